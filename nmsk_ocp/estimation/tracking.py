"""State estimation by tracking: joint angles fitted with the skeleton's dynamics, so the model is
compared with a measurement through a residual torque and the kinematics, not through
twice-differentiated angles.

Inverse dynamics differentiates the measured angles twice, so white angle noise reaches the
target torques amplified by ``omega^2`` times the body's inertia: 0.05 deg of motion-capture
jitter, low-passed at 6 Hz, leaves 16 / 10 / 5 N m (ankle / knee / hip) in a 12 s multisine,
more than the effects the diagnosis looks for. Tracking asks instead which trajectory the model
could have produced. Over the angles ``q_k`` (3 per sample) it minimises

    sum_k |(q_k - q_meas,k) / sigma_q|^2  +  sum_k |r_k / sigma_r|^2,
    r_k = ID(q_k, qdot_k, qddot_k, deck_k) - tau_muscle(q_k, qdot_k, a_k)

with ``qdot_k``, ``qddot_k`` the central differences of the ``q`` being fitted, ``a_k`` the
activations of the trial's envelopes (data here), ``sigma_q`` each joint's white angle noise
(Winter's intercept, :func:`nmsk_ocp.signals.residual_analysis.cutoff_check`) and ``sigma_r`` [N m] the
size of residual torque the model is expected to leave. ``r`` is the residual torque the
skeleton needs on top of the muscles to follow the measured motion within its noise: where the
model lacks an effect, ``r`` carries it.

Both terms come from the model's own CasADi functions (``inverse_dynamics``, ``joint_torques``);
the Jacobians of ``r`` with respect to ``q``, ``qdot`` and ``qddot`` per sample are CasADi's, and
the problem's banded Jacobian is their chain through the difference stencil. The cost is a sum
of squares, solved by Gauss-Newton with a sparse solve (the problem is nearly linear: a few
iterations from the filtered angles).

A compliant tendon's fibre lengths are computed once along the filtered angles and held during
the tracking (the angle changes are hundredths of a degree).

Measured on a 12 s multisine of one subject with 0.05 deg of white angle noise
(docs/calibration.md section 9; ``tests/test_state_estimation.py``): the truth model's residual
falls from 16.1 / 10.3 / 4.9 N m (the 6 Hz pipeline) to 0.4 / 0.6 / 0.7 N m. A hidden joint
damping (0.33 N m RMS at the ankle on this trial) is recovered whole on clean data, where the
6 Hz filter's own distortion leaves 0.9 N m in inverse dynamics; under the noise, at 0.87 of
its size.

Example
-------
>>> est = track_states(model, trial, p)                       # doctest: +SKIP
>>> est.residual.shape, est.angle_misfit_deg                  # doctest: +SKIP
((3, 1201), {'ankle': 0.048, 'knee': 0.044, 'hip': 0.044})
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import JOINTS
from nmsk_ocp.estimation.config import TRACKING_RESIDUAL_SIGMA

#: The residual torque [N m] the model is expected to leave, by default (``sigma_r``): the trade
#: between the angle noise let through and the model error absorbed into the angles. Measured on
#: the 12 s multisine of the module docstring at 0.05 deg: sigma_r = 1 / 3 / 10 N m leaves
#: 0.1 / 0.4 / 1.9 N m of the noise at the ankle, keeps 0.66 / 0.87 / 0.97 of a hidden damping's
#: torque there, and 63 / 92 / 98 % of a 7 N m error of wrong muscle strengths.
RESIDUAL_SIGMA = TRACKING_RESIDUAL_SIGMA
#: The smallest angle noise [deg] the tracking assumes (clean data: Winter's intercept is ~0).
MIN_ANGLE_SIGMA_DEG = 0.005
#: Gauss-Newton stops, converged, when no angle moves by more than this [rad], or when the
#: Gauss-Newton decrement (twice the predicted decrease of the objective) is below DECREMENT_TOL of
#: the objective; otherwise it stops after MAX_ITERATIONS and says so (``converged`` False).
STEP_TOL = 1e-8
DECREMENT_TOL = 1e-10
MAX_ITERATIONS = 20


@dataclass
class TrackedStates:
    """The result of :func:`track_states` (a plain object).

    ``q``, ``qdot``, ``qddot`` (3, N) [rad, rad/s, rad/s^2]: the estimated kinematics;
    ``residual`` (3, N) [N m]: the residual torque ``r``; ``muscle_torque`` (3, N) [N m]: the
    model's joint torques along ``q`` (in both, the two end samples, where the central
    differences are not defined, take their neighbours' values);
    ``angle_misfit_deg``: per joint, the RMS of ``q - q_measured`` [deg]; ``sigma_q_deg`` per joint
    and ``sigma_r`` [N m]: the weights used; ``iterations``; ``converged``: whether Gauss-Newton
    met its stopping test (:data:`STEP_TOL`, :data:`DECREMENT_TOL`) before :data:`MAX_ITERATIONS`;
    ``last_step`` [rad]: the largest angle change of the last iteration; ``decrement`` [1]: the
    last Gauss-Newton decrement.
    """

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    residual: np.ndarray
    muscle_torque: np.ndarray
    angle_misfit_deg: dict
    sigma_q_deg: dict
    sigma_r: float
    iterations: int
    converged: bool = True
    last_step: float = 0.0
    decrement: float = 0.0

    @property
    def target(self) -> np.ndarray:
        """The torque the skeleton needs along ``q`` [N m] (3, N): muscles plus residual."""
        return self.muscle_torque + self.residual


def _stencil_function(model):
    """Per sample: ``r`` and its Jacobians with respect to ``q``, ``qdot``, ``qddot`` (3 x 3 each)."""
    def build():
        q, qd, qdd = ca.SX.sym("q", 3), ca.SX.sym("qdot", 3), ca.SX.sym("qddot", 3)
        deck, a = ca.SX.sym("deck", 9), ca.SX.sym("a", 7)
        p = ca.SX.sym("p", model.p0.size)
        jt = model.function("joint_torques")
        extra = [ca.SX.sym("LM", 7)] if model.compliant else []
        tau = jt(q, qd, a, *extra, p)
        r = model.function("inverse_dynamics")(q, qd, qdd, deck, p) - tau
        return ca.Function("tracking_residual", [q, qd, qdd, deck, a, *extra, p],
                           [r, ca.jacobian(r, q), ca.jacobian(r, qd), ca.jacobian(r, qdd), tau],
                           ["q", "qdot", "qddot", "deck", "a", *(["LM"] if extra else []), "p"],
                           ["r", "dr_dq", "dr_dqdot", "dr_dqddot", "tau"])
    return model.cached(("tracking_residual",), build)


def _mapped(model, n):
    f = _stencil_function(model)
    return model.cached(("tracking_residual_map", int(n)),
                        lambda: f.map(f"tracking_residual_map{n}", "serial", n, [f.index_in("p")], []))


def _differences(Q, dt):
    """Central first and second differences of ``Q`` (3, N) at the interior samples."""
    return (Q[:, 2:] - Q[:, :-2]) / (2 * dt), (Q[:, 2:] - 2 * Q[:, 1:-1] + Q[:, :-2]) / dt ** 2


def track_states(model, trial, p=None, activation=None, sigma_q_deg=None, sigma_r: float = RESIDUAL_SIGMA,
                 fibre_lengths=None) -> TrackedStates:
    """Estimate a trial's kinematics with the model's dynamics (see the module docstring).

    Parameters
    ----------
    model : Model
    trial : CalibrationTrial
        A prepared trial with its raw angles (``raw_q`` [rad]): the measurement tracked; its
        filtered ``q`` is the starting point.
    p : array, optional
        The model's parameter vector (default ``model.p0``).
    activation : array (7, N), optional
        The activations of the trial's envelopes at ``p`` (computed when not given).
    sigma_q_deg : float or (3,), optional
        The white angle noise [deg] per joint; default Winter's intercept of the raw angles
        (at least :data:`MIN_ANGLE_SIGMA_DEG`).
    sigma_r : float
        [N m] the residual torque the model is expected to leave (:data:`RESIDUAL_SIGMA`).
    fibre_lengths : array (7, N), optional
        A compliant tendon's fibre lengths [m] (default: along the filtered angles).

    Returns
    -------
    TrackedStates

    Example
    -------
    >>> est = track_states(model, trial, res.p)                   # doctest: +SKIP
    >>> float(np.sqrt(np.mean(est.residual[0] ** 2)))             # doctest: +SKIP
    0.41
    """
    raw = getattr(trial, "raw_q", None)
    if raw is None:
        raise DataError(f"{trial.name}: tracking needs the measured angles (the trial gave derivatives, so "
                        f"nothing was filtered); use the inverse-dynamics target")
    if not sigma_r or sigma_r <= 0:
        raise DataError(f"tracking: sigma_r must be a positive torque [N m], got {sigma_r!r}")
    p = model.p0 if p is None else np.asarray(p, float)
    n, dt = trial.n, trial.dt
    if n < 5:
        raise DataError(f"{trial.name}: tracking needs at least 5 samples, got {n}")
    if activation is None:
        activation = np.array(model.activation_series(n, dt)(trial.emg, p)[2])
    A = np.asarray(activation, float)
    if sigma_q_deg is None:
        from nmsk_ocp.signals.residual_analysis import cutoff_check
        chk = cutoff_check(np.degrees(raw), 1.0 / dt, trial.cutoff_hz or 6.0)
        sigma_q_deg = [chk["per_joint"][j]["noise_deg"] for j in JOINTS]
    sq = np.maximum(np.broadcast_to(np.asarray(sigma_q_deg, float), (3,)), MIN_ANGLE_SIGMA_DEG)
    wq = 1.0 / np.radians(sq) ** 2                       # per joint
    extra = []
    if model.compliant:
        if fibre_lengths is None:
            from nmsk_ocp.model.series import compliant_fibre_series
            fibre_lengths = compliant_fibre_series(model, trial.q, trial.qdot, A, dt, p)
        extra = [np.asarray(fibre_lengths, float)[:, 1:-1]]
    F = _mapped(model, n - 2)
    deck = np.asarray(trial.deck, float)[:, 1:-1]
    a_in = A[:, 1:-1]
    qm = np.asarray(raw, float)
    Q = np.array(trial.q, float)
    m = n - 2
    # the stencil: r_k (rows 3k..3k+2 over the interior) depends on q_(k), q_(k+1), q_(k+2) (columns
    # 3k.., all samples), through qdot = (q+ - q-) / 2dt and qddot = (q+ - 2q + q-) / dt^2
    k, i, j = np.arange(m)[:, None, None], np.arange(3)[None, :, None], np.arange(3)[None, None, :]
    rows = np.tile(np.broadcast_to(3 * k + i, (m, 3, 3)).ravel(), 3)
    cols = np.concatenate([np.broadcast_to(3 * (k + s) + j, (m, 3, 3)).ravel() for s in range(3)])
    Wq = sp.diags(np.tile(wq, n))
    def objective(Q):
        """Half the weighted sum of squares: angle misfits and residual torques [1]."""
        qd, qdd = _differences(Q, dt)
        r = np.asarray(F(Q[:, 1:-1], qd, qdd, deck, a_in, *extra, p)[0])
        e = (Q - qm).T.ravel()
        return 0.5 * float(e @ (Wq @ e) + np.sum(r ** 2) / sigma_r ** 2)

    it, converged, decrement, step = 0, False, np.inf, np.inf
    for it in range(1, MAX_ITERATIONS + 1):
        qd, qdd = _differences(Q, dt)
        r, Jq, Jqd, Jqdd, _ = (np.asarray(v) for v in F(Q[:, 1:-1], qd, qdd, deck, a_in, *extra, p))
        # mapped Jacobians come side by side: (3, 3 m) -> (m, 3, 3)
        Jq, Jqd, Jqdd = (J.reshape(3, m, 3).transpose(1, 0, 2) for J in (Jq, Jqd, Jqdd))
        blocks = (-Jqd / (2 * dt) + Jqdd / dt ** 2, Jq - 2 * Jqdd / dt ** 2, Jqd / (2 * dt) + Jqdd / dt ** 2)
        J = sp.csr_matrix((np.concatenate([B.ravel() for B in blocks]), (rows, cols)), shape=(3 * m, 3 * n))
        e = (Q - qm).T.ravel()                          # sample-major, as the columns of J
        rv = r.T.ravel()
        f = 0.5 * float(e @ (Wq @ e) + np.sum(r ** 2) / sigma_r ** 2)      # objective(Q), from this r
        H = (Wq + (J.T @ J) / sigma_r ** 2).tocsc()
        g = Wq @ e + J.T @ rv / sigma_r ** 2
        dx = spl.spsolve(H, -g)
        if not np.all(np.isfinite(dx)):
            raise SolverError(f"{trial.name}: the tracking's Gauss-Newton step is not finite (iteration {it})")
        decrement = float(-g @ dx)                      # the Gauss-Newton decrement: the model's decrease x 2
        # a backtracking line search: the full step unless it raises the objective (the linearised
        # dynamics overshoot), then halved until it lowers it (Armijo, 1e-4 of the predicted decrease)
        alpha = 1.0
        while True:
            Qt = Q + alpha * dx.reshape(n, 3).T
            ft = objective(Qt)
            if ft <= f - 1e-4 * alpha * 0.5 * decrement or alpha < 2 ** -10:
                break
            alpha /= 2
        Q = Qt
        step = alpha * float(np.abs(dx).max())
        if step < STEP_TOL or decrement <= DECREMENT_TOL * max(ft, 1.0):
            converged = True
            break
    qd, qdd = _differences(Q, dt)
    r, _, _, _, tau = (np.asarray(v) for v in F(Q[:, 1:-1], qd, qdd, deck, a_in, *extra, p))
    def pad(X):
        """The interior samples' series, its end values repeated at the two end samples."""
        return np.hstack([X[:, :1], X, X[:, -1:]])
    qdot = np.gradient(Q, dt, axis=1)
    qddot = pad(qdd)
    qdot[:, 1:-1] = qd
    misfit = np.degrees(np.sqrt(np.mean((Q - qm) ** 2, axis=1)))
    return TrackedStates(Q, qdot, qddot, pad(r), pad(tau), dict(zip(JOINTS, map(float, misfit))),
                         dict(zip(JOINTS, map(float, sq))), float(sigma_r), it, converged, float(step),
                         float(decrement))

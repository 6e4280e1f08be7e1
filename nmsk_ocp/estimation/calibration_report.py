"""Calibration results and reporting: time series, RMSE tables, identifiability (docs/calibration.md).

:func:`trial_series` evaluates a trial through the model at a parameter
vector (target and model torques, activations, musculotendon forces,
energetics, joint power), :func:`torque_series` only its target and model
torques; :func:`rmse_table` and :func:`pooled_rmse` the
torque errors; :class:`CalibrationResult` is what a calibration returns;
:func:`identifiability` names parameters at their bounds or not determined
by the data; :class:`ProgressCallback` prints Ipopt's iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.estimation.calibration_setup import CalibrationTrial
from nmsk_ocp.signals.statistics import effective_sample_size


def _muscle_inputs(model, trial: CalibrationTrial, p, a) -> dict:
    """The inputs of the model's muscle Functions on a trial at activations ``a`` (7, N):
    ``q``, ``qdot``, ``a`` and, for a compliant tendon, the fibre lengths ``LM``."""
    args = {"q": trial.q, "qdot": trial.qdot, "a": a}
    if model.compliant:
        from nmsk_ocp.model.series import compliant_fibre_series
        args["LM"] = compliant_fibre_series(model, trial.q, trial.qdot, a, trial.dt, p)
    return args


def target_torques(model, trial: CalibrationTrial, p=None) -> np.ndarray:
    """The joint torques (3, N) [N m] a calibration fits on a trial: the measured ones
    (``trial.target == "measured"``), else inverse dynamics at ``p`` (default ``p0``).

    Examples
    --------
    >>> target_torques(model, trial).shape                 # doctest: +SKIP
    (3, 2001)
    """
    if trial.target == "measured":
        return np.asarray(trial.measured_torque, float)
    p = model.p0 if p is None else np.asarray(p, float)
    return model.evaluate("inverse_dynamics", p=p, q=trial.q, qdot=trial.qdot, qddot=trial.qddot,
                          deck=trial.deck)["tau"]


def torque_series(model, trial: CalibrationTrial, p=None):
    """``(target, model)`` joint torques (3, N) [N m] of a trial at ``p`` (default ``p0``):
    only what the torque error needs (cheaper than :func:`trial_series`).

    Examples
    --------
    >>> target, tau = torque_series(model, trial)          # doctest: +SKIP
    >>> float(np.sqrt(np.mean((target - tau) ** 2)))       # doctest: +SKIP
    4.2
    """
    p = model.p0 if p is None else np.asarray(p, float)
    a = np.array(model.activation_series(trial.n, trial.dt)(trial.emg, p)[2])
    return _torques(model, trial, p, _muscle_inputs(model, trial, p, a))


def _torques(model, trial, p, args):
    """``(target, model)`` torques of a trial given its muscle inputs ``args``; for a tracking
    target, the model's torques along the kinematics it tracked, and those plus the residual
    torque it needed (:func:`nmsk_ocp.estimation.tracking.track_states`)."""
    if trial.target == "tracking":
        from nmsk_ocp.estimation.tracking import track_states
        est = track_states(model, trial, p, args["a"], sigma_r=trial.residual_sigma, fibre_lengths=args.get("LM"))
        return est.target, est.muscle_torque
    return target_torques(model, trial, p), model.evaluate("joint_torques", p=p, **args)["tau"]


def trial_series(model, trial: CalibrationTrial, p=None) -> dict:
    """Numeric time series of a trial at ``p`` (default ``p0``): target and model torques,
    activations, musculotendon forces and energetics. Arrays have samples as columns."""
    p = model.p0 if p is None else np.asarray(p, float)
    Ed, U, A = (np.array(v) for v in model.activation_series(trial.n, trial.dt)(trial.emg, p))
    args = _muscle_inputs(model, trial, p, A)
    mt = model.evaluate("musculotendon", p=p, **args)
    tau_target, tau_model = _torques(model, trial, p, args)
    ener = model.evaluate("energetics", p=p, **{**args, "u": U})
    joint_power = model.evaluate("joint_power", p=p, tau=tau_target, qdot=trial.qdot)["power"].ravel()
    return {"time": trial.time, "tau_target": tau_target, "tau_model": tau_model, "activation": A,
            "excitation": U, "FT": mt["FT"], "lM": mt["lM"], "VM": mt["VM"], "VMT": mt["VMT"],
            "energy_rate": ener["total"].ravel(),
            "Edot": ener["Edot"], "joint_power": joint_power}


def rmse_table(model, trials, p=None) -> dict:
    """Per trial and joint RMSE [N m] between target and model torques: ``{trial: {joint: value}}``."""
    out = {}
    for tr in trials:
        target, tau = torque_series(model, tr, p)
        r = np.sqrt(np.mean((target - tau) ** 2, axis=1))
        out[tr.name] = dict(zip(JOINTS, map(float, r)))
    return out


def pooled_rmse(model, trials, p=None) -> dict:
    """Per joint RMSE [N m] pooling every sample of ``trials``, and its norm: ``{joint: value, "norm": ..}``."""
    ss, n = np.zeros(3), 0
    for tr in trials:
        target, tau = torque_series(model, tr, p)
        ss += np.sum((target - tau) ** 2, axis=1)
        n += tr.n
    r = np.sqrt(ss / n)
    return {**dict(zip(JOINTS, map(float, r))), "norm": float(np.linalg.norm(r))}


@dataclass
class CalibrationResult:
    """The outcome of a calibration: a plain object that can be saved and reopened.

    ``x`` decision values by name; ``scale`` and ``fiso`` per muscle [N];
    ``p`` the full calibrated parameter vector; ``rmse_before`` / ``rmse_after``
    per training trial and joint [N m]; ``status`` Ipopt's return status;
    ``success``; ``iterations``; ``wall_time`` [s]; ``at_bounds`` and
    ``not_identifiable`` (name -> reason); ``history`` (per-iteration cost and
    per-joint RMSE).
    """

    model: object
    free: list
    x: dict
    p: np.ndarray
    status: str
    success: bool
    iterations: int
    wall_time: float
    cost: float
    rmse_before: dict
    rmse_after: dict
    at_bounds: dict = field(default_factory=dict)
    not_identifiable: dict = field(default_factory=dict)
    standard_error: dict = field(default_factory=dict)
    history: list = field(default_factory=list)

    @property
    def scale(self) -> dict:
        """Fiso scale per muscle (calibrated value / nominal value of the model)."""
        v = self.model.values(self.p)
        return {m: v[f"{m}.Fiso"] / self.model.p0[self.model.index[f"{m}.Fiso"]] for m in MUSCLES}

    @property
    def fiso(self) -> dict:
        """Calibrated Fiso per muscle [N] (one leg)."""
        v = self.model.values(self.p)
        return {m: v[f"{m}.Fiso"] for m in MUSCLES}

    def calibrated_parameters(self):
        """The calibrated :class:`~nmsk_ocp.model.parameters.ModelParameters` (effects included)."""
        P = self.model.to_parameters(self.p)
        P.name = f"{self.model.parameters.name}-calibrated"
        return P

    def calibrated_model(self):
        """A model built from the calibrated parameters (same structure and effects: the
        parameters carry the muscle model, fibre velocity and activation smoothing)."""
        from nmsk_ocp.model.assembly import build_model
        return build_model(self.calibrated_parameters())


class ProgressCallback(ca.Callback):
    """Ipopt iteration callback: one line per iteration with the cost and per-joint RMSE."""

    def __init__(self, cal, resid):
        ca.Callback.__init__(self)
        self.cal, self.resid, self.k = cal, resid, 0
        self.nx = len(cal.free)
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("f",):
            return ca.Sparsity.scalar()
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        x = np.array(arg[0]).ravel()
        R = np.array(self.resid(x)[1])
        rm = np.sqrt(np.mean(R**2, axis=1))
        cost = float(arg[1])
        self.cal._history.append({"iteration": self.k, "cost": cost, **dict(zip(JOINTS, map(float, rm)))})
        print(f"{self.k:4d} {cost:12.6g} " + " ".join(f"{v:11.3f}" for v in rm)
              + f" {np.linalg.norm(rm):8.3f}", file=self.cal.stream, flush=True)
        self.k += 1
        return [0]


#: A scale is called determined when two standard errors are within this fraction of its value.
DETERMINED_WITHIN = 0.05


def independent_samples(r, trials) -> float:
    """The independent samples in a calibration's scaled residual ``r`` = vec(R) / sqrt(N)
    (R: 3 joints x the trials' samples, trial after trial), per joint and trial."""
    R = np.asarray(r, float).reshape((3, -1), order="F")
    edges = np.cumsum([0] + [t.n for t in trials])
    blocks = [R[:, a:b] for a, b in zip(edges[:-1], edges[1:])] if edges[-1] == R.shape[1] else [R]
    return effective_sample_size(blocks)


def identifiability(free, x, J, r, trials, model):
    """Parameters at their bounds, parameters the data do not constrain, standard errors.

    ``J`` is the Jacobian of the scaled residual (cost = 0.5 |r|^2). A parameter is
    not identifiable when, with each variable measured in units of its bound range,
    its Jacobian column carries less than 1e-3 of the largest column's squared norm,
    or it dominates (|component| > 0.5) an eigenvector of J^T J whose eigenvalue is
    below 1e-6 of the largest (a flat direction), or when its standard error (from
    the Gauss-Newton covariance, counted over the residual's independent samples, and
    including any Gaussian prior) exceeds 10% of its bound range, or, for a scale, when
    two standard errors exceed :data:`DETERMINED_WITHIN` (5%) of its value. Muscles whose
    envelope is near zero in every training trial are named with that reason.
    """
    rng = np.array([f.upper - f.lower for f in free])
    at_bounds = {}
    for f, v, w in zip(free, x, rng):
        if v - f.lower < 1e-3 * w:
            at_bounds[f.name] = f"at its lower bound {f.lower:g}"
        elif f.upper - v < 1e-3 * w:
            at_bounds[f.name] = f"at its upper bound {f.upper:g}"
    Js = J * rng[None, :]
    col = np.sum(Js**2, axis=0)
    not_id = {}
    cmax = col.max() if col.size else 0.0
    for f, c in zip(free, col):
        if cmax == 0 or c < 1e-3 * cmax:
            not_id[f.name] = (f"flat direction: its effect on the torques is {np.sqrt(c / cmax) if cmax else 0:.1e} "
                              f"of the strongest parameter's over its bound range")
    H = Js.T @ Js
    w_, V = np.linalg.eigh(H)
    for k in range(len(w_)):
        if w_[k] < 1e-6 * w_.max():
            for j in np.nonzero(np.abs(V[:, k]) > 0.5)[0]:
                not_id.setdefault(free[j].name, f"flat direction of the Jacobian (eigenvalue "
                                                f"{w_[k] / w_.max():.1e} of the largest)")
    emg_rms = np.sqrt(np.mean(np.hstack([t.emg for t in trials]) ** 2, axis=1))
    for i, m in enumerate(MUSCLES):
        if emg_rms[i] < 0.005:
            for f in free:
                if any(t.startswith(f"{m}.") for t in f.targets) and len(f.targets) == 1:
                    not_id[f.name] = (not_id.get(f.name, "") + ("; " if f.name in not_id else "")
                                      + f"{m}'s EMG is near zero in every training trial (RMS {emg_rms[i]:.4f}): "
                                        f"only passive force depends on it")
    # standard errors from the Gauss-Newton covariance sigma^2 (J^T J)^-1 (residual r = R / sqrt(N)),
    # inflated by the residual's own autocorrelation: filtered torque residuals hold far fewer
    # independent samples than samples (nmsk_ocp.signals.statistics, shared with the diagnosis criterion)
    N = r.size
    s2 = float(r @ r) * N / max(N - len(free), 1)     # variance of one torque residual [N m]^2
    inflation = N / max(independent_samples(r, trials), 1.0)
    # the posterior precision: the data's, plus each Gaussian prior's 1 / sd^2
    prior_precision = np.diag([0.0 if f.prior is None else 1.0 / f.prior[1] ** 2 for f in free])
    try:
        cov = np.linalg.pinv(J.T @ J * N / (s2 * inflation) + prior_precision)
        se = {f.name: float(np.sqrt(max(cov[j, j], 0))) for j, f in enumerate(free)}
    except np.linalg.LinAlgError:
        se = {}
    for f, w, v in zip(free, rng, x):
        if f.name not in se or f.name in not_id:
            continue
        if se[f.name] > 0.1 * w:
            not_id[f.name] = (f"poorly determined: standard error {se[f.name]:.3g} is "
                              f"{100 * se[f.name] / w:.0f}% of its bound range")
        elif f.scale and 2 * se[f.name] > DETERMINED_WITHIN * abs(v):
            not_id[f.name] = (f"poorly determined: the data pin it to +-{200 * se[f.name] / abs(v):.0f}% "
                              f"(2 standard errors), not to {100 * DETERMINED_WITHIN:.0f}%")
    return at_bounds, not_id, se

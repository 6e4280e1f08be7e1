"""Time series over sampled trials: the compliant tendon's fibre lengths.

The compliant tendon is stiff (time constants well below a millisecond), so
on sampled data its fibre length is integrated by implicit Euler steps, each
solved by Newton's method (a CasADi ``rootfinder``), run over the trial with
``mapaccum``. The result is a CasADi Function of the joint angles, the
activations and ``p``, differentiable (implicit function theorem), so a
calibration with ``tendon_compliance`` gets exact Jacobians. Every step's
residual is an output too, and checked (:func:`check_fibre_series`): a step
Newton did not solve is a :class:`~nmsk_ocp.base.errors.SolverError` naming its
time, muscle and residual, never a silent number.

Example
-------
>>> import numpy as np, nmsk_ocp as nm
>>> from nmsk_ocp.model.series import compliant_fibre_series
>>> m = nm.build_model("consistent", effects=["tendon_compliance"])
>>> q = np.tile(np.radians([[20.0], [-40.0], [30.0]]), (1, 50))
>>> LM = compliant_fibre_series(m, q, np.zeros_like(q), np.full((7, 50), 0.2), 0.01)
>>> bool(np.allclose(LM[:, 0], LM[:, -1]))       # isometric: stays at equilibrium
True
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import SolverError
from nmsk_ocp.base.names import MUSCLES, N_MUSCLES

#: Largest implicit-Euler residual per L0 (``LM - LM_prev - dt VM``) accepted as a solved step.
FIBRE_STEP_TOL = 1e-8


def fibre_series_function(model, n: int, dt: float) -> ca.Function:
    """``(LM0 [7], Q [3 x n], A [7 x n], p) -> (LM [7 x n], residual [7 x n])``: implicit-Euler
    fibre lengths [m] and each step's residual per L0 (0 in the first column).

    ``LM[:, 0] = LM0``; ``LM[:, k]`` solves ``LM - LM[:, k-1] - dt VM(LM, q_k, a_k) = 0``; check the
    residual with :func:`check_fibre_series` (Newton's failures are not exceptions inside CasADi).
    """
    if not model.compliant:
        raise ValueError("fibre_series_function needs a model with tendon_compliance")
    return model.cached(("fibre_series", int(n), round(float(dt), 12)), lambda: _fibre_series(model, int(n), dt))


def _fibre_series(model, n, dt):
    q, a, LM, LMp = (ca.SX.sym(k, d) for k, d in (("q", 3), ("a", N_MUSCLES), ("LM", N_MUSCLES),
                                                   ("LMp", N_MUSCLES)))
    VM = model.musculotendon_expressions(q, ca.SX.zeros(3), a, LM)["VM"]
    res = LM - LMp - dt * VM
    g = ca.Function("g", [LM, ca.vertcat(LMp, q, a, model.p)], [res])
    scaled = ca.Function("g_per_L0", [LM, ca.vertcat(LMp, q, a, model.p)], [res / model.muscle_vector("L0")])
    rf = ca.rootfinder("fibre_step", "newton", g, {"abstol": 1e-12, "max_iter": 60, "error_on_fail": False})
    LMp_, q_, a_, p_ = ca.MX.sym("LMp", 7), ca.MX.sym("q", 3), ca.MX.sym("a", 7), ca.MX.sym("p", model.p.numel())
    prm = ca.vertcat(LMp_, q_, a_, p_)
    LMn = rf(LMp_, prm)
    step = ca.Function("step", [LMp_, q_, a_, p_], [LMn, scaled(LMn, prm)])
    LM0 = ca.MX.sym("LM0", 7)
    Q, A, P = ca.MX.sym("Q", 3, n), ca.MX.sym("A", 7, n), ca.MX.sym("p", model.p.numel())
    if n == 1:
        out, R = LM0, ca.MX.zeros(N_MUSCLES, 1)
    else:
        LMs, Rs = step.mapaccum("fibres", n - 1)(LM0, Q[:, 1:], A[:, 1:], P)
        out, R = ca.horzcat(LM0, LMs), ca.horzcat(ca.MX.zeros(N_MUSCLES, 1), Rs)
    return ca.Function("fibre_series", [LM0, Q, A, P], [out, R], ["LM0", "Q", "A", "p"], ["LM", "residual"])


def check_fibre_series(residual, dt, t0=0.0, where="compliant fibre lengths", tol=FIBRE_STEP_TOL):
    """Raise :class:`~nmsk_ocp.base.errors.SolverError` when a step's residual (7, n; per L0, the second
    output of :func:`fibre_series_function`) exceeds ``tol`` or is not finite, naming the first such
    sample's time [s] (``t0 + k dt``), its muscle and residual, and how many samples failed."""
    R = np.abs(np.asarray(residual, float))
    bad = ~(R <= tol)                               # NaN counts as a failure
    if not bad.any():
        return
    cols = np.flatnonzero(bad.any(axis=0))
    k = int(cols[0])
    i = int(np.flatnonzero(bad[:, k])[0])
    raise SolverError(f"{where}: Newton's implicit-Euler step did not converge at {cols.size} sample(s), first "
                      f"at t = {t0 + k * dt:.4g} s ({MUSCLES[i]}, residual {R[i, k]:.3g} per L0 > {tol:g}); "
                      f"check the activations and joint angles there (a fibre the tendon cannot balance)")


def compliant_fibre_series(model, q, qdot, A, dt, p=None, t0=0.0) -> np.ndarray:
    """Fibre lengths (7, N) [m] of a compliant-tendon model along joint angles ``q`` (3, N) [rad]
    driven by activations ``A`` (7, N), starting from static equilibrium at the first sample.

    Both rootfinders are checked: the equilibrium (``Model.equilibrium_fibre_length``) and every
    implicit-Euler step (:func:`check_fibre_series`; ``t0`` [s] is the first sample's time in the
    message). A failure is a :class:`~nmsk_ocp.base.errors.SolverError`."""
    p = model.p0 if p is None else np.asarray(p, float)
    q = np.asarray(q, float)
    LM0 = model.equilibrium_fibre_length(q[:, 0], np.asarray(A, float)[:, 0], p)
    F = fibre_series_function(model, q.shape[1], dt)
    LM, R = F(LM0, q, A, p)
    check_fibre_series(R, dt, t0)
    return np.array(LM)

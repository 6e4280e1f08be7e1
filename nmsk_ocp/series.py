"""Time series over sampled trials: the compliant tendon's fibre lengths.

The compliant tendon is stiff (time constants well below a millisecond), so
on sampled data its fibre length is integrated by implicit Euler steps, each
solved by Newton's method (a CasADi ``rootfinder``), run over the trial with
``mapaccum``. The result is a CasADi Function of the joint angles, the
activations and ``p``, differentiable (implicit function theorem), so a
calibration with ``tendon_compliance`` gets exact Jacobians.

Example
-------
>>> import numpy as np, nmsk_ocp as nm
>>> from nmsk_ocp.series import compliant_fibre_series
>>> m = nm.build_model("consistent", effects=["tendon_compliance"])
>>> q = np.tile(np.radians([[20.0], [-40.0], [30.0]]), (1, 50))
>>> LM = compliant_fibre_series(m, q, np.zeros_like(q), np.full((7, 50), 0.2), 0.01)
>>> bool(np.allclose(LM[:, 0], LM[:, -1]))       # isometric: stays at equilibrium
True
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .names import N_MUSCLES


def fibre_series_function(model, n: int, dt: float) -> ca.Function:
    """``(LM0 [7], Q [3 x n], A [7 x n], p) -> LM [7 x n]``: implicit-Euler fibre lengths [m].

    ``LM[:, 0] = LM0``; ``LM[:, k]`` solves ``LM - LM[:, k-1] - dt VM(LM, q_k, a_k) = 0``.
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
    rf = ca.rootfinder("fibre_step", "newton", g, {"abstol": 1e-12, "max_iter": 60, "error_on_fail": False})
    LMp_, q_, a_, p_ = ca.MX.sym("LMp", 7), ca.MX.sym("q", 3), ca.MX.sym("a", 7), ca.MX.sym("p", model.p.numel())
    step = ca.Function("step", [LMp_, q_, a_, p_], [rf(LMp_, ca.vertcat(LMp_, q_, a_, p_))])
    LM0 = ca.MX.sym("LM0", 7)
    Q, A, P = ca.MX.sym("Q", 3, n), ca.MX.sym("A", 7, n), ca.MX.sym("p", model.p.numel())
    out = LM0 if n == 1 else ca.horzcat(LM0, step.mapaccum("fibres", n - 1)(LM0, Q[:, 1:], A[:, 1:], P))
    return ca.Function("fibre_series", [LM0, Q, A, P], [out], ["LM0", "Q", "A", "p"], ["LM"])


def compliant_fibre_series(model, q, qdot, A, dt, p=None) -> np.ndarray:
    """Fibre lengths (7, N) [m] of a compliant-tendon model along joint angles ``q`` (3, N) [rad]
    driven by activations ``A`` (7, N), starting from static equilibrium at the first sample."""
    p = model.p0 if p is None else np.asarray(p, float)
    q = np.asarray(q, float)
    LM0 = model.equilibrium_fibre_length(q[:, 0], np.asarray(A, float)[:, 0], p)
    F = fibre_series_function(model, q.shape[1], dt)
    return np.array(F(LM0, q, A, p))

"""Parameter checks: fibre-length operating ranges and inconsistent parameters (``nmsk check``).

Also derives the shipped ``consistent`` parameter set (docs/model.md section 9), so
that its numbers are reproducible: Table 2.1 with every tendon slack length
re-set so that the fibre sits at its optimal length (``lM = 1``) in the
thesis's semi-squat ``q* = (20, -40, 30) deg``, ``Ls = LMT(q*) - L0 cos(alpha0)``
(the construction of the benchmark model, docs/benchmarks.md section 1, whose numbers it reproduces);
``L0``, ``Fiso``, ``alpha0`` and ``fFT`` are Table 2.1's. Alternatives that
were measured (README, "Parameter sets"): optimal at the middle of each LMT
range leaves SOL at lM = 1.48 in the semi-squat (2.3 kN of passive force per
leg); scaling ``L0`` and ``Ls`` together changes ``Vmax`` and the muscle
masses and gives wider ranges for every muscle.

Example
-------
>>> from nmsk_ocp.model.check import operating_ranges
>>> rows = operating_ranges("consistent")
>>> 0.7 < rows["VAS"]["lM_min"] < 1.0 < rows["VAS"]["lM_max"] < 1.3
True
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES, REFERENCE_POSTURE_DEG
from nmsk_ocp.model.parameters import load_parameters
from nmsk_ocp.physics import contraction as con
from nmsk_ocp.physics.geometry import Geometry


def _grid(n):
    grids = [np.linspace(*JOINT_RANGES_DEG[j], n) for j in JOINTS]
    return np.array(np.meshgrid(*grids, indexing="ij")).reshape(3, -1)


def operating_ranges(parameters="consistent", n: int = 21, posture_deg=None) -> dict:
    """Normalized fibre-length range of each muscle over a grid of the joint ranges (rigid tendon).

    Returns ``{muscle: {"LMT_min", "LMT_max" [m], "lM_min", "lM_max", "lM_ref",
    "slack_fraction", "flags": [...]}}``; ``lM_ref`` at the reference posture
    (default the semi-squat 20/-40/30 deg); ``slack_fraction`` is the share of
    the grid where the tendon slack length exceeds the musculotendon length.
    """
    from nmsk_ocp.model.assembly import build_model
    P = load_parameters(parameters)
    model = build_model(P)
    vals = model.effective_values()
    geo = model.geometry
    Q = _grid(n)
    L = np.array(geo.functions["LMT"].map(Q.shape[1])(Q))
    ref = np.array([(posture_deg or REFERENCE_POSTURE_DEG)[j] for j in JOINTS], float).reshape(3, 1)
    # the model's rigid-tendon fibre lengths (docs/model.md section 2) and its fL curve
    LM = model.evaluate("rigid_fibre_length", q=np.radians(Q))["LM"]
    LM_ref = model.evaluate("rigid_fibre_length", q=np.radians(ref))["LM"].ravel()
    x = ca.SX.sym("lM")
    fL = ca.Function("fL", [x, model.p], [con.active_force_length(x, model.P("curves.gammaL"))])
    out = {}
    for i, m in enumerate(MUSCLES):
        L0, Ls = vals[f"{m}.L0"], vals[f"{m}.Ls"]
        lms = LM[i] / L0
        slack = float(np.mean(L[i] <= Ls))
        flags = []
        if slack == 1.0:
            flags.append(f"tendon slack length Ls = {Ls:.4f} m exceeds the musculotendon length "
                         f"({L[i].min():.3f}-{L[i].max():.3f} m) everywhere: the fibre sits at LM = h, "
                         f"its force does not depend on the posture")
        elif slack > 0:
            flags.append(f"Ls exceeds LMT in {100 * slack:.0f}% of the joint-range grid (fibre at its shortest there)")
        if lms.max() < 0.5 or lms.min() > 1.5:
            flags.append(f"fibre far from optimal length everywhere (lM {lms.min():.2f}-{lms.max():.2f})")
        elif lms.min() < 0.5 and slack < 1.0:
            flags.append(f"lM falls to {lms.min():.2f} in parts of the range (active force below "
                         f"{float(fL(lms.min(), model.p0)):.2f} of Fiso)")
        if lms.max() > 1.6:
            flags.append(f"lM reaches {lms.max():.2f}: large passive force in parts of the range")
        out[m] = {"LMT_min": float(L[i].min()), "LMT_max": float(L[i].max()), "lM_min": float(lms.min()),
                  "lM_max": float(lms.max()), "lM_ref": float(LM_ref[i] / L0), "slack_fraction": slack,
                  "flags": flags}
    return out


def format_ranges(rows: dict, title: str = "") -> str:
    """The table ``nmsk check`` prints."""
    lines = [title] if title else []
    lines.append(f"{'muscle':6s} {'LMT range [m]':>15s} {'lM range':>13s} {'lM at ref':>9s}  flags")
    for m, r in rows.items():
        lines.append(f"{m:6s} {r['LMT_min']:7.3f}-{r['LMT_max']:.3f} {r['lM_min']:6.2f}-{r['lM_max']:5.2f} "
                     f"{r['lM_ref']:9.2f}  {'; '.join(r['flags']) or 'ok'}")
    return "\n".join(lines)


def derive_consistent_set(posture_deg=None) -> dict:
    """The ``consistent`` set's tendon slack lengths [m], recomputed from Tables 2.1 and 2.2.

    ``Ls = LMT(q*) - L0 cos(alpha0)``: the fibre at its optimal length in the
    posture ``q*`` (default the semi-squat 20, -40, 30 deg).
    """
    P = load_parameters("thesis")
    geo = Geometry()
    ref = [(posture_deg or REFERENCE_POSTURE_DEG)[j] for j in JOINTS]
    L = np.array(geo.functions["LMT"](ref)).ravel()
    # the tendon length with the fibre at L0 (docs/model.md section 2): the rigid tendon's slack length
    LMT, L0, alpha0 = ca.SX.sym("LMT"), ca.SX.sym("L0"), ca.SX.sym("alpha0")
    LT = ca.Function("LT", [LMT, L0, alpha0], [con.tendon_length(L0, LMT, L0, alpha0)])
    return {m: float(LT(L[i], P[f"{m}.L0"], P[f"{m}.alpha0"])) for i, m in enumerate(MUSCLES)}

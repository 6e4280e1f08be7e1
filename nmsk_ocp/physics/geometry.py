"""Musculotendon geometry: Menegaldo's polynomials (thesis Table 2.2, eqs 2.49-2.54).

The polynomials take relative joint angles in DEGREES (the only place degrees
enter the model, docs/model.md section 5); everything returned is SI. The package
carries its own copy of the decoded coefficients (``data/menegaldo_geometry.yaml``).

Example
-------
>>> import casadi as ca
>>> from nmsk_ocp.physics.geometry import Geometry
>>> geo = Geometry()
>>> f = ca.Function("LMT", [geo.q_deg_sym], [geo.length(geo.q_deg_sym)])
>>> float(f([0, 0, 0])[0])   # GLU length at the neutral posture, m
0.1992
"""

from __future__ import annotations

from functools import cached_property
from importlib import resources

import casadi as ca
import numpy as np
import yaml

from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES

_FORMS = {  # number of coefficients; evaluated by _poly
    "lin1": 2, "quad1": 3, "cub1": 4, "quad2": 5, "cub2": 7,
}


def _poly(form, c, x, y=None):
    """Menegaldo's polynomial forms (2.49-2.53); x, y in degrees."""
    if len(c) != _FORMS[form]:
        raise ValueError(f"form {form} needs {_FORMS[form]} coefficients, got {len(c)}")
    if form == "lin1":
        return c[0] + c[1] * x
    if form == "quad1":
        return c[0] + c[1] * x + c[2] * x**2
    if form == "cub1":
        return c[0] + c[1] * x + c[2] * x**2 + c[3] * x**3
    if form == "quad2":
        return c[0] + c[1] * x + c[2] * y + c[3] * x**2 + c[4] * y**2
    return c[0] + c[1] * x + c[2] * y + c[3] * x**2 + c[4] * y**2 + c[5] * x**3 + c[6] * y**3


def load_geometry_table():
    """The decoded Table 2.2 (a dict as in ``data/menegaldo_geometry.yaml``)."""
    with (resources.files("nmsk_ocp") / "data" / "menegaldo_geometry.yaml").open() as f:
        return yaml.safe_load(f)


class Geometry:
    """Symbolic musculotendon lengths and moment arms of the seven muscles.

    Parameters
    ----------
    moment_arms : {"polynomial", "length_gradient"}
        ``polynomial`` uses the separately fitted moment-arm polynomials of
        Table 2.2 (the thesis, eq 2.54); ``length_gradient`` uses
        ``r = -dLMT/dtheta`` of the length polynomial (theta in rad), which
        makes muscle power equal joint power exactly (docs/benchmarks.md section 1).
    """

    def __init__(self, moment_arms: str = "polynomial"):
        if moment_arms not in ("polynomial", "length_gradient"):
            raise ValueError(f"moment_arms must be 'polynomial' or 'length_gradient', got {moment_arms!r}")
        self.moment_arms = moment_arms
        self.table = load_geometry_table()
        self.q_deg_sym = ca.SX.sym("q_deg", len(JOINTS))

    def _coords(self, m, q_deg):
        idx = [JOINTS.index(j) for j in self.table["muscles"][m]["coords"]]
        xs = [q_deg[i] for i in idx]
        return xs[0], (xs[1] if len(xs) > 1 else None)

    def fitted_length(self, q_deg):
        """LMT [m] (7x1) of Table 2.2's polynomials themselves at ``q_deg`` [deg] (3x1), with no
        extension: valid inside :data:`~nmsk_ocp.base.names.JOINT_RANGES_DEG` only."""
        out = []
        for m in MUSCLES:
            e = self.table["muscles"][m]["length"]
            x, y = self._coords(m, q_deg)
            out.append(_poly(e["form"], e["coef"], x, y))
        return ca.vertcat(*out)

    @cached_property
    def _fitted_length_jacobian(self):
        q = self.q_deg_sym
        return ca.Function("dLMT_ddeg", [q], [ca.jacobian(self.fitted_length(q), q)])

    def length(self, q_deg):
        """LMT [m] (7x1) at relative joint angles ``q_deg`` [deg] (3x1).

        Inside the polynomials' fitted range (``JOINT_RANGES_DEG``) this is Table 2.2's
        polynomial. Outside it the path is extended to first order from the nearest posture
        in range, ``LMT(q) = LMT(q_c) + dLMT/dq(q_c) (q - q_c)`` with ``q_c`` the posture clamped
        to the range, so the length and its gradient are continuous at the edge and each moment
        arm keeps its value at the edge (a muscle wrapping over a joint keeps its lever arm).
        Trusted up to :data:`EXTENSION_TRUSTED_DEG` beyond the range (:func:`range_report`).

        Example
        -------
        >>> import numpy as np
        >>> geo = Geometry()
        >>> f = geo.functions["LMT"]
        >>> edge, out = np.array([10.0, -40.0, 95.0]), np.array([10.0, -40.0, 98.0])   # hip 3 deg past 95
        >>> d = np.array(geo.functions["dLMT"](edge))[:, 2] * np.pi / 180        # dLMT/dhip, per degree
        >>> bool(np.allclose(np.array(f(out)).ravel(), np.array(f(edge)).ravel() + 3 * d))
        True
        """
        qc = clamp_to_range(q_deg)
        return self.fitted_length(qc) + ca.mtimes(self._fitted_length_jacobian(qc), q_deg - qc)

    def moment_arm(self, q_deg):
        """Moment arms r [m] (7x3, MUSCLES x JOINTS) at ``q_deg`` [deg].

        Sign (docs/model.md section 0): positive turns the joint toward its positive angle.
        Outside the fitted range each arm keeps its value at the nearest posture in range, as
        the extended length's gradient does (:meth:`length`).
        """
        if self.moment_arms == "length_gradient":
            return -self.length_gradient(q_deg)
        q_deg = clamp_to_range(q_deg)
        R = ca.SX.zeros(len(MUSCLES), len(JOINTS)) if isinstance(q_deg, ca.SX) else ca.MX.zeros(7, 3)
        for i, m in enumerate(MUSCLES):
            x, y = self._coords(m, q_deg)
            for joint, e in self.table["muscles"][m]["arm"].items():
                R[i, JOINTS.index(joint)] = _poly(e["form"], e["coef"], x, y)
        return R

    def length_gradient(self, q_deg):
        """dLMT/dtheta [m/rad] (7x3), theta in rad (``q_deg`` may be any expression)."""
        q = self.q_deg_sym
        # d/dtheta_rad = (180/pi) d/dtheta_deg, taken on the geometry's own symbol
        grad = ca.Function("dLMT", [q], [ca.jacobian(self.length(q), q) * (180.0 / np.pi)])
        return grad(q_deg)

    @cached_property
    def functions(self):
        """Numeric helpers: ``LMT(q_deg)``, ``r(q_deg)``, ``dLMT(q_deg)`` as CasADi Functions."""
        q = self.q_deg_sym
        return {
            "LMT": ca.Function("LMT", [q], [self.length(q)], ["q_deg"], ["LMT"]),
            "r": ca.Function("r", [q], [self.moment_arm(q)], ["q_deg"], ["r"]),
            "dLMT": ca.Function("dLMT", [q], [self.length_gradient(q)], ["q_deg"], ["dLMT_dtheta"]),
            "r_gradient": ca.Function("r_gradient", [q], [-self.length_gradient(q)], ["q_deg"], ["r"]),
        }

    def length_range(self, n: int = 25):
        """Min and max LMT [m] of each muscle over a grid of the joint ranges (7,), (7,)."""
        grids = [np.linspace(*JOINT_RANGES_DEG[j], n) for j in JOINTS]
        Q = np.array(np.meshgrid(*grids, indexing="ij")).reshape(3, -1)
        L = np.array(self.functions["LMT"].map(Q.shape[1])(Q))
        return L.min(axis=1), L.max(axis=1)


#: How far beyond the fitted range [deg] the extended paths are trusted: over the last 10 deg
#: inside the range each moment arm changes by at most a fifth of its largest value over the
#: range (0.14 for the fitted arms, 0.20 for ``-dLMT/dtheta``; ``tests/test_geometry.py``
#: measures it), so holding the edge's arm as far out errs by about as much as the fit's own
#: curvature over that span.
EXTENSION_TRUSTED_DEG = 10.0

_LO = np.array([JOINT_RANGES_DEG[j][0] for j in JOINTS], float)
_HI = np.array([JOINT_RANGES_DEG[j][1] for j in JOINTS], float)


def clamp_to_range(q_deg):
    """``q_deg`` [deg] (3x1, CasADi or numeric) clamped joint by joint to ``JOINT_RANGES_DEG``.

    Example
    -------
    >>> np.array(clamp_to_range(ca.DM([-35.0, -40.0, 100.0]))).ravel().tolist()
    [-30.0, -40.0, 95.0]
    """
    return ca.fmin(ca.fmax(q_deg, ca.DM(_LO)), ca.DM(_HI))


def range_report(q_deg) -> dict:
    """Per joint, how much of a motion lies outside the geometry's fitted range.

    ``q_deg`` (3, N) [deg]. Returns ``{joint: {"outside": fraction of samples outside the range,
    "beyond_trusted": fraction more than EXTENSION_TRUSTED_DEG beyond it, "worst_deg": the largest
    excursion beyond the range [deg] (0 inside), "range_deg": [lo, hi]}}``.

    Example
    -------
    >>> r = range_report(np.array([[-32.0, 0.0], [-40.0, -40.0], [30.0, 30.0]]))
    >>> r["ankle"]["outside"], r["ankle"]["worst_deg"], r["knee"]["outside"]
    (0.5, 2.0, 0.0)
    """
    q = np.atleast_2d(np.asarray(q_deg, dtype=float))
    out = {}
    for i, j in enumerate(JOINTS):
        over = np.maximum(np.maximum(_LO[i] - q[i], q[i] - _HI[i]), 0.0)
        out[j] = {"outside": float(np.mean(over > 1e-9)),
                  "beyond_trusted": float(np.mean(over > EXTENSION_TRUSTED_DEG)),
                  "worst_deg": float(over.max(initial=0.0)), "range_deg": [float(_LO[i]), float(_HI[i])]}
    return out


def out_of_range(q_deg, margin_deg: float = 0.0) -> list[str]:
    """Describe the first sample of each joint more than ``margin_deg`` [deg] outside its
    polynomial range (0: any sample outside; :data:`EXTENSION_TRUSTED_DEG`: beyond the span
    the extended paths are trusted).

    ``q_deg`` is (3, N) in degrees. Returns readable messages (empty if none).

    Example
    -------
    >>> out_of_range(np.array([[-45.0], [-40.0], [30.0]]), margin_deg=EXTENSION_TRUSTED_DEG)
    ["ankle angle -45.00 deg at sample 0 is 15 deg outside the geometry's range [-30, 30] deg (1 samples in all)"]
    """
    q = np.atleast_2d(np.asarray(q_deg, dtype=float))
    msgs = []
    for i, j in enumerate(JOINTS):
        lo, hi = JOINT_RANGES_DEG[j]
        bad = np.nonzero((q[i] < lo - margin_deg - 1e-9) | (q[i] > hi + margin_deg + 1e-9))[0]
        if bad.size:
            k = int(bad[0])
            past = max(lo - q[i, k], q[i, k] - hi)
            msgs.append(f"{j} angle {q[i, k]:.2f} deg at sample {k} is {past:.3g} deg outside the geometry's "
                        f"range [{lo:g}, {hi:g}] deg ({bad.size} samples in all)")
    return msgs


def range_warnings(report: dict, name: str) -> list[str]:
    """Readable lines of a :func:`range_report` for the joints that leave the fitted range.

    Example
    -------
    >>> w = range_warnings(range_report(np.array([[0.0, 0.0], [-40.0, -40.0], [-10.5, 20.0]])), "walk")
    >>> w[0].split(";")[0]
    "walk: hip outside the geometry's fitted range [-10, 95] deg in 50 % of the samples (at most 0.5 deg past it)"
    """
    out = []
    for j, r in report.items():
        if r["outside"] > 0:
            lo, hi = r["range_deg"]
            out.append(f"{name}: {j} outside the geometry's fitted range [{lo:g}, {hi:g}] deg in "
                       f"{100 * r['outside']:.3g} % of the samples (at most {r['worst_deg']:.3g} deg past it); "
                       f"the muscle paths are extended there (docs/model.md section 5)")
    return out

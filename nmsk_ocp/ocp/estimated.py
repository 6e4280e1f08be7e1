"""Time-invariant unknowns of a problem: decision variables beside the trajectories.

An estimation (:mod:`nmsk_ocp.estimation.dynamic`) asks, with the states and
controls on the grid, for numbers that hold over the whole horizon: model
parameters (a muscle's ``Fiso`` scale, an effect's parameter) and the
measurement model's (an EMG channel's gain and baseline, the coefficients of
an angle's slow bias). :class:`EstimatedVariables` names them, bounds them and
says how the model parameters among them enter the model's parameter vector:
the physics at every grid point sees

    p_eff = p * keep + A e,    keep_i = 0 where row i of A is non-zero, else 1,

with ``p`` the problem's parameter vector (an NLP parameter) and ``e`` the
estimated variables. The transcription (:mod:`nmsk_ocp.ocp.transcription`)
carries ``e`` in every grid point's stacked vector ``z = [x; u; v; e]``, so
the exact Jacobians and the Hessian of the Lagrangian are assembled from the
per-point derivatives as for the trajectories, and the coupling of every grid
point through ``e`` is exact.

Example
-------
>>> import numpy as np
>>> ev = EstimatedVariables(("VAS.Fiso", "emg_gain_VAS"), lower=[0.5, 0.5], upper=[1.5, 2.0],
...                         initial=[1.0, 1.0], parameter_map=np.zeros((4, 2)))
>>> ev.size, ev.layout().index("emg_gain_VAS")
(2, 1)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import Group, Layout


@dataclass
class EstimatedVariables:
    """Named time-invariant decision variables of a problem (see the module docstring).

    Parameters
    ----------
    names : sequence of str
        One name per variable (``"VAS.Fiso"``, ``"emg_gain_VAS"``, ...).
    lower, upper, initial : sequence of float
        Bounds and initial guess (the variable's own unit: a scale [1], a value in its unit).
    parameter_map : array (n_p, n)
        ``A``: column j puts variable j into the model's parameter vector (its nominal value
        times a scale, or the value; zero columns for measurement parameters).
    """

    names: tuple
    lower: np.ndarray
    upper: np.ndarray
    initial: np.ndarray
    parameter_map: np.ndarray
    keep: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.names = tuple(self.names)
        n = len(self.names)
        if len(set(self.names)) != n:
            raise DataError(f"estimated variables: a name appears twice in {list(self.names)}")
        for k in ("lower", "upper", "initial"):
            v = np.asarray(getattr(self, k), float).ravel()
            if v.size != n:
                raise DataError(f"estimated variables: {k} has {v.size} values for {n} names")
            setattr(self, k, v)
        if np.any(self.lower > self.upper):
            bad = [m for m, lo, hi in zip(self.names, self.lower, self.upper) if lo > hi]
            raise DataError(f"estimated variables: lower bound above upper for {', '.join(bad)}")
        self.initial = np.clip(self.initial, self.lower, self.upper)
        A = np.asarray(self.parameter_map, float)
        if A.ndim != 2 or A.shape[1] != n:
            raise DataError(f"estimated variables: parameter_map must have {n} columns, got shape {A.shape}")
        self.parameter_map = A
        self.keep = (~np.any(A != 0, axis=1)).astype(float)

    @property
    def size(self) -> int:
        return len(self.names)

    def layout(self) -> Layout:
        """The named rows of ``e`` (one group ``estimated``)."""
        return Layout("estimated", (Group("estimated", self.names, self.names, self.names),))

    def effective_parameters(self, p, e):
        """``p * keep + A e``: the model parameter vector the physics sees (SX or numbers)."""
        if isinstance(p, np.ndarray) and isinstance(e, np.ndarray):
            return p * self.keep + self.parameter_map @ e
        return p * ca.DM(self.keep) + ca.mtimes(ca.DM(self.parameter_map), e)

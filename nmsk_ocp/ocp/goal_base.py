"""The base of the optimal-control goals: :class:`Goal` and the checks goals share (docs/optimal-control.md
section 3).

A goal is ``weight * (integral integrand dt + endpoint)``; subclasses live in
:mod:`nmsk_ocp.ocp.effort_goals` and :mod:`nmsk_ocp.ocp.tracking_goals`, and
:mod:`nmsk_ocp.ocp.goals` gathers them.
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES

from ..config.keys import check_names

#: Agonist-antagonist pairs per joint (the co-contraction terms and index).
#: Ankle: dorsiflexor TA against the plantarflexors; knee: extensor VAS against
#: the flexors BF and GAS; hip: flexor RF against the extensors GLU and BF.
ANTAGONIST_PAIRS = {"ankle": (("TA", "SOL"), ("TA", "GAS")),
                    "knee": (("VAS", "BF"), ("VAS", "GAS")),
                    "hip": (("RF", "GLU"), ("RF", "BF"))}
#: Short-range stiffness factor gamma [1] (k = gamma F / L0; Cui et al. 2008 J Biomech).
SHORT_RANGE_STIFFNESS = 23.4


class Goal:
    """Base class of goals: ``weight * (integral integrand dt + endpoint)``.

    Subclasses override any of:

    * ``integrand(s) -> SX scalar`` (s a :class:`Sample`), or None;
    * ``endpoint(start, end) -> SX scalar`` (two Samples), or None;
    * ``reference(time) -> array (k, N)``: time-varying data the integrand
      reads as ``s.reference`` (k rows sampled at the N grid times [s]);
    * ``validate(problem)``: raise DataError before solving.

    Parameters
    ----------
    weight : float
        Multiplier of the goal in the objective.

    Example
    -------
    >>> class FinalKnee(Goal):
    ...     def endpoint(self, start, end):
    ...         return (end["knee"] - start["knee"]) ** 2
    >>> FinalKnee(weight=5.0).describe()["type"]
    'FinalKnee'
    """

    name = "goal"

    def __init__(self, weight: float = 1.0):
        w = float(weight)
        if not np.isfinite(w):
            raise DataError(f"goal {type(self).__name__}: weight must be finite, got {weight!r}")
        self.weight = w

    def integrand(self, s):
        return None

    def endpoint(self, start, end):
        return None

    def reference(self, time):
        return None

    def validate(self, problem):
        return None

    def describe(self) -> dict:
        """A plain dict of the goal's settings (for summary.json)."""
        out = {"type": type(self).__name__, "weight": self.weight}
        for k, v in vars(self).items():
            if k == "weight" or k.startswith("_"):
                continue
            if isinstance(v, np.ndarray):
                if v.size > 16:
                    continue
                v = v.tolist()
            if isinstance(v, (int, float, str, bool, list, tuple, dict)) or v is None:
                out[k] = v
        return out

    def __repr__(self):
        return f"{type(self).__name__}(weight={self.weight:g})"


def check_muscles(muscles, where):
    """The muscles named (all for None); an unknown one is a DataError (see :func:`check_names`)."""
    return check_names(muscles, MUSCLES, "muscle", where)


def check_joints(joints, where):
    """The joints named (all for None); an unknown one is a DataError (see :func:`check_names`)."""
    return check_names(joints, JOINTS, "joint", where)

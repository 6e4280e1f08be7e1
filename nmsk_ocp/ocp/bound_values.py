"""Bounds of an optimal-control problem's variables as numbers and as a person reads them.

Example
-------
>>> show_bound("knee", -1.5707963, -0.1745329)
'[-90, -10] deg'
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS


def bound_interval(value, what):
    """(lo, hi) from a number (fixed value) or a pair; checks lo <= hi."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        lo = hi = float(v)
    elif v.shape == (2,):
        lo, hi = float(v[0]), float(v[1])
    else:
        raise DataError(f"{what}: expected a number or a (lower, upper) pair, got {value!r}")
    if np.isnan(lo) or np.isnan(hi):
        raise DataError(f"{what}: NaN in bound {value!r}")
    if lo > hi:
        raise DataError(f"{what}: lower bound {lo:g} exceeds upper bound {hi:g}")
    return lo, hi


def unit_of(name):
    """The SI unit of a problem variable by its name."""
    if name in JOINTS:
        return "rad"
    if name.endswith("_vel"):
        return "rad/s"
    if name.startswith("torque_"):
        return "N m"
    if name.startswith("fibre_length_"):
        return "m"
    return "1"


def show_bound(name, lo, hi):
    """A bound as a person reads it (angles also in degrees)."""
    if name in JOINTS:
        return f"[{np.degrees(lo):.4g}, {np.degrees(hi):.4g}] deg"
    return f"[{lo:.4g}, {hi:.4g}] {unit_of(name)}"

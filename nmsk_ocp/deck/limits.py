"""The MOOG 6DOF-2000E platform's software limits (thesis Table 3.3) and the check of a deck motion.

:func:`check_platform_limits` samples a :class:`~nmsk_ocp.deck.DeckMotion`
(or takes a sampled 9-row array) and reports every broken limit; the
limits hold for one DOF at a time, so passing is necessary, not sufficient.

Example
-------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 11)
>>> check_platform_limits(np.zeros((9, 11)), t).ok
True
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK
from nmsk_ocp.deck.profiles import AXIS_COLUMN

#: Standard gravity: the "g" of the platform's data sheet (Table 3.3).
STANDARD_GRAVITY = 9.80665
_G = STANDARD_GRAVITY
_DEG = np.pi / 180.0
#: MOOG 6DOF-2000E software limits (Table 3.3), SI, per axis:
#: (displacement, velocity, acceleration). They hold for one DOF at a time;
#: combined motions have less room (the actuators' stroke), so passing this
#: check is necessary, not sufficient.
PLATFORM_LIMITS = MappingProxyType({
    "pitch": (22.0 * _DEG, 30.0 * _DEG, 500.0 * _DEG),
    "heave": (0.18, 0.3, 0.5 * _G),
    "surge": (0.25, 0.5, 0.6 * _G),
})
QUANTITIES = ("displacement", "velocity", "acceleration")
_SI_UNITS = {"pitch": ("rad", "rad/s", "rad/s^2"), "heave": ("m", "m/s", "m/s^2"),
             "surge": ("m", "m/s", "m/s^2")}
# The table's own units, for the text a person reads.
_SHOW = {"pitch": [(1 / _DEG, "deg"), (1 / _DEG, "deg/s"), (1 / _DEG, "deg/s^2")],
         "heave": [(1.0, "m"), (1.0, "m/s"), (1 / _G, "g")],
         "surge": [(1.0, "m"), (1.0, "m/s"), (1 / _G, "g")]}


@dataclass(frozen=True)
class LimitViolation:
    """One broken limit (SI units).

    Attributes
    ----------
    axis : str
        'surge', 'heave' or 'pitch'.
    quantity : str
        'displacement', 'velocity' or 'acceleration'.
    limit : float
        |limit|, SI.
    worst : float
        Signed value of largest magnitude, SI.
    worst_time : float
        When it occurs, s.
    first_time : float
        First time the limit is exceeded, s.
    unit : str
        SI unit of limit and worst.
    """

    axis: str
    quantity: str
    limit: float
    worst: float
    worst_time: float
    first_time: float
    unit: str

    def __str__(self):
        k, unit = _SHOW[self.axis][QUANTITIES.index(self.quantity)]
        return (f"{self.axis} {self.quantity}: limit ±{self.limit * k:.4g} {unit}, worst "
                f"{self.worst * k:+.4g} {unit} at t = {self.worst_time:.3f} s, first broken "
                f"at t = {self.first_time:.3f} s")


@dataclass(frozen=True)
class LimitReport:
    """Result of :func:`check_platform_limits`.

    Attributes
    ----------
    violations : tuple of LimitViolation
        Every broken limit, in axis then quantity order.
    usage : dict[(axis, quantity), float]
        Largest |value| / limit for all nine checks (1 = at the limit).
    t_range : (float, float)
        Time span checked, s.
    """

    violations: tuple
    usage: dict
    t_range: tuple

    @property
    def ok(self) -> bool:
        """True when no limit is broken."""
        return not self.violations

    def __str__(self):
        head = (f"over t = {self.t_range[0]:g}..{self.t_range[1]:g} s; largest use of a limit: "
                f"{max(self.usage.values()):.1%} ({' '.join(max(self.usage, key=self.usage.get))})")
        if self.ok:
            return f"Deck motion within the MOOG 6DOF-2000E limits (Table 3.3) {head}"
        lines = [f"Deck motion breaks {len(self.violations)} MOOG 6DOF-2000E limit(s) "
                 f"(Table 3.3) {head}:"]
        return "\n".join(lines + [f"  - {v}" for v in self.violations])


def check_platform_limits(deck, t=None, rate: float = 1000.0) -> LimitReport:
    """Check a deck motion against the platform limits of Table 3.3.

    Parameters
    ----------
    deck : DeckMotion or array (9, N)
        The motion; an array is in names.DECK order, SI.
    t : array (N,), optional
        Times, s; required for an array. For a DeckMotion the default is
        its whole span sampled at ``rate``.
    rate : float
        Hz, for the default grid (1 kHz resolves a 2 Hz chirp's peaks to 2e-5).

    Returns
    -------
    LimitReport
        ``str(report)`` lists each broken limit: axis, quantity, limit,
        worst value and the first time it is broken.

    Examples
    --------
    >>> from nmsk_ocp.deck import DeckMotion
    >>> rep = check_platform_limits(DeckMotion.chirp("heave", 0.2, f0=0.1, kf=0.0,
    ...                                              duration=20.0))
    >>> rep.ok, rep.violations[0].quantity
    (False, 'displacement')
    """
    if hasattr(deck, "evaluate") and hasattr(deck, "duration"):        # a DeckMotion
        if t is None:
            n = int(np.ceil(deck.duration * rate)) + 1
            t = np.linspace(deck.start, deck.end, n)
        values = deck.evaluate(t)
    else:
        values = np.asarray(deck, dtype=float)
        if t is None:
            raise DataError("check_platform_limits: times t are needed with an array")
        if values.shape != (len(DECK), np.size(t)):
            raise DataError(f"check_platform_limits: expected shape (9, {np.size(t)}) in "
                            f"names.DECK order, got {values.shape}")
    t = np.asarray(t, dtype=float)
    violations, usage = [], {}
    for axis in ("pitch", "heave", "surge"):
        col = AXIS_COLUMN[axis]
        for q, suffix, limit, unit in zip(QUANTITIES, ("", "_vel", "_acc"), PLATFORM_LIMITS[axis],
                                          _SI_UNITS[axis]):
            x = values[DECK.index(col + suffix)]
            iw = int(np.argmax(np.abs(x)))
            usage[(axis, q)] = float(abs(x[iw]) / limit)
            over = np.flatnonzero(np.abs(x) > limit)
            if over.size:
                violations.append(LimitViolation(axis, q, limit, float(x[iw]), float(t[iw]),
                                                 float(t[over[0]]), unit))
    return LimitReport(tuple(violations), usage, (float(t[0]), float(t[-1])))


"""One axis of prescribed deck motion, written once as CasADi expressions (thesis 3.3).

* :class:`Chirp`: ``A sin(2 pi (f0 t + kf t^2 / 2))`` (eq 3.1), whose exact
  derivatives carry the instantaneous frequency ``f0 + kf t`` (eqs 3.3-3.4
  written correctly: ``v = 2 pi (f0 + kf t) A cos(phi)``,
  ``a = -4 pi^2 (f0 + kf t)^2 A sin(phi) + 2 pi kf A cos(phi)``);
* :class:`Multisine`: ``sum_i A_i sin(n_i w0 t + phi_i)`` (eq 3.2);
* :class:`Zero`;
* :class:`Sampled`: a sampled table (a trial's platform columns) through
  quintic splines.

Each axis has ``expression(t)``, its displacement, velocity and acceleration
as CasADi expressions of a symbolic time (what the optimal control and the
simulations use), and ``evaluate(t)``, the same numbers on numpy times: a
chirp or multisine evaluates the CasADi Function of its own expression, so
there is no numeric twin of the formulas (a sampled axis is data, evaluated
by its splines). :mod:`nmsk_ocp.deck` assembles three axes into a
:class:`~nmsk_ocp.deck.DeckMotion`.

Example
-------
>>> import casadi as ca
>>> t = ca.SX.sym("t")
>>> x, v, a = Chirp(0.042, 0.01, 0.0093).expression(t)
>>> round(float(ca.Function("v", [t], [v])(0.0)), 6)      # 2 pi f0 A
0.002639
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.interpolate import make_interp_spline

from nmsk_ocp.base.layout import DECK_LAYOUT

#: Deck axes and the names.DECK column of their displacement.
AXES = ("surge", "heave", "pitch")
AXIS_COLUMN = dict(zip(AXES, DECK_LAYOUT.get("deck_position").names))
AXIS_UNIT = {"surge": "m", "heave": "m", "pitch": "rad"}
#: Rate [Hz] of the grid a sampled axis is interpolated on in a CasADi expression.
SAMPLED_EXPRESSION_RATE = 1000.0


def chirp_expression(t, amplitude, f0, kf):
    """Displacement, velocity, acceleration of the chirp (eqs 3.1, 3.3, 3.4) as expressions of ``t`` [s]."""
    phase = 2.0 * np.pi * (f0 * t + 0.5 * kf * t**2)
    w = 2.0 * np.pi * (f0 + kf * t)          # d(phase)/dt
    s, c = ca.sin(phase), ca.cos(phase)
    A = amplitude
    return A * s, A * w * c, -A * w**2 * s + A * 2.0 * np.pi * kf * c


def multisine_expression(t, amplitudes, harmonics, w0, phases):
    """Displacement, velocity, acceleration of ``sum_i A_i sin(n_i w0 t + phi_i)`` (eq 3.2), exact."""
    A = ca.DM(np.asarray(amplitudes, float))
    w = ca.DM(np.asarray(harmonics, float) * w0)
    arg = w * t + ca.DM(np.asarray(phases, float))
    s, c = ca.sin(arg), ca.cos(arg)
    return ca.dot(A, s), ca.dot(A * w, c), -ca.dot(A * w**2, s)


@lru_cache(maxsize=64)
def _numeric(axis) -> ca.Function:
    """The CasADi Function ``t -> (x, v, a)`` of an axis's expression (built once per axis)."""
    t = ca.SX.sym("t")
    return ca.Function(type(axis).__name__.lower(), [t], list(axis.expression(t)), ["t"], ["x", "v", "a"])


def _evaluate(axis, t):
    t = np.asarray(t, dtype=float)
    flat = t.reshape(1, -1)
    if flat.size == 0:
        return tuple(np.zeros(t.shape) for _ in range(3))
    f = _numeric(axis)
    out = f.map(flat.shape[1])(flat) if flat.shape[1] > 1 else f(flat)
    return tuple(np.array(v, dtype=float).reshape(t.shape) for v in out)


@dataclass(frozen=True)
class Zero:
    """An axis that does not move.

    Examples
    --------
    >>> Zero().evaluate(np.array([0.0, 1.0]))[0]
    array([0., 0.])
    """

    def expression(self, t, span=None):
        """Displacement, velocity, acceleration (all zero) as expressions of ``t``."""
        return 0 * t, 0 * t, 0 * t

    def evaluate(self, t: np.ndarray):
        """Displacement, velocity, acceleration at times t (all zero)."""
        z = np.zeros_like(t, dtype=float)
        return z, z.copy(), z.copy()


@dataclass(frozen=True)
class Chirp:
    """Linear chirp ``A sin(2 pi (f0 t + kf t^2 / 2))`` (eq 3.1).

    Attributes
    ----------
    amplitude : float
        A, m (surge, heave) or rad (pitch).
    f0 : float
        Starting frequency, Hz.
    kf : float
        Chirp rate, Hz/s: the frequency at time t is ``f0 + kf t``.

    Examples
    --------
    >>> x, v, a = Chirp(0.042, 0.01, 0.0093).evaluate(np.array([0.0]))
    >>> round(float(v[0]), 6)          # 2 pi f0 A
    0.002639
    """

    amplitude: float
    f0: float
    kf: float

    def expression(self, t, span=None):
        """Displacement, velocity, acceleration as CasADi expressions of ``t`` [s] (eqs 3.1, 3.3, 3.4)."""
        return chirp_expression(t, self.amplitude, self.f0, self.kf)

    def evaluate(self, t: np.ndarray):
        """Displacement, velocity, acceleration at times t (s), exact (eqs 3.1, 3.3, 3.4)."""
        return _evaluate(self, t)


@dataclass(frozen=True)
class Multisine:
    """Sum of harmonics ``sum_i A_i sin(n_i w0 t + phi_i)`` (eq 3.2).

    Attributes
    ----------
    amplitudes : tuple of float
        A_i, m or rad.
    harmonics : tuple of int
        Harmonic numbers n_i.
    w0 : float
        Fundamental, rad/s (``2 pi / duration`` makes the profile periodic).
    phases : tuple of float
        phi_i, rad.

    Examples
    --------
    >>> m = Multisine((0.01,), (10,), 2 * np.pi / 100, (0.0,))
    >>> round(float(m.evaluate(np.array([2.5]))[0][0]), 6)   # quarter period of 0.1 Hz
    0.01
    """

    amplitudes: tuple
    harmonics: tuple
    w0: float
    phases: tuple

    def expression(self, t, span=None):
        """Displacement, velocity, acceleration as CasADi expressions of ``t`` [s], exact (eq 3.2)."""
        return multisine_expression(t, self.amplitudes, self.harmonics, self.w0, self.phases)

    def evaluate(self, t: np.ndarray):
        """Displacement, velocity, acceleration at times t (s), exact."""
        return _evaluate(self, t)


@dataclass(frozen=True, eq=False)
class Sampled:
    """A sampled axis: quintic interpolating splines of value and derivatives.

    Built by :meth:`DeckMotion.from_trial`; given derivative samples are
    interpolated themselves, missing ones come from the spline derivative.
    """

    splines: tuple   # three scipy BSpline: value, velocity, acceleration

    def evaluate(self, t: np.ndarray):
        """Displacement, velocity, acceleration at times t (s)."""
        t = np.asarray(t, dtype=float)
        return tuple(np.asarray(s(t), dtype=float) for s in self.splines)

    def expression(self, t, span):
        """Displacement, velocity, acceleration as expressions of ``t``: cubic B-splines through the
        values on a grid of ``SAMPLED_EXPRESSION_RATE`` over ``span = (start, end)`` [s]."""
        start, end = span
        grid = np.linspace(start, end, max(int(round((end - start) * SAMPLED_EXPRESSION_RATE)) + 1, 4))
        vals = np.array(self.evaluate(grid))
        tag = f"{id(self):x}"
        return tuple(ca.interpolant(f"deck_sampled_{tag}_{k}", "bspline", [grid], vals[k])(t) for k in range(3))

    @classmethod
    def from_samples(cls, t, x, vel=None, acc=None, k: int = 5) -> "Sampled":
        """Splines through x(t) (and through vel, acc when given).

        Examples
        --------
        >>> t = np.linspace(0, 1, 11)
        >>> s = Sampled.from_samples(t, t**2)
        >>> round(float(s.evaluate(np.array([0.5]))[2][0]), 8)
        2.0
        """
        sx = make_interp_spline(t, x, k=k)
        sv = make_interp_spline(t, vel, k=k) if vel is not None else sx.derivative(1)
        sa = (make_interp_spline(t, acc, k=k) if acc is not None
              else sv.derivative(1))
        return cls((sx, sv, sa))

"""Prescribed deck motion with analytic derivatives (thesis 3.3, Tables 3.3-3.4).

The deck moves in surge (``platform_x``, m), heave (``platform_y``, m) and
pitch (``platform_pitch``, rad). Each axis is one of

* a chirp ``A sin(2 pi (f0 t + kf t^2 / 2))`` (eq 3.1), whose exact
  derivatives carry the instantaneous frequency ``f0 + kf t`` (eqs 3.3-3.4
  written correctly: ``v = 2 pi (f0 + kf t) A cos(phi)``,
  ``a = -4 pi^2 (f0 + kf t)^2 A sin(phi) + 2 pi kf A cos(phi)``);
* a multisine ``sum_i A_i sin(i w0 t + phi_i)`` (eq 3.2) with seeded random
  phases;
* zero;
* a sampled table (a trial's platform columns) through quintic splines.

:meth:`DeckMotion.evaluate` returns the (9, N) input of every dynamics
Function, in names.DECK order. :func:`check_platform_limits` checks a motion
against the MOOG 6DOF-2000E software limits (Table 3.3).

Examples
--------
>>> deck = PROFILES["surge_chirp"]
>>> d = deck.evaluate([0.0, 100.0])
>>> d.shape
(9, 2)
>>> print(check_platform_limits(deck))                    # doctest: +ELLIPSIS
Deck motion within the MOOG 6DOF-2000E limits (Table 3.3) ...
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy.interpolate import make_interp_spline

from .config.keys import check_keys, nearest_hint
from .errors import DataError
from .names import DECK

#: Deck axes and the names.DECK column of their displacement.
AXES = ("surge", "heave", "pitch")
AXIS_COLUMN = dict(zip(AXES, DECK[:3]))
AXIS_UNIT = {"surge": "m", "heave": "m", "pitch": "rad"}
#: Standard gravity: the "g" of the platform's data sheet (Table 3.3).
STANDARD_GRAVITY = 9.80665


# ---------------------------------------------------------------------------
# one axis


@dataclass(frozen=True)
class Zero:
    """An axis that does not move.

    Examples
    --------
    >>> Zero().evaluate(np.array([0.0, 1.0]))[0]
    array([0., 0.])
    """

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

    def evaluate(self, t: np.ndarray):
        """Displacement, velocity, acceleration at times t (s), exact (eqs 3.1, 3.3, 3.4)."""
        t = np.asarray(t, dtype=float)
        phase = 2.0 * np.pi * (self.f0 * t + 0.5 * self.kf * t**2)
        w = 2.0 * np.pi * (self.f0 + self.kf * t)       # d(phase)/dt
        s, c = np.sin(phase), np.cos(phase)
        A = self.amplitude
        return A * s, A * w * c, -A * w**2 * s + A * 2.0 * np.pi * self.kf * c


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

    def evaluate(self, t: np.ndarray):
        """Displacement, velocity, acceleration at times t (s), exact."""
        t = np.asarray(t, dtype=float)
        A = np.asarray(self.amplitudes)
        w = np.asarray(self.harmonics, dtype=float) * self.w0
        phi = np.asarray(self.phases)
        flat = t.reshape(-1)
        out = np.empty((3, flat.size))
        # In chunks: the (samples x harmonics) table of a 100 s profile at
        # 1 kHz would otherwise take hundreds of MB.
        for i in range(0, flat.size, 8192):
            arg = np.multiply.outer(flat[i:i + 8192], w) + phi
            s, c = np.sin(arg), np.cos(arg)
            out[:, i:i + 8192] = s @ A, c @ (A * w), -(s @ (A * w**2))
        return tuple(row.reshape(t.shape) for row in out)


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


# ---------------------------------------------------------------------------
# the deck


def _number(value, key, where, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DataError(f"{where}: '{key}' must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise DataError(f"{where}: '{key}' must be > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class DeckMotion:
    """Prescribed 3-DOF deck motion over ``[start, start + duration]`` s.

    Attributes
    ----------
    surge, heave, pitch : Zero | Chirp | Multisine | Sampled
        One description per axis (m, m, rad).
    duration : float
        s.
    start : float
        First valid time, s (0 except for motions taken from a trial).
    name : str
        Label for reports.

    Examples
    --------
    >>> deck = DeckMotion.chirp("heave", amplitude=0.05, f0=0.2, kf=0.1, duration=10.0)
    >>> deck.evaluate(np.linspace(0, 10, 5)).shape
    (9, 5)
    """

    surge: object = Zero()
    heave: object = Zero()
    pitch: object = Zero()
    duration: float = 0.0
    start: float = 0.0
    name: str = "deck"

    def __post_init__(self):
        if not (isinstance(self.duration, (int, float)) and self.duration > 0):
            raise DataError(f"deck motion '{self.name}': duration must be > 0 s, got {self.duration!r}")

    @property
    def end(self) -> float:
        """Last valid time, s."""
        return self.start + self.duration

    def evaluate(self, t) -> np.ndarray:
        """Deck state at times t, shape (9, N) in names.DECK order, SI units.

        Rows: x, y [m], pitch [rad], their velocities [m/s, rad/s] and
        accelerations [m/s^2, rad/s^2]. Times must lie in [start, end]
        (to 1e-9 of the duration): a profile is not extrapolated.

        Examples
        --------
        >>> DeckMotion.still(5.0).evaluate([0.0, 5.0])[:, 1]
        array([0., 0., 0., 0., 0., 0., 0., 0., 0.])
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tol = 1e-9 * self.duration
        if t.size and (t.min() < self.start - tol or t.max() > self.end + tol):
            raise DataError(f"deck motion '{self.name}' is defined on [{self.start:g}, "
                            f"{self.end:g}] s; asked for [{t.min():g}, {t.max():g}] s")
        t = np.clip(t, self.start, self.end)
        out = {}
        for axis in AXES:
            x, v, a = getattr(self, axis).evaluate(t)
            col = AXIS_COLUMN[axis]
            out[col], out[f"{col}_vel"], out[f"{col}_acc"] = x, v, a
        return np.array([out[n] for n in DECK])

    def truncated(self, duration: float) -> "DeckMotion":
        """The same motion over a shorter duration, s.

        Examples
        --------
        >>> PROFILES["pitch_chirp"].truncated(20.0).duration
        20.0
        """
        if not 0 < duration <= self.duration:
            raise DataError(f"deck motion '{self.name}': duration {duration} s must be in "
                            f"(0, {self.duration}] s")
        return dataclasses.replace(self, duration=float(duration))

    # -- constructors --------------------------------------------------
    @classmethod
    def chirp(cls, axis: str | None = None, amplitude: float | None = None, *, f0: float,
              kf: float, duration: float, surge_amplitude: float | None = None,
              heave_amplitude: float | None = None, pitch_amplitude: float | None = None,
              name: str = "chirp") -> "DeckMotion":
        """Chirp on one axis (``axis``, ``amplitude``) or several (``<axis>_amplitude``).

        Parameters
        ----------
        axis : {'surge', 'heave', 'pitch'}, optional
        amplitude : float, optional
            m for surge/heave, rad for pitch.
        f0 : float
            Starting frequency, Hz.
        kf : float
            Chirp rate, Hz/s.
        duration : float
            s.
        surge_amplitude, heave_amplitude, pitch_amplitude : float, optional
            The other way to give amplitudes (several axes share f0, kf).

        Examples
        --------
        >>> d = DeckMotion.chirp("surge", 0.042, f0=0.01, kf=0.0093, duration=200.0)
        >>> d.surge
        Chirp(amplitude=0.042, f0=0.01, kf=0.0093)
        >>> DeckMotion.chirp(heave_amplitude=0.05, f0=0.2, kf=0.1, duration=10.0).heave.amplitude
        0.05
        """
        where = f"deck chirp '{name}'"
        per_axis = {"surge": surge_amplitude, "heave": heave_amplitude, "pitch": pitch_amplitude}
        if axis is not None or amplitude is not None:
            if any(v is not None for v in per_axis.values()):
                raise DataError(f"{where}: give either axis + amplitude or <axis>_amplitude, not both")
            if axis not in AXES:
                raise DataError(f"{where}: axis {axis!r} is not one of {', '.join(AXES)}"
                                f"{nearest_hint(axis, AXES) if axis else ''}")
            if amplitude is None:
                raise DataError(f"{where}: axis '{axis}' needs an amplitude ({AXIS_UNIT[axis]})")
            per_axis[axis] = amplitude
        if all(v is None for v in per_axis.values()):
            raise DataError(f"{where}: no amplitude given (axis + amplitude, or "
                            "surge_amplitude / heave_amplitude / pitch_amplitude)")
        f0 = _number(f0, "f0", where)
        kf = _number(kf, "kf", where)
        duration = _number(duration, "duration", where, positive=True)
        parts = {a: Chirp(_number(v, f"{a}_amplitude", where), f0, kf)
                 for a, v in per_axis.items() if v is not None}
        return cls(**parts, duration=duration, name=name)

    @classmethod
    def multisine(cls, duration: float = 100.0, *, peak_acceleration: Mapping | None = None,
                  amplitudes: Mapping | None = None, harmonics: Sequence[int] = range(20, 61),
                  w0: float | None = None, seed: int = 0, name: str = "multisine"
                  ) -> "DeckMotion":
        """Multisine on one or more axes (eq 3.2), seeded random phases.

        Parameters
        ----------
        duration : float
            s.
        peak_acceleration : mapping axis -> float, optional
            Scale each listed axis so that its largest |acceleration| over
            ``[0, duration]`` (1 kHz grid) is this, m/s^2 or rad/s^2.
        amplitudes : mapping axis -> float or sequence, optional
            Per-harmonic amplitudes, m or rad: absolute when
            ``peak_acceleration`` is not given, otherwise the relative shape
            (default: equal amplitudes).
        harmonics : sequence of int
            Harmonic numbers; default 20..60, i.e. 0.2-0.6 Hz at w0 = 2 pi/100 s.
        w0 : float, optional
            Fundamental, rad/s; default ``2 pi / duration`` (periodic profile).
        seed : int
            numpy ``default_rng`` seed; phases are drawn uniform in [0, 2 pi)
            for surge, heave, pitch in that order, whether used or not, so
            one axis's phases do not depend on which others are present.

        Examples
        --------
        >>> d = DeckMotion.multisine(60.0, peak_acceleration={"heave": 0.5})
        >>> a = d.evaluate(np.arange(0, 60, 1e-3))[DECK.index("platform_y_acc")]
        >>> round(float(np.abs(a).max()), 6)
        0.5
        """
        where = f"deck multisine '{name}'"
        duration = _number(duration, "duration", where, positive=True)
        w0 = 2.0 * np.pi / duration if w0 is None else _number(w0, "w0", where, positive=True)
        harmonics = tuple(int(h) for h in harmonics)
        if not harmonics or min(harmonics) < 1:
            raise DataError(f"{where}: harmonics must be positive integers, got {harmonics}")
        peak_acceleration = dict(peak_acceleration or {})
        amplitudes = dict(amplitudes or {})
        for key in (*peak_acceleration, *amplitudes):
            if key not in AXES:
                raise DataError(f"{where}: unknown axis '{key}'{nearest_hint(key, AXES)}")
        if not peak_acceleration and not amplitudes:
            raise DataError(f"{where}: give peak_acceleration or amplitudes for at least one axis")
        rng = np.random.default_rng(seed)
        phases = {a: rng.uniform(0.0, 2.0 * np.pi, len(harmonics)) for a in AXES}
        grid = np.arange(0.0, duration, 1e-3)
        parts = {}
        for axis in AXES:
            if axis not in peak_acceleration and axis not in amplitudes:
                continue
            shape = np.broadcast_to(np.asarray(amplitudes.get(axis, 1.0), dtype=float),
                                    (len(harmonics),)).copy()
            ms = Multisine(tuple(shape), harmonics, w0, tuple(phases[axis]))
            if axis in peak_acceleration:
                target = _number(peak_acceleration[axis], f"peak_acceleration.{axis}", where,
                                 positive=True)
                peak = np.abs(ms.evaluate(grid)[2]).max()
                ms = Multisine(tuple(shape * (target / peak)), harmonics, w0, tuple(phases[axis]))
            parts[axis] = ms
        return cls(**parts, duration=duration, name=name)

    @classmethod
    def still(cls, duration: float, name: str = "still") -> "DeckMotion":
        """A deck at rest for ``duration`` s.

        Examples
        --------
        >>> float(np.abs(DeckMotion.still(3.0).evaluate([1.0])).max())
        0.0
        """
        return cls(duration=_number(duration, "duration", f"deck '{name}'", positive=True),
                   name=name)

    @classmethod
    def from_trial(cls, trial, cutoff_hz: float | None = None) -> "DeckMotion":
        """The deck motion recorded in a trial (quintic splines through the samples).

        Derivative columns of the trial (``platform_x_vel``, ...) are used
        when present; otherwise the splines are differentiated. The samples
        are not filtered unless ``cutoff_hz`` is given (commanded platform
        trajectories are clean; measured ones may need 6 Hz).

        Examples
        --------
        >>> deck = DeckMotion.from_trial(load_trial("S1_pitch.csv.gz"))   # doctest: +SKIP
        """
        from .processing import butter_lowpass

        t = trial.time
        parts = {}
        for axis, x in zip(AXES, trial.platform):
            col = AXIS_COLUMN[axis]
            vel, acc = trial.derivatives.get(f"{col}_vel"), trial.derivatives.get(f"{col}_acc")
            if cutoff_hz is not None and vel is None and acc is None:
                x = butter_lowpass(x, trial.rate, cutoff_hz)
            parts[axis] = Sampled.from_samples(t, x, vel, acc)
        return cls(**parts, duration=float(t[-1] - t[0]), start=float(t[0]),
                   name=f"trial {trial.name}")

    @classmethod
    def from_config(cls, config: Mapping, base_dir: str | None = None) -> "DeckMotion":
        """Build from a study-YAML ``deck`` mapping.

        ``profile`` selects the form; the other keys per profile are:

        * ``chirp``: ``axis``, ``amplitude``, ``f0``, ``kf``, ``duration``, or
          ``surge_amplitude``/``heave_amplitude``/``pitch_amplitude``;
        * ``multisine``: ``duration``, ``peak_acceleration``, ``amplitudes``,
          ``harmonics``, ``w0``, ``seed``;
        * ``still``: ``duration``;
        * ``preset``: ``name`` (a key of :data:`PROFILES`), ``duration``
          (optional, to truncate); ``profile: <preset name>`` is shorthand;
        * ``trial``: ``path`` (relative to ``base_dir``), ``cutoff_hz``.

        Unknown keys are a DataError naming the nearest known one.

        Examples
        --------
        >>> DeckMotion.from_config({"profile": "chirp", "heave_amplitude": 0.05,
        ...                         "f0": 0.2, "kf": 0.1, "duration": 10.0}).heave.f0
        0.2
        >>> DeckMotion.from_config({"profile": "preset", "name": "surge_chirp"}).duration
        200.0
        """
        where = "deck"
        check_keys(config, ("profile", *sorted({k for ks in _CONFIG_KEYS.values() for k in ks})),
                   where)
        profile = config.get("profile")
        cfg = dict(config)
        cfg.pop("profile", None)
        if profile in PROFILES:
            cfg = {"name": profile, **cfg}
            profile = "preset"
        if profile not in _CONFIG_KEYS:
            raise DataError(f"{where}: profile {profile!r} is not one of "
                            f"{', '.join([*_CONFIG_KEYS, *PROFILES])}"
                            f"{nearest_hint(profile, [*_CONFIG_KEYS, *PROFILES])}")
        check_keys(cfg, _CONFIG_KEYS[profile], f"{where} (profile: {profile})")
        if profile == "chirp":
            return cls.chirp(**cfg)
        if profile == "multisine":
            if "harmonics" in cfg:
                cfg["harmonics"] = tuple(cfg["harmonics"])
            return cls.multisine(**cfg)
        if profile == "still":
            if "duration" not in cfg:
                raise DataError(f"{where}: profile 'still' needs a duration (s)")
            return cls.still(cfg["duration"])
        if profile == "preset":
            name = cfg.get("name")
            if name not in PROFILES:
                raise DataError(f"{where}: preset {name!r} is not one of {', '.join(PROFILES)}"
                                f"{nearest_hint(name, PROFILES)}")
            deck = PROFILES[name]
            return deck.truncated(cfg["duration"]) if "duration" in cfg else deck
        from .trial import load_trial          # profile == "trial"
        if "path" not in cfg:
            raise DataError(f"{where}: profile 'trial' needs a path")
        path = cfg["path"]
        if base_dir is not None and not os.path.isabs(path):
            path = os.path.join(base_dir, path)
        return cls.from_trial(load_trial(path), cutoff_hz=cfg.get("cutoff_hz"))


_CONFIG_KEYS = {
    "chirp": ("axis", "amplitude", "f0", "kf", "duration", "surge_amplitude",
              "heave_amplitude", "pitch_amplitude", "name"),
    "multisine": ("duration", "peak_acceleration", "amplitudes", "harmonics", "w0", "seed",
                  "name"),
    "still": ("duration",),
    "preset": ("name", "duration"),
    "trial": ("path", "cutoff_hz"),
}


# ---------------------------------------------------------------------------
# Table 3.4 profiles

#: Thesis Table 3.4: three 200 s chirps and the 100 s combined 3-DOF multisine.
#: 'combined' stands in for the scaled frigate record (not published): harmonics
#: 20..60 of w0 = 2 pi / 100 s (0.2-0.6 Hz, frigate wave periods of 5-15 s after
#: the thesis's time compression by 3), equal amplitudes per axis, phases from
#: default_rng(2024), scaled to the Table 3.4 peak accelerations: pitch
#: 1 rad/s^2, surge 0.55 m/s^2, heave 0.59 m/s^2.
PROFILES = MappingProxyType({
    "pitch_chirp": DeckMotion.chirp("pitch", 0.064, f0=0.01, kf=0.00645, duration=200.0,
                                    name="pitch_chirp"),
    "surge_chirp": DeckMotion.chirp("surge", 0.042, f0=0.01, kf=0.0093, duration=200.0,
                                    name="surge_chirp"),
    "heave_chirp": DeckMotion.chirp("heave", 0.03, f0=0.01, kf=0.0079, duration=200.0,
                                    name="heave_chirp"),
    "combined": DeckMotion.multisine(100.0, peak_acceleration={"pitch": 1.0, "surge": 0.55,
                                                               "heave": 0.59},
                                     harmonics=range(20, 61), seed=2024, name="combined"),
})


# ---------------------------------------------------------------------------
# Table 3.3 limits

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
    >>> rep = check_platform_limits(DeckMotion.chirp("heave", 0.2, f0=0.1, kf=0.0,
    ...                                              duration=20.0))
    >>> rep.ok, rep.violations[0].quantity
    (False, 'displacement')
    """
    if isinstance(deck, DeckMotion):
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

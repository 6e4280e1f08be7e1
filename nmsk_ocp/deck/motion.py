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
Function, in names.DECK order; :meth:`DeckMotion.expression` the same as a
CasADi expression of a symbolic time (the axes' formulas are written once,
in :mod:`nmsk_ocp.deck.profiles`, and evaluated through CasADi).
:func:`check_platform_limits` checks a motion against the MOOG 6DOF-2000E
software limits (Table 3.3, :mod:`nmsk_ocp.deck.limits`).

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
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK
from nmsk_ocp.config.keys import check_keys, nearest_hint
from nmsk_ocp.config.schema import check_number
from nmsk_ocp.deck.limits import (
    PLATFORM_LIMITS,
    QUANTITIES,
    STANDARD_GRAVITY,
    LimitReport,
    LimitViolation,
    check_platform_limits,
)
from nmsk_ocp.deck.profiles import (
    AXES,
    AXIS_COLUMN,
    AXIS_UNIT,
    Chirp,
    Multisine,
    Sampled,
    Zero,
    chirp_expression,
    multisine_expression,
)

__all__ = ["AXES", "AXIS_COLUMN", "AXIS_UNIT", "STANDARD_GRAVITY", "PLATFORM_LIMITS", "QUANTITIES", "PROFILES",
           "Zero", "Chirp", "Multisine", "Sampled", "DeckMotion", "LimitViolation", "LimitReport",
           "check_platform_limits", "chirp_expression", "multisine_expression", "still_if_none"]


# ---------------------------------------------------------------------------
# the deck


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

    def expression(self, t):
        """The deck state as a CasADi expression of time ``t`` [s]: a 9-vector in names.DECK order.

        Chirp, multisine and still axes are their exact formulas; a sampled
        axis (a trial's deck) is a cubic B-spline through its values at 1 kHz.

        Examples
        --------
        >>> import casadi as ca
        >>> t = ca.SX.sym("t")
        >>> d = DeckMotion.chirp("surge", 0.01, f0=1.0, kf=0.0, duration=2.0).expression(t)
        >>> round(float(ca.Function("d", [t], [d])(0.25)[0]), 6)
        0.01
        """
        out = {}
        for axis in AXES:
            x, v, a = getattr(self, axis).expression(t, (self.start, self.end))
            col = AXIS_COLUMN[axis]
            out[col], out[f"{col}_vel"], out[f"{col}_acc"] = x, v, a
        return ca.vertcat(*[out[n] for n in DECK])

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
        f0 = check_number(f0, "'f0'", where)
        kf = check_number(kf, "'kf'", where)
        duration = check_number(duration, "'duration'", where, "s", lo=0.0, lo_open=True)
        parts = {a: Chirp(check_number(v, f"'{a}_amplitude'", where), f0, kf)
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
        duration = check_number(duration, "'duration'", where, "s", lo=0.0, lo_open=True)
        w0 = 2.0 * np.pi / duration if w0 is None else check_number(w0, "'w0'", where, "rad/s", lo=0.0,
                                                                    lo_open=True)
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
                target = check_number(peak_acceleration[axis], f"'peak_acceleration.{axis}'", where,
                                      lo=0.0, lo_open=True)
                peak = np.abs(ms.evaluate(grid)[2]).max()
                ms = Multisine(tuple(shape * (target / peak)), harmonics, w0, tuple(phases[axis]))
            parts[axis] = ms
        return cls(**parts, duration=duration, name=name)

    @classmethod
    def still(cls, duration: float, name: str = "still", start: float = 0.0) -> "DeckMotion":
        """A deck at rest for ``duration`` s from ``start`` s.

        Examples
        --------
        >>> float(np.abs(DeckMotion.still(3.0).evaluate([1.0])).max())
        0.0
        >>> DeckMotion.still(2.0, start=1.0).end
        3.0
        """
        return cls(duration=check_number(duration, "'duration'", f"deck '{name}'", "s", lo=0.0,
                                           lo_open=True),
                   start=check_number(start, "'start'", f"deck '{name}'", "s"), name=name)

    def columns(self, t) -> dict:
        """The deck at times ``t`` [s] as trajectory columns: names.DECK name -> (N,) values, SI
        (what :class:`~nmsk_ocp.trials.trajectory.Trajectory` holds).

        Examples
        --------
        >>> sorted(DeckMotion.still(1.0).columns([0.0, 0.5]))[:2]
        ['platform_pitch', 'platform_pitch_acc']
        """
        return dict(zip(DECK, self.evaluate(t)))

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
        return cls.from_trajectory(trial.to_trajectory(), cutoff_hz, name=f"trial {trial.name}")

    @classmethod
    def from_trajectory(cls, trajectory, cutoff_hz: float | None = None, name: str | None = None
                        ) -> "DeckMotion":
        """The deck motion of a :class:`~nmsk_ocp.trials.trajectory.Trajectory`'s deck columns
        (``platform_x`` [m], ``platform_y`` [m], ``platform_pitch`` [rad]; their ``_vel`` and
        ``_acc`` columns when present), through quintic splines; the samples are low-pass filtered
        at ``cutoff_hz`` [Hz] only when given and the axis has no derivative column. A trajectory
        sampled from a deck motion gives that motion back.

        Examples
        --------
        >>> from nmsk_ocp.trials.trajectory import Trajectory
        >>> t = np.linspace(0.0, 2.0, 201)
        >>> deck = PROFILES["surge_chirp"].truncated(2.0)
        >>> back = DeckMotion.from_trajectory(Trajectory(t, deck=deck))
        >>> bool(np.allclose(back.evaluate(t), deck.evaluate(t), atol=1e-12))
        True
        """
        from nmsk_ocp.signals.processing import butter_lowpass

        t = trajectory.time
        parts = {}
        for axis in AXES:
            col = AXIS_COLUMN[axis]
            x = trajectory[col]
            vel, acc = (trajectory[c] if c in trajectory else None for c in (f"{col}_vel", f"{col}_acc"))
            if cutoff_hz is not None and vel is None and acc is None:
                x = butter_lowpass(x, (t.size - 1) / (t[-1] - t[0]), cutoff_hz)
            parts[axis] = Sampled.from_samples(t, x, vel, acc)
        return cls(**parts, duration=float(t[-1] - t[0]), start=float(t[0]),
                   name=name or f"trajectory {trajectory.name}")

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
        from nmsk_ocp.trials.trial import load_trial  # profile == "trial"
        if "path" not in cfg:
            raise DataError(f"{where}: profile 'trial' needs a path")
        path = cfg["path"]
        if base_dir is not None and not os.path.isabs(path):
            path = os.path.join(base_dir, path)
        return cls.from_trial(load_trial(path), cutoff_hz=cfg.get("cutoff_hz"))


def still_if_none(deck, duration: float, start: float = 0.0) -> "DeckMotion":
    """The deck motion a function was given, or, for ``None``, a still deck over ``[start, start +
    duration]`` s: the one place where "no deck" becomes :meth:`DeckMotion.still` (public functions
    accept ``deck=None`` for a still deck and convert it here, once).

    Examples
    --------
    >>> still_if_none(None, 2.0).name, still_if_none(PROFILES["combined"], 2.0).name
    ('still', 'combined')
    """
    return DeckMotion.still(duration, start=start) if deck is None else deck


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

"""Trials: one recording of a subject on the moving deck (docs/data-formats.md section 3).

A trial CSV has one header row and one row per sample, uniformly sampled:

========================================  =====  =================================
column                                    unit   meaning
========================================  =====  =================================
``time``                                  s      strictly increasing, uniform
``platform_x``, ``platform_y``            m      deck surge, heave (ankle point)
``platform_pitch``                        rad    deck pitch
``ankle``, ``knee``, ``hip``              deg    relative joint angles (docs/model.md section 0)
``emg_GLU`` ... ``emg_SOL``               1      MVC-normalized EMG envelope e(t)
``torque_ankle|knee|hip`` (optional)      N m    measured joint torques
``metabolic_power`` (optional)            W      respirometry, may have empty cells
``<signal>_vel``, ``<signal>_acc`` (opt.) deg/s, deg/s^2 (angles); m/s, rad/s, ...
========================================  =====  =================================

Unknown columns are kept in :attr:`Trial.extra` and ignored. Every problem is
a :class:`~nmsk_ocp.base.errors.DataError` naming the file, the column, the first
offending data row (1-based, header not counted) with its time, and what to
do; nothing is dropped, repaired or extrapolated.

Examples
--------
>>> import numpy as np
>>> from nmsk_ocp.trials.trial import Trial
>>> t = np.arange(5) * 0.01
>>> tr = Trial.from_arrays(t, np.zeros((3, 5)), np.tile([[10.0], [-40.0], [30.0]], 5),
...                        np.full((7, 5), 0.1), name="demo")
>>> tr.rate
100.0
"""

from __future__ import annotations

import csv
import gzip
import io
import math
import os
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, JOINT_RANGES_DEG, JOINTS, MUSCLES
from nmsk_ocp.physics.geometry import EXTENSION_TRUSTED_DEG

PLATFORM_COLUMNS = DECK[:3]                         # platform_x, platform_y, platform_pitch
EMG_COLUMNS = tuple(f"emg_{m}" for m in MUSCLES)
TORQUE_COLUMNS = tuple(f"torque_{j}" for j in JOINTS)
REQUIRED_COLUMNS = ("time",) + PLATFORM_COLUMNS + JOINTS + EMG_COLUMNS
#: Optional derivative columns: angles in deg/s and deg/s^2, deck in SI.
DERIVATIVE_COLUMNS = tuple(f"{s}_{d}" for s in JOINTS + PLATFORM_COLUMNS for d in ("vel", "acc"))
METABOLIC_COLUMN = "metabolic_power"
#: Accepted range of the normalized envelope; above 1 is allowed because a
#: trial can exceed the squat-jump MVC peak a little, far above it means the
#: signal was not normalized.
EMG_RANGE = (0.0, 1.5)
#: Relative tolerance on the sampling interval (fraction of dt).
TIME_RTOL = 1e-6

_ANGLE_HINT = ("joint angles are in degrees, geometry convention (docs/model.md section 0: "
               "ankle + dorsiflexion, knee 0 at full extension and negative in flexion, "
               "hip + flexion)")
_EMG_HINT = ("expected the processed, MVC-normalized EMG envelope e(t) (0 at rest, 1 at the "
             "MVC peak, at most 1.5); run raw EMG through nmsk_ocp.signals.processing.emg_envelope "
             "with the muscle's MVC peak first")


def trial_stem(path: str) -> str:
    """The name of a trial file: its base name without the folder and the extension, where
    ``.csv.gz`` counts as one extension (the trial's default name, and the import's).

    Example
    -------
    >>> trial_stem("results/S3/squat_fast.csv.gz"), trial_stem("squat.csv"), trial_stem("S3_lab.c3d")
    ('squat_fast', 'squat', 'S3_lab')
    """
    base = os.path.basename(path)
    for ext in (".csv.gz", ".csv"):
        if base.endswith(ext):
            return base[: -len(ext)]
    return os.path.splitext(base)[0]


def _row_ref(time: np.ndarray | None, i: int) -> str:
    # 1-based data row, plus the time value when it is known and finite, so
    # the user can find the sample either in a spreadsheet or on a plot.
    ref = f"data row {i + 1}"
    if time is not None and i < len(time) and math.isfinite(time[i]):
        ref += f" (time {time[i]:.6g} s)"
    return ref


def _as_rows(value, names, what, where) -> np.ndarray:
    """Stack a (k,N) array or a mapping name -> (N,) into a float (k,N) array."""
    if isinstance(value, Mapping):
        missing = [n for n in names if n not in value]
        if missing:
            raise DataError(f"{where}: {what} is missing {', '.join(missing)} "
                            f"(expected keys {', '.join(names)})")
        value = [value[n] for n in names]
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != len(names):
        raise DataError(f"{where}: {what} must have shape ({len(names)}, N) in the order "
                        f"{', '.join(names)}; got shape {arr.shape}")
    return arr


@dataclass(eq=False)
class Trial:
    """A validated trial; arrays are SI except the joint angles (degrees).

    Attributes
    ----------
    name : str
        File stem (without .csv/.csv.gz) or a given name.
    time : ndarray (N,)
        Sample times, s, strictly increasing and uniform.
    platform : ndarray (3, N)
        Deck surge x [m], heave y [m], pitch [rad] (names.DECK[:3] order).
    angles_deg : ndarray (3, N)
        Relative joint angles, degrees, names.JOINTS order.
    emg : ndarray (7, N)
        MVC-normalized envelopes in [0, 1.5], names.MUSCLES order.
    torque : ndarray (3, N) or None
        Measured joint torques, N m, JOINTS order.
    metabolic_power : ndarray (N,) or None
        Respirometry power, W; NaN where the file's cell is empty.
    derivatives : dict[str, ndarray (N,)]
        Given derivative columns by file name (``ankle_vel`` deg/s,
        ``platform_x_acc`` m/s^2, ...).
    extra : dict[str, ndarray (N,)]
        Unknown columns, kept as they are (float, or str if not numeric).
    source : str or None
        The file the trial was read from; used in error messages.

    Examples
    --------
    >>> tr = load_trial("trials/S1_pitch.csv.gz")        # doctest: +SKIP
    >>> tr.angles_deg[1].min()                           # doctest: +SKIP
    -52.3
    """

    name: str
    time: np.ndarray
    platform: np.ndarray
    angles_deg: np.ndarray
    emg: np.ndarray
    torque: np.ndarray | None = None
    metabolic_power: np.ndarray | None = None
    derivatives: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self):
        where = self.source if self.source is not None else f"trial {self.name!r}"
        self.time = np.asarray(self.time, dtype=float)
        if self.time.ndim != 1 or self.time.size < 2:
            raise DataError(f"{where}: 'time' must be a 1-D array of at least 2 samples, "
                            f"got shape {self.time.shape}")
        n = self.time.size
        self.platform = _as_rows(self.platform, PLATFORM_COLUMNS, "platform", where)
        self.angles_deg = _as_rows(self.angles_deg, JOINTS, "angles_deg", where)
        self.emg = _as_rows(self.emg, MUSCLES, "emg", where)
        if self.torque is not None:
            self.torque = _as_rows(self.torque, JOINTS, "torque", where)
        if self.metabolic_power is not None:
            self.metabolic_power = np.asarray(self.metabolic_power, dtype=float)
        self.derivatives = {k: np.asarray(v, dtype=float) for k, v in self.derivatives.items()}
        self.extra = {k: np.asarray(v) for k, v in self.extra.items()}
        for key in self.derivatives:
            if key not in DERIVATIVE_COLUMNS:
                raise DataError(f"{where}: unknown derivative column '{key}'; known: "
                                f"{', '.join(DERIVATIVE_COLUMNS)}")
        reserved = set(REQUIRED_COLUMNS) | set(TORQUE_COLUMNS) | set(DERIVATIVE_COLUMNS) | {METABOLIC_COLUMN}
        for key in self.extra:
            if key in reserved:
                raise DataError(f"{where}: extra column '{key}' is a known column; pass it "
                                "through its own argument")
        for col, arr in self.columns().items():
            if np.shape(arr) != (n,):
                raise DataError(f"{where}: column '{col}' has {np.shape(arr)} samples, "
                                f"'time' has {n}")
        _validate(self, where)

    # -- sampling --------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.time.size)

    @property
    def dt(self) -> float:
        """Sampling interval, s (mean over the trial; uniform to 1e-6 dt)."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def rate(self) -> float:
        """Sampling rate, Hz."""
        return 1.0 / self.dt

    # -- construction and views -------------------------------------------
    @classmethod
    def from_arrays(cls, time, platform, angles_deg, emg, *, torque=None, metabolic_power=None,
                    derivatives=None, extra=None, name: str = "trial",
                    source: str | None = None) -> "Trial":
        """Build and validate a trial from arrays (e.g. in a data generator).

        Parameters
        ----------
        time : array (N,)
            s.
        platform : array (3, N) or mapping
            ``platform_x`` [m], ``platform_y`` [m], ``platform_pitch`` [rad];
            a mapping is read by those names.
        angles_deg : array (3, N) or mapping
            ankle, knee, hip, degrees (a mapping by JOINTS names).
        emg : array (7, N) or mapping
            Normalized envelopes (a mapping by MUSCLES names).
        torque, metabolic_power, derivatives, extra, name, source
            As the attributes of :class:`Trial`.

        Examples
        --------
        >>> t = np.linspace(0.0, 1.0, 101)
        >>> tr = Trial.from_arrays(t, np.zeros((3, 101)),
        ...                        {"ankle": 10 + 0 * t, "knee": -40 + 0 * t, "hip": 30 + 0 * t},
        ...                        np.zeros((7, 101)))
        >>> tr.n_samples
        101
        """
        return cls(name=name, time=time, platform=platform, angles_deg=angles_deg, emg=emg,
                   torque=torque, metabolic_power=metabolic_power,
                   derivatives=dict(derivatives or {}), extra=dict(extra or {}), source=source)

    def columns(self) -> dict[str, np.ndarray]:
        """All columns by their file names, in the order they are written.

        Examples
        --------
        >>> list(tr.columns())[:4]                       # doctest: +SKIP
        ['time', 'platform_x', 'platform_y', 'platform_pitch']
        """
        cols = {"time": self.time}
        cols.update(zip(PLATFORM_COLUMNS, self.platform))
        cols.update(zip(JOINTS, self.angles_deg))
        cols.update(zip(EMG_COLUMNS, self.emg))
        if self.torque is not None:
            cols.update(zip(TORQUE_COLUMNS, self.torque))
        if self.metabolic_power is not None:
            cols[METABOLIC_COLUMN] = self.metabolic_power
        cols.update(self.derivatives)
        cols.update(self.extra)
        return cols

    def slice(self, t0: float, t1: float) -> "Trial":
        """The samples with ``t0 <= time <= t1`` as a new trial (times kept, not re-zeroed).

        Parameters
        ----------
        t0, t1 : float
            Window, s; the bounds are inclusive to 1e-6 of a sample interval.

        Examples
        --------
        >>> part = tr.slice(10.0, 20.0)                  # doctest: +SKIP
        """
        tol = TIME_RTOL * self.dt
        keep = (self.time >= t0 - tol) & (self.time <= t1 + tol)
        where = self.source if self.source is not None else f"trial {self.name!r}"
        if keep.sum() < 2:
            raise DataError(f"{where}: slice [{t0}, {t1}] s holds {int(keep.sum())} samples; "
                            f"the trial spans [{self.time[0]}, {self.time[-1]}] s")
        return Trial(
            name=self.name, time=self.time[keep], platform=self.platform[:, keep],
            angles_deg=self.angles_deg[:, keep], emg=self.emg[:, keep],
            torque=None if self.torque is None else self.torque[:, keep],
            metabolic_power=None if self.metabolic_power is None else self.metabolic_power[keep],
            derivatives={k: v[keep] for k, v in self.derivatives.items()},
            extra={k: v[keep] for k, v in self.extra.items()}, source=self.source)

    # -- the trial as a trajectory ----------------------------------------
    def to_trajectory(self):
        """The trial as a :class:`~nmsk_ocp.trials.trajectory.Trajectory` (SI: angles in rad, their
        given derivatives in rad/s and rad/s^2): the joint angles, the deck columns (positions, and
        the velocities and accelerations the trial gives), ``emg_<M>``, ``joint_torque_<joint>``
        (the measured torques), ``metabolic_power`` and the numeric extra columns.

        Examples
        --------
        >>> traj = tr.to_trajectory()                    # doctest: +SKIP
        >>> traj.unit("knee"), traj.column("knee", "deg")[0] == tr.angles_deg[1, 0]   # doctest: +SKIP
        ('rad', True)
        """
        from .trajectory import Trajectory
        cols = dict(zip(JOINTS, np.radians(self.angles_deg)))
        for j in JOINTS:
            for d in ("vel", "acc"):
                if f"{j}_{d}" in self.derivatives:
                    cols[f"{j}_{d}"] = np.radians(self.derivatives[f"{j}_{d}"])
        cols.update(zip(PLATFORM_COLUMNS, self.platform))
        cols.update({k: v for k, v in self.derivatives.items() if k.startswith("platform_")})
        cols.update(zip(EMG_COLUMNS, self.emg))
        if self.torque is not None:
            cols.update(zip((f"joint_{c}" for c in TORQUE_COLUMNS), self.torque))
        if self.metabolic_power is not None:
            cols[METABOLIC_COLUMN] = self.metabolic_power
        cols.update({k: v for k, v in self.extra.items() if v.dtype.kind in "fiub"})
        return Trajectory(self.time, cols, name=self.name)

    @classmethod
    def from_trajectory(cls, trajectory, emg=None, name: str | None = None,
                        source: str | None = None) -> "Trial":
        """A trial from a :class:`~nmsk_ocp.trials.trajectory.Trajectory` (a simulation, an OCP
        solution, a .sto file): the joint angles [rad] to degrees, their ``_vel``/``_acc`` columns
        as derivative columns (deg/s, deg/s^2), the deck columns, ``joint_torque_<joint>`` as the
        torque columns, ``metabolic_power``; other columns are kept as extras.

        Parameters
        ----------
        trajectory : Trajectory
            Uniformly sampled, with the joint angles and the deck's positions.
        emg : array (7, N), optional
            The EMG envelopes when the trajectory has no ``emg_<M>`` columns (a trial always has
            EMG; nothing is made up from activations or excitations).
        name, source : str, optional
            Default: the trajectory's name.

        Examples
        --------
        >>> tr = Trial.from_trajectory(simulation, emg=np.zeros((7, simulation.time.size)))   # doctest: +SKIP
        """
        where = f"trajectory '{trajectory.name}'"
        emg_given = all(c in trajectory for c in EMG_COLUMNS)
        if emg is None and not emg_given:
            raise DataError(f"{where}: no emg_<M> columns; a trial needs the EMG envelopes: pass emg= "
                            f"(7, N) in the order {', '.join(MUSCLES)}")
        emg = trajectory.rows(EMG_COLUMNS) if emg is None else emg
        derivatives = {}
        for j in JOINTS:
            for d in ("vel", "acc"):
                if f"{j}_{d}" in trajectory:
                    derivatives[f"{j}_{d}"] = np.degrees(trajectory[f"{j}_{d}"])
        derivatives.update({c: trajectory[c] for c in DECK[3:] if c in trajectory})
        joint_torque = [f"joint_{c}" for c in TORQUE_COLUMNS]
        torque = trajectory.rows(joint_torque) if trajectory.has(joint_torque) else None
        power = trajectory[METABOLIC_COLUMN] if METABOLIC_COLUMN in trajectory else None
        used = set(JOINTS) | set(DECK) | set(EMG_COLUMNS) | set(derivatives) | set(joint_torque) \
            | set(TORQUE_COLUMNS) | {METABOLIC_COLUMN}
        extra = {k: trajectory[k] for k in trajectory.names if k not in used}
        return cls.from_arrays(trajectory.time, trajectory.platform, np.degrees(trajectory.q), emg, torque=torque,
                               metabolic_power=power, derivatives=derivatives, extra=extra,
                               name=name or trajectory.name, source=source)

    def animate(self, model, path, **options) -> str:
        """Animate the trial (the body of ``model`` on the deck, muscles coloured by the
        activations ``model`` computes from the EMG) to ``path`` (.gif, .mp4 or .png); options
        as :func:`nmsk_ocp.plots.animation.animate` (``fps``, ``speed``, ``trail``, ...).

        Examples
        --------
        >>> tr.animate(model, "trial.gif", fps=30)       # doctest: +SKIP
        """
        from nmsk_ocp.plots.animation import animate
        from nmsk_ocp.plots.scenes import motion_from_trial
        return animate(model, [motion_from_trial(model, self)], path, **options)


def _validate(trial: Trial, where: str) -> None:
    """The checks of docs/data-formats.md section 3, in the order a user would fix them."""
    t = trial.time
    must_be_finite = [("time", t)]
    must_be_finite += list(zip(PLATFORM_COLUMNS, trial.platform))
    must_be_finite += list(zip(JOINTS, trial.angles_deg))
    must_be_finite += list(zip(EMG_COLUMNS, trial.emg))
    if trial.torque is not None:
        must_be_finite += list(zip(TORQUE_COLUMNS, trial.torque))
    must_be_finite += list(trial.derivatives.items())
    for col, x in must_be_finite:
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            i = int(bad[0])
            raise DataError(f"{where}: column '{col}', {_row_ref(t, i)}: value {x[i]!r} is not a "
                            f"finite number ({bad.size} of {x.size} rows); this column is required to "
                            "be complete: fill or cut the gap before loading, nothing is "
                            "interpolated here")
    if trial.metabolic_power is not None:
        bad = np.flatnonzero(np.isinf(trial.metabolic_power))
        if bad.size:
            i = int(bad[0])
            raise DataError(f"{where}: column '{METABOLIC_COLUMN}', {_row_ref(t, i)}: infinite "
                            "value; leave the cell empty where there is no measurement")

    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(f"{where}: column 'time', {_row_ref(t, i)}: time does not increase "
                        f"(previous row has {t[i - 1]:.6g} s); sort the rows and remove "
                        "duplicated samples")
    # The median step is the nominal one: a single gap or jitter is then
    # reported where it is, not at row 2.
    dt = float(np.median(steps))
    bad = np.flatnonzero(np.abs(steps - dt) > TIME_RTOL * dt)
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(f"{where}: column 'time', {_row_ref(t, i)}: step {steps[i - 1]:.9g} s "
                        f"differs from the nominal {dt:.9g} s (tolerance {TIME_RTOL:g} dt); "
                        "sampling must be uniform: resample the trial "
                        "(nmsk_ocp.signals.processing.resample) or write time with more digits")

    for col, x in zip(JOINTS, trial.angles_deg):
        # the muscle paths are extended past the fitted range and trusted EXTENSION_TRUSTED_DEG
        # beyond it (physics.geometry); further out an angle is more likely a sign or unit error
        lo, hi = JOINT_RANGES_DEG[col]
        bad = np.flatnonzero((x < lo - EXTENSION_TRUSTED_DEG) | (x > hi + EXTENSION_TRUSTED_DEG))
        if bad.size:
            i = int(bad[0])
            raise DataError(f"{where}: column '{col}', {_row_ref(t, i)}: {x[i]:.6g} deg is more than "
                            f"{EXTENSION_TRUSTED_DEG:g} deg outside the geometry's range [{lo:g}, {hi:g}] deg, "
                            f"beyond which the muscle paths are not trusted ({bad.size} of {x.size} rows); "
                            f"{_ANGLE_HINT}; a sign or unit error in the column map is the usual cause")
    lo, hi = EMG_RANGE
    for col, x in zip(EMG_COLUMNS, trial.emg):
        bad = np.flatnonzero((x < lo) | (x > hi))
        if bad.size:
            i = int(bad[0])
            raise DataError(f"{where}: column '{col}', {_row_ref(t, i)}: {x[i]:.6g} is outside "
                            f"[{lo:g}, {hi:g}]; {_EMG_HINT}")


# -- files -------------------------------------------------------------------
def _open_text(path: str, mode: str):
    # reading accepts a UTF-8 byte-order mark (spreadsheet programs write one)
    encoding = "utf-8-sig" if mode == "r" else "utf-8"
    if path.endswith(".gz"):
        return io.TextIOWrapper(gzip.open(path, mode + "b"), encoding=encoding, newline="")
    return open(path, mode, encoding=encoding, newline="")


#: The fewest rows a trial may have: the zero-lag band-pass needs 16 samples, the low-pass 10.
MIN_SAMPLES = 16
#: Above this sampling rate a time column is taken to be in the wrong unit.
MAX_RATE_HZ = 10_000.0


def _check_time_unit(time, where):
    """Refuse a time column in milliseconds (or samples): seconds are required."""
    step = float(np.median(np.diff(time))) if len(time) > 1 else 0.0
    if step > 0 and (1.0 / step > MAX_RATE_HZ or (step >= 1.0 and float(step).is_integer())):
        raise DataError(f"{where}: column 'time' steps by {step:g} per row ({1 / step:g} Hz if seconds); it looks "
                        f"like milliseconds or sample numbers. Give time in seconds (divide by 1000 for ms)")


def _parse_numbers(cells, col, where, time, allow_empty):
    """Float values of one column; the first bad cell is reported with its row."""
    out = np.empty(len(cells))
    for i, s in enumerate(cells):
        if s == "":
            if allow_empty:
                out[i] = np.nan
                continue
            raise DataError(f"{where}: column '{col}', {_row_ref(time, i)}: empty cell in a "
                            "required column; the column must be complete (fill or cut the "
                            "gap before loading)")
        try:
            out[i] = float(s)
        except ValueError:
            raise DataError(f"{where}: column '{col}', {_row_ref(time, i)}: {s!r} is not a "
                            "number; write plain decimal numbers (units: see docs/data-formats.md section 3)"
                            ) from None
    return out


def load_trial(path: str | os.PathLike) -> Trial:
    """Read and validate a trial CSV (``.csv`` or gzip-compressed ``.csv.gz``).

    Parameters
    ----------
    path : str or path-like
        The trial file.

    Returns
    -------
    Trial
        ``name`` is the file stem, ``source`` the path.

    Raises
    ------
    DataError
        Missing required column, empty/NaN/non-numeric cell in a required
        column, non-increasing or non-uniform time, an angle more than
        ``EXTENSION_TRUSTED_DEG`` (10 deg) outside names.JOINT_RANGES_DEG (within
        it the extended muscle paths serve), EMG outside [0, 1.5]; the message names the
        file, the column, the first bad data row (1-based) and its time.

    Examples
    --------
    >>> tr = load_trial("trials/S1_surge.csv.gz")        # doctest: +SKIP
    >>> tr.name, tr.rate                                 # doctest: +SKIP
    ('S1_surge', 100.0)
    """
    path = os.fspath(path)
    where = str(path)
    try:
        with _open_text(path, "r") as f:
            rows = list(csv.reader(f))
    except (EOFError, zlib.error, gzip.BadGzipFile) as e:
        raise DataError(f"{where}: the gzip file is truncated or corrupted ({e}); copy or export it again") from None
    except OSError as e:
        raise DataError(f"{where}: cannot read the trial file ({e})") from None
    except (UnicodeDecodeError, csv.Error) as e:
        raise DataError(f"{where}: not a readable UTF-8 CSV file ({e})") from None
    while rows and not any(c.strip() for c in rows[-1]):
        rows.pop()                                  # trailing blank lines only
    if not rows:
        raise DataError(f"{where}: the file is empty; expected a header row "
                        f"({', '.join(REQUIRED_COLUMNS)}) and one row per sample")
    header = [c.strip() for c in rows[0]]
    data = rows[1:]
    seen = set()
    for c in header:
        if c in seen:
            raise DataError(f"{where}: column '{c}' appears twice in the header")
        seen.add(c)
    missing = [c for c in REQUIRED_COLUMNS if c not in seen]
    if missing:
        raise DataError(f"{where}: missing required column(s) {', '.join(missing)}; "
                        f"a trial needs {', '.join(REQUIRED_COLUMNS)} (docs/data-formats.md section 3)")
    torque_given = [c for c in TORQUE_COLUMNS if c in seen]
    if torque_given and len(torque_given) != len(TORQUE_COLUMNS):
        absent = [c for c in TORQUE_COLUMNS if c not in seen]
        raise DataError(f"{where}: missing column(s) {', '.join(absent)}: torque columns "
                        "come as a set of three, or not at all (then inverse dynamics "
                        "computes them)")
    for i, r in enumerate(data):
        if len(r) != len(header):
            raise DataError(f"{where}: data row {i + 1} (line {i + 2} of the file) has "
                            f"{len(r)} cells, the header has {len(header)} columns")
    if len(data) < MIN_SAMPLES:
        raise DataError(f"{where}: {len(data)} data rows; a trial needs at least {MIN_SAMPLES} samples for the "
                        f"zero-lag filters and splines (0.16 s at 100 Hz)")
    cells = {c: [r[j].strip() for r in data] for j, c in enumerate(header)}
    time = _parse_numbers(cells["time"], "time", where, None, allow_empty=False)
    _check_time_unit(time, where)

    def num(col, allow_empty=False):
        return _parse_numbers(cells[col], col, where, time, allow_empty)

    derivatives = {c: num(c) for c in header if c in DERIVATIVE_COLUMNS}
    known = set(REQUIRED_COLUMNS) | set(TORQUE_COLUMNS) | set(DERIVATIVE_COLUMNS) | {METABOLIC_COLUMN}
    extra = {}
    for c in header:
        if c in known:
            continue
        try:  # unknown columns stay numeric when they are, text otherwise
            extra[c] = np.array([float(s) if s != "" else np.nan for s in cells[c]])
        except ValueError:
            extra[c] = np.array(cells[c], dtype=str)
    return Trial(
        name=trial_stem(path), time=time,
        platform=np.array([num(c) for c in PLATFORM_COLUMNS]),
        angles_deg=np.array([num(c) for c in JOINTS]),
        emg=np.array([num(c) for c in EMG_COLUMNS]),
        torque=np.array([num(c) for c in TORQUE_COLUMNS]) if torque_given else None,
        metabolic_power=num(METABOLIC_COLUMN, allow_empty=True) if METABOLIC_COLUMN in seen else None,
        derivatives=derivatives, extra=extra, source=where)


def _format_column(x: np.ndarray) -> list[str]:
    if x.dtype.kind in "fiub":
        # repr() is the shortest string that reads back to the same double.
        return ["" if math.isnan(v) else repr(v) for v in x.astype(float).tolist()]
    return [str(v) for v in x.tolist()]


def save_trial(trial: Trial, path: str | os.PathLike) -> None:
    """Write a trial CSV (gzip-compressed if the name ends with .gz).

    Values are written with Python's float repr, so :func:`load_trial` reads
    back exactly the same numbers; NaN in ``metabolic_power`` (and in numeric
    unknown columns) becomes an empty cell.

    Examples
    --------
    >>> save_trial(tr, "/tmp/S1_pitch.csv.gz")           # doctest: +SKIP
    """
    path = os.fspath(path)
    cols = trial.columns()
    text = {k: _format_column(np.asarray(v)) for k, v in cols.items()}
    with _open_text(path, "w") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(list(cols))
        w.writerows(zip(*text.values()))

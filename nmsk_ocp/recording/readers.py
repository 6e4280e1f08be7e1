"""Reading lab recordings: C3D (through ezc3d), TRC, CSV, .mot/.sto, BVH.

Every reader returns plain dataclasses in SI units with the file's own labels,
and checks what it reads: the frame range of a C3D, the units it converts, a
uniform time column. Nothing is filled, cropped or resampled here; the later
stages (:mod:`.markers`, :mod:`.emg`, :mod:`.deck_pose`) do that and say so.

* :func:`read_c3d` -- points (mm/cm/m -> m) and analogs (V/mV/uV -> V), both
  rates, labels, the first frame; through `ezc3d <https://github.com/pyomeca/ezc3d>`_.
* :func:`read_trc` -- markers of an OpenSim/Motion Analysis ``.trc`` file.
* :func:`read_csv_markers`, :func:`read_csv_analogs` -- a ``time`` column plus
  ``<label>_x/_y/_z`` marker columns, or one column per analog channel.
* :func:`read_joint_angles` -- relative joint angles from ``.mot``/``.sto``
  (:mod:`nmsk_ocp.trials.storage`) or ``.bvh`` (:mod:`nmsk_ocp.trials.bvh`).

The motion-base log and deck IMU readers are in :mod:`.deck_logs`, the C3D and
TRC writers in :mod:`.writers`; both use the unit and CSV helpers here
(:func:`length_scale`, :func:`voltage_scale`, :func:`read_csv_columns`, :func:`read_timed_csv`).

Times: a C3D frame ``i`` (0-based in the file) is at ``(first_frame + i) /
point_rate`` s, where ``first_frame`` is the header's first frame counted from
0, and its analog sample ``k`` at ``first_frame / point_rate + k /
analog_rate``. Frames are reported to users by their C3D frame number
``first_frame + i + 1`` (C3D numbers frames from 1).

Example
-------
>>> rec = read_c3d("tests/data/markers_analogs.c3d")            # doctest: +SKIP
>>> len(rec.points), rec.point_rate, len(rec.analogs), rec.analog_rate  # doctest: +SKIP
(51, 100.0, 38, 2000.0)
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field

import numpy as np

from nmsk_ocp.base.errors import DataError

#: Length units of marker files, to metres.
LENGTH_UNITS = {"mm": 1e-3, "cm": 1e-2, "dm": 0.1, "m": 1.0, "in": 0.0254}
#: Voltage units of analog channels, to volts.
VOLTAGE_UNITS = {"v": 1.0, "mv": 1e-3, "uv": 1e-6, "\u00b5v": 1e-6, "\u03bcv": 1e-6}
#: Relative tolerance on a time column's step before it counts as non-uniform.
UNIFORM_RTOL = 1e-3


@dataclass(eq=False)
class Recording:
    """Markers and analog channels of one lab file, SI units.

    Attributes
    ----------
    points : dict[str, ndarray (n, 3)]
        Marker label -> lab-frame position, m; NaN where the marker is missing.
    point_rate : float or None
        Marker frames per second, Hz (None when the file has no markers).
    analogs : dict[str, ndarray (m,)]
        Channel label -> samples, V for voltage channels (see ``analog_units``).
    analog_rate : float or None
        Analog samples per second, Hz (None when the file has no analogs).
    first_frame : int
        The first frame's index on the recording clock (0 for most files).
    path : str
        The file read; named in every error.
    analog_units : dict[str, str]
        Each channel's unit after conversion: ``'V'`` for voltages, else the
        file's own unit (e.g. ``'N'``), or ``''`` when the file gives none.
    point_unit : str
        The marker unit in the file (converted to m here).
    notes : list of str
        What the reader assumed or converted, for the import report.
    start_time : float
        Time of the first frame / sample, s.

    Examples
    --------
    >>> rec = Recording(points={"RKNE": np.zeros((3, 3))}, point_rate=100.0, analogs={},
    ...                 analog_rate=None, path="x.c3d")
    >>> rec.point_time
    array([0.  , 0.01, 0.02])
    """

    points: dict
    point_rate: float | None
    analogs: dict
    analog_rate: float | None
    first_frame: int = 0
    path: str = ""
    analog_units: dict = field(default_factory=dict)
    point_unit: str = "m"
    notes: list = field(default_factory=list)
    start_time: float | None = None

    def __post_init__(self):
        if self.start_time is None:
            rate = self.point_rate or self.analog_rate or 1.0
            self.start_time = self.first_frame / rate

    @property
    def n_frames(self) -> int:
        """Marker frames (0 without markers)."""
        return next(iter(self.points.values())).shape[0] if self.points else 0

    @property
    def n_analog_samples(self) -> int:
        """Samples per analog channel (0 without analogs)."""
        return next(iter(self.analogs.values())).shape[0] if self.analogs else 0

    @property
    def point_time(self) -> np.ndarray:
        """Marker frame times, s."""
        return self.start_time + np.arange(self.n_frames) / self.point_rate

    @property
    def analog_time(self) -> np.ndarray:
        """Analog sample times, s."""
        return self.start_time + np.arange(self.n_analog_samples) / self.analog_rate

    def frame_ref(self, i: int) -> str:
        """``"frame F (t = ... s)"`` for marker frame index ``i``: the C3D frame number (from 1).

        Examples
        --------
        >>> Recording({"M": np.zeros((600, 3))}, 100.0, {}, None, first_frame=0).frame_ref(500)
        'frame 501 (t = 5.000 s)'
        """
        t = self.start_time + i / self.point_rate
        return f"frame {self.first_frame + i + 1} (t = {t:.3f} s)"


@dataclass(frozen=True)
class JointAngles:
    """Relative joint angles from a kinematics file.

    Attributes
    ----------
    time : ndarray (N,)
        s, uniform.
    angles_deg : ndarray (3, N)
        ankle, knee, hip (names.JOINTS), degrees, geometry convention
        (docs/model.md section 0).
    rate : float
        Hz.
    path : str
    notes : tuple of str
    """

    time: np.ndarray
    angles_deg: np.ndarray
    rate: float
    path: str
    notes: tuple = ()


# ---------------------------------------------------------------------------- helpers


def _c3d_labels(group, n, where, notes):
    """The first ``n`` labels of a C3D parameter group (``LABELS``, then ``LABELS2``, ``LABELS3``...
    where more than 255 are stored), made unique."""
    labels = list(group["LABELS"]["value"])
    k = 2
    while f"LABELS{k}" in group:
        labels += list(group[f"LABELS{k}"]["value"])
        k += 1
    return _unique_labels(labels[:n], where, notes)


def _unique_labels(labels, where, notes):
    """Labels stripped, duplicates made unique as 'label (2)', with a note."""
    out, seen = [], {}
    for lab in labels:
        lab = str(lab).strip()
        if lab in seen:
            seen[lab] += 1
            new = f"{lab} ({seen[lab]})"
            notes.append(f"{where}: label '{lab}' appears more than once; the copy number "
                         f"{seen[lab]} is called '{new}'")
            lab = new
        else:
            seen[lab] = 1
        out.append(lab)
    return out


def length_scale(unit, where) -> float:
    """Metres per ``unit`` (a key of :data:`LENGTH_UNITS`, any case); another unit is a DataError.

    Examples
    --------
    >>> length_scale("MM", "k.trc")
    0.001
    """
    u = str(unit).strip().lower()
    if u not in LENGTH_UNITS:
        raise DataError(f"{where}: marker unit {unit!r} is not one of {', '.join(LENGTH_UNITS)}; "
                        "convert the file, or give its unit (e.g. point_unit: mm)")
    return LENGTH_UNITS[u]


def voltage_scale(unit) -> float | None:
    """Volts per ``unit`` (a key of :data:`VOLTAGE_UNITS`, any case), or None for a non-voltage unit.

    Examples
    --------
    >>> voltage_scale("mV"), voltage_scale("N")
    (0.001, None)
    """
    return VOLTAGE_UNITS.get(str(unit).strip().lower())


def check_uniform_time(t, where, what="time") -> float:
    """The sampling rate of a uniform time column, Hz; a non-increasing or non-uniform
    step is a :class:`DataError` naming the row.

    Examples
    --------
    >>> check_uniform_time(np.arange(5) * 0.01, "k.mot")
    100.0
    """
    t = np.asarray(t, float)
    if t.size < 2:
        raise DataError(f"{where}: '{what}' has {t.size} sample(s); need at least 2")
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise DataError(f"{where}: '{what}', data row {i + 1}: not a finite number")
    steps = np.diff(t)
    dt = float(np.median(steps))
    bad = np.flatnonzero((steps <= 0) | (np.abs(steps - dt) > UNIFORM_RTOL * dt))
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(f"{where}: '{what}', data row {i + 1} (t = {t[i]:.6g} s): step "
                        f"{steps[i - 1]:.6g} s differs from the nominal {dt:.6g} s; the import needs "
                        "uniformly sampled signals (resample the file first)")
    return float((t.size - 1) / (t[-1] - t[0]))


# ---------------------------------------------------------------------------- C3D


def read_c3d(path, frames=None) -> Recording:
    """Read a C3D file's markers and analog channels (ezc3d).

    Markers are scaled to metres by ``POINT:UNITS`` (mm, cm, m; a file without
    a unit is taken as mm, the C3D default, with a note); a marker the file
    flags as invalid (negative residual, which ezc3d returns as NaN) or at
    exactly (0, 0, 0) (how several systems write a missing marker) is NaN.
    Analog channels come scaled by ezc3d (``ANALOG:SCALE``, ``OFFSET``,
    ``GEN_SCALE``) and are converted to volts by ``ANALOG:UNITS`` (V, mV,
    uV); channels in other units (force, N) keep them, as ``analog_units`` says.

    Parameters
    ----------
    path : str or path-like
    frames : (int, int), optional
        First and last C3D frame number to keep (1-based, inclusive, as
        motion-capture software shows them); must lie in the file's range.

    Returns
    -------
    Recording

    Raises
    ------
    DataError
        Unreadable file; a header frame range that disagrees with the data;
        an analog block shorter than the markers' (names the channel); an
        unknown marker unit; ``frames`` outside the file's range.

    Examples
    --------
    >>> rec = read_c3d("trial.c3d")                              # doctest: +SKIP
    >>> rec.points["RKNE"].shape, rec.analogs["EMG1"].shape        # doctest: +SKIP
    ((1000, 3), (20000,))
    """
    try:
        import ezc3d
    except ImportError:                                   # pragma: no cover - a declared dependency
        raise DataError("reading C3D files needs the ezc3d package: pip install ezc3d") from None
    where = os.fspath(path)
    if not os.path.isfile(where):
        raise DataError(f"C3D file '{where}' does not exist")
    try:
        c = ezc3d.c3d(where)
    except Exception as e:                                # ezc3d raises plain RuntimeError/IOError
        raise DataError(f"{where}: not a readable C3D file ({e})") from None
    notes = []
    header = c["header"]
    params = c["parameters"]
    pts = np.asarray(c["data"]["points"], dtype=float)          # (4, n_points, n_frames)
    ana = np.asarray(c["data"]["analogs"], dtype=float)         # (1, n_channels, n_samples)
    first = int(header["points"]["first_frame"])
    last = int(header["points"]["last_frame"])
    point_rate = float(header["points"]["frame_rate"])
    n_frames = pts.shape[2] if pts.ndim == 3 else 0
    n_points = pts.shape[1] if pts.ndim == 3 else 0
    if n_points and point_rate <= 0:
        raise DataError(f"{where}: the header gives a point rate of {point_rate} Hz")
    if n_points and last - first + 1 != n_frames:
        raise DataError(f"{where}: the header's frame range {first + 1}..{last + 1} holds "
                        f"{last - first + 1} frames but the file has {n_frames}; the file is "
                        "truncated or its header is wrong")
    point_labels = []
    if n_points:
        point_labels = _c3d_labels(params["POINT"], n_points, where, notes)
    unit = ""
    if n_points and "UNITS" in params["POINT"] and len(params["POINT"]["UNITS"]["value"]):
        unit = str(params["POINT"]["UNITS"]["value"][0]).strip()
    if n_points and not unit:
        unit = "mm"
        notes.append(f"{where}: POINT:UNITS is empty; markers taken as mm (the C3D default)")
    scale = length_scale(unit, where) if n_points else 1.0

    n_channels = ana.shape[1] if ana.ndim == 3 else 0
    analog_rate = float(header["analogs"]["frame_rate"]) if n_channels else None
    analog_labels, units = [], {}
    if n_channels:
        analog_labels = _c3d_labels(params["ANALOG"], n_channels, where, notes)
        file_units = list(params["ANALOG"]["UNITS"]["value"]) if "UNITS" in params["ANALOG"] else []
        file_units += [""] * (n_channels - len(file_units))
        per_frame = analog_rate / point_rate if (n_points and point_rate > 0) else None
        if per_frame is not None:
            if abs(per_frame - round(per_frame)) > 1e-6 * per_frame:
                raise DataError(f"{where}: analog rate {analog_rate:g} Hz is not a whole multiple of the "
                                f"point rate {point_rate:g} Hz (channel '{analog_labels[0]}')")
            expected = int(round(per_frame)) * n_frames
            if ana.shape[2] < expected:
                raise DataError(f"{where}: channel '{analog_labels[0]}' has {ana.shape[2]} samples but the "
                                f"{n_frames} marker frames need {expected} ({int(round(per_frame))} per "
                                "frame): the analog range is shorter than the points'")
    if frames is not None:
        f0, f1 = (int(v) for v in frames)
        lo, hi = first + 1, first + n_frames
        if not (lo <= f0 <= f1 <= hi):
            raise DataError(f"{where}: frames {f0}..{f1} are outside the file's range {lo}..{hi}")
        i0, i1 = f0 - lo, f1 - lo + 1
        pts = pts[:, :, i0:i1]
        if n_channels and n_points:
            q = int(round(analog_rate / point_rate))
            ana = ana[:, :, i0 * q:i1 * q]
        first = f0 - 1
    points = {}
    for i, lab in enumerate(point_labels):
        xyz = pts[:3, i, :].T * scale
        missing = np.all(xyz == 0.0, axis=1) | np.any(~np.isfinite(xyz), axis=1)
        xyz[missing] = np.nan
        points[lab] = xyz
    analogs = {}
    for i, lab in enumerate(analog_labels):
        x = ana[0, i, :].copy()
        u = str(file_units[i]).strip()
        s = voltage_scale(u)
        if s is not None:
            x *= s
            units[lab] = "V"
        else:
            units[lab] = u
        analogs[lab] = x
    no_unit = [lab for lab, u in units.items() if u == ""]
    if no_unit:
        notes.append(f"{where}: {len(no_unit)} analog channel(s) have no unit in ANALOG:UNITS "
                     f"(e.g. '{no_unit[0]}'); their values are used as volts")
        for lab in no_unit:
            units[lab] = "V"
    rate = point_rate if point_rate > 0 else (analog_rate or 1.0)      # frames count at the point rate
    return Recording(points=points, point_rate=point_rate if n_points else None, analogs=analogs,
                     analog_rate=analog_rate, first_frame=first, path=where, analog_units=units,
                     point_unit=unit if n_points else "m", notes=notes, start_time=first / rate)


# ---------------------------------------------------------------------------- TRC


def read_trc(path, unit: str | None = None) -> Recording:
    """Read a ``.trc`` marker file (OpenSim / Motion Analysis format).

    The header's ``Units`` (mm or m) scales to metres unless ``unit`` is given;
    empty or NaN cells are missing markers (NaN). Times come from the
    ``Time`` column and must be uniform.

    Examples
    --------
    >>> rec = read_trc("walk.trc")                               # doctest: +SKIP
    >>> rec.point_rate                                           # doctest: +SKIP
    100.0
    """
    where = os.fspath(path)
    try:
        with open(where, encoding="utf-8", errors="replace") as f:
            lines = [ln.rstrip("\r\n") for ln in f]
    except OSError as e:
        raise DataError(f"{where}: cannot read the TRC file ({e.strerror})") from None
    if len(lines) < 6 or not lines[0].startswith("PathFileType"):
        raise DataError(f"{where}: not a TRC file (the first line must start with 'PathFileType')")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    meta = dict(zip([k.strip() for k in keys], [v.strip() for v in vals]))
    file_unit = unit or meta.get("Units", "mm")
    scale = length_scale(file_unit, where)
    names = lines[3].split("\t")
    markers = [s.strip() for s in names[2::3] if s.strip()]
    if not markers:
        raise DataError(f"{where}: line 4 names no markers")
    notes = []
    markers = _unique_labels(markers, where, notes)
    body = [(i + 1, ln) for i, ln in enumerate(lines[5:], start=5) if ln.strip()]
    n = len(body)
    time = np.empty(n)
    frame_no = np.empty(n, dtype=int)
    xyz = np.full((len(markers), n, 3), np.nan)
    for r, (ln, s) in enumerate(body):
        cells = s.split("\t")
        try:
            frame_no[r] = int(float(cells[0]))
            time[r] = float(cells[1])
        except (ValueError, IndexError):
            raise DataError(f"{where}: line {ln}: the frame number and time are not numbers") from None
        for m in range(len(markers)):
            for a in range(3):
                j = 2 + 3 * m + a
                if j < len(cells) and cells[j].strip() not in ("", "nan", "NaN"):
                    try:
                        xyz[m, r, a] = float(cells[j])
                    except ValueError:
                        raise DataError(f"{where}: line {ln}, marker '{markers[m]}': {cells[j]!r} is "
                                        "not a number") from None
    rate = check_uniform_time(time, where, "Time")
    points = {}
    for m, lab in enumerate(markers):
        p = xyz[m] * scale
        p[np.all(p == 0.0, axis=1)] = np.nan
        points[lab] = p
    first = int(frame_no[0]) - 1 if n else 0
    return Recording(points=points, point_rate=rate, analogs={}, analog_rate=None, first_frame=first,
                     path=where, point_unit=file_unit, notes=notes, start_time=float(time[0]))


# ---------------------------------------------------------------------------- CSV


def read_csv_columns(path, what):
    """``(path, header, data)`` of a numeric CSV with a ``time`` column; empty or NaN cells are NaN.

    ``what`` names the file's kind in errors (``'marker'``, ``'IMU'``, ...); ``data`` is
    ``(rows, columns)`` in the header's order.

    Examples
    --------
    >>> where, header, data = read_csv_columns("emg.csv", "analog")     # doctest: +SKIP
    """
    where = os.fspath(path)
    try:
        with open(where, encoding="utf-8-sig", newline="") as f:
            rows = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    except OSError as e:
        raise DataError(f"{where}: cannot read the {what} CSV ({e.strerror})") from None
    if len(rows) < 3:
        raise DataError(f"{where}: the {what} CSV needs a header row and at least two data rows")
    header = [c.strip() for c in rows[0]]
    if "time" not in header:
        raise DataError(f"{where}: no 'time' column (columns: {', '.join(header)})")
    data = np.full((len(rows) - 1, len(header)), np.nan)
    for r, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise DataError(f"{where}: data row {r + 1} has {len(row)} cells, the header {len(header)}")
        for c, cell in enumerate(row):
            cell = cell.strip()
            if cell in ("", "nan", "NaN"):
                continue
            try:
                data[r, c] = float(cell)
            except ValueError:
                raise DataError(f"{where}: data row {r + 1}, column '{header[c]}': {cell!r} is not a "
                                "number") from None
    return where, header, data


def read_timed_csv(path, what, columns=(), layout=""):
    """``(path, header, data, time, rate)``: :func:`read_csv_columns`, its ``time`` [s] checked
    uniform (``rate`` in Hz), and each of ``columns`` present (``layout``, what such a file holds,
    ends the error) with a number in every row.

    Examples
    --------
    >>> where, header, data, t, rate = read_timed_csv("imu.csv", "IMU", ("gyro",))   # doctest: +SKIP
    """
    where, header, data = read_csv_columns(path, what)
    missing = [c for c in columns if c not in header]
    if missing:
        raise DataError(f"{where}: missing column(s) {', '.join(missing)}; {layout}")
    t = data[:, header.index("time")]
    rate = check_uniform_time(t, where)
    for c in columns:
        bad = np.flatnonzero(~np.isfinite(data[:, header.index(c)]))
        if bad.size:
            raise DataError(f"{where}: column '{c}', data row {bad[0] + 1} (t = {t[bad[0]]:.6g} s): empty "
                            "or not a number")
    return where, header, data, t, rate


def read_csv_markers(path, unit: str = "mm") -> Recording:
    """Markers from a CSV: ``time`` [s] and ``<label>_x, <label>_y, <label>_z`` in ``unit``.

    Examples
    --------
    >>> rec = read_csv_markers("markers.csv", unit="mm")          # doctest: +SKIP
    """
    where, header, data, t, rate = read_timed_csv(path, "marker")
    scale = length_scale(unit, where)
    groups = {}
    for c, name in enumerate(header):
        if name == "time":
            continue
        base, sep, axis = name.rpartition("_")
        if not sep or axis.lower() not in ("x", "y", "z"):
            raise DataError(f"{where}: column '{name}' is not '<marker>_x', '_y' or '_z'")
        groups.setdefault(base, {})[axis.lower()] = c
    points = {}
    for lab, cols in groups.items():
        if set(cols) != {"x", "y", "z"}:
            raise DataError(f"{where}: marker '{lab}' lacks column(s) "
                            f"{', '.join(f'{lab}_{a}' for a in 'xyz' if a not in cols)}")
        points[lab] = data[:, [cols["x"], cols["y"], cols["z"]]] * scale
    return Recording(points=points, point_rate=rate, analogs={}, analog_rate=None, path=where,
                     point_unit=unit, start_time=float(t[0]))


def read_csv_analogs(path, unit: str = "V") -> Recording:
    """Analog channels from a CSV: ``time`` [s] and one column per channel in ``unit``.

    Examples
    --------
    >>> rec = read_csv_analogs("emg.csv", unit="mV")              # doctest: +SKIP
    """
    where, header, data, t, rate = read_timed_csv(path, "analog")
    s = voltage_scale(unit)
    analogs, units = {}, {}
    for c, name in enumerate(header):
        if name == "time":
            continue
        analogs[name] = data[:, c] * (s if s is not None else 1.0)
        units[name] = "V" if s is not None else unit
    return Recording(points={}, point_rate=None, analogs=analogs, analog_rate=rate, path=where,
                     analog_units=units, start_time=float(t[0]))


# ---------------------------------------------------------------------------- joint angles


def read_joint_angles(path, **options) -> JointAngles:
    """Relative joint angles (degrees, docs/model.md section 0) from ``.mot``/``.sto`` or ``.bvh``.

    ``.mot``/``.sto`` go through :func:`nmsk_ocp.trials.storage.kinematics_from_storage`
    (our own ``ankle/knee/hip`` columns, or OpenSim's ``ankle_angle_r``,
    ``knee_angle_r`` (its sign from the data: kept when negative in flexion, as in
    gait2354, flipped when positive, as in Rajagopal), ``hip_flexion_r``); ``.bvh`` through
    :func:`nmsk_ocp.trials.bvh.bvh_to_trial_columns` (sagittal joint centres).
    ``options`` go to those functions (``in_degrees``, ``side``; ``joints``,
    ``forward_axis``, ``up_axis``).

    Examples
    --------
    >>> k = read_joint_angles("S1_ik.mot")                         # doctest: +SKIP
    >>> k.angles_deg.shape                                          # doctest: +SKIP
    (3, 2001)
    """
    where = os.fspath(path)
    low = where.lower()
    notes = []
    if low.endswith((".mot", ".sto")):
        from nmsk_ocp.trials.storage import kinematics_from_storage
        t, q = kinematics_from_storage(where, **options)
    elif low.endswith(".bvh"):
        from nmsk_ocp.trials.bvh import bvh_to_trial_columns, read_bvh
        cols = bvh_to_trial_columns(read_bvh(where), **options)
        t, q = cols["time"], np.array([cols[j] for j in ("ankle", "knee", "hip")])
        notes.append(f"{where}: joint angles from the BVH joint centres (sagittal projection)")
    else:
        raise DataError(f"{where}: joint angles are read from .mot, .sto or .bvh files "
                        "(markers from .c3d or .trc)")
    rate = check_uniform_time(t, where)
    # A text file's times carry its rounding; the samples are uniform to UNIFORM_RTOL, so the
    # time base is rebuilt from the first time and the rate (the deviation is reported).
    t_uniform = t[0] + np.arange(t.size) / rate
    dev = float(np.max(np.abs(t_uniform - t)))
    if dev > 1e-9:
        notes.append(f"{where}: time column regularized to {rate:.6g} Hz (largest change {dev:.2e} s)")
    bad = np.flatnonzero(~np.all(np.isfinite(q), axis=0))
    if bad.size:
        raise DataError(f"{where}: data row {bad[0] + 1} (t = {t[bad[0]]:.6g} s): a joint angle is not a "
                        "finite number; fill the gap in the kinematics first")
    return JointAngles(t_uniform, q, rate, where, tuple(notes))

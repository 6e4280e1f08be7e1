"""OpenSim Storage files (``.sto``, ``.mot``): read, write, extract kinematics.

A Storage file is a text header closed by ``endheader``, one label row that
starts with ``time``, and one whitespace-separated row per sample. The header
variants in use are all read:

* OpenSim 3 / Storage: a name line, ``version=1``, ``nRows=``,
  ``nColumns=`` (time included), ``inDegrees=yes|no``, free text lines;
* SIMM-era ``.mot``: a name line, ``datacolumns N``, ``datarows N``,
  ``range a b``;
* OpenSim 4 TimeSeriesTable: only ``key=value`` lines (``DataType=``,
  ``version=3``, ``OpenSimVersion=``, ``inDegrees=``), no name line (or an
  empty first line).

Labels and values are separated by tabs or spaces. As in OpenSim 4's own
reader (``DelimFileAdapter``), the table is what the label row and the data
rows say: ``nRows`` and ``nColumns`` are informational, and when they
disagree with the table (OpenSim writes ``nColumns=40`` over 32 labels in
some analyses; some tutorial files say ``nRows=120`` over 119 rows) the file
is read and the header's ``notes`` say so. A data row whose number of values
differs from the label row is an error, as it is for OpenSim.

:func:`write_storage` writes the OpenSim 4 Storage form (name line,
``version=1``, ``nRows``, ``nColumns``, ``inDegrees``, ``endheader``, tab
separated labels and values).

Examples
--------
>>> import numpy as np
>>> write_storage("/tmp/ik.mot", np.linspace(0, 1, 11),
...               {"knee_angle_r": np.full(11, 40.0)}, in_degrees=True)   # doctest: +SKIP
>>> header, labels, data = read_storage("/tmp/ik.mot")                   # doctest: +SKIP
>>> labels                                                               # doctest: +SKIP
['time', 'knee_angle_r']
"""

from __future__ import annotations

import os
import re

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS

_SIMM_KEYS = {"datacolumns": "nColumns", "datarows": "nRows"}

#: OpenSim coordinate names of the right leg, with the sign that turns each into the geometry
#: convention of docs/model.md section 0 (ankle + dorsiflexion, knee negative in flexion, hip
#: + flexion). The knee's sign depends on the OpenSim model: gait2354, gait2392 and
#: gait10dof18musc have knee_angle_r negative in flexion (range -120..10 deg), as ours is;
#: Rajagopal-type models have it positive in flexion (range 0..120 deg). ``None``: decided
#: from the data (:func:`knee_sign_from_data`).
OPENSIM_COORDINATES = {"ankle": ("ankle_angle", 1.0), "knee": ("knee_angle", None),
                       "hip": ("hip_flexion", 1.0)}
#: Knee angles [deg] inside +-this are possible in both OpenSim knee conventions.
KNEE_AMBIGUOUS_DEG = 10.0


def _parse_bool(value: str, where: str, line_no: int) -> bool:
    v = value.strip().lower()
    if v in ("yes", "true", "1"):
        return True
    if v in ("no", "false", "0"):
        return False
    raise DataError(f"{where}: line {line_no}: inDegrees={value!r}; expected yes or no")


def read_header_lines(path: str | os.PathLike, marker: str, what: str, missing: str) -> tuple[str, list[str], int]:
    """Read a text data file whose header ends at the line ``marker`` (an OpenSim
    Storage's ``endheader``, a BVH's ``MOTION``), in any case and spacing.

    Returns ``(where, lines, i)``: the path as a string, the file's lines and the
    index of the marker line. An unreadable file is a :class:`DataError`
    ``"<where>: cannot read the <what> (<reason>)"``, a file without the marker
    ``"<where>: <missing>"``.

    Examples
    --------
    >>> where, lines, end = read_header_lines("ik.mot", "endheader", "storage file",
    ...                                       "no 'endheader' line")    # doctest: +SKIP
    """
    where = os.fspath(path)
    try:
        with open(where, encoding="utf-8", errors="replace") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise DataError(f"{where}: cannot read the {what} ({e.strerror})") from None
    key = marker.casefold()
    end = next((i for i, s in enumerate(lines) if s.strip().casefold() == key), None)
    if end is None:
        raise DataError(f"{where}: {missing}")
    return where, lines, end


def read_storage(path: str | os.PathLike) -> tuple[dict, list[str], np.ndarray]:
    """Read an OpenSim ``.sto`` / ``.mot`` file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    header : dict
        ``name`` (str or None), ``inDegrees`` (bool, or None if the header
        does not say), ``nRows``/``nColumns``/``version`` as int when given,
        every other ``key=value`` as a string, and ``comments``: the free text
        lines.
    labels : list of str
        Column labels, ``labels[0]`` is normally ``time``.
    data : ndarray (N, ncols)
        The values, in the units of the file.

    Raises
    ------
    DataError
        No ``endheader``, a data row whose number of values differs from the
        label row, a non-numeric cell (naming the line and the column), or a
        ``DataType`` other than ``double`` (quaternion or vector tables).

    Examples
    --------
    >>> header, labels, data = read_storage("subject01_ik.mot")   # doctest: +SKIP
    >>> header["inDegrees"], data.shape                            # doctest: +SKIP
    (True, (301, 24))
    """
    where, lines, end = read_header_lines(path, "endheader", "storage file",
                                          "no 'endheader' line; not an OpenSim Storage file")
    header: dict = {"name": None, "inDegrees": None, "comments": []}
    for i, raw in enumerate(lines[:end]):
        s = raw.strip()
        if not s:
            continue
        if "=" in s:
            key, value = (p.strip() for p in s.split("=", 1))
            if key == "inDegrees":
                header[key] = _parse_bool(value, where, i + 1)
            elif key in ("nRows", "nColumns", "version") and re.fullmatch(r"[+-]?\d+", value):
                header[key] = int(value)
            else:
                header[key] = value
            continue
        words = s.split()
        if words[0].lower() in _SIMM_KEYS and len(words) == 2 and words[1].isdigit():
            header[_SIMM_KEYS[words[0].lower()]] = int(words[1])
            header["simm"] = True
        elif words[0].lower() == "range" and len(words) == 3:
            header["range"] = (float(words[1]), float(words[2]))
        elif i == 0:
            header["name"] = s          # the first line is the name when it is not key=value
        else:
            header["comments"].append(s)
    dtype = str(header.get("DataType", "double")).strip()
    if dtype.lower() != "double":
        raise DataError(f"{where}: DataType={dtype}: each cell holds a {dtype}, not one number; only "
                        "tables of numbers (DataType=double: angles, moments, envelopes) are read")
    body = [(i, s) for i, s in enumerate(lines[end + 1:], start=end + 2) if s.strip()]
    if not body:
        raise DataError(f"{where}: no column label row after 'endheader'")
    label_line, label_text = body[0]
    labels = label_text.strip("\n").split("\t") if "\t" in label_text else label_text.split()
    labels = [s.strip() for s in labels if s.strip()]
    data = np.empty((len(body) - 1, len(labels)))
    for r, (line_no, s) in enumerate(body[1:]):
        cells = s.split()
        if len(cells) != len(labels):
            raise DataError(f"{where}: line {line_no} has {len(cells)} values, the label row "
                            f"(line {label_line}) has {len(labels)} columns")
        for c, cell in enumerate(cells):
            try:
                data[r, c] = float(cell)
            except ValueError:
                raise DataError(f"{where}: line {line_no} (data row {r + 1}), column "
                                f"'{labels[c]}': {cell!r} is not a number") from None
    header["notes"] = []
    if isinstance(header.get("nRows"), int) and header["nRows"] != data.shape[0]:
        header["notes"].append(f"{where}: the header says nRows={header['nRows']}, the file has "
                               f"{data.shape[0]} data rows; the rows were read (as OpenSim does)")
    if isinstance(header.get("nColumns"), int) and header["nColumns"] != len(labels):
        header["notes"].append(f"{where}: the header says nColumns={header['nColumns']}, the label row "
                               f"(line {label_line}) has {len(labels)} columns (time included); the "
                               "label row was used (as OpenSim does)")
    return header, labels, data


def write_storage(path: str | os.PathLike, time, columns: dict, in_degrees: bool,
                  name: str | None = None) -> None:
    """Write an OpenSim 4 readable Storage file.

    Parameters
    ----------
    path : str or path-like
        ``.sto`` or ``.mot``.
    time : array (N,)
        s.
    columns : dict[str, array (N,)]
        Column label -> values, written in dict order after ``time``.
    in_degrees : bool
        Whether the angles in ``columns`` are in degrees (``inDegrees=yes``).
    name : str, optional
        First header line; default: the file name without its folder.

    Examples
    --------
    >>> write_storage("/tmp/k.mot", [0.0, 0.01], {"ankle": [10.0, 10.5]}, True)  # doctest: +SKIP
    """
    path = os.fspath(path)
    time = np.asarray(time, dtype=float)
    if time.ndim != 1:
        raise DataError(f"{path}: time must be 1-D, got shape {time.shape}")
    cols = {}
    for label, values in columns.items():
        v = np.asarray(values, dtype=float)
        if v.shape != time.shape:
            raise DataError(f"{path}: column '{label}' has shape {v.shape}, time has {time.shape}")
        if label == "time" or any(ch.isspace() for ch in label):
            raise DataError(f"{path}: column label {label!r} is 'time' or contains whitespace")
        cols[label] = v
    name = os.path.basename(path) if name is None else name
    lines = [name, "version=1", f"nRows={time.size}", f"nColumns={len(cols) + 1}",
             f"inDegrees={'yes' if in_degrees else 'no'}", "endheader",
             "\t".join(["time", *cols])]
    table = np.column_stack([time, *cols.values()]) if cols else time[:, None]
    # repr() keeps every double exactly; OpenSim parses it like %.8f output.
    lines += ["\t".join(repr(v) for v in row) for row in table.tolist()]
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write("\n".join(lines) + "\n")


def _find(labels: list[str], candidates: list[str]) -> int | None:
    # OpenSim 4 may write full paths such as /jointset/knee_r/knee_angle_r/value.
    for cand in candidates:
        for i, lab in enumerate(labels):
            parts = [p for p in lab.split("/") if p]
            leaf = parts[-2] if len(parts) >= 2 and parts[-1] == "value" else (parts[-1] if parts else lab)
            if lab == cand or leaf == cand:
                return i
    return None


def angles_in_degrees(header: dict, where: str) -> tuple[bool | None, str | None]:
    """Whether a Storage file's angles are in degrees, and a note when that was not written.

    ``inDegrees`` when the header has it; a SIMM motion file (``datacolumns``/``datarows``)
    without it is in degrees, SIMM's convention (the note says so); otherwise None.

    Example
    -------
    >>> angles_in_degrees({"inDegrees": None, "simm": True}, "walk.mot")[0]
    True
    """
    if header.get("inDegrees") is not None:
        return header["inDegrees"], None
    if header.get("simm"):
        return True, f"{where}: a SIMM motion file without inDegrees: its angles are taken in degrees (SIMM's unit)"
    return None, None


def check_angle_unit(values, in_degrees: bool, where: str, column: str) -> None:
    """Refuse radians that cannot be radians: an angle column read as radians that goes past
    2 pi (a joint angle of more than a turn) is in degrees under a wrong header (OpenSim 3's
    RRA and CMC ``Kinematics_q.sto`` say ``inDegrees=no`` over degrees).

    Example
    -------
    >>> check_angle_unit([0.3, -1.2], False, "ik.sto", "knee_angle_r")
    """
    x = np.asarray(values, float)
    if not in_degrees and x.size and float(np.nanmax(np.abs(x))) > 2 * np.pi:
        k = int(np.nanargmax(np.abs(x)))
        raise DataError(f"{where}: the header says inDegrees=no (radians) but column '{column}' reaches "
                        f"{x[k]:.4g} at data row {k + 1}, more than a turn: the values are degrees. Fix the header "
                        "(inDegrees=yes); OpenSim 3's RRA and CMC Kinematics_q.sto write degrees under inDegrees=no")


def knee_sign_from_data(knee_deg, where: str = "storage file", column: str = "knee_angle_r") -> float:
    """The sign that turns an OpenSim knee angle into the model's (negative in flexion).

    The two OpenSim conventions do not overlap outside +-:data:`KNEE_AMBIGUOUS_DEG`:
    gait2354/gait2392/gait10dof18musc knees range over -120..10 deg (negative in flexion:
    the sign is +1), Rajagopal-type knees over 0..120 deg (positive in flexion: -1). The
    sign is the one under which the largest excursion is flexion.

    Parameters
    ----------
    knee_deg : array (N,)
        The file's knee angle, deg.
    where, column : str
        For the message.

    Returns
    -------
    float
        +1.0 or -1.0.

    Raises
    ------
    DataError
        The knee never leaves +-10 deg (a standing trial): either convention fits, and the
        sign must be given (a map's ``knee: -knee_angle_r`` or ``knee_sign``).

    Example
    -------
    >>> knee_sign_from_data([5.0, 40.0, 70.0]), knee_sign_from_data([-5.0, -55.0])
    (-1.0, 1.0)
    """
    x = np.asarray(knee_deg, float)
    lo, hi = float(np.nanmin(x)), float(np.nanmax(x))
    if max(abs(lo), abs(hi)) <= KNEE_AMBIGUOUS_DEG:
        raise DataError(f"{where}: column '{column}' stays within +-{KNEE_AMBIGUOUS_DEG:g} deg "
                        f"({lo:.1f} to {hi:.1f} deg), so it cannot tell whether the OpenSim model's knee "
                        "is positive in flexion (Rajagopal: flip it, 'knee: -knee_angle_r' in a map) or "
                        "negative (gait2354, gait2392, gait10dof18musc: keep it); say which")
    return -1.0 if hi > -lo else 1.0


def kinematics_from_storage(path: str | os.PathLike, in_degrees: bool | None = None,
                            side: str = "r", knee_sign: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Time and the three relative joint angles (degrees, geometry convention).

    Columns are found, per joint, first by our own names ``ankle``, ``knee``,
    ``hip`` (taken as already in the geometry convention of docs/model.md
    section 0), then by the OpenSim coordinate names ``ankle_angle_r``,
    ``knee_angle_r``, ``hip_flexion_r`` (or ``_l`` with ``side='l'``, or
    the OpenSim 4 path form ``/jointset/.../knee_angle_r/value``).

    Conversions: radians -> degrees when the file says ``inDegrees=no``.
    Our knee is 0 at full extension and negative in flexion; OpenSim's
    ``knee_angle_r`` is negative in flexion in gait2354, gait2392 and
    gait10dof18musc (kept) and positive in flexion in Rajagopal-type models
    (negated). ``knee_sign`` says which (+1 keeps, -1 flips); without it the
    data decide (:func:`knee_sign_from_data`, an error when the knee never
    leaves +-10 deg). OpenSim's ankle (+ dorsiflexion) and hip_flexion
    (+ flexion) already agree in sign. Note that OpenSim's hip_flexion is thigh-to-pelvis, while the
    model's hip is thigh-to-HAT; the lumbar angle is not added here.

    Parameters
    ----------
    path : str or path-like
    in_degrees : bool, optional
        Overrides the header; required when the header has no ``inDegrees``.
    side : {'r', 'l'}
        Which leg's OpenSim coordinates to use.
    knee_sign : {1.0, -1.0}, optional
        Multiplies an OpenSim knee column; default: from the data.

    Returns
    -------
    time : ndarray (N,)
        s.
    angles_deg : ndarray (3, N)
        ankle, knee, hip in names.JOINTS order, degrees.

    Examples
    --------
    >>> t, q = kinematics_from_storage("subject01_ik.mot")      # doctest: +SKIP
    >>> q[1].max() <= 0.0                                        # doctest: +SKIP
    True
    """
    where = os.fspath(path)
    header, labels, data = read_storage(where)
    if in_degrees is None:
        in_degrees, _ = angles_in_degrees(header, where)
    if in_degrees is None:
        raise DataError(f"{where}: the header has no inDegrees line; pass in_degrees=True "
                        "or False to say whether the angles are in degrees")
    it = _find(labels, ["time"])
    if it is None:
        raise DataError(f"{where}: no 'time' column (labels: {', '.join(labels)})")
    angles = []
    for joint in JOINTS:
        opensim, sign = OPENSIM_COORDINATES[joint]
        i = _find(labels, [joint])
        if i is None:
            i = _find(labels, [f"{opensim}_{side}"])
        else:
            sign = 1.0                  # our own name: already our convention
        if i is None:
            raise DataError(f"{where}: no column for the {joint} angle; expected '{joint}' or "
                            f"'{opensim}_{side}' (labels: {', '.join(labels)})")
        check_angle_unit(data[:, i], in_degrees, where, labels[i])
        x = data[:, i] if in_degrees else np.degrees(data[:, i])
        if sign is None:
            sign = knee_sign if knee_sign is not None else knee_sign_from_data(x, where, labels[i])
        angles.append(sign * x)
    return data[:, it].copy(), np.array(angles)

"""Writing lab recordings: the inverse of the C3D and TRC marker readers of :mod:`.readers`.

Used for synthetic recordings (:mod:`.demo`) and tests. Positions are given in
metres and voltages in volts, and written in the unit asked for.

* :func:`write_c3d` -- markers and analog channels to a C3D file (ezc3d).
* :func:`write_trc` -- markers to an OpenSim/Motion Analysis ``.trc`` file.

Example
-------
>>> import os, tempfile
>>> import numpy as np
>>> from nmsk_ocp.recording.readers import read_trc
>>> path = os.path.join(tempfile.mkdtemp(), "knee.trc")
>>> write_trc(path, {"RKNE": np.full((5, 3), 0.25)}, 100.0, unit="mm")
>>> rec = read_trc(path)
>>> rec.point_rate, rec.point_unit, float(rec.points["RKNE"][4, 1])
(100.0, 'mm', 0.25)
"""

from __future__ import annotations

import os

import numpy as np

from .readers import length_scale, voltage_scale


def write_c3d(path, points: dict, point_rate: float, analogs: dict | None = None,
              analog_rate: float | None = None, point_unit: str = "mm", analog_unit: str = "V",
              first_frame: int = 0) -> None:
    """Write markers and analog channels to a C3D file (ezc3d), float storage.

    Parameters
    ----------
    path : str
        Ends with ``.c3d``.
    points : dict[str, array (n, 3)]
        Lab-frame positions, m (written in ``point_unit``); NaN = missing. May be
        empty (an analog-only file; ``point_rate`` still sets the frame rate).
    point_rate : float
        Hz.
    analogs : dict[str, array (m,)], optional
        Channels in V (written in ``analog_unit``); ``m`` must be a whole
        multiple of ``n`` (the analog samples of each frame).
    analog_rate : float, optional
        Hz, a whole multiple of ``point_rate``.
    point_unit, analog_unit : str
        Units written in the file (``'mm'``, ``'V'``, ``'mV'``).
    first_frame : int
        The first frame's index, 0-based (the file's header says ``first_frame + 1``).

    Examples
    --------
    >>> write_c3d("/tmp/x.c3d", {"M": np.zeros((10, 3))}, 100.0,
    ...           {"EMG": np.zeros(200)}, 2000.0)                 # doctest: +SKIP
    """
    import ezc3d
    analogs = analogs or {}
    labels = list(points)
    if points:
        n = next(iter(points.values())).shape[0]
    else:                                   # analog channels only: the frames they span
        n = int(np.asarray(next(iter(analogs.values()))).shape[0] * point_rate / analog_rate)
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(point_rate)]
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    c["parameters"]["POINT"]["UNITS"]["value"] = [point_unit]
    scale = 1.0 / length_scale(point_unit, path)
    data = np.ones((4, len(labels), n))
    for i, lab in enumerate(labels):
        data[:3, i, :] = np.asarray(points[lab], float).T * scale
    c["data"]["points"] = data
    if analogs:
        alabels = list(analogs)
        m = np.asarray(analogs[alabels[0]]).shape[0]
        vs = voltage_scale(analog_unit) or 1.0
        c["parameters"]["ANALOG"]["RATE"]["value"] = [float(analog_rate)]
        c["parameters"]["ANALOG"]["LABELS"]["value"] = alabels
        c["parameters"]["ANALOG"]["UNITS"]["value"] = [analog_unit] * len(alabels)
        data = np.array([np.asarray(analogs[a], float) / vs for a in alabels])
        c["data"]["analogs"] = data.reshape(1, len(alabels), m)
    c["header"]["points"]["first_frame"] = int(first_frame)
    c.write(os.fspath(path))


def write_trc(path, points: dict, rate: float, unit: str = "mm", start_time: float = 0.0) -> None:
    """Write markers (m) to a ``.trc`` file in ``unit``; NaN is written as an empty cell.

    Examples
    --------
    >>> write_trc("/tmp/x.trc", {"RKNE": np.zeros((5, 3))}, 100.0)   # doctest: +SKIP
    """
    labels = list(points)
    n = next(iter(points.values())).shape[0]
    s = 1.0 / length_scale(unit, path)
    out = ["PathFileType\t4\t(X/Y/Z)\t" + os.path.basename(os.fspath(path)),
           "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
           f"{rate:g}\t{rate:g}\t{n}\t{len(labels)}\t{unit}\t{rate:g}\t1\t{n}",
           "Frame#\tTime\t" + "\t\t\t".join(labels) + "\t\t",
           "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(labels)))]
    for r in range(n):
        cells = [str(r + 1), repr(start_time + r / rate)]
        for lab in labels:
            p = np.asarray(points[lab][r], float) * s
            cells += ["" if not np.isfinite(v) else repr(float(v)) for v in p]
        out.append("\t".join(cells))
    with open(os.fspath(path), "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")

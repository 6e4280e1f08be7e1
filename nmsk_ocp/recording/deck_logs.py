"""Reading the deck's motion from a motion-base log or an IMU on the deck (CSV files).

* :func:`read_deck_log` -- a motion-base log CSV (``time, x, y, pitch``) as a :class:`DeckLog`.
* :func:`read_imu_csv` -- an IMU CSV (``time, acc_x, acc_y, gyro``) in SI units.

Both check the time column (uniform, see :func:`.readers.read_timed_csv`) and
every value; :mod:`.deck_pose` turns them into the deck's pose.

Example
-------
>>> import os, tempfile
>>> path = os.path.join(tempfile.mkdtemp(), "moog.csv")
>>> with open(path, "w") as f:
...     _ = f.write("time,x,y,pitch\\n0.00,0,0,0\\n0.02,1.5,-2,5\\n0.04,3,-4,10\\n")
>>> log = read_deck_log(path, pitch_unit="deg", length_unit="mm")
>>> float(log.x[2]), round(float(log.pitch[2]), 4)
(0.003, 0.1745)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nmsk_ocp.base.errors import DataError

from .readers import length_scale, read_timed_csv


@dataclass(frozen=True)
class DeckLog:
    """A motion-base log: the deck's commanded or measured pose.

    Attributes
    ----------
    time : ndarray (N,)
        s.
    x, y : ndarray (N,)
        Surge and heave of the deck's reference point, m.
    pitch : ndarray (N,)
        rad, toe-down positive (docs/model.md section 0).
    path : str
    """

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    pitch: np.ndarray
    path: str


def read_deck_log(path, pitch_unit: str = "rad", length_unit: str = "m") -> DeckLog:
    """A motion-base log CSV: ``time`` [s], ``x``, ``y`` [``length_unit``], ``pitch`` [``pitch_unit``].

    Parameters
    ----------
    path : str
    pitch_unit : {'rad', 'deg'}
        Pitch in the file; toe-down positive (flip the sign in the file if
        the platform's convention differs).
    length_unit : {'m', 'mm', 'cm'}

    Examples
    --------
    >>> log = read_deck_log("moog.csv", pitch_unit="deg")          # doctest: +SKIP
    """
    where, header, data, t, _ = read_timed_csv(path, "motion-base log", ("x", "y", "pitch"),
                                               "a motion-base log has time [s], x [m], y [m], pitch [rad or deg]")
    if pitch_unit not in ("rad", "deg"):
        raise DataError(f"{where}: pitch_unit must be 'rad' or 'deg', got {pitch_unit!r}")
    ls = length_scale(length_unit, where)
    x, y, pitch = (data[:, header.index(c)] for c in ("x", "y", "pitch"))
    return DeckLog(t, x * ls, y * ls, np.radians(pitch) if pitch_unit == "deg" else pitch, where)


def read_imu_csv(path, acc_unit: str = "m/s2", gyro_unit: str = "rad/s"):
    """An IMU CSV on the deck: ``time`` [s], ``acc_x``, ``acc_y`` (specific force along the
    deck's forward and up axes), ``gyro`` (pitch rate, toe-down positive).

    Returns ``(time, acc_x, acc_y, gyro)`` in s, m/s^2, m/s^2, rad/s.

    Parameters
    ----------
    acc_unit : {'m/s2', 'g'}
    gyro_unit : {'rad/s', 'deg/s'}

    Examples
    --------
    >>> t, ax, ay, gz = read_imu_csv("deck_imu.csv", gyro_unit="deg/s")   # doctest: +SKIP
    """
    where, header, data, t, _ = read_timed_csv(path, "IMU", ("acc_x", "acc_y", "gyro"),
                                               "an IMU file has time, acc_x, acc_y, gyro")
    acc_scale = {"m/s2": 1.0, "g": 9.80665}.get(acc_unit)
    gyro_scale = {"rad/s": 1.0, "deg/s": np.pi / 180.0}.get(gyro_unit)
    if acc_scale is None or gyro_scale is None:
        raise DataError(f"{where}: acc_unit must be m/s2 or g and gyro_unit rad/s or deg/s")
    return (t, *(data[:, header.index(c)] * s
                 for c, s in (("acc_x", acc_scale), ("acc_y", acc_scale), ("gyro", gyro_scale))))

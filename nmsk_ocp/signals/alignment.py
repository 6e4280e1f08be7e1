"""Foot-stomp alignment of EMG to kinematics (thesis section 3.7, Fig 3.11; docs/model.md section 7).

At the start of each profile the participant stomps the right foot; the knee
excursion and the knee extensors' burst it causes are cross-correlated to find
the lag between the EMG and the kinematics clocks (:func:`align_by_stomp`).
The signals are checked and resampled by :mod:`nmsk_ocp.signals.processing`.

Examples
--------
>>> import numpy as np
>>> from nmsk_ocp.base.names import MUSCLES
>>> t = np.arange(0.0, 10.0, 0.01)
>>> knee = 20.0 + 15.0 * np.exp(-((t - 3.0) / 0.15) ** 2)        # the stomp at 3 s (kinematics clock)
>>> burst = np.exp(-((t - 2.5) / 0.15) ** 2)                     # its burst at 2.5 s (EMG clock)
>>> env = np.array([burst if m in ("VAS", "RF") else 0.1 + 0 * t for m in MUSCLES])
>>> round(align_by_stomp(t, knee, t, env, window=(0.0, 10.0), max_lag=2.0).lag, 2)
0.5
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.signals.processing import check_signal, muscle_rows, resample


@dataclass(frozen=True)
class StompAlignment:
    """Result of :func:`align_by_stomp`.

    Attributes
    ----------
    lag : float
        s to add to EMG times to put them on the kinematics clock
        (``t_kin = t_emg + lag``).
    correlation : float
        Normalized cross-correlation at the lag (1 = identical shapes).
    stomp_time : float
        Time of the stomp on the kinematics clock, s (the knee-extensor
        burst peak, shifted).
    time : ndarray (M,)
        Kinematics sample times covered by the shifted EMG, s.
    knee_deg : ndarray (M,)
        Knee angle at those times, degrees.
    emg : ndarray (7, M)
        EMG envelopes shifted and resampled onto ``time``, MUSCLES order.
    """

    lag: float
    correlation: float
    stomp_time: float
    time: np.ndarray
    knee_deg: np.ndarray
    emg: np.ndarray


def _standardize(x):
    x = x - np.mean(x)
    s = np.std(x)
    if s == 0:
        raise DataError("align_by_stomp: a signal is constant in the search window; "
                        "the stomp is not in it")
    return x / s


def align_by_stomp(t_kin, knee_deg, t_emg, emg, window=(0.0, 15.0), max_lag: float = 5.0,
                   rate: float = 100.0) -> StompAlignment:
    """Time-align EMG to kinematics by the foot stomp (thesis section 3.7, Fig 3.11).

    At the start of each profile the participant stomps the right foot: the
    knee angle swings away from its stance value and the knee extensors (VAS,
    RF) burst. Within ``window`` (on each clock), the knee excursion
    ``|knee - median(knee)|`` and the mean VAS/RF envelope above its median
    are standardized and cross-correlated; the lag (limited to ``max_lag``,
    refined by a parabola through the peak) maximizes the correlation.
    The match is between signatures, like the thesis's visual one: a
    systematic delay between the knee excursion and the burst peak is part
    of the lag.

    Parameters
    ----------
    t_kin : array (N,)
        Kinematics times, s.
    knee_deg : array (N,)
        Knee angle, degrees.
    t_emg : array (L,)
        EMG times, s.
    emg : array (7, L) or mapping muscle -> (L,)
        EMG envelopes (names.MUSCLES order); VAS and RF are used.
    window : (float, float)
        Search window, s, on both clocks.
    max_lag : float
        Largest |lag| considered, s.
    rate : float
        Common rate of the correlation, Hz.

    Returns
    -------
    StompAlignment

    Examples
    --------
    >>> r = align_by_stomp(t_mocap, knee, t_emg, envelopes)      # doctest: +SKIP
    >>> round(r.lag, 2)                                         # doctest: +SKIP
    0.35
    """
    t_kin, t_emg = np.asarray(t_kin, float), np.asarray(t_emg, float)
    knee = check_signal(knee_deg, "knee_deg")
    rows = muscle_rows(emg, "emg")
    ext = 0.5 * (rows[MUSCLES.index("VAS")] + rows[MUSCLES.index("RF")])
    dt = 1.0 / rate

    def grid(t):
        lo, hi = max(window[0], t[0]), min(window[1], t[-1])
        if hi - lo < 10 * dt:
            raise DataError(f"align_by_stomp: window {window} s does not overlap the signal "
                            f"([{t[0]:.3g}, {t[-1]:.3g}] s)")
        return lo + dt * np.arange(int(np.floor((hi - lo) / dt + 1e-9)) + 1)

    gk, ge = grid(t_kin), grid(t_emg)
    k_sig = resample(t_kin, knee, gk, k=1)
    fk = _standardize(np.abs(k_sig - np.median(k_sig)))
    e_sig = resample(t_emg, ext, ge, k=1)
    fe = _standardize(e_sig - np.median(e_sig))
    c = np.correlate(fk, fe, mode="full") / np.sqrt(np.sum(fk**2) * np.sum(fe**2))
    shifts = np.arange(-(fe.size - 1), fk.size)
    lags = gk[0] - ge[0] + shifts * dt
    allowed = np.flatnonzero(np.abs(lags) <= max_lag)
    if allowed.size == 0:
        raise DataError(f"align_by_stomp: no lag within ±{max_lag} s fits both windows")
    i = allowed[np.argmax(c[allowed])]
    lag = float(lags[i])
    if 0 < i < c.size - 1:                       # parabolic sub-sample refinement
        den = c[i - 1] - 2 * c[i] + c[i + 1]
        if den < 0:
            lag += float(0.5 * (c[i - 1] - c[i + 1]) / den * dt)
    stomp = float(ge[np.argmax(fe)] + lag)
    lo, hi = t_emg[0] + lag, t_emg[-1] + lag
    keep = (t_kin >= lo) & (t_kin <= hi)
    if keep.sum() < 2:
        raise DataError("align_by_stomp: the shifted EMG does not overlap the kinematics")
    shifted = np.array([resample(t_emg + lag, r, t_kin[keep]) for r in rows])
    return StompAlignment(lag=lag, correlation=float(c[i]), stomp_time=stomp,
                          time=t_kin[keep], knee_deg=knee[keep], emg=shifted)

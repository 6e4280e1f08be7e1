"""Putting the EMG on the kinematics clock: ``t_kinematics = t_emg + lag``.

* ``none`` -- one clock (EMG and markers in one C3D, or files started by one
  trigger): ``lag = 0``.
* ``trigger`` -- a trigger channel in the analogs: its first threshold
  crossing (linear interpolation between samples) marks the instant
  ``event_time_s`` of the kinematics clock (:func:`trigger_time`).
* ``stomp`` -- the foot-stomp alignment of thesis section 3.7
  (:func:`nmsk_ocp.signals.alignment.align_by_stomp`): the knee excursion against
  the knee extensors' burst (:func:`stomp_lag`).

Example
-------
>>> import numpy as np
>>> fs = 1000.0
>>> x = np.r_[np.zeros(1500), np.full(500, 5.0)]              # a 5 V pulse from 1.5 s
>>> round(float(trigger_time(x, fs, 0.0)), 4)
1.4995
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nmsk_ocp.base.errors import DataError

from .config import METHODS, SYNC_DEFAULTS, SYNC_KEYS  # noqa: F401  (defined in .config)


@dataclass(frozen=True)
class SyncResult:
    """How the clocks were joined.

    Attributes
    ----------
    method : str
    lag : float
        s, added to EMG times.
    detail : str
        For the report.
    """

    method: str
    lag: float
    detail: str


def trigger_time(x, fs: float, t0: float, threshold: float | None = None, edge: str = "rising",
                 label: str = "trigger", where: str = "") -> float:
    """Time of the first threshold crossing of a trigger channel, s.

    Parameters
    ----------
    x : array (m,)
        The trigger channel, V.
    fs : float
        Hz.
    t0 : float
        Time of sample 0, s.
    threshold : float, optional
        V; default half-way between the channel's minimum and maximum.
    edge : {'rising', 'falling'}

    Raises
    ------
    DataError
        A flat channel, or no crossing, naming the file and channel.

    Examples
    --------
    >>> round(float(trigger_time(np.r_[5.0, 5.0, 0.0, 0.0], 100.0, 0.0, edge="falling")), 6)
    0.015
    """
    x = np.asarray(x, float)
    lo, hi = float(np.nanmin(x)), float(np.nanmax(x))
    if hi - lo <= 0:
        raise DataError(f"{where}: trigger channel '{label}' is flat ({lo:g} V throughout); no trigger was recorded")
    thr = 0.5 * (lo + hi) if threshold is None else float(threshold)
    if edge not in ("rising", "falling"):
        raise DataError(f"sync.edge must be 'rising' or 'falling', got {edge!r}")
    above = x > thr if edge == "rising" else x < thr
    idx = np.flatnonzero(~above[:-1] & above[1:])
    if idx.size == 0:
        raise DataError(f"{where}: trigger channel '{label}' never crosses {thr:g} V ({edge}); its range is "
                        f"{lo:g} to {hi:g} V: set sync.threshold")
    i = int(idx[0])
    frac = (thr - x[i]) / (x[i + 1] - x[i])
    return float(t0 + (i + frac) / fs)


def stomp_lag(t_kin, knee_deg, t_emg, envelopes, window=(0.0, 15.0), max_lag: float = 5.0) -> SyncResult:
    """The foot-stomp lag (thesis 3.7) from the knee angle and the EMG envelopes, as a :class:`SyncResult`.

    The arguments are those of :func:`nmsk_ocp.signals.alignment.align_by_stomp`
    (times in s, the knee angle in degrees, ``t_emg`` on the EMG's own clock,
    ``envelopes`` (7, L) in names.MUSCLES order).

    Examples
    --------
    >>> r = stomp_lag(t, knee, t_env, env)                    # doctest: +SKIP
    >>> round(r.lag, 2)                                      # doctest: +SKIP
    0.35
    """
    from nmsk_ocp.signals.alignment import align_by_stomp
    r = align_by_stomp(t_kin, knee_deg, t_emg, envelopes, window=tuple(window), max_lag=max_lag)
    return SyncResult("stomp", r.lag, f"foot stomp at {r.stomp_time:.3f} s: lag {r.lag:+.4f} s "
                                      f"(correlation {r.correlation:.2f})")


def sync_from_trigger(rec, cfg: dict) -> SyncResult:
    """``lag = event_time_s - trigger_time`` from the trigger channel of recording ``rec``.

    Examples
    --------
    >>> sync_from_trigger(rec, {**SYNC_DEFAULTS, "method": "trigger", "channel": "Trigger"})  # doctest: +SKIP
    SyncResult(method='trigger', lag=-1.25, detail='...')
    """
    from .channel_map import require_label
    lab = cfg.get("channel")
    if not lab:
        raise DataError("sync: method 'trigger' needs 'channel' (the trigger's analog label)")
    require_label(lab, rec.analogs, "analog channel", rec.path, "sync.channel")
    tc = trigger_time(rec.analogs[lab], rec.analog_rate, rec.start_time, cfg.get("threshold"),
                      cfg.get("edge", "rising"), lab, rec.path)
    lag = float(cfg.get("event_time_s", 0.0)) - tc
    return SyncResult("trigger", lag, f"trigger '{lab}' crosses at {tc:.4f} s on the EMG clock = "
                                      f"{cfg.get('event_time_s', 0.0):g} s on the kinematics clock: lag {lag:+.4f} s")

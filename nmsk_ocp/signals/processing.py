"""Signal processing of thesis chapter 3 (docs/model.md section 7).

* Zero-lag Butterworth filters: the thesis's "fourth-order zero-lag" filter
  is a 2nd-order Butterworth run forward and backward (``butter(2, ...)`` +
  ``filtfilt``), so its gain is ``|H|^2`` of the 2nd-order filter and its
  phase is zero.
* EMG: band-pass 30-450 Hz, full-wave rectify, divide by the MVC peak,
  low-pass 6 Hz -> envelope ``e(t)``.
* Kinematics: low-pass (6 Hz for chirp trials, 3 Hz otherwise), then quintic
  interpolating splines differentiated analytically.
* Resampling to a common rate (the foot-stomp alignment of section 3.7, built
  on it, is :mod:`nmsk_ocp.signals.alignment`).

Examples
--------
>>> import numpy as np
>>> fs = 100.0
>>> t = np.arange(1000) / fs
>>> y = butter_lowpass(np.sin(2 * np.pi * 1.0 * t), fs, cutoff=6.0)
>>> round(float(y[525]), 4)           # a crest: gain |H(1 Hz)|^2, no phase lag
0.9993
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.signal import butter, sosfiltfilt

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES

# ---------------------------------------------------------------------------
# (a) zero-lag Butterworth filters


def check_signal(x, name="x") -> np.ndarray:
    """``x`` as a float array; a non-finite sample is a DataError naming ``name`` and its index."""
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        i = int(np.flatnonzero(~np.isfinite(x).reshape(-1))[0])
        raise DataError(f"{name}: non-finite value at flat index {i}; filters would spread it "
                        "over the whole signal, so fill or cut the gap first")
    return x


def butter_lowpass(x, fs: float, cutoff: float, order: int = 2, axis: int = -1) -> np.ndarray:
    """Zero-lag Butterworth low-pass (forward-backward, effective order 2*order).

    Parameters
    ----------
    x : array
        Signal, any units; filtered along ``axis``.
    fs : float
        Sampling rate, Hz.
    cutoff : float
        -3 dB frequency of the one-pass filter, Hz, ``0 < cutoff < fs/2``.
        The forward-backward gain there is 1/2 (-6 dB).
    order : int
        Order of the one-pass filter (2 gives the thesis's "4th order").
    axis : int
        Time axis.

    Returns
    -------
    ndarray, same shape as x

    Examples
    --------
    >>> y = butter_lowpass(np.ones(50), fs=100.0, cutoff=6.0)
    >>> float(np.max(np.abs(y - 1.0))) < 1e-12
    True
    """
    x = check_signal(x)
    if not 0.0 < cutoff < fs / 2.0:
        raise DataError(f"low-pass cut-off {cutoff:g} Hz must lie in (0, fs/2 = {fs / 2:g} Hz) for a signal "
                        f"sampled at {fs:g} Hz")
    # Second-order sections: the same response as (b, a) + filtfilt, but
    # numerically safe for band-pass filters at kHz rates.
    sos = butter(order, cutoff, btype="low", fs=fs, output="sos")
    return sosfiltfilt(sos, _long_enough(x, sos, axis, fs), axis=axis)


def butter_bandpass(x, fs: float, low: float, high: float, order: int = 2,
                    axis: int = -1) -> np.ndarray:
    """Zero-lag Butterworth band-pass, e.g. the 30-450 Hz EMG filter.

    Parameters
    ----------
    x : array
        Signal; filtered along ``axis``.
    fs : float
        Sampling rate, Hz.
    low, high : float
        Band edges, Hz, ``0 < low < high < fs/2``.
    order : int
        Butterworth prototype order (scipy's ``butter(order, [low, high])``).

    Examples
    --------
    >>> fs = 4000.0
    >>> t = np.arange(8000) / fs
    >>> y = butter_bandpass(1.0 + np.sin(2 * np.pi * 100 * t), fs, 30.0, 450.0)
    >>> abs(float(y[4000:4400].mean())) < 1e-3     # the DC offset is removed
    True
    """
    x = check_signal(x)
    if not 0.0 < low < high < fs / 2.0:
        raise DataError(f"band ({low:g}, {high:g}) Hz must satisfy 0 < low < high < fs/2 = {fs / 2:g} Hz "
                        f"(signal sampled at {fs:g} Hz)")
    sos = butter(order, [low, high], btype="band", fs=fs, output="sos")
    return sosfiltfilt(sos, _long_enough(x, sos, axis, fs), axis=axis)


def filter_min_samples(sos) -> int:
    """The fewest samples the zero-lag filter ``sos`` can run on (scipy's default padding + 1)."""
    return 3 * (2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))) + 1


def _long_enough(x, sos, axis, fs):
    need = filter_min_samples(sos)
    if x.shape[axis] < need:
        raise DataError(f"the signal has {x.shape[axis]} samples ({x.shape[axis] / fs:.3g} s at {fs:g} Hz); the "
                        f"zero-lag filter needs at least {need}: record a longer trial")
    return x


# ---------------------------------------------------------------------------
# (b) EMG


def muscle_rows(emg, what: str) -> list[np.ndarray]:
    """(7,N) array or mapping muscle -> (N_i,) as a list in MUSCLES order."""
    if isinstance(emg, Mapping):
        missing = [m for m in MUSCLES if m not in emg]
        if missing:
            raise DataError(f"{what}: missing muscles {', '.join(missing)}")
        return [np.asarray(emg[m], dtype=float) for m in MUSCLES]
    arr = np.asarray(emg, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != len(MUSCLES):
        raise DataError(f"{what}: expected shape (7, N) in the order {', '.join(MUSCLES)}, "
                        f"got {arr.shape}")
    return list(arr)


def _envelope_unnormalized(raw, fs, band, lowpass):
    rect = np.abs(butter_bandpass(raw, fs, band[0], band[1]))
    return butter_lowpass(rect, fs, lowpass)


def emg_envelope(raw, fs: float, mvc_peak, band=(30.0, 450.0), lowpass: float = 6.0,
                 out_rate: float | None = None) -> np.ndarray:
    """Normalized EMG envelope ``e(t)`` (thesis 3.5.1, Fig 3.9).

    Band-pass (zero-lag Butterworth), full-wave rectify, divide by the MVC
    peak, low-pass. The low-pass of a non-negative signal can undershoot
    zero by a hair near sharp bursts; those samples are set to 0, because
    an excitation cannot be negative.

    Parameters
    ----------
    raw : array (N,) or (m, N)
        Raw EMG, V (any unit, the same as ``mvc_peak``), along the last axis.
    fs : float
        Sampling rate of ``raw``, Hz (4000 in the thesis).
    mvc_peak : float or array (m,)
        Peak of the un-normalized envelope of the MVC trial, same unit as
        ``raw`` (see :func:`mvc_peaks`).
    band : (float, float)
        Band-pass edges, Hz.
    lowpass : float
        Envelope low-pass cutoff, Hz.
    out_rate : float, optional
        Resample the envelope to this rate, Hz (cubic spline), at times
        ``k / out_rate`` from the first raw sample (t = 0) to the last;
        must exceed ``2 * lowpass``.

    Returns
    -------
    ndarray (N,) or (m, N) (or (..., M) when resampled)
        ``e(t)``, 1 (1 = the MVC peak).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> raw = 1e-3 * rng.normal(size=8000)                # 2 s of 1 mV white noise
    >>> e = emg_envelope(raw, 4000.0, mvc_peak=2e-3, out_rate=100.0)
    >>> e.shape
    (200,)
    """
    raw = check_signal(raw, "raw EMG")
    peak = np.asarray(mvc_peak, dtype=float)
    if np.any(~np.isfinite(peak)) or np.any(peak <= 0):
        raise ValueError(f"mvc_peak must be positive and finite, got {mvc_peak!r}")
    if raw.ndim == 2:
        peak = np.broadcast_to(peak, (raw.shape[0],))[:, None]
    env = np.maximum(_envelope_unnormalized(raw, fs, band, lowpass) / peak, 0.0)
    if out_rate is None:
        return env
    if out_rate <= 2.0 * lowpass:
        raise ValueError(f"out_rate {out_rate} Hz must exceed twice the low-pass cutoff "
                         f"({2 * lowpass} Hz) or the envelope aliases")
    t = np.arange(raw.shape[-1]) / fs
    new_t = np.arange(int(np.floor(t[-1] * out_rate + 1e-9)) + 1) / out_rate
    return resample(t, env, new_t)


@dataclass(frozen=True)
class MVCReport:
    """Where each muscle's MVC peak was found.

    Attributes
    ----------
    muscles : tuple of str
        names.MUSCLES.
    peak : ndarray (7,)
        Peak of the un-normalized envelope, units of the raw EMG.
    index : ndarray (7,) of int
        Sample index of the peak in that muscle's recording.
    time : ndarray (7,)
        Time of the peak, s from the recording's first sample.
    """

    muscles: tuple
    peak: np.ndarray
    index: np.ndarray
    time: np.ndarray

    def __str__(self):
        rows = [f"{'muscle':<7}{'peak':>12}{'time [s]':>11}"]
        rows += [f"{m:<7}{p:>12.5g}{t:>11.3f}" for m, p, t in zip(self.muscles, self.peak, self.time)]
        return "\n".join(rows)


def mvc_peaks(raw_mvc_trial, fs: float, band=(30.0, 450.0), lowpass: float = 6.0,
              ignore_edges: float = 0.0) -> MVCReport:
    """Per-muscle MVC peak of a squat-jump trial (thesis 3.5.1).

    The peak is the maximum of the un-normalized envelope (same band-pass,
    rectification and low-pass as :func:`emg_envelope`), so that an
    envelope normalized by it is 1 at the strongest contraction of the MVC
    trial; each muscle's peak is taken at its own time (the thesis selects
    the largest of ten repetitions per muscle).

    Parameters
    ----------
    raw_mvc_trial : array (7, N) or mapping muscle -> (N_i,)
        Raw EMG of the MVC trial(s), names.MUSCLES order.
    fs : float
        Sampling rate, Hz.
    band, lowpass
        As :func:`emg_envelope`.
    ignore_edges : float
        Seconds at each end excluded from the search (filter transients).

    Returns
    -------
    MVCReport

    Examples
    --------
    >>> t = np.arange(8000) / 4000.0
    >>> raw = np.sin(2 * np.pi * 100 * t) * (1 + 4 * (np.abs(t - 1.2) < 0.1))
    >>> rep = mvc_peaks(np.tile(raw, (7, 1)), 4000.0)
    >>> round(float(rep.time[0]), 1)
    1.2
    """
    rows = muscle_rows(raw_mvc_trial, "MVC trial")
    peaks, idx, times = [], [], []
    for m, raw in zip(MUSCLES, rows):
        env = _envelope_unnormalized(check_signal(raw, f"MVC trial, {m}"), fs, band, lowpass)
        skip = int(round(ignore_edges * fs))
        if 2 * skip >= env.size:
            raise ValueError(f"ignore_edges {ignore_edges} s leaves no samples of {m}")
        i = skip + int(np.argmax(env[skip: env.size - skip]))
        peaks.append(env[i])
        idx.append(i)
        times.append(i / fs)
    return MVCReport(MUSCLES, np.array(peaks), np.array(idx), np.array(times))


# ---------------------------------------------------------------------------
# (c) splines and resampling


def spline_derivatives(t, x, k: int = 5, t_eval=None):
    """Value, first and second derivative of the interpolating spline through x(t).

    scipy ``make_interp_spline`` of degree ``k`` (default quintic, as in the
    thesis) with its default (not-a-knot) end conditions, differentiated
    analytically; a polynomial of degree <= k is reproduced exactly.

    Parameters
    ----------
    t : array (N,)
        Strictly increasing sample times, s; N > k.
    x : array (..., N)
        Samples along the last axis.
    k : int
        Spline degree (>= 3 so that the second derivative is continuous).
    t_eval : array (M,), optional
        Where to evaluate; default the sample times. Must lie in [t0, tN].

    Returns
    -------
    value, first, second : ndarray (..., N) or (..., M)
        x, dx/dt, d2x/dt2 in units of x, x/s, x/s^2.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 21)
    >>> _, v, a = spline_derivatives(t, t**3)
    >>> round(float(v[10]), 8), round(float(a[10]), 8)
    (0.75, 3.0)
    """
    t = np.asarray(t, dtype=float)
    x = check_signal(x)
    if t.ndim != 1 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be 1-D and strictly increasing")
    if t.size <= k:
        raise ValueError(f"a degree-{k} spline needs more than {k} samples, got {t.size}")
    spl = make_interp_spline(t, x, k=k, axis=-1)
    te = t if t_eval is None else _inside(t, np.asarray(t_eval, dtype=float))
    return spl(te), spl.derivative(1)(te), spl.derivative(2)(te)


def _inside(t, new_t):
    # Tolerance of a millionth of a step for grids built by arithmetic.
    tol = 1e-6 * (t[-1] - t[0]) / max(t.size - 1, 1)
    if new_t.size and (new_t.min() < t[0] - tol or new_t.max() > t[-1] + tol):
        raise DataError(f"requested times [{new_t.min():.6g}, {new_t.max():.6g}] s leave the "
                        f"data's span [{t[0]:.6g}, {t[-1]:.6g}] s; nothing is extrapolated")
    return np.clip(new_t, t[0], t[-1])


def resample(t, x, new_t, k: int = 3) -> np.ndarray:
    """Interpolate samples x(t) at new times (spline of degree k, no extrapolation).

    Parameters
    ----------
    t : array (N,)
        Strictly increasing times, s.
    x : array (..., N)
        Samples along the last axis.
    new_t : array (M,)
        Times inside [t[0], t[-1]], s.
    k : int
        1 linear, 3 cubic (default), 5 quintic.

    Returns
    -------
    ndarray (..., M)

    Examples
    --------
    >>> resample([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0], [0.5, 2.25]).round(12)
    array([0.5 , 2.25])
    """
    t = np.asarray(t, dtype=float)
    x = check_signal(x)
    if t.ndim != 1 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be 1-D and strictly increasing")
    new_t = _inside(t, np.asarray(new_t, dtype=float))
    k = min(k, t.size - 1)
    return make_interp_spline(t, x, k=k, axis=-1)(new_t)


# ---------------------------------------------------------------------------
# (d) kinematics of a trial


@dataclass(frozen=True)
class Kinematics:
    """Joint and deck kinematics of a trial, SI units.

    Attributes
    ----------
    time : ndarray (N,)
        s.
    q, qdot, qddot : ndarray (3, N)
        Relative joint angles (names.JOINTS order, geometry convention of
        docs/model.md section 0), rad, rad/s, rad/s^2.
    deck : ndarray (9, N)
        names.DECK order: x, y [m], pitch [rad], their velocities and
        accelerations.
    cutoff_hz : float
        Low-pass cutoff used for the filtered signals.
    sources : dict[str, str]
        Per signal (``ankle``, ..., ``platform_pitch``) how it was obtained:
        ``'filtered+spline'`` or ``'given'`` plus what was derived.
    """

    time: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    deck: np.ndarray
    cutoff_hz: float
    sources: dict


def _signal_kinematics(t, x, vel, acc, fs, cutoff):
    """Value, rate and acceleration of one signal, and how they were made.

    A signal with a derivative column is taken as clean (analytic deck motion,
    or derivatives from a better source): it is not filtered, the given
    derivatives are used, and a missing order comes from the spline of the
    next lower given one.
    """
    if vel is None and acc is None:
        y = butter_lowpass(x, fs, cutoff)
        v0, v1, v2 = spline_derivatives(t, y)
        return v0, v1, v2, "filtered+spline"
    if vel is not None and acc is not None:
        return x, vel, acc, "given (value, vel, acc)"
    if vel is not None:
        _, a, _ = spline_derivatives(t, vel)
        return x, vel, a, "given (value, vel); acc = spline derivative of vel"
    _, v, _ = spline_derivatives(t, x)
    return x, v, acc, "given (value, acc); vel = spline derivative of value"


#: The thesis's kinematics cut-off rule (3.4.1): 6 Hz when the deck drives the body, 3 Hz otherwise.
DECK_DRIVEN_CUTOFF_HZ = 6.0
STILL_DECK_CUTOFF_HZ = 3.0
#: A deck that moves less than this (m, and deg for pitch) over the trial counts as still.
STILL_DECK_SPAN = 1e-4


def deck_cutoff_rule(trial) -> float:
    """The thesis's cut-off [Hz] of a trial's kinematics (3.4.1): 6 Hz when the deck moves
    during the trial (the body follows its excitation), 3 Hz when it is still (squats and
    other voluntary motion).

    Example
    -------
    >>> from nmsk_ocp.trials.trial import load_trial
    >>> deck_cutoff_rule(load_trial("nmsk_ocp/data/demo/S1/S1_squat.csv.gz"))      # doctest: +SKIP
    3.0
    """
    span = np.ptp(np.asarray(trial.platform, float), axis=1)
    return DECK_DRIVEN_CUTOFF_HZ if np.any(span > STILL_DECK_SPAN) else STILL_DECK_CUTOFF_HZ


def kinematics(trial, cutoff_hz: float = 6.0, deck_cutoff_hz: float | None = None) -> Kinematics:
    """Filtered joint angles, deck motion, and their analytic derivatives.

    Each angle and deck displacement is low-pass filtered (zero-lag, 2nd
    order forward-backward) and then interpolated by a quintic spline that
    is differentiated analytically (docs/model.md section 7). Where the trial
    gives derivative columns (``ankle_vel`` [deg/s], ``ankle_acc``
    [deg/s^2], ``platform_x_vel`` [m/s], ...), those are used instead and
    the signal is not filtered (see ``sources`` of the result).

    Parameters
    ----------
    trial : Trial
    cutoff_hz : float
        Kinematics cutoff, Hz: 6 for chirp trials, 3 otherwise (thesis 3.4.1).
    deck_cutoff_hz : float, optional
        Cutoff for the deck displacements; default ``cutoff_hz``.

    Returns
    -------
    Kinematics

    Examples
    --------
    >>> k = kinematics(load_trial("S1_pitch.csv.gz"), cutoff_hz=6.0)   # doctest: +SKIP
    >>> k.q.shape, k.deck.shape                                       # doctest: +SKIP
    ((3, 20001), (9, 20001))
    """
    t, fs = trial.time, trial.rate
    d = trial.derivatives
    deck_cut = cutoff_hz if deck_cutoff_hz is None else deck_cutoff_hz
    q, qd, qdd, sources = [], [], [], {}
    for j, x in zip(JOINTS, trial.angles_deg):
        vel, acc = d.get(f"{j}_vel"), d.get(f"{j}_acc")
        v0, v1, v2, how = _signal_kinematics(t, x, vel, acc, fs, cutoff_hz)
        q.append(np.radians(v0))
        qd.append(np.radians(v1))
        qdd.append(np.radians(v2))
        sources[j] = how
    deck = {}
    for name, x in zip(DECK[:3], trial.platform):
        v0, v1, v2, how = _signal_kinematics(t, x, d.get(f"{name}_vel"), d.get(f"{name}_acc"),
                                             fs, deck_cut)
        deck[name], deck[f"{name}_vel"], deck[f"{name}_acc"] = v0, v1, v2
        sources[name] = how
    return Kinematics(time=t.copy(), q=np.array(q), qdot=np.array(qd), qddot=np.array(qdd),
                      deck=np.array([deck[n] for n in DECK]), cutoff_hz=float(cutoff_hz),
                      sources=sources)

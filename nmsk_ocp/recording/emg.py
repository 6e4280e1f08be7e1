"""Raw EMG to the normalized envelope e(t): the thesis chapter 3 pipeline, step by step.

The steps, each a function and each a key of the ``emg`` config section
(:data:`EMG_DEFAULTS`; docs/model.md section 7, docs/recording.md):

1. :func:`remove_dc` -- subtract the channel's mean (``dc_removal``).
2. :func:`notch` -- optional zero-lag notch at the mains frequency and its
   harmonics (``notch_hz``, ``notch_q``).
3. :func:`band_pass` -- zero-lag Butterworth band-pass, 30-450 Hz
   (``band_hz``, ``band_order``).
4. :func:`rectify` -- full-wave rectification.
5. :func:`low_pass` -- zero-lag Butterworth low-pass, 6 Hz (``lowpass_hz``,
   ``lowpass_order``), ends mirror-padded: the un-normalized envelope, in V.
6. :func:`mvc_peak` -- normalization per channel by the MVC peak: the highest
   ``mvc_window_s`` moving average of the MVC trials' envelope (``normalize:
   mvc``), or by the trial's own envelope peak (``normalize: peak``, only when
   asked; it makes every muscle reach 1 and is warned about).
7. :func:`decimate_to` -- to the kinematics rate by ``scipy.signal.resample_poly``
   (a zero-phase FIR anti-aliasing filter, then one sample in ``q``), then
   onto the trial's time base by a cubic spline (which reproduces the samples
   when the clocks agree). Never by picking samples.

Quality checks (:func:`channel_quality`, :func:`snr_db`): dead or disconnected
channels (RMS below ``dead_rms_v``, or three or fewer distinct values),
clipping (flat tops at the channel's extreme values), mains interference
(the power at 50/60 Hz against the neighbouring bins), and the SNR against a
rest window. NaN runs are refused by :func:`check_finite` with the file,
channel and time.

Example
-------
>>> import numpy as np
>>> fs = 2000.0
>>> rng = np.random.default_rng(0)
>>> raw = 1e-4 * rng.standard_normal(20000) + 0.01           # 10 s, 0.1 mV RMS, 10 mV DC
>>> env = envelope(raw, fs)
>>> 4e-5 < float(np.median(env)) < 6e-5                       # ~0.8 x the band-passed RMS, V
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt, iirnotch, resample_poly, sosfiltfilt, welch

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.signals.processing import butter_bandpass, resample

from .config import EMG_DEFAULTS, EMG_KEYS, NORMALIZE, emg_config  # noqa: F401  (defined in .config)

# ---------------------------------------------------------------------------- the steps


def check_finite(x, label: str, where: str, t0: float, fs: float) -> None:
    """Refuse a channel with NaN/inf samples, naming the file, the channel and the time.

    Parameters
    ----------
    x : array (m,)
        Raw EMG, V.
    label, where : str
        Channel label and file, for the message.
    t0 : float
        Time of sample 0, s.
    fs : float
        Hz.

    Examples
    --------
    >>> check_finite(np.r_[0.0, np.nan, np.nan, 0.0], "EMG1", "t.c3d", 0.0, 1000.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nmsk_ocp.base.errors.DataError: t.c3d: channel 'EMG1' has 1 run(s) of NaN/inf samples (2 samples); the first ...
    """
    bad = ~np.isfinite(x)
    if not bad.any():
        return
    d = np.diff(np.r_[0, bad.astype(np.int8), 0])
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    i = int(starts[0])
    raise DataError(f"{where}: channel '{label}' has {starts.size} run(s) of NaN/inf samples "
                    f"({int(bad.sum())} samples); the first starts at t = {t0 + i / fs:.6g} s (sample {i + 1}) "
                    f"and lasts {(ends[0] - starts[0]) / fs:.6g} s. A filter would spread them over the whole "
                    "channel: re-export the file without gaps, or cut the recording")


def remove_dc(x) -> np.ndarray:
    """Subtract the mean (the amplifier's DC offset), V.

    Examples
    --------
    >>> remove_dc(np.array([1.0, 2.0, 3.0]))
    array([-1.,  0.,  1.])
    """
    x = np.asarray(x, float)
    return x - x.mean()


def notch(x, fs: float, f0: float, q: float = 30.0) -> np.ndarray:
    """Zero-lag IIR notch at ``f0`` Hz (``scipy.signal.iirnotch``, forward-backward), the ends
    padded by whole mains periods of the signal so the hum is removed up to them.

    Parameters
    ----------
    x : array
        Signal, V. fs : Hz. f0 : notch frequency, Hz, below fs/2.
    q : float
        Quality factor: the -3 dB width is ``f0 / q``.

    Examples
    --------
    >>> t = np.arange(8000) / 2000.0
    >>> y = notch(np.sin(2 * np.pi * 50 * t + 0.7), 2000.0, 50.0)
    >>> float(np.abs(y).max()) < 0.05                     # up to the ends (unpadded: 0.5)
    True
    """
    if not 0 < f0 < fs / 2:
        raise DataError(f"notch at {f0} Hz must lie below half the sampling rate ({fs / 2} Hz)")
    x = np.asarray(x, float)
    b, a = iirnotch(f0, q, fs=fs)
    # The notch settles in ~3 q / (pi f0) s. Each end is padded by a copy of its first (last) whole
    # number of mains periods, so the hum runs on in phase and is removed up to the ends.
    settle = 3.0 * q / (np.pi * f0)
    period = next((m * fs / f0 for m in range(1, 101) if abs(m * fs / f0 - round(m * fs / f0)) < 1e-6), None)
    if period is None or x.size < 4:
        return filtfilt(b, a, x)
    npad = int(round(period * max(1, np.ceil(settle * fs / period))))
    npad = min(npad, int(round(period * np.floor((x.size - 1) / period))))
    if npad < 1:
        return filtfilt(b, a, x)
    y = filtfilt(b, a, np.concatenate([x[:npad], x, x[-npad:]]))
    return y[npad: npad + x.size]


def band_pass(x, fs: float, band=(30.0, 450.0), order: int = 2) -> np.ndarray:
    """Zero-lag Butterworth band-pass (:func:`nmsk_ocp.signals.processing.butter_bandpass`), V.

    Examples
    --------
    >>> y = band_pass(np.ones(4000), 2000.0)
    >>> float(np.abs(y[1000:3000]).max()) < 1e-6
    True
    """
    if band[1] >= fs / 2:
        raise DataError(f"band-pass upper edge {band[1]} Hz must lie below half the sampling rate "
                        f"({fs / 2} Hz); lower emg.band_hz for this recording")
    return butter_bandpass(x, fs, band[0], band[1], order=order)


def rectify(x) -> np.ndarray:
    """Full-wave rectification, V.

    Examples
    --------
    >>> rectify(np.array([-1.0, 2.0]))
    array([1., 2.])
    """
    return np.abs(x)


def low_pass(x, fs: float, cutoff: float = 6.0, order: int = 2) -> np.ndarray:
    """Zero-lag Butterworth low-pass of the rectified signal, V.

    The same filter as :func:`nmsk_ocp.signals.processing.butter_lowpass` (second-order
    sections run forward and backward), but the ends are padded by their
    mirror image over one cut-off period (``fs / cutoff`` samples) instead of
    scipy's default odd extension, which would pin the envelope's first and
    last values to one rectified sample and bend the first and last ~0.1 s.

    Examples
    --------
    >>> round(float(low_pass(np.ones(1000), 2000.0)[500]), 9)
    1.0
    """
    x = np.asarray(x, float)
    if not 0.0 < cutoff < fs / 2.0:
        raise DataError(f"low-pass cutoff {cutoff} Hz must lie in (0, fs/2 = {fs / 2} Hz)")
    sos = butter(order, cutoff, btype="low", fs=fs, output="sos")
    return sosfiltfilt(sos, x, padtype="even", padlen=min(x.size - 1, int(round(fs / cutoff))))


def envelope(raw, fs: float, cfg: dict | None = None) -> np.ndarray:
    """The un-normalized envelope of one raw channel: steps 1-5, V.

    Parameters
    ----------
    raw : array (m,)
        Raw EMG, V, finite.
    fs : float
        Hz.
    cfg : dict, optional
        The ``emg`` section (:func:`emg_config`); default :data:`EMG_DEFAULTS`.

    Returns
    -------
    ndarray (m,)
        V; the low-pass's undershoot below zero near sharp bursts is set to 0.

    Examples
    --------
    >>> env = envelope(np.random.default_rng(1).standard_normal(8000) * 1e-4, 2000.0)
    >>> env.shape
    (8000,)
    """
    cfg = EMG_DEFAULTS if cfg is None else cfg
    x = remove_dc(raw) if cfg["dc_removal"] else np.asarray(raw, float)
    for f0 in cfg["notch_hz"] or ():
        x = notch(x, fs, f0, cfg["notch_q"])
    x = band_pass(x, fs, cfg["band_hz"], cfg["band_order"])
    x = rectify(x)
    return np.maximum(low_pass(x, fs, cfg["lowpass_hz"], cfg["lowpass_order"]), 0.0)


def moving_average(x, n: int) -> np.ndarray:
    """Mean over each window of ``n`` samples (``len(x) - n + 1`` values).

    Examples
    --------
    >>> moving_average(np.arange(5.0), 2)
    array([0.5, 1.5, 2.5, 3.5])
    """
    if n <= 1:
        return np.asarray(x, float)
    c = np.cumsum(np.r_[0.0, np.asarray(x, float)])
    return (c[n:] - c[:-n]) / n


def mvc_peak(env, fs: float, window_s: float = 0.5, ignore_edges_s: float = 0.25):
    """The MVC peak of an envelope: the highest ``window_s`` moving average, V.

    A peak of a stochastic envelope rides on its noise: the plain maximum
    (``window_s = 0``) of a 6 Hz envelope of sustained contractions is about
    20 % above the contraction's mean level, a 0.5 s window about 7 %, 2 s
    about 2 % (docs/recording.md). Use a window no longer than the MVC
    contractions.

    Parameters
    ----------
    env : array (m,)
        Un-normalized envelope, V.
    fs : float
        Hz.
    window_s, ignore_edges_s : float
        s.

    Returns
    -------
    (peak, index) : (float, int)
        V, and the sample index of the window's centre.

    Examples
    --------
    >>> e = np.r_[np.zeros(1000), np.ones(2000), np.zeros(1000)]
    >>> mvc_peak(e, 1000.0, 0.5)
    (1.0, 1250)
    """
    env = np.asarray(env, float)
    skip = int(round(ignore_edges_s * fs))
    n = max(int(round(window_s * fs)), 1)
    seg = env[skip: env.size - skip] if skip else env
    if seg.size < n:
        raise DataError(f"an MVC recording of {env.size / fs:.3g} s is too short for a {window_s} s window "
                        f"after leaving out {ignore_edges_s} s at each end")
    ma = moving_average(seg, n)
    k = int(np.argmax(ma))
    return float(ma[k]), skip + k + n // 2


def decimate_to(env, fs: float, t0: float, rate: float, target_time, where: str = "",
                label: str = "") -> np.ndarray:
    """An envelope at ``fs`` onto ``target_time`` at the kinematics rate ``rate`` (step 7).

    ``scipy.signal.resample_poly(env, 1, q)`` (``q = fs / rate``, a whole
    number) filters with a zero-phase FIR low-pass at the new Nyquist
    frequency and keeps every q-th filtered sample, so sample ``k`` is at
    ``t0 + k / rate``; a cubic spline then evaluates that series at
    ``target_time`` (exact on the samples themselves). ``target_time`` must
    lie inside the decimated span: nothing is extrapolated.

    Parameters
    ----------
    env : array (m,)
        Envelope at ``fs`` Hz, sample 0 at ``t0`` s (on the kinematics clock).
    rate : float
        Kinematics rate, Hz.
    target_time : array (N,)
        s.
    where, label : str
        File and channel, for the error when the rates do not divide.

    Examples
    --------
    >>> e = np.ones(2000)
    >>> decimate_to(e, 2000.0, 0.0, 100.0, [0.0, 0.5, 0.99]).round(6)
    array([1., 1., 1.])
    """
    ratio = fs / rate
    q = int(round(ratio))
    if q < 1 or abs(ratio - q) > 1e-6 * ratio:
        raise DataError(f"{where}: channel '{label}' is sampled at {fs:g} Hz, which is not a whole multiple "
                        f"of the kinematics rate {rate:g} Hz; resample one of the two recordings so that "
                        "the rates divide")
    y = resample_poly(np.asarray(env, float), 1, q, padtype="line") if q > 1 else np.asarray(env, float)
    tk = t0 + np.arange(y.size) / rate
    return resample(tk, y, np.asarray(target_time, float))


def decimated_span(n: int, fs: float, t0: float, rate: float) -> tuple:
    """First and last time of the decimated series of :func:`decimate_to`, s.

    Examples
    --------
    >>> decimated_span(2000, 2000.0, 0.0, 100.0)
    (0.0, 0.99)
    """
    q = int(round(fs / rate))
    m = -(-n // q)
    return t0, t0 + (m - 1) / rate


# ---------------------------------------------------------------------------- quality


@dataclass
class ChannelQuality:
    """The checks of one analog channel.

    Attributes
    ----------
    label : str
    rms_v : float
        RMS after DC removal, V.
    dead : bool
        RMS below ``dead_rms_v`` or three or fewer distinct values.
    flat_top_samples : int
        Samples at the channel's extreme values whose neighbour is there too.
    clipped : bool
        ``flat_top_samples >= clip_min_samples``.
    mains_ratio : dict[float, float]
        Mains frequency [Hz] -> power in its bin / median of the bins 3-8 Hz away.
    mains : bool
        A ratio above ``mains_ratio_max``.
    snr_db : float or None
        Envelope mean over the trial / over the rest window, dB (mapped channels).
    snr_how : str
        Which rest window.
    """

    label: str
    rms_v: float
    dead: bool
    flat_top_samples: int = 0
    clipped: bool = False
    mains_ratio: dict = None
    mains: bool = False
    snr_db: float | None = None
    snr_how: str = ""


def channel_quality(x, fs: float, label: str, cfg: dict | None = None) -> ChannelQuality:
    """Dead, clipping and mains checks of one raw channel (V, finite).

    Examples
    --------
    >>> q = channel_quality(np.zeros(4000), 2000.0, "Sensor 9")
    >>> q.dead
    True
    """
    cfg = EMG_DEFAULTS if cfg is None else cfg
    x = np.asarray(x, float)
    xc = x - x.mean()
    rms = float(np.sqrt(np.mean(xc ** 2)))
    step = max(1, x.size // 20000)
    levels = np.unique(x[::step]).size
    dead = rms < cfg["dead_rms_v"] or levels <= 3
    if dead:
        return ChannelQuality(label, rms, True, mains_ratio={})
    hi, lo = x.max(), x.min()
    tol = 1e-6 * (hi - lo)
    at = (x >= hi - tol) | (x <= lo + tol)
    flat = at & (np.r_[at[1:], False] | np.r_[False, at[:-1]])
    n_flat = int(flat.sum())
    ratios = {}
    seg = xc[: int(min(x.size, 60 * fs))]
    nper = int(fs)
    if seg.size >= 4 * nper:
        f, p = welch(seg, fs, nperseg=nper)
        for f0 in cfg["mains_hz"]:
            if f0 + 8 >= fs / 2:
                continue
            peak = p[(f >= f0 - 1) & (f <= f0 + 1)].max()
            side = p[((f >= f0 - 8) & (f <= f0 - 3)) | ((f >= f0 + 3) & (f <= f0 + 8))]
            ratios[float(f0)] = float(peak / max(np.median(side), 1e-300))
    return ChannelQuality(label, rms, False, n_flat, n_flat >= cfg["clip_min_samples"], ratios,
                          any(r > cfg["mains_ratio_max"] for r in ratios.values()))


def snr_db(env, fs: float, t0: float, rest_window_s=None, window_s: float = 0.5):
    """SNR of an envelope: its mean over the recording against its mean over a rest window, dB.

    Parameters
    ----------
    env, fs
        As :func:`mvc_peak`: the un-normalized envelope (m,) [V] and its rate [Hz].
    t0 : float
        Time of sample 0, s (the clock of ``rest_window_s``).
    rest_window_s : (float, float), optional
        The rest window, s; default: the quietest ``window_s`` of the recording
        (an optimistic SNR when the subject never rests).

    Returns
    -------
    (snr_db, how) : (float, str)

    Examples
    --------
    >>> e = np.r_[np.full(1000, 0.01), np.full(3000, 1.0)]
    >>> round(snr_db(e, 1000.0, 0.0, (0.0, 0.9))[0], 1)
    37.5
    """
    env = np.asarray(env, float)
    if rest_window_s is not None:
        i0 = max(int(round((rest_window_s[0] - t0) * fs)), 0)
        i1 = min(int(round((rest_window_s[1] - t0) * fs)), env.size)
        if i1 - i0 < 2:
            raise DataError(f"emg.rest_window_s {list(rest_window_s)} s is outside the recording "
                            f"[{t0:.3f}, {t0 + env.size / fs:.3f}] s")
        rest = float(env[i0:i1].mean())
        how = f"rest window {rest_window_s[0]:g}-{rest_window_s[1]:g} s"
    else:
        n = max(int(round(window_s * fs)), 1)
        ma = moving_average(env, min(n, env.size))
        k = int(np.argmin(ma))
        rest = float(ma[k])
        how = f"quietest {window_s:g} s (from {t0 + k / fs:.2f} s)"
    return float(20 * np.log10(env.mean() / max(rest, 1e-300))), how


def quality_line(q: ChannelQuality, mapped_to: str | None, cfg: dict | None = None) -> str:
    """One report line for a channel's checks.

    Examples
    --------
    >>> quality_line(ChannelQuality("EMG9", 0.0, True), None)
    'EMG9: dead (RMS 0 V), not mapped'
    """
    cfg = EMG_DEFAULTS if cfg is None else cfg
    role = f"-> {mapped_to}" if mapped_to else "not mapped"
    if q.dead:
        return f"{q.label}: dead (RMS {q.rms_v:.3g} V), {role}"
    parts = [f"RMS {q.rms_v * 1e3:.4g} mV"]
    if q.snr_db is not None:
        parts.append(f"SNR {q.snr_db:.1f} dB ({q.snr_how})")
    if q.mains_ratio:
        parts.append("mains " + ", ".join(f"{f:g} Hz x{r:.1f}" for f, r in q.mains_ratio.items()))
    if q.mains:
        notched = cfg.get("notch_hz") or []
        parts.append("MAINS INTERFERENCE" + (f" (notch at {', '.join(f'{f:g}' for f in notched)} Hz applied)"
                                             if notched else " (consider emg.notch_hz)"))
    if q.clipped:
        parts.append(f"CLIPPED ({q.flat_top_samples} flat-top samples)")
    return f"{q.label}: " + ", ".join(parts) + f", {role}"

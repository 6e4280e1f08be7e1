"""Signal processing: zero-lag filters, EMG envelope and MVC peaks, quintic
spline derivatives, trial kinematics, resampling, foot-stomp alignment."""

import numpy as np
import pytest
from scipy.signal import butter, sosfreqz

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, MUSCLES
from nmsk_ocp.signals.alignment import align_by_stomp
from nmsk_ocp.signals.processing import (
    butter_bandpass,
    butter_lowpass,
    emg_envelope,
    kinematics,
    mvc_peaks,
    resample,
    spline_derivatives,
)
from nmsk_ocp.trials.trial import Trial


def amplitude_phase(t, y, f):
    """Amplitude and phase (rad) of the f-Hz component of y, by least squares."""
    M = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    s, c = np.linalg.lstsq(M, y, rcond=None)[0]
    return np.hypot(s, c), np.arctan2(c, s)


@pytest.mark.parametrize("f", [0.5, 2.0, 6.0, 12.0])
def test_lowpass_sine_gain_is_H_squared_and_phase_zero(f):
    fs, cutoff = 100.0, 6.0
    t = np.arange(4000) / fs
    y = butter_lowpass(np.sin(2 * np.pi * f * t), fs, cutoff)
    mid = slice(500, 3500)                     # away from the end transients
    amp, phase = amplitude_phase(t[mid], y[mid], f)
    _, h = sosfreqz(butter(2, cutoff, fs=fs, output="sos"), worN=[f], fs=fs)
    assert amp == pytest.approx(abs(h[0]) ** 2, rel=1e-6)
    assert abs(phase) < 1e-6
    if f == cutoff:                            # -3 dB per pass -> gain 1/2 forward-backward
        assert amp == pytest.approx(0.5, rel=1e-9)


def test_bandpass_passes_band_and_removes_drift():
    fs = 4000.0
    t = np.arange(16000) / fs
    y = butter_bandpass(2.0 + 0.5 * t + np.sin(2 * np.pi * 120 * t) + np.sin(2 * np.pi * 3 * t),
                        fs, 30.0, 450.0)
    mid = slice(2000, 14000)
    a120, p120 = amplitude_phase(t[mid], y[mid], 120.0)
    a3, _ = amplitude_phase(t[mid], y[mid], 3.0)
    _, h = sosfreqz(butter(2, [30, 450], btype="band", fs=fs, output="sos"), worN=[120.0, 3.0],
                    fs=fs)
    assert a120 == pytest.approx(abs(h[0]) ** 2, rel=1e-4) and abs(p120) < 1e-4
    assert a3 < 1e-3 and abs(np.mean(y[mid])) < 1e-3


def test_filters_reject_bad_arguments():
    with pytest.raises(ValueError, match="fs/2"):
        butter_lowpass(np.zeros(100), 100.0, 60.0)
    with pytest.raises(DataError, match="non-finite"):
        butter_lowpass(np.array([0.0, np.nan] * 50), 100.0, 6.0)


def test_emg_envelope_of_modulated_carrier():
    # Raw = m(t) sin(2 pi 150 t): the rectified mean is (2/pi) m(t), so with
    # mvc_peak = (2/pi) max(m) the envelope is m / max(m).
    fs = 4000.0
    t = np.arange(int(6 * fs)) / fs
    m = 1e-3 * (1.5 + np.sin(2 * np.pi * 0.5 * t))          # V
    raw = m * np.sin(2 * np.pi * 150 * t)
    e = emg_envelope(raw, fs, mvc_peak=(2 / np.pi) * 2.5e-3)
    mid = slice(int(fs), int(5 * fs))
    np.testing.assert_allclose(e[mid], (m / 2.5e-3)[mid], atol=0.01)
    assert e.min() >= 0.0
    e100 = emg_envelope(np.tile(raw, (7, 1)), fs, mvc_peak=np.full(7, (2 / np.pi) * 2.5e-3),
                        out_rate=100.0)
    assert e100.shape == (7, 600)
    np.testing.assert_allclose(e100[3, 100:500], (m / 2.5e-3)[::40][100:500], atol=0.01)
    with pytest.raises(ValueError, match="aliases"):
        emg_envelope(raw, fs, 1e-3, out_rate=10.0)


def test_mvc_peaks_find_each_muscles_burst():
    fs = 4000.0
    t = np.arange(int(4 * fs)) / fs
    burst_times = np.linspace(0.8, 3.2, 7)
    carrier = np.sin(2 * np.pi * 100 * t)
    raw = np.array([1e-4 * carrier + 2e-3 * carrier * np.exp(-0.5 * ((t - tb) / 0.1) ** 2)
                    for tb in burst_times])
    rep = mvc_peaks(raw, fs)
    np.testing.assert_allclose(rep.time, burst_times, atol=0.01)
    # Envelope peak of a 0.1 s Gaussian burst: (2/pi) * 2.1 mV, slightly lowered by the 6 Hz filter.
    assert np.all((rep.peak > 0.9 * (2 / np.pi) * 2.1e-3) & (rep.peak < (2 / np.pi) * 2.1e-3))
    assert rep.muscles == MUSCLES and "VAS" in str(rep)
    # Normalizing the same trial by its peaks gives envelopes that peak at 1.
    e = emg_envelope(raw, fs, rep.peak)
    np.testing.assert_allclose(e.max(axis=1), 1.0, rtol=1e-12)


def test_spline_derivatives_exact_for_quintic():
    t = np.linspace(0.0, 2.0, 41)
    c = [1.0, -2.0, 0.5, 0.3, -0.2, 0.05]                   # degree 5
    p = np.polynomial.Polynomial(c)
    x0, x1, x2 = spline_derivatives(t, p(t))
    for got, ref in [(x0, p), (x1, p.deriv(1)), (x2, p.deriv(2))]:
        np.testing.assert_allclose(got, ref(t), atol=1e-8)
    te = np.linspace(0.013, 1.987, 97)                       # between samples too
    y0, y1, y2 = spline_derivatives(t, np.array([p(t), 2 * p(t)]), t_eval=te)
    np.testing.assert_allclose(y1[1], 2 * p.deriv(1)(te), atol=1e-8)
    np.testing.assert_allclose(y2[0], p.deriv(2)(te), atol=1e-8)
    with pytest.raises(ValueError, match="more than 5 samples"):
        spline_derivatives(t[:5], t[:5])


def test_resample_no_extrapolation():
    t = np.arange(11) * 0.1
    x = 3.0 * t - 1.0
    np.testing.assert_allclose(resample(t, x, [0.05, 0.55, 1.0], k=1), [-0.85, 0.65, 2.0])
    np.testing.assert_allclose(resample(t, x**2, [0.55]), [0.65**2], rtol=1e-12)  # cubic exact
    with pytest.raises(DataError, match="nothing is extrapolated"):
        resample(t, x, [1.05])


def make_kinematic_trial(given_deck=False, given_knee=False):
    fs, n = 100.0, 1001
    t = np.arange(n) / fs
    w = 2 * np.pi * 0.3
    ang = np.array([10 + 5 * np.sin(w * t), -40 + 10 * np.sin(w * t), 30 + 5 * np.cos(w * t)])
    plat = np.array([0.05 * np.sin(w * t), 0.02 * np.sin(2 * w * t), 0.03 * np.cos(w * t)])
    der = {}
    if given_deck:
        der["platform_x_vel"] = 0.05 * w * np.cos(w * t)
        der["platform_x_acc"] = -0.05 * w**2 * np.sin(w * t)
    if given_knee:
        der["knee_vel"] = 10 * w * np.cos(w * t)          # deg/s
    tr = Trial.from_arrays(t, plat, ang, np.full((7, n), 0.1), derivatives=der)
    return tr, t, w


def test_kinematics_filtered_and_spline_differentiated():
    tr, t, w = make_kinematic_trial()
    k = kinematics(tr, cutoff_hz=6.0)
    mid = slice(100, 900)
    # 0.3 Hz is far below 6 Hz: the filter gain differs from 1 by ~6e-6.
    np.testing.assert_allclose(k.q[1, mid], np.radians(-40 + 10 * np.sin(w * t[mid])), atol=1e-5)
    np.testing.assert_allclose(k.qdot[1, mid], np.radians(10 * w * np.cos(w * t[mid])), atol=1e-5)
    np.testing.assert_allclose(k.qddot[2, mid], np.radians(-5 * w**2 * np.cos(w * t[mid])),
                               atol=1e-5)
    # At 0.6 Hz the gain is |H|^2 = 0.9999: the deck acceleration is exact once it is applied.
    _, h = sosfreqz(butter(2, 6.0, fs=100.0, output="sos"), worN=[2 * w / (2 * np.pi)], fs=100.0)
    iy = DECK.index("platform_y_acc")
    np.testing.assert_allclose(k.deck[iy, mid],
                               -abs(h[0]) ** 2 * 0.02 * (2 * w) ** 2 * np.sin(2 * w * t[mid]),
                               atol=1e-7)
    assert k.sources["knee"] == "filtered+spline" and k.deck.shape == (9, t.size)


def test_kinematics_uses_given_derivatives():
    tr, t, w = make_kinematic_trial(given_deck=True, given_knee=True)
    k = kinematics(tr)
    ix, iv, ia = (DECK.index(n) for n in ("platform_x", "platform_x_vel", "platform_x_acc"))
    assert np.array_equal(k.deck[ix], tr.platform[0])                 # not filtered
    assert np.array_equal(k.deck[iv], tr.derivatives["platform_x_vel"])
    assert np.array_equal(k.deck[ia], tr.derivatives["platform_x_acc"])
    np.testing.assert_allclose(k.qdot[1], np.radians(tr.derivatives["knee_vel"]), rtol=1e-15)
    # The missing acceleration is the spline derivative of the given velocity.
    np.testing.assert_allclose(k.qddot[1, 50:950], np.radians(-10 * w**2 * np.sin(w * t[50:950])),
                               atol=1e-7)
    assert k.sources["platform_x"].startswith("given") and k.sources["ankle"] == "filtered+spline"


def test_align_by_stomp_recovers_known_lag():
    rate = 100.0
    t_kin = np.arange(0, 30, 1 / rate)
    knee = -20 - 25 * np.exp(-0.5 * ((t_kin - 4.0) / 0.15) ** 2) + 0.5 * np.sin(0.7 * t_kin)
    lag_true = 1.237                                   # EMG clock starts 1.237 s late
    t_emg = np.arange(0, 30, 1 / rate)
    burst = np.exp(-0.5 * ((t_emg - (4.0 - lag_true)) / 0.1) ** 2)
    emg = np.full((7, t_emg.size), 0.05)
    emg[MUSCLES.index("VAS")] += 0.6 * burst
    emg[MUSCLES.index("RF")] += 0.4 * burst
    r = align_by_stomp(t_kin, knee, t_emg, emg, window=(0, 15), max_lag=3.0)
    assert r.lag == pytest.approx(lag_true, abs=2e-3)
    assert r.stomp_time == pytest.approx(4.0, abs=0.011) and r.correlation > 0.8
    # The shifted VAS envelope peaks at the stomp on the kinematics clock.
    assert r.time[np.argmax(r.emg[MUSCLES.index("VAS")])] == pytest.approx(4.0, abs=0.011)
    assert r.time[0] >= lag_true - 1e-9 and r.emg.shape == (7, r.time.size)

"""Measurement noise in the diagnosis: Winter's residual analysis on a closed-form signal, the
noise floor of the held-out error, and the generator's noise statistics."""

import numpy as np
import pytest

from nmsk_ocp.residual_analysis import cutoff_check, winter_residual

FS = 100.0
SIGNAL_HZ = (0.3, 1.1, 2.0)


def sinusoids(n, fs=FS):
    t = np.arange(n) / fs
    return sum(a * np.sin(2 * np.pi * f * t + ph) for a, f, ph in zip((10.0, 4.0, 2.0), SIGNAL_HZ, (0.0, 1.0, 2.0)))


@pytest.mark.parametrize("sigma", [0.01, 0.05, 0.2])
def test_winter_intercept_recovers_the_white_noise_and_the_cutoff_lies_between_the_bands(sigma):
    # a sum of sinusoids up to 2 Hz plus white noise of known RMS: the noise line's intercept is the
    # noise's RMS, and the suggested cut-off lies above the signal's band and below the band where
    # the residual is noise alone (from 0.15 fs = 15 Hz)
    for seed in range(3):
        x = sinusoids(6000) + sigma * np.random.default_rng(seed).standard_normal(6000)
        r = winter_residual(x, FS)
        assert r["noise_rms"] == pytest.approx(sigma, rel=0.05)
        assert max(SIGNAL_HZ) < r["suggested_cutoff_hz"] < 0.15 * FS
        # the residual falls with the cut-off, and meets the intercept at the suggestion
        R = np.asarray(r["residual_rms"])
        fc = np.asarray(r["cutoff_hz"])
        assert np.interp(r["suggested_cutoff_hz"], fc, R) == pytest.approx(r["noise_intercept"], rel=1e-6)


def test_cutoff_check_warns_when_the_cutoff_in_use_is_far_from_winters():
    q = np.vstack([sinusoids(6000)] * 3) + 0.05 * np.random.default_rng(4).standard_normal((3, 6000))
    ok = cutoff_check(q, FS, used_hz=6.0)
    assert ok["warning"] is None and 4.0 < ok["winter_hz"] < 9.0
    far = cutoff_check(q, FS, used_hz=20.0)
    assert far["ratio"] > 1.5 and "noise passes" in far["warning"]

"""The effective sample size against closed-form cases (AR(1), white noise, a low-passed noise)."""

import numpy as np
import pytest

from nmsk_ocp.signals.statistics import effective_sample_size, integrated_autocorrelation_time


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8, 0.95])
def test_ar1_effective_samples_equal_the_closed_form(phi):
    rng = np.random.default_rng(3)
    e = rng.standard_normal(200_000)
    x = np.empty_like(e)
    x[0] = e[0]
    for k in range(1, len(e)):
        x[k] = phi * x[k - 1] + e[k]
    expected = (1 - phi) / (1 + phi)
    assert effective_sample_size(x) / len(x) == pytest.approx(expected, rel=0.08, abs=0.01)


def test_rows_and_lists_add_up():
    rng = np.random.default_rng(4)
    a, b = rng.standard_normal((2, 3, 5000))
    assert effective_sample_size([a, b]) == pytest.approx(effective_sample_size(a) + effective_sample_size(b))
    assert 5.0 < effective_sample_size(a) <= 15000


def test_low_passed_noise_holds_about_two_samples_per_cutoff_period():
    # the thesis-era rule of thumb (2 fc / fs per sample) is the white-noise-through-a-filter case
    from nmsk_ocp.signals.processing import butter_lowpass
    rng = np.random.default_rng(5)
    fs, fc = 100.0, 6.0
    x = butter_lowpass(rng.standard_normal(100_000), fs, fc)
    ratio = effective_sample_size(x) / len(x)
    assert 0.5 * 2 * fc / fs < ratio < 2.0 * 2 * fc / fs
    assert integrated_autocorrelation_time(np.zeros(10)) == 1.0

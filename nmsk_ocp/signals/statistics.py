"""How many independent samples a residual holds, from its own autocorrelation.

Filtered, sampled signals are correlated from sample to sample, so counting
every sample as independent makes standard errors too small and information
criteria too confident. The effective sample size of a series of N samples is

    N_eff = N / tau,   tau = 1 + 2 sum_{k>=1} rho_k,

with rho_k the sample autocorrelation at lag k, summed up to the first lag
where it is no longer positive (the initial positive sequence). For an AR(1)
process with coefficient phi this gives N (1 - phi) / (1 + phi).

One function serves the calibration's standard errors and the diagnosis's
information criterion, so both count the same samples.
"""

from __future__ import annotations

import numpy as np


def integrated_autocorrelation_time(x) -> float:
    """tau of one series (>= 1): 1 + 2 x the sum of its positive initial autocorrelations.

    Example
    -------
    >>> rng = np.random.default_rng(0)
    >>> round(integrated_autocorrelation_time(rng.standard_normal(20000)), 1)
    1.0
    """
    x = np.asarray(x, float).ravel()
    x = x - x.mean()
    n = len(x)
    if n < 3 or not np.any(x):
        return 1.0
    f = np.fft.rfft(x, 2 * n)
    acov = np.fft.irfft(f * np.conj(f))[:n]
    rho = acov / acov[0]
    neg = np.nonzero(rho[1:] <= 0.0)[0]
    stop = neg[0] + 1 if len(neg) else n
    return float(max(1.0, 1.0 + 2.0 * rho[1:stop].sum()))


def effective_sample_size(residuals) -> float:
    """The independent samples in one residual series or many.

    Parameters
    ----------
    residuals : array (N,), array (m, N), or a list of such arrays
        Each row is one series (a joint's residual in one trial, say); rows are
        counted separately and added up.

    Returns
    -------
    float
        Sum over rows of N_row / tau_row, between the number of rows and the
        number of samples.

    Example
    -------
    >>> rng = np.random.default_rng(1)
    >>> e = rng.standard_normal(50000)
    >>> ar = np.zeros_like(e)
    >>> for k in range(1, len(e)):
    ...     ar[k] = 0.8 * ar[k - 1] + e[k]
    >>> round(effective_sample_size(ar) / len(ar), 2)      # (1 - 0.8) / (1 + 0.8) = 0.11
    0.11
    """
    items = residuals if isinstance(residuals, (list, tuple)) else [residuals]
    total = 0.0
    for r in items:
        r = np.atleast_2d(np.asarray(r, float))
        for row in r:
            total += len(row) / integrated_autocorrelation_time(row)
    return float(total)

"""Metabolic power from respirometry (thesis section 3.6, eq 3.14, Table 3.6).

The modified Weir equation gives the energy rate from the O2 consumed and
the CO2 produced, both in L/min at STPD (0 degC, 101.32 kPa):
``Edot [kcal/min] = 3.94 VO2 + 1.11 VCO2``. With the respiratory exchange
ratio ``RER = VCO2 / VO2`` this is ``VO2 * (3.94 + 1.11 RER)`` kcal/min, close
to Table 3.6's energy per litre of O2 (within 0.7 %).

Examples
--------
>>> round(weir_power_w(1.0, 0.85), 2)       # 1 L/min O2 at RER 0.85
340.77
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

#: Weir coefficients, kcal per litre (STPD) of O2 consumed and of CO2 produced.
WEIR_O2_KCAL_PER_L = 3.94
WEIR_CO2_KCAL_PER_L = 1.11
#: 1 kcal/min in W with the International Table calorie (4186.8 J / 60 s);
#: the thermochemical calorie (4184 J) would give 69.73 W.
KCAL_PER_MIN_TO_W = 69.78
#: Logger Pro reports kcal/day (thesis 3.6): 1 kcal/day in W.
KCAL_PER_DAY_TO_W = KCAL_PER_MIN_TO_W / 1440.0

#: Thesis Table 3.6: RER, energy per litre of O2 [kcal/L], % energy from
#: carbohydrate, % energy from fat.
RER_TABLE = MappingProxyType({
    "rer": (0.70, 0.75, 0.80, 0.85, 0.90, 0.96, 1.00),
    "kcal_per_litre_o2": (4.69, 4.74, 4.80, 4.86, 4.92, 4.99, 5.05),
    "carbohydrate_percent": (0.0, 15.6, 33.4, 50.7, 67.5, 84.0, 100.0),
    "fat_percent": (100.0, 84.4, 66.6, 49.3, 32.5, 16.0, 0.0),
})


def weir_kcal_per_min(vo2, vco2):
    """Energy rate by the modified Weir equation (eq 3.14), kcal/min.

    Parameters
    ----------
    vo2, vco2 : float or array
        O2 consumption and CO2 production, L/min (STPD).

    Returns
    -------
    float or ndarray
        kcal/min.

    Examples
    --------
    >>> round(weir_kcal_per_min(1.0, 1.0), 6)
    5.05
    """
    out = (WEIR_O2_KCAL_PER_L * np.asarray(vo2, dtype=float)
           + WEIR_CO2_KCAL_PER_L * np.asarray(vco2, dtype=float))
    return float(out) if np.ndim(out) == 0 else out


def weir_power_w(vo2, vco2):
    """Metabolic power by the Weir equation, W.

    Parameters
    ----------
    vo2, vco2 : float or array
        L/min (STPD).

    Returns
    -------
    float or ndarray
        W (``KCAL_PER_MIN_TO_W`` per kcal/min).

    Examples
    --------
    >>> round(weir_power_w(0.3, 0.255), 3)      # quiet standing: about 0.3 L/min O2
    102.231
    """
    return weir_kcal_per_min(vo2, vco2) * KCAL_PER_MIN_TO_W


def respiratory_exchange_ratio(vo2, vco2):
    """RER = VCO2 / VO2 (eq 3.11), 1.

    Examples
    --------
    >>> respiratory_exchange_ratio(2.0, 1.7)
    0.85
    """
    out = np.asarray(vco2, dtype=float) / np.asarray(vo2, dtype=float)
    return float(out) if np.ndim(out) == 0 else out


def energy_per_litre_o2(rer):
    """Energy per litre of O2, kcal/L, interpolated linearly in Table 3.6.

    Parameters
    ----------
    rer : float or array
        Respiratory exchange ratio in [0.70, 1.00] (the table's span; above
        1.0, past the lactate threshold, the table does not apply: use
        :func:`weir_power_w`, which needs no table).

    Returns
    -------
    float or ndarray
        kcal per litre O2.

    Raises
    ------
    ValueError
        RER outside the table (no extrapolation).

    Examples
    --------
    >>> round(energy_per_litre_o2(0.825), 3)
    4.83
    """
    r = np.asarray(rer, dtype=float)
    lo, hi = RER_TABLE["rer"][0], RER_TABLE["rer"][-1]
    if np.any(~np.isfinite(r)) or np.any((r < lo) | (r > hi)):
        raise ValueError(f"RER {rer!r} outside Table 3.6 ({lo}..{hi}); use weir_power_w(vo2, "
                         "vco2) for RER above 1.0")
    out = np.interp(r, RER_TABLE["rer"], RER_TABLE["kcal_per_litre_o2"])
    return float(out) if np.ndim(out) == 0 else out


def power_from_vo2_rer(vo2, rer):
    """Metabolic power from O2 consumption and RER via Table 3.6, W.

    Parameters
    ----------
    vo2 : float or array
        L/min (STPD).
    rer : float or array
        In [0.70, 1.00].

    Returns
    -------
    float or ndarray
        W.

    Examples
    --------
    >>> round(power_from_vo2_rer(1.0, 1.0), 3)    # 5.05 kcal/min
    352.389
    """
    out = np.asarray(vo2, dtype=float) * energy_per_litre_o2(rer) * KCAL_PER_MIN_TO_W
    return float(out) if np.ndim(out) == 0 else out

"""Respirometry: Weir's equation by hand and Table 3.6."""

import numpy as np
import pytest

from nmsk_ocp.signals.respirometry import (
    KCAL_PER_DAY_TO_W,
    KCAL_PER_MIN_TO_W,
    RER_TABLE,
    energy_per_litre_o2,
    power_from_vo2_rer,
    respiratory_exchange_ratio,
    weir_kcal_per_min,
    weir_power_w,
)


def test_weir_by_hand():
    # 1.2 L/min O2, 1.0 L/min CO2: 3.94 * 1.2 + 1.11 * 1.0 = 4.728 + 1.11 = 5.838 kcal/min
    assert weir_kcal_per_min(1.2, 1.0) == pytest.approx(5.838, abs=1e-12)
    # 5.838 kcal/min * 69.78 W per kcal/min = 407.37564 W
    assert weir_power_w(1.2, 1.0) == pytest.approx(407.37564, abs=1e-9)
    # Resting: 0.25 L/min O2 at RER 0.8 -> (0.985 + 0.222) kcal/min = 1.207 kcal/min = 84.22446 W
    assert weir_power_w(0.25, 0.2) == pytest.approx(84.22446, abs=1e-9)
    np.testing.assert_allclose(weir_power_w(np.array([1.0, 2.0]), np.array([1.0, 2.0])),
                               [5.05 * 69.78, 10.1 * 69.78])


def test_unit_conversions():
    assert KCAL_PER_MIN_TO_W == 69.78
    assert 4186.8 / 60 == pytest.approx(KCAL_PER_MIN_TO_W, abs=1e-9)     # International Table kcal
    assert 1440 * KCAL_PER_DAY_TO_W == pytest.approx(69.78)               # Logger Pro kcal/day
    assert respiratory_exchange_ratio(2.0, 1.7) == pytest.approx(0.85)


def test_table_3_6_values_and_interpolation():
    assert RER_TABLE["rer"] == (0.70, 0.75, 0.80, 0.85, 0.90, 0.96, 1.00)
    for r, e in zip(RER_TABLE["rer"], RER_TABLE["kcal_per_litre_o2"]):
        assert energy_per_litre_o2(r) == pytest.approx(e, abs=1e-12)
    for c, f in zip(RER_TABLE["carbohydrate_percent"], RER_TABLE["fat_percent"]):
        assert c + f == pytest.approx(100.0)
    assert energy_per_litre_o2(0.93) == pytest.approx((4.92 + 4.99) / 2, abs=1e-12)  # halfway
    np.testing.assert_allclose(energy_per_litre_o2(np.array([0.7, 1.0])), [4.69, 5.05])
    with pytest.raises(ValueError, match="outside Table 3.6"):
        energy_per_litre_o2(1.1)


def test_table_agrees_with_weir():
    # Per litre of O2, Weir gives 3.94 + 1.11 RER kcal; Table 3.6 differs by at most 0.7 % (at RER 0.75).
    rer = np.array(RER_TABLE["rer"])
    weir = 3.94 + 1.11 * rer
    assert np.max(np.abs(np.array(RER_TABLE["kcal_per_litre_o2"]) / weir - 1)) < 0.007
    assert power_from_vo2_rer(1.5, 0.85) == pytest.approx(1.5 * 4.86 * 69.78, rel=1e-12)
    assert power_from_vo2_rer(1.5, 0.85) == pytest.approx(weir_power_w(1.5, 1.5 * 0.85), rel=0.007)

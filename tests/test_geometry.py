"""Geometry: Menegaldo's polynomials (Table 2.2), moment arms vs -dLMT/dtheta, signs."""

import numpy as np
import yaml

from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES
from nmsk_ocp.physics.geometry import Geometry, load_geometry_table, out_of_range


def _grid(n=15):
    g = [np.linspace(*JOINT_RANGES_DEG[j], n) for j in JOINTS]
    return np.array(np.meshgrid(*g, indexing="ij")).reshape(3, -1)


def test_packaged_copy_equals_reference(reference_data):
    with open(reference_data / "menegaldo_geometry.yaml") as f:
        assert yaml.safe_load(f) == load_geometry_table()


def test_moment_arms_match_length_gradient_within_11mm():
    geo = Geometry("polynomial")
    Q = _grid()
    R = np.array(geo.functions["r"].map(Q.shape[1])(Q)).reshape(7, -1, 3)
    G = -np.array(geo.functions["dLMT"].map(Q.shape[1])(Q)).reshape(7, -1, 3)
    table = load_geometry_table()["muscles"]
    worst = 0.0
    for i, m in enumerate(MUSCLES):
        for j, joint in enumerate(JOINTS):
            if joint not in table[m]["arm"]:
                assert np.all(G[i, :, j] == 0), f"{m} has length dependence on {joint} but no arm"
                continue
            err = np.max(np.abs(R[i, :, j] - G[i, :, j]))
            worst = max(worst, err)
            assert err < 0.011, f"{m} {joint}: |r + dLMT/dtheta| up to {err * 1000:.1f} mm"
    assert worst > 0.001   # the fits are independent: they do not agree exactly


def test_moment_arm_signs_follow_anatomy():
    """Extensors have negative-angle-direction arms per docs/model.md section 0."""
    geo = Geometry()
    r = np.array(geo.functions["r"]([20, -40, 30]))
    i = {m: k for k, m in enumerate(MUSCLES)}
    a, k, h = 0, 1, 2
    assert r[i["TA"], a] > 0 and r[i["SOL"], a] < 0 and r[i["GAS"], a] < 0      # dorsi+ / plantar-
    assert r[i["VAS"], k] > 0 and r[i["RF"], k] > 0 and r[i["BF"], k] < 0 and r[i["GAS"], k] < 0
    assert r[i["GLU"], h] < 0 and r[i["BF"], h] < 0 and r[i["RF"], h] > 0


def test_length_gradient_option_equals_minus_derivative():
    geo = Geometry("length_gradient")
    q = np.array([10.0, -60.0, 45.0])
    R = np.array(geo.functions["r"](q))
    h = 1e-4
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        fd = (np.array(geo.functions["LMT"](q + dq)) - np.array(geo.functions["LMT"](q - dq))).ravel() / (2 * h)
        np.testing.assert_allclose(R[:, j], -fd * 180 / np.pi, atol=1e-9)


def test_glu_length_by_hand():
    geo = Geometry()
    hip = 30.0
    L = np.array(geo.functions["LMT"]([0, 0, hip])).ravel()
    assert abs(L[0] - (1.9920e-01 + 7.8172e-04 * hip - 2.6248e-06 * hip**2)) < 1e-12


def test_out_of_range_reports_joint_and_sample():
    q = np.zeros((3, 5))
    q[1, 3] = 10.0
    msgs = out_of_range(q)
    assert len(msgs) == 1 and "knee" in msgs[0] and "sample 3" in msgs[0]

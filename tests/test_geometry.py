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


def _random_postures(n, seed=0):
    """The joint ranges' bounds [deg] and n postures drawn uniformly inside them."""
    lo = np.array([JOINT_RANGES_DEG[j][0] for j in JOINTS])
    hi = np.array([JOINT_RANGES_DEG[j][1] for j in JOINTS])
    return lo, hi, np.random.default_rng(seed).uniform(lo, hi, size=(n, 3))


def test_paths_inside_the_fitted_range_are_table_2_2s_polynomials():
    import casadi as ca

    from nmsk_ocp.physics.geometry import Geometry
    geo = Geometry()
    q = geo.q_deg_sym
    fitted = ca.Function("fitted", [q], [geo.fitted_length(q)])
    _, _, Q = _random_postures(300)
    for x in Q:
        assert np.array_equal(np.array(geo.functions["LMT"](x)), np.array(fitted(x)))


def test_paths_beyond_the_range_continue_with_the_edge_moment_arm():
    # outside the range: length continuous at the edge, its gradient (CasADi's, against central
    # differences of the extended length itself) the edge's, and the polynomial arms held
    from nmsk_ocp.physics.geometry import Geometry
    geo = Geometry()
    L, dL, r = geo.functions["LMT"], geo.functions["dLMT"], geo.functions["r"]
    lo, hi, Q = _random_postures(50, seed=1)
    h = 1e-4
    for x in Q:
        for i in range(3):
            for edge, sign in ((lo[i], -1.0), (hi[i], 1.0)):
                at, out = x.copy(), x.copy()
                at[i], out[i] = edge, edge + sign * 7.0
                assert np.allclose(np.array(L(at + sign * h * np.eye(3)[i])), np.array(L(at)), atol=1e-9)
                g_fd = (np.array(L(out + h * np.eye(3)[i])) - np.array(L(out - h * np.eye(3)[i]))).ravel() / (2 * h)
                g = np.array(dL(out))[:, i] * np.pi / 180            # per degree
                assert np.allclose(g, g_fd, rtol=1e-6, atol=1e-10)
                assert np.allclose(g, np.array(dL(at))[:, i] * np.pi / 180, rtol=1e-12, atol=1e-15)
                assert np.allclose(np.array(r(out))[:, i], np.array(r(at))[:, i], rtol=1e-12, atol=1e-15)


def test_the_extension_is_trusted_as_far_as_the_fit_curves_over_that_span():
    # EXTENSION_TRUSTED_DEG: over the last 10 deg inside the range each moment arm changes by at
    # most a fifth of its largest value over the range, for both kinds of moment arm
    from nmsk_ocp.physics.geometry import EXTENSION_TRUSTED_DEG, Geometry
    geo = Geometry()
    lo, hi, Q = _random_postures(400, seed=2)
    for name in ("r", "dLMT"):
        F = geo.functions[name]
        peak = np.abs(np.array(F.map(Q.shape[0])(Q.T))).reshape(7, Q.shape[0], 3).max(axis=1)  # (7, 3)
        worst = 0.0
        for x in Q[:150]:
            for i in range(3):
                for edge, inward in ((lo[i], 1.0), (hi[i], -1.0)):
                    a, b = x.copy(), x.copy()
                    a[i], b[i] = edge, edge + inward * EXTENSION_TRUSTED_DEG
                    d = np.abs(np.array(F(b))[:, i] - np.array(F(a))[:, i])
                    big = peak[:, i] > 1e-4
                    worst = max(worst, float((d[big] / peak[big, i]).max(initial=0.0)))
        assert 0.05 < worst < 0.2, (name, worst)

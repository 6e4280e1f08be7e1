"""The De Groote 2016 muscle (Moco's DeGrooteFregly2016Muscle): curve values by hand,
published properties, exact inverses, the activation dynamics, and the model's dispatch."""

import casadi as ca
import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.physics import activation as act
from nmsk_ocp.physics import degroote as dg


def _f(expr_fn):
    x = ca.SX.sym("x")
    return ca.Function("f", [x], [expr_fn(x)])


def _np(fun, x):
    return np.array(fun.map(len(x))(np.asarray(x, float).reshape(1, -1))).ravel()


def test_active_force_length_by_hand_and_peak():
    fL = _f(dg.active_force_length)
    # sum of the three Gaussian-like terms written out for lM = 0.5 (constants of Moco's header)
    x = 0.5
    terms = ((0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
             (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
             (0.1, 1.0, 0.353553390593274, 0.0))
    hand = sum(b1 * np.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2) for b1, b2, b3, b4 in terms)
    assert float(fL(0.5)) == pytest.approx(hand, rel=1e-14)
    assert float(fL(1.0)) == pytest.approx(1.0, abs=1e-9)           # b11 chosen for this
    grid = np.linspace(0.3, 1.8, 3001)
    vals = _np(fL, grid)
    assert 0.99 < grid[np.argmax(vals)] < 1.05 and vals.max() < 1.002
    assert vals[0] < 0.15 and vals[-1] < 0.2


def test_passive_force_length_offset_and_scale():
    fPE = _f(dg.passive_force_length)
    assert float(fPE(1.0)) == pytest.approx(0.0182, abs=5e-5)         # docs/benchmarks.md section 1
    assert float(fPE(1.0)) == pytest.approx((1 - np.exp(-16 / 3)) / (np.exp(4) - np.exp(-16 / 3)), rel=1e-14)
    assert abs(float(fPE(0.2))) < 1e-15 and float(fPE(1.6)) == pytest.approx(1.0, rel=1e-14)
    assert np.all(np.diff(_np(fPE, np.linspace(0.2, 1.8, 200))) > 0)


def test_force_velocity_points_and_exact_inverse():
    fV, inv = _f(dg.force_velocity), _f(dg.force_velocity_inverse)
    assert float(fV(0.0)) == pytest.approx(1.0, abs=1e-12)
    assert float(fV(-1.0)) == pytest.approx(0.0, abs=1e-12)
    assert float(fV(1.0)) == pytest.approx(1.794, abs=1e-3)           # Moco: range [0, 1.794]
    v = np.linspace(-1.0, 1.0, 401)
    f = _np(fV, v)
    assert np.all(np.diff(f) > 0)
    np.testing.assert_allclose(_np(inv, f), v, atol=1e-12)
    np.testing.assert_allclose(_np(fV, _np(inv, np.linspace(0.05, 1.7, 50))), np.linspace(0.05, 1.7, 50), atol=1e-12)
    # smooth (no branch): the AD slope equals a central difference everywhere, also at v = 0
    x = ca.SX.sym("x")
    dfun = ca.Function("d", [x], [ca.jacobian(dg.force_velocity(x), x)])
    for v0 in (-0.7, 0.0, 0.4):
        fd = (float(fV(v0 + 1e-6)) - float(fV(v0 - 1e-6))) / 2e-6
        assert float(dfun(v0)) == pytest.approx(fd, rel=1e-7)


def test_tendon_curve_and_inverse():
    fT, inv = _f(dg.tendon_force_length), _f(dg.tendon_force_length_inverse)
    assert abs(float(fT(1.0))) < 1e-15 and float(fT(1.049)) == pytest.approx(1.0, rel=1e-12)
    f = np.linspace(0.0, 1.5, 30)
    np.testing.assert_allclose(_np(fT, _np(inv, f)), f, atol=1e-12)


def test_activation_dynamics_by_hand_and_limits():
    a, u = ca.SX.sym("a"), ca.SX.sym("u")
    F = ca.Function("da", [a, u], [dg.activation_derivative(a, u)])
    # a = 0, u = 1: f = 0.5 tanh(0.1), z = 0.5
    f = 0.5 * np.tanh(0.1)
    hand = (f + 0.5) / (0.015 * 0.5) + (0.5 - f) * 0.5 / 0.060
    assert float(F(0.0, 1.0)) == pytest.approx(hand, rel=1e-14)
    assert float(F(0.3, 0.3)) == 0.0
    # a steep blend is Thelen's switch (the thesis's form) with the same time constants
    G = ca.Function("da", [a, u], [dg.activation_derivative(a, u, 0.015, 0.060, smoothing=1e4)])
    T = ca.Function("th", [a, u], [act.activation_derivative(a, u, 0.015, 0.060)])
    for a0, u0 in ((0.1, 0.8), (0.7, 0.2), (0.4, 0.45)):
        assert float(G(a0, u0)) == pytest.approx(float(T(a0, u0)), rel=1e-6)


def test_model_dispatch_uses_degroote_curves(rng):
    model = nm.build_model("consistent", muscle_model="degroote2016")
    thesis = nm.build_model("consistent")
    q = np.radians([[15.0], [-50.0], [40.0]])
    qd = np.array([[0.3], [-0.5], [0.2]])
    a = rng.uniform(0.05, 0.9, (7, 1))
    mt = model.evaluate("musculotendon", q=q, qdot=qd, a=a)
    mt_thesis = thesis.evaluate("musculotendon", q=q, qdot=qd, a=a)
    # same kinematics (the geometry and the rigid tendon), different curves
    np.testing.assert_allclose(mt["LM"], mt_thesis["LM"], rtol=1e-14)
    F = _f(dg.active_force_length)
    np.testing.assert_allclose(mt["fL"].ravel(), _np(F, mt["lM"].ravel()), rtol=1e-14)
    np.testing.assert_allclose(mt["fV"].ravel(), _np(_f(dg.force_velocity), mt["vM"].ravel()), rtol=1e-14)
    Fiso = np.array([model.values()[f"{m}.Fiso"] for m in MUSCLES])[:, None]
    np.testing.assert_allclose(mt["FT"], Fiso * (a * mt["fL"] * mt["fV"] + mt["fPE"]) * np.cos(mt["alpha"]),
                               rtol=1e-12)
    assert not np.allclose(mt["fL"], mt_thesis["fL"])


def test_model_activation_dynamics_dispatch():
    model = nm.build_model("configs/models/benchmark_moco.yaml", muscle_model="degroote2016")
    x = np.concatenate([np.radians([20.0, -40.0, 30.0]), np.zeros(3), np.full(7, 0.2)])
    u = np.linspace(0.0, 0.9, 7)
    xdot = np.array(model.function("ode_excitation")(x, u, np.zeros(9), model.p0)).ravel()
    a, uu = ca.SX.sym("a"), ca.SX.sym("u")
    F = ca.Function("da", [a, uu], [dg.activation_derivative(a, uu, 0.015, 0.060, 0.1)])
    np.testing.assert_allclose(xdot[6:], [float(F(0.2, v)) for v in u], rtol=1e-13)
    # a given smoothing width w is the steepness 1/w
    m2 = nm.build_model("configs/models/benchmark_moco.yaml", muscle_model="degroote2016",
                        activation_smoothing=0.1)
    xdot2 = np.array(m2.function("ode_excitation")(x, u, np.zeros(9), m2.p0)).ravel()
    F2 = ca.Function("da", [a, uu], [dg.activation_derivative(a, uu, 0.015, 0.060, 10.0)])
    np.testing.assert_allclose(xdot2[6:], [float(F2(0.2, v)) for v in u], rtol=1e-13)


def test_degroote_with_compliant_tendon_is_refused():
    model = nm.build_model("consistent", effects=["tendon_compliance"], muscle_model="degroote2016")
    with pytest.raises(DataError, match="rigid tendon"):
        model.function("musculotendon")


def test_benchmark_model_fibres_optimal_at_the_semi_squat():
    model = nm.build_model("configs/models/benchmark_moco.yaml", muscle_model="degroote2016")
    mt = model.evaluate("musculotendon", q=np.radians([20.0, -40.0, 30.0]), qdot=np.zeros(3), a=np.full(7, 0.1))
    np.testing.assert_allclose(mt["lM"], 1.0, atol=1e-3)      # docs/benchmarks.md: Ls = LMT(q*) - L0 cos(alpha0)
    assert model.values()["activation.tau_act"] == 0.015

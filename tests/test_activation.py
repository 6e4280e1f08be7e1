"""EMG-to-activation: the twitch filter against scipy's lfilter (a second route),
Lloyd's nonlinearity, the delay, the activation dynamics' exact step."""

import casadi as ca
import numpy as np
from scipy.signal import lfilter

import nmsk_ocp as nm
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.physics import activation as act


def test_twitch_filter_equals_lfilter_with_delay(model, rng):
    n, dt = 400, 0.01
    E = np.clip(rng.normal(0.3, 0.1, (7, n)), 0, 1)
    Ed, U, A = (np.array(v) for v in model.activation_series(n, dt)(E, model.p0))
    d = 4   # 40 ms at 100 Hz
    g1 = g2 = -0.5
    b1, b2 = g1 + g2, g1 * g2
    for i in range(7):
        e = np.concatenate([np.full(d, E[i, 0]), E[i, :-d]])
        np.testing.assert_allclose(Ed[i], e, atol=1e-14)
        # initial conditions: u[-1] = u[-2] = e[0]
        zi = -np.array([b1 * e[0] + b2 * e[0], b2 * e[0]])
        u = lfilter([1 + b1 + b2], [1, b1, b2], e, zi=zi)[0]
        np.testing.assert_allclose(U[i], u, atol=1e-12)


def test_unit_dc_gain_and_steady_state(model):
    E = np.full((7, 200), 0.4)
    A = model.activations(E, 0.01)
    expected = (np.exp(-0.4) - 1) / (np.exp(-1.0) - 1)
    np.testing.assert_allclose(A, expected, rtol=1e-12)


def test_fractional_delay_interpolates():
    m = nm.build_model("consistent")
    p = m.pvector(**{f"{mu}.delay": 0.045 for mu in MUSCLES})
    E = np.tile(np.arange(20.0) / 20, (7, 1))
    Ed = np.array(m.activation_series(20, 0.01)(E, p)[0])
    # 4.5 samples: the mean of e[k-4] and e[k-5]
    np.testing.assert_allclose(Ed[0, 10], (E[0, 6] + E[0, 5]) / 2, atol=1e-14)


def test_lloyd_values_and_limit():
    u, G = ca.SX.sym("u"), ca.SX.sym("G")
    F = ca.Function("a", [u, G], [act.lloyd_nonlinearity(u, G)])
    assert abs(float(F(0.5, -3.0)) - (np.exp(-1.5) - 1) / (np.exp(-3) - 1)) < 1e-14
    assert float(F(0.0, -2.0)) == 0.0 and abs(float(F(1.0, -2.0)) - 1.0) < 1e-14
    assert abs(float(F(0.3, 0.0)) - 0.3) < 1e-15
    # continuous through the series/exact switch at |G| = 1e-4
    for uu in (0.1, 0.5, 0.9):
        assert abs(float(F(uu, -1e-4 + 1e-13)) - float(F(uu, -1e-4 - 1e-13))) < 1e-11


def test_activation_exact_step_equals_analytic_solution():
    a, u = ca.SX.sym("a"), ca.SX.sym("u")
    step = ca.Function("s", [a, u], [act.activation_exact_step(a, u, 0.01)])
    # rising from 0 toward 1: tau = 0.010 (0.5 + 1.5 * 0) = 5 ms at the step's start
    assert abs(float(step(0.0, 1.0)) - (1 - np.exp(-2.0))) < 1e-14
    # falling from 1: tau = 0.040 / 2 = 20 ms
    assert abs(float(step(1.0, 0.0)) - np.exp(-0.5)) < 1e-14


def test_activation_dynamics_series_starts_at_u0_and_lags():
    m = nm.build_model("consistent", effects=["activation_dynamics"])
    E = np.zeros((7, 60))
    E[:, 20:] = 0.5
    A_dyn = m.activations(E, 0.01)
    A = nm.build_model("consistent").activations(E, 0.01)
    assert np.all(A_dyn[:, :24] == 0) and np.all(A_dyn[:, 25:40] < A[:, 25:40])
    np.testing.assert_allclose(A_dyn[:, -1], A[:, -1], rtol=1e-6)


def test_smoothed_time_constant_approaches_switch():
    a, u = ca.SX.sym("a"), ca.SX.sym("u")
    sm = ca.Function("t", [a, u], [act.activation_time_constant_smooth(a, u, width=1e-3)])
    ex = ca.Function("t", [a, u], [act.activation_time_constant(a, u)])
    for aa, uu in [(0.2, 0.5), (0.5, 0.2), (0.9, 0.1)]:
        assert abs(float(sm(aa, uu)) - float(ex(aa, uu))) < 1e-12

"""Skeleton: energy conservation, inverse of forward dynamics, hand-written mass matrix and statics."""

import numpy as np

from nmsk_ocp.model.forward_simulation import simulate
from nmsk_ocp.physics.skeleton import hand_mass_matrix, segment_properties

STILL = np.zeros((9, 1))


def test_energy_conserved_with_zero_torque_on_still_deck(model):
    res = simulate(model, duration=5.0, rate=100, q0_deg=[5.0, -10.0, 10.0], rtol=1e-12, atol=1e-12)
    E = res.energy
    assert np.ptp(res.kinetic) > 100.0          # it really moves (falls and swings)
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-6


def test_inverse_dynamics_of_forward_simulation_returns_torques(model, rng):
    for _ in range(20):
        q = np.radians(rng.uniform([-30, -120, -10], [30, 0, 95])).reshape(3, 1)
        qd = rng.normal(0, 2, (3, 1))
        tau = rng.normal(0, 100, (3, 1))
        deck = rng.normal(0, 1, (9, 1))
        qdd = model.evaluate("forward_dynamics", q=q, qdot=qd, tau=tau, deck=deck)["qddot"]
        back = model.evaluate("inverse_dynamics", q=q, qdot=qd, qddot=qdd, deck=deck)["tau"]
        np.testing.assert_allclose(back, tau, atol=1e-8)


def test_inverse_dynamics_along_a_simulated_trajectory(model):
    """A deck-driven, PD-controlled simulation: ID from the integrator's states returns the torques."""
    import casadi as ca

    from nmsk_ocp.model.forward_simulation import PostureController

    class Surge:
        def symbolic(self, t):
            w = 2 * np.pi
            return ca.vertcat(0.04 * ca.sin(w * t), 0, 0, 0.04 * w * ca.cos(w * t), 0, 0,
                              -0.04 * w**2 * ca.sin(w * t), 0, 0)

    res = simulate(model, 1.0, 200, controller=PostureController(model), deck=Surge(), rtol=1e-12, atol=1e-12)
    k = slice(10, -10)
    qdd = model.evaluate("forward_dynamics", q=res.q[:, k], qdot=res.qdot[:, k], tau=res.tau[:, k],
                         deck=res.deck[:, k])["qddot"]
    # the state derivative along the trajectory, by the integrator, differentiated numerically
    fd = np.gradient(res.qdot, res.time, axis=1)[:, k]
    assert np.max(np.abs(qdd - fd)) < 0.02 * max(1, np.max(np.abs(qdd)))
    back = model.evaluate("inverse_dynamics", q=res.q[:, k], qdot=res.qdot[:, k], qddot=qdd,
                          deck=res.deck[:, k])["tau"]
    np.testing.assert_allclose(back, res.tau[:, k], atol=1e-8)


def test_mass_matrix_equals_hand_written(model, rng):
    seg = segment_properties(1.75, 75.0)
    for _ in range(10):
        q = np.radians(rng.uniform([-30, -120, -10], [30, 0, 95]))
        pitch = rng.uniform(-0.3, 0.3)
        deck = np.zeros(9)
        deck[2] = pitch
        M = model.evaluate("mass_matrix", q=q, deck=deck)["M"]
        th1 = q[0] + pitch
        th = [th1, th1 + q[1], th1 + q[1] + q[2]]
        np.testing.assert_allclose(M, hand_mass_matrix(th, seg), rtol=1e-12)


def test_static_torques_by_hand(model):
    q = np.radians([20.0, -40.0, 30.0])
    tau = model.evaluate("inverse_dynamics", q=q, qdot=np.zeros(3), qddot=np.zeros(3), deck=np.zeros(9))["tau"]
    seg = segment_properties(1.75, 75.0)
    m, l, k = seg["mass"], seg["length"], seg["com"]
    th = np.cumsum(q)
    g = 9.81
    Q3 = -m[2] * g * k[2] * np.sin(th[2])
    Q2 = -(m[1] * k[1] + m[2] * l[1]) * g * np.sin(th[1])
    Q1 = -(m[0] * k[0] + (m[1] + m[2]) * l[0]) * g * np.sin(th[0])
    np.testing.assert_allclose(tau.ravel(), [Q1 + Q2 + Q3, Q2 + Q3, Q3], rtol=1e-12)


def test_benchmark_segment_numbers():
    """The skeleton numbers of docs/benchmarks.md section 1 (1.75 m, 75 kg, legs = 2)."""
    seg = segment_properties(1.75, 75.0)
    np.testing.assert_allclose(seg["mass"], [6.975, 15.0, 50.85], rtol=1e-12)
    np.testing.assert_allclose(seg["length"], [0.43050, 0.42875, 0.50400], rtol=1e-12)
    np.testing.assert_allclose(seg["com"], [0.24409, 0.24310, 0.31550], atol=6e-6)
    np.testing.assert_allclose(seg["inertia"], [0.11790, 0.28768, 3.17772], atol=6e-5)


def test_surge_acceleration_acts_like_inertial_force(model):
    """Deck surge acceleration xdd: ID torque equals the static torque minus the pseudo-force moments."""
    q = np.radians([10.0, -20.0, 15.0])
    z = np.zeros(3)
    deck = np.zeros(9)
    deck[6] = 1.0      # 1 m/s^2 surge
    tau_acc = model.evaluate("inverse_dynamics", q=q, qdot=z, qddot=z, deck=deck)["tau"].ravel()
    tau0 = model.evaluate("inverse_dynamics", q=q, qdot=z, qddot=z, deck=np.zeros(9))["tau"].ravel()
    seg = segment_properties(1.75, 75.0)
    m, l, k = seg["mass"], seg["length"], seg["com"]
    th = np.cumsum(q)
    # pseudo-force -m xdd at each CoM: hip moment = m3 k3 cos(th3) * xdd, ...
    H = m[2] * k[2] * np.cos(th[2])
    K = H + (m[1] * k[1] + m[2] * l[1]) * np.cos(th[1])
    A = K + (m[0] * k[0] + (m[1] + m[2]) * l[0]) * np.cos(th[0])
    np.testing.assert_allclose(tau_acc - tau0, [A, K, H], rtol=1e-12)

"""The model's Functions: derivatives against finite differences, mapped vs single-sample
evaluation, consistency between Functions, parameter files and validation."""

import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES


def _state(rng, n=1):
    q = np.radians(rng.uniform([-25, -100, 0], [25, -10, 80], (n, 3)).T)
    return q, rng.normal(0, 1, (3, n)), rng.uniform(0.05, 0.9, (7, n))


def _fd(fun, x, h=1e-6):
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d.flat[i] = h
        cols.append((fun(x + d) - fun(x - d)) / (2 * h))
    return np.array(cols).T


def test_muscle_torque_jacobian_matches_finite_differences(model, rng):
    import casadi as ca
    f = model.function("joint_torques")
    q, qd, a = _state(rng)
    # exact Jacobian w.r.t. (q, a) from CasADi vs central differences of the numeric Function
    ins = f.mx_in()
    Jf = ca.Function("J", ins, [ca.jacobian(f.call(ins)[0], ca.vertcat(ins[0], ins[2]))])
    Jn = np.array(Jf(q, qd, a, model.p0))
    x0 = np.concatenate([q.ravel(), a.ravel()])
    num = _fd(lambda x: np.array(f(x[:3], qd, x[3:], model.p0)).ravel(), x0)
    np.testing.assert_allclose(Jn, num, rtol=1e-5, atol=1e-4)


def test_parameter_jacobian_of_torques(model, rng):
    import casadi as ca
    f = model.function("muscle_torques")
    q, qd, a = _state(rng)
    ins = f.mx_in()
    Jf = ca.Function("J", ins, [ca.jacobian(f.call(ins)[0], ins[3])])
    Jn = np.array(Jf(q, qd, a, model.p0))
    idx = [model.index[f"{m}.{k}"] for m in MUSCLES for k in ("Fiso", "L0", "Ls")]
    for i in idx:
        h = 1e-7 * max(1.0, abs(model.p0[i]))
        pp, pm = model.p0.copy(), model.p0.copy()
        pp[i] += h
        pm[i] -= h
        num = (np.array(f(q, qd, a, pp)) - np.array(f(q, qd, a, pm))).ravel() / (2 * h)
        np.testing.assert_allclose(Jn[:, i], num, rtol=1e-4, atol=1e-6 * max(1, np.abs(num).max()))


def test_mapped_equals_single_sample(model, rng):
    q, qd, a = _state(rng, 25)
    full = model.evaluate("joint_torques", q=q, qdot=qd, a=a)["tau"]
    for k in range(25):
        one = model.evaluate("joint_torques", q=q[:, k], qdot=qd[:, k], a=a[:, k])["tau"]
        np.testing.assert_allclose(full[:, [k]], one, rtol=1e-14)


def test_torques_equal_moment_arms_times_tendon_force(model, rng):
    from nmsk_ocp.physics.geometry import Geometry
    q, qd, a = _state(rng)
    mt = model.evaluate("musculotendon", q=q, qdot=qd, a=a)
    R = np.array(Geometry().functions["r"](np.degrees(q)))
    tau = model.evaluate("muscle_torques", q=q, qdot=qd, a=a)["tau"]
    np.testing.assert_allclose(tau, 2 * R.T @ mt["FT"], rtol=1e-12)
    # fibre velocity from the chain rule equals a finite difference of the fibre length
    dt = 1e-6
    mt2 = model.evaluate("musculotendon", q=q + qd * dt, qdot=qd, a=a)
    mt1 = model.evaluate("musculotendon", q=q - qd * dt, qdot=qd, a=a)
    np.testing.assert_allclose(mt["VM"], (mt2["LM"] - mt1["LM"]) / (2 * dt), rtol=1e-5, atol=1e-9)


def test_ode_activation_is_forward_dynamics_of_joint_torques(model, rng):
    q, qd, a = _state(rng)
    deck = rng.normal(0, 0.5, (9, 1))
    xdot = model.evaluate("ode_activation", x=np.vstack([q, qd]), a=a, deck=deck)["xdot"]
    tau = model.evaluate("joint_torques", q=q, qdot=qd, a=a)["tau"]
    qdd = model.evaluate("forward_dynamics", q=q, qdot=qd, tau=tau, deck=deck)["qddot"]
    np.testing.assert_allclose(xdot[3:], qdd, rtol=1e-10)
    np.testing.assert_allclose(xdot[:3], qd)


def test_ode_excitation_activation_rows(model):
    """The chain's rows: the twitch filter's two lags (rate -100 ln 0.5 = 69.3 1/s at 100 Hz), the
    activation dynamics on the filter's output, the same rows as the chain alone."""
    m = nm.build_model("consistent", effects=["activation_dynamics"])
    lay = m.layout("ode_excitation")
    x = np.zeros(lay.size)
    x[lay.q] = np.radians([20, -40, 30])
    x[lay.twitch1], x[lay.twitch2], x[lay.activation_dynamics] = 0.3, 0.6, 0.2
    u = np.full(7, 0.5)
    xdot = m.evaluate("ode_excitation", x=x, u=u, deck=np.zeros(9))["xdot"].ravel()
    lam = -100.0 * np.log(0.5)
    np.testing.assert_allclose(xdot[lay.twitch1], lam * (0.5 - 0.3), rtol=1e-12)
    np.testing.assert_allclose(xdot[lay.twitch2], lam * (0.3 - 0.6), rtol=1e-12)
    tau = 0.010 * (0.5 + 1.5 * 0.2)
    np.testing.assert_allclose(xdot[lay.activation_dynamics], (0.6 - 0.2) / tau, rtol=1e-12)
    rows = slice(lay.twitch1.start, lay.activation_dynamics.stop)
    chain = m.evaluate("excitation_chain", x=x[rows], u=u)
    np.testing.assert_allclose(xdot[rows], chain["xdot"].ravel(), rtol=1e-14)
    np.testing.assert_allclose(chain["a"].ravel(), (np.exp(-0.2) - 1) / (np.exp(-1) - 1), rtol=1e-12)


def test_energetics_total_is_legs_times_sum(model, rng):
    q, qd, a = _state(rng)
    e = model.evaluate("energetics", q=q, qdot=qd, a=a, u=a)
    np.testing.assert_allclose(e["total"], 2 * e["Edot"].sum(), rtol=1e-12)
    np.testing.assert_allclose(e["Edot"], e["hAM"] + e["hSL"] + e["Wdot"], rtol=1e-12)


def test_compliant_model_approaches_rigid_with_stiff_tendon():
    """Tendon forces at static equilibrium converge to the rigid model's as e0T falls."""
    q = np.radians([20.0, -40.0, 30.0])
    a = np.full(7, 0.3)
    errs = []
    for e0T in (0.033, 0.01, 0.005):
        P = nm.load_parameters("consistent").copy(**{"curves.e0T": e0T})
        comp = nm.build_model(P, effects=["tendon_compliance"])
        LM = comp.equilibrium_fibre_length(q, a)
        mt_c = comp.evaluate("musculotendon", q=q, qdot=np.zeros(3), a=a, LM=LM)
        mt_r = nm.build_model(P).evaluate("musculotendon", q=q, qdot=np.zeros(3), a=a)
        assert np.all(np.abs(mt_c["VM"]) < 1e-8)      # equilibrium: zero fibre velocity
        errs.append(np.abs(mt_c["FT"] - mt_r["FT"]).ravel() / mt_r["FT"].ravel())
    errs = np.array(errs)
    assert np.all(errs[1] < errs[0] + 1e-9) and np.all(errs[2] < errs[1] + 1e-9)
    assert errs[2].max() < 0.5 * errs[0].max() and np.median(errs[2]) < 0.01


def test_parameter_yaml_round_trip(tmp_path):
    P = nm.load_parameters("consistent").copy(**{"VAS.Fiso": 4321.0, "GLU.delay": 0.05})
    path = tmp_path / "m.yaml"
    P.save(path)
    Q = nm.load_parameters(str(path))
    assert Q.values == P.values


def test_consistent_set_is_reproducible():
    from nmsk_ocp.model.check import derive_consistent_set
    P = nm.load_parameters("consistent")
    for m, Ls in derive_consistent_set().items():
        assert abs(P[f"{m}.Ls"] - Ls) < 6e-5, m
    T = nm.load_parameters("thesis")
    for m in MUSCLES:
        for k in ("L0", "Fiso", "alpha0", "fFT"):
            assert P[f"{m}.{k}"] == T[f"{m}.{k}"]


def test_thesis_set_is_table_2_1():
    T = nm.load_parameters("thesis")
    assert T["SOL.Ls"] == 0.4125 and T["VAS.Fiso"] == 4530.0 and T["RF.alpha0"] == 0.0872


def test_unknown_key_names_nearest(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("base: thesis\nmuscles:\n  VAS: {Fsio: 4000}\n")
    with pytest.raises(DataError, match=r"muscles.VAS: unknown key 'Fsio'; did you mean 'Fiso'"):
        nm.load_parameters(str(path))


def test_out_of_range_value_names_key_and_range(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("base: thesis\nmuscles:\n  TA: {fFT: 1.4}\n")
    with pytest.raises(DataError, match=r"TA.fFT = 1.4 is outside its allowed range \[0, 1\]"):
        nm.load_parameters(str(path))


def test_unknown_effect_is_an_error():
    with pytest.raises(DataError, match="did you mean 'tendon_compliance'"):
        nm.build_model("consistent", effects=["tendon_complaince"])


def test_user_effect_adds_joint_torque():
    import casadi as ca

    from nmsk_ocp.model.effects import Effect, register_effect

    class KneeSpring(Effect):
        name = "test_knee_spring"
        parameters = (("k", 50.0, 0.0, 500.0, "N m/rad", "knee stiffness"),)

        def joint_torque(self, model, q, qdot, a):
            return ca.vertcat(0, -model.P("test_knee_spring.k") * q[1], 0)

    register_effect(KneeSpring, replace=True)
    m = nm.build_model("consistent", effects=["test_knee_spring"])
    base = nm.build_model("consistent")
    q, qd, a = np.radians([0, -30.0, 0]), np.zeros(3), np.full(7, 0.1)
    d = m.evaluate("joint_torques", q=q, qdot=qd, a=a)["tau"] - base.evaluate("joint_torques", q=q, qdot=qd, a=a)["tau"]
    np.testing.assert_allclose(d.ravel(), [0, 50.0 * np.radians(30), 0], rtol=1e-12)

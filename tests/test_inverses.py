"""The inverses the data generator uses are inverses of the model's own expressions:
forward(inverse(x)) == x to tight tolerance, for every closed form and rootfinder
(docs/model.md sections 1-3), and a rootfinder that fails says so."""

import casadi as ca
import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.base.errors import SolverError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.physics import activation as act
from nmsk_ocp.physics import contraction as con

CURVES = {"kPE": 4.0, "e0": 0.6, "gammaL": 0.45, "Sf": 0.3, "Flen": 1.8, "vmax": 10.0, "e0T": 0.033}


def _fn(expr_of, *names):
    syms = [ca.SX.sym(n) for n in names]
    return ca.Function("f", syms, [expr_of(*syms)])


def _eval(f, *args):
    n = np.broadcast(*args).size
    cols = [np.broadcast_to(np.asarray(a, float), (n,)).reshape(1, -1) for a in args]
    return np.array(f.map(n)(*cols)).ravel()


# ---------------------------------------------------------------------- contraction


def test_tendon_strain_inverts_the_tendon_curve():
    fwd = _fn(lambda e: con.tendon_force_strain(e, CURVES["e0T"]), "eps")
    inv = _fn(lambda f: con.tendon_strain(f, CURVES["e0T"]), "fT")
    fT = np.concatenate([np.geomspace(1e-9, 0.33, 50), np.linspace(0.33, 3.0, 50)])
    np.testing.assert_allclose(_eval(fwd, _eval(inv, fT)), fT, rtol=1e-12, atol=1e-15)
    eps = np.linspace(1e-6, 0.1, 80)
    np.testing.assert_allclose(_eval(inv, _eval(fwd, eps)), eps, rtol=1e-10, atol=1e-15)
    assert np.all(_eval(inv, np.array([0.0, -0.2])) == 0.0)        # slack: taken at the slack length


@pytest.mark.parametrize("alpha0", [0.0, 0.0872, 0.4363])
def test_fibre_length_from_tendon_inverts_the_pennation_geometry(alpha0):
    L0, LMT = 0.1, 0.45
    h = L0 * np.sin(alpha0)
    # from the fibre's height (inside the pennation cap) to a long fibre
    LM = np.concatenate([np.linspace(max(h, 1e-3), 1.1 * max(h, 1e-3), 20), np.linspace(0.3 * L0, 1.8 * L0, 40)])
    fwd = _fn(lambda lm: con.tendon_length(lm, LMT, L0, alpha0), "LM")
    inv = _fn(lambda lt: con.fibre_length_from_tendon(lt, LMT, L0, alpha0), "LT")
    LT = _eval(fwd, LM)
    np.testing.assert_allclose(_eval(inv, LT), LM, rtol=1e-12)
    np.testing.assert_allclose(_eval(fwd, _eval(inv, LT)), LT, rtol=1e-13)


def test_compliant_fibre_length_inverts_the_tendon_state():
    L0, Ls, alpha0, Fiso, LMT = 0.1, 0.35, 0.2, 3000.0, 0.47
    inv = _fn(lambda ft: con.compliant_fibre_length(ft, LMT, L0, Ls, alpha0, Fiso, CURVES["e0T"]), "FT")
    fwd = _fn(lambda lm: con.compliant_tendon_state(lm, LMT, L0, Ls, alpha0, Fiso, CURVES["e0T"])[3], "LM")
    FT = np.linspace(1.0, 2.5 * Fiso, 60)
    np.testing.assert_allclose(_eval(fwd, _eval(inv, FT)), FT, rtol=1e-11)


def test_force_velocity_inverse_and_rounded_kink():
    fwd = _fn(lambda v: con.force_velocity(v, CURVES["Sf"], CURVES["Flen"]), "v")
    inv = _fn(lambda f: con.force_velocity_inverse(f, CURVES["Sf"], CURVES["Flen"]), "f")
    f = np.linspace(-0.2, 1.75, 200)
    np.testing.assert_allclose(_eval(fwd, _eval(inv, f)), f, rtol=1e-12, atol=1e-14)
    rounded = _fn(lambda v: con.force_velocity_rounded(v, CURVES["Sf"], CURVES["Flen"]), "v")
    v = np.linspace(-0.5, 0.5, 101)
    assert _eval(rounded, np.array([0.0]))[0] == 1.0
    assert np.abs(_eval(rounded, v) - _eval(fwd, v)).max() < 7e-4


@pytest.mark.parametrize("kink_width", [None, 1e-3])
def test_muscle_activation_inverts_the_muscle_force(kink_width):
    a = np.linspace(0.0, 1.0, 11)
    lM = np.linspace(0.6, 1.5, 11)
    vM = np.linspace(-0.6, 0.4, 11)
    A, L, V = (x.ravel() for x in np.meshgrid(a, lM, vM))
    Fiso = 2000.0
    fwd = _fn(lambda a_, l_, v_: con.muscle_force(a_, l_, v_, Fiso, CURVES, kink_width)[0], "a", "lM", "vM")
    inv = _fn(lambda F_, l_, v_: con.muscle_activation(F_, l_, v_, Fiso, CURVES, kink_width), "FM", "lM", "vM")
    np.testing.assert_allclose(_eval(inv, _eval(fwd, A, L, V), L, V), A, atol=1e-12)


def test_compliant_activation_inverts_the_compliant_fibre_velocity():
    L0, Ls, alpha0, Fiso, LMT = 0.1, 0.35, 0.2, 3000.0, 0.45
    a = np.linspace(0.02, 1.0, 15)
    LM = np.linspace(0.07, 0.12, 15)
    A, L = (x.ravel() for x in np.meshgrid(a, LM))
    vel = _fn(lambda lm, a_: con.compliant_fibre_velocity(lm, LMT, a_, L0, Ls, alpha0, Fiso, CURVES), "LM", "a")
    inv = _fn(lambda lm, vm: con.compliant_activation(lm, vm, LMT, L0, Ls, alpha0, Fiso, CURVES), "LM", "VM")
    VM = _eval(vel, L, A)
    np.testing.assert_allclose(_eval(inv, L, VM), A, rtol=1e-10)


def test_newton_inverse_reports_its_residual():
    x, prm = ca.SX.sym("x"), ca.SX.sym("y")
    f = con.newton_inverse("cube_root", x**3 - prm, x, prm)
    xs, r = (float(v) for v in f(1.0, 8.0))
    assert abs(xs - 2.0) < 1e-12 and abs(r) < 1e-12
    g = con.newton_inverse("no_root", x**2 + prm, x, prm, max_iter=5)
    _, r = (float(v) for v in g(3.0, 1.0))
    assert not abs(r) <= 1e-9                             # no real root: the residual says so


# ---------------------------------------------------------------------- activation


@pytest.mark.parametrize("G", [-3.0, -1.0, -2e-4, -1e-4, -5e-5, 0.0])
def test_lloyd_inverse(G):
    a = np.linspace(0.0, 1.0, 51)
    fwd = _fn(lambda u: act.lloyd_nonlinearity(u, G), "u")
    inv = _fn(lambda x: act.lloyd_inverse(x, G), "a")
    np.testing.assert_allclose(_eval(fwd, _eval(inv, a)), a, atol=1e-11)


def test_activation_exact_step_inverse():
    ap, an = (x.ravel() for x in np.meshgrid(np.linspace(0.0, 1.0, 21), np.linspace(0.0, 1.0, 21)))
    fwd = _fn(lambda a_, u_: act.activation_exact_step(a_, u_, 0.01, 0.015, 0.05), "a", "u")
    inv = _fn(lambda a_, b_: act.activation_exact_step_inverse(a_, b_, 0.01, 0.015, 0.05), "a_prev", "a")
    np.testing.assert_allclose(_eval(fwd, ap, _eval(inv, ap, an)), an, atol=1e-12)


def test_twitch_step_inverse():
    u, u1, u2 = (x.ravel() for x in np.meshgrid(*[np.linspace(0.0, 1.0, 6)] * 3))
    g1, g2 = -1.6, 0.64
    fwd = _fn(lambda e, a, b: act.twitch_step(e, a, b, g1, g2), "e", "u1", "u2")
    inv = _fn(lambda x, a, b: act.twitch_step_inverse(x, a, b, g1, g2), "u", "u1", "u2")
    np.testing.assert_allclose(_eval(fwd, _eval(inv, u, u1, u2), u1, u2), u, atol=1e-13)


# ---------------------------------------------------------------------- the model's Functions


@pytest.fixture(scope="module", params=["inverse", "thelen"])
def compliant(request):
    return nm.build_model("consistent", effects=["tendon_compliance"], fibre_velocity=request.param)


def _trajectory(n=40):
    t = np.linspace(0.0, 1.0, n)
    q = np.radians(np.vstack([20 + 5 * np.sin(3 * t), -40 - 20 * np.sin(2 * t), 30 + 10 * np.sin(t)]))
    qd = np.radians(np.vstack([15 * np.cos(3 * t), -40 * np.cos(2 * t), 10 * np.cos(t)]))
    return q, qd


def test_model_fibre_length_inverts_the_tendon_force(compliant):
    q, qd = _trajectory()
    LM = compliant.evaluate("fibre_length_guess", q=q)["LM"]
    a = np.full(LM.shape, 0.3)
    FT = compliant.evaluate("musculotendon", q=q, qdot=qd, a=a, LM=LM)["FT"]
    out = compliant.evaluate("compliant_fibre_length", q=q, FT=FT)
    assert not out["floored"].any()
    back = compliant.evaluate("musculotendon", q=q, qdot=qd, a=a, LM=out["LM"])["FT"]
    np.testing.assert_allclose(back, FT, rtol=1e-10)
    rigid = [i for i, m in enumerate(MUSCLES) if m not in compliant.compliant_muscles]
    np.testing.assert_allclose(out["LM"][rigid], compliant.evaluate("rigid_fibre_length", q=q)["LM"][rigid])


def test_model_activation_inverts_the_fibre_velocity(compliant):
    q, qd = _trajectory()
    LM = compliant.evaluate("fibre_length_guess", q=q)["LM"]
    a = 0.05 + 0.6 * np.random.default_rng(0).random(LM.shape)
    mt = compliant.evaluate("musculotendon", q=q, qdot=qd, a=a, LM=LM)
    out = compliant.evaluate("compliant_activation", q=q, qdot=qd, LM=LM, VM=mt["VM"], FT=mt["FT"])
    moderate = np.abs(mt["vM"]) <= 1.0                 # the fibre velocities of a motion (|VM| <= Vmax)
    assert moderate.mean() > 0.8
    assert np.abs(out["residual"][moderate]).max() < 1e-9
    # forward(inverse): the fibre velocity at the activation found is the one given
    back = compliant.evaluate("musculotendon", q=q, qdot=qd, a=out["a"], LM=LM)["VM"]
    np.testing.assert_allclose(back[moderate], mt["VM"][moderate], rtol=1e-8, atol=1e-12)
    if compliant.fibre_velocity_form == "inverse":        # a closed form, so the activation itself
        np.testing.assert_allclose(out["a"], a, rtol=1e-8)


@pytest.mark.parametrize("effects", [[], ["activation_dynamics"]])
def test_model_activation_series_inverse(effects):
    model = nm.build_model("consistent", effects=effects)
    p = model.pvector(**{f"{m}.delay": 0.0 for m in MUSCLES})      # the delay is the caller's to invert
    n, dt = 150, 0.01
    t = np.arange(n) * dt
    A = 0.1 + 0.3 * (0.5 - 0.5 * np.cos(2 * np.pi * t / 1.5)) * np.linspace(0.5, 1.0, 7)[:, None]
    Ed, U = (np.array(v) for v in model.activation_series_inverse(n, dt)(A, p))
    fwd = model.activation_series(n, dt)(Ed, p)
    np.testing.assert_allclose(np.array(fwd[1]), U, atol=1e-12)
    np.testing.assert_allclose(np.array(fwd[2]), A, atol=1e-12)


def test_failed_equilibrium_is_an_error():
    model = nm.build_model("consistent", effects=["tendon_compliance"])
    LM = model.equilibrium_fibre_length(np.radians([20.0, -40.0, 30.0]), np.full(7, 0.2))
    assert np.all(np.isfinite(LM))
    with pytest.raises(SolverError, match="compliant equilibrium not found"):
        model.equilibrium_fibre_length([np.nan, 0.0, 0.0], np.full(7, 0.2))

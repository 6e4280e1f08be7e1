"""Muscle curves: hand values, continuity and C1 at branch joins, OpenSim references."""

import json

import casadi as ca
import numpy as np
import pytest

from nmsk_ocp.physics import contraction as con

x = ca.SX.sym("x")
FPE = ca.Function("fpe", [x], [con.passive_force_length(x)])
FL = ca.Function("fl", [x], [con.active_force_length(x)])
FV = ca.Function("fv", [x], [con.force_velocity(x)])
FVI = ca.Function("fvi", [x], [con.force_velocity_inverse(x)])
FT = ca.Function("ft", [x], [con.tendon_force_strain(x)])
dFV = ca.Function("dfv", [x], [ca.jacobian(con.force_velocity(x), x)])
dFPE = ca.Function("dfpe", [x], [ca.jacobian(con.passive_force_length(x), x)])
dFT = ca.Function("dft", [x], [ca.jacobian(con.tendon_force_strain(x), x)])
Sf, Flen = 0.3, 1.8
c = 1 + 1 / Sf
vstar = 10 * (Flen - 1) * (0.95 * Flen - 1) / (c * Flen)


def f(F, v):
    return float(F(v))


def test_hand_values():
    assert f(FL, 1.0) == 1.0
    assert abs(f(FL, 1.3) - np.exp(-0.09 / 0.6)) < 1e-15
    assert abs(f(FPE, 1.0) - np.exp(-4)) < 1e-15             # no -1 terms: exp(-kPE) at lM = 1
    assert abs(f(FPE, 1.6) - 1.0) < 1e-14
    assert abs(f(FPE, 1.8) - (1 + 4 / 0.6 * 0.2)) < 1e-13
    assert f(FV, 0.0) == 1.0
    assert abs(f(FV, -0.5) - 0.5 / (1 + 0.5 / 0.3)) < 1e-15
    assert abs(f(FV, -1.0)) < 1e-15
    assert abs(f(FV, vstar) - 0.95 * Flen) < 1e-12
    assert f(FT, -0.01) == 0.0
    assert abs(f(FT, 0.033) - (1.712 / 0.033 * (0.033 - 0.609 * 0.033) + 0.33)) < 1e-12


@pytest.mark.parametrize("F, dF, x0", [(FV, dFV, -1.0), (FV, dFV, vstar), (FPE, dFPE, 1.6),
                                       (FT, dFT, 0.609 * 0.033)])
def test_continuous_and_c1_at_joins(F, dF, x0):
    h = 1e-9
    assert abs(f(F, x0 - h) - f(F, x0 + h)) < 1e-6
    # the tendon's rounded constants (0.609, 1.712) leave a 0.07% slope step; the others are exact
    assert abs(f(dF, x0 - h) - f(dF, x0 + h)) < 1e-3 * max(1, abs(f(dF, x0 + h)))


def test_force_velocity_kink_at_zero():
    h = 1e-8
    assert abs(f(FV, -h) - f(FV, h)) < 1e-6
    assert abs(f(dFV, -h) - c) < 1e-5
    assert abs(f(dFV, h) - 2 * c) < 1e-5


def test_tendon_toe_continuity_is_approximate_with_rounded_constants():
    """Rounded etoe/klin (spec) leave a tiny slope mismatch at the toe; value is continuous."""
    e = 0.609 * 0.033
    assert abs(f(FT, e - 1e-9) - f(FT, e + 1e-9)) < 1e-6


def test_force_velocity_inverse_is_exact():
    v = np.concatenate([np.linspace(-1.5, 1.5, 301), [vstar + 0.1, 2.0]])
    back = np.array([f(FVI, f(FV, vi)) for vi in v])
    np.testing.assert_allclose(back, v, atol=1e-12)


def _ref(reference_data, name):
    with open(reference_data / "opensim" / name) as fh:
        return json.load(fh)


def test_active_force_length_equals_opensim(reference_data):
    d = _ref(reference_data, "curves.json")["active_force_length"]
    ours = np.array([f(FL, v) for v in d["norm_fiber_length"]])
    np.testing.assert_allclose(ours, d["fL"], atol=1e-12)


def test_force_velocity_equals_opensim_at_full_activation(reference_data):
    """OpenSim scales velocity by (0.25 + 0.75 a): the two agree at a = 1 only (tests/data/README.md)."""
    rows = [r for r in _ref(reference_data, "curves.json")["force_velocity_forward"] if r["activation"] == 1.0]
    assert rows
    for r in rows:
        v = np.array(r["norm_fiber_velocity"])
        ok = (v >= -1) & (np.array(r["fv"]) < 0.95 * Flen)   # OpenSim extrapolates beyond 0.95 Flen
        ours = np.array([f(FV, vi) for vi in v[ok]])
        np.testing.assert_allclose(ours, np.array(r["fv"])[ok], atol=1e-9)


def test_tendon_matches_opensim_within_rounding(reference_data):
    """Spec rounds etoe/klin; OpenSim uses the exact constants: at most 6.6e-4 of Fiso apart."""
    d = _ref(reference_data, "curves.json")["tendon_force_strain"]
    ours = np.array([f(FT, e) for e in d["strain"]])
    assert np.max(np.abs(ours - np.array(d["fT"]))) < 7e-4


def test_rigid_tendon_kinematics_equal_opensim(reference_data):
    d = _ref(reference_data, "rigid_tendon_single_muscle.json")
    L0, Ls, a0 = 0.1, 0.2, 0.3
    LMT, VMT = ca.SX.sym("LMT"), ca.SX.sym("VMT")
    LM, alpha, VM = con.rigid_tendon_kinematics(LMT, VMT, L0, Ls, a0)
    F = ca.Function("rk", [LMT, VMT], [LM, alpha, VM])
    for r in d["rigid_tendon"]:
        lm, al, vm = (float(v) for v in F(r["mt_length"], r["mt_lengthening_speed"]))
        assert abs(lm - r["fiber_length"]) < 1e-9
        assert abs(al - r["pennation_angle"]) < 1e-9
        assert abs(vm - r["fiber_velocity"]) < 1e-9
        fl = f(FL, lm / L0)
        assert abs(fl - r["active_force_length_multiplier"]) < 1e-9
        if r["activation"] == 1.0 and -1 <= vm / (10 * L0) and r["force_velocity_multiplier"] < 0.95 * Flen:
            assert abs(f(FV, vm / (10 * L0)) - r["force_velocity_multiplier"]) < 1e-6


def test_slack_tendon_puts_fibre_at_its_height():
    LMT, VMT = ca.SX.sym("LMT"), ca.SX.sym("VMT")
    LM, alpha, VM = con.rigid_tendon_kinematics(LMT, VMT, 0.03, 0.41, 0.4363)
    F = ca.Function("rk", [LMT, VMT], [LM, alpha, VM])
    lm, al, vm = (float(v) for v in F(0.30, 0.2))
    h = 0.03 * np.sin(0.4363)
    assert abs(lm - h) < 1e-9 and vm == 0.0
    assert abs(np.cos(al) - 0.1) < 1e-9          # pennation capped at acos(0.1)


def test_compliant_equilibrium_equals_opensim(reference_data):
    """Static equilibrium fibre length with the compliant tendon vs OpenSim's (rounded-constant tendon)."""
    rows = _ref(reference_data, "rigid_tendon_single_muscle.json")["compliant_tendon_e0T_0.033"]
    curves = {"kPE": 4.0, "e0": 0.6, "gammaL": 0.6, "Sf": 0.3, "Flen": 1.8, "vmax": 10.0, "e0T": 0.033}
    LM, LMT, a = ca.SX.sym("LM"), ca.SX.sym("LMT"), ca.SX.sym("a")
    res = con.compliant_equilibrium_residual(LM, LMT, a, 0.1, 0.2, 0.3, 1000.0, curves)
    rf = ca.rootfinder("rf", "newton", ca.Function("g", [LM, ca.vertcat(LMT, a)], [res]))
    n = 0
    for r in rows:
        if abs(r["mt_lengthening_speed"]) > 0 or r["passive_fiber_force"] > 1e-6:
            continue
        lm = float(rf(r["fiber_length"] * 1.01, ca.vertcat(r["mt_length"], r["activation"])))
        # OpenSim's exact tendon constants differ from the spec's rounded ones by < 6.6e-4 Fiso,
        # which moves the fibre by well under 0.1 mm
        assert abs(lm - r["fiber_length"]) < 2e-4, (r["mt_length"], r["activation"], lm, r["fiber_length"])
        n += 1
    assert n >= 3


def test_compliant_velocity_reduces_to_rigid_as_tendon_stiffens():
    curves = {"kPE": 4.0, "e0": 0.6, "gammaL": 0.6, "Sf": 0.3, "Flen": 1.8, "vmax": 10.0, "e0T": 1e-6}
    L0, Ls, a0, Fiso, a = 0.1, 0.2, 0.3, 1000.0, 1.0
    LM = ca.SX.sym("LM")
    # choose LM, then the LMT at which the tendon force equals the rigid force at fibre velocity vM
    # (in the tendon's linear region: FT / Fiso > 0.33)
    vM = -0.1
    lm = 0.09
    alpha = np.arcsin(L0 * np.sin(a0) / lm)
    FM = Fiso * (a * float(FL(lm / L0)) * float(FV(vM)) + float(FPE(lm / L0)))
    ftarget = FM * np.cos(alpha) / Fiso
    # invert the linear tendon region for the strain
    etoe, klin = 0.609 * 1e-6, 1.712 / 1e-6
    assert ftarget > 0.33
    eps = (ftarget - 0.33) / klin + etoe
    LMT = lm * np.cos(alpha) + Ls * (1 + eps)
    v = con.compliant_fibre_velocity(LM, LMT, a, L0, Ls, a0, Fiso, curves)
    vm = float(ca.Function("v", [LM], [v])(lm))
    assert abs(vm - vM * 10 * L0) < 1e-6

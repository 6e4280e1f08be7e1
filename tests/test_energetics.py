"""Umberger energetics: hand values, non-negative heat, the OpenSim probe where it agrees."""

import json

import casadi as ca
import pytest

from nmsk_ocp.physics.energetics import muscle_mass, umberger_rates

S = [ca.SX.sym(n) for n in ("u", "a", "lM", "VM", "fL", "fV", "L0", "Fiso", "fFT", "zeta")]
RATES = ca.Function("u", S, list(umberger_rates(*S)))


def rates(**kw):
    args = [kw[s.name()] for s in S]
    return [float(v) for v in RATES(*args)]


BASE = dict(L0=0.1, Fiso=1000.0, fFT=0.5, zeta=1.5)


def test_isometric_by_hand():
    m = muscle_mass(0.1, 1000.0)
    hAM, hSL, W, E = rates(u=0.5, a=0.5, lM=1.0, VM=0.0, fL=1.0, fV=1.0, **BASE)
    assert abs(hAM - m * 0.5**0.6 * 1.5 * (128 * 0.5 + 25)) < 1e-12
    assert hSL == 0.0 and W == 0.0 and abs(E - hAM) < 1e-12


def test_shortening_by_hand():
    m = muscle_mass(0.1, 1000.0)
    VM, fL, fV = -0.3, 0.9, 0.4      # 3 L0/s shortening, at lM = 1.1 (> 1: fAM, fSL depend on fL)
    hAM, hSL, W, E = rates(u=0.8, a=0.6, lM=1.1, VM=VM, fL=fL, fV=fV, **BASE)
    vbar = VM / 0.1
    assert abs(hAM - m * 0.8**0.6 * 1.5 * (0.4 + 0.6 * fL) * 89) < 1e-12
    assert abs(hSL - m * 0.8**2 * 1.5 * fL * (-10 * vbar * 0.5 - 153 / 25 * vbar * 0.5)) < 1e-12
    assert abs(W - (-1000 * 0.6 * fL * fV * VM)) < 1e-12 and W > 0


def test_lengthening_by_hand():
    m = muscle_mass(0.1, 1000.0)
    hAM, hSL, W, E = rates(u=0.2, a=0.6, lM=0.9, VM=0.2, fL=0.98, fV=1.5, **BASE)
    xi = (0.2 + 0.6) / 2          # deactivating: xi = (u + a) / 2
    assert abs(hAM - m * xi**0.6 * 1.5 * 89) < 1e-12
    assert abs(hSL - m * xi * 1.5 * 40 * 2.0) < 1e-12
    assert W < 0 and abs(E - (hAM + hSL + W)) < 1e-12


def test_heat_never_negative(rng):
    for _ in range(2000):
        u, a = rng.uniform(0, 1, 2)
        r = rates(u=u, a=a, lM=rng.uniform(0.5, 1.6), VM=rng.uniform(-1.2, 0.5), fL=rng.uniform(0.1, 1),
                  fV=rng.uniform(0, 1.7), **BASE)
        assert r[0] >= 0 and r[1] >= 0


def test_against_opensim_umberger_probe(reference_data):
    """Vmax = 25 variant with fixed fibre types and clamps off: terms equal the spec's,
    except OpenSim caps slow-twitch shortening heat at 100 W/kg (below -10 L0/s; tests/data/README.md)."""
    with open(reference_data / "opensim" / "umberger_vmax25_const.json") as f:
        d = json.load(f)
    assert abs(muscle_mass(0.1, 1000.0) - d["muscle_mass_kg"]) < 1e-12
    n = 0
    for pt in d["points"]:
        if pt["fiber_velocity_Lopt_per_s"] < -10:
            continue
        fl = pt["active_force_length_multiplier"]
        a = pt["activation"]
        fv = pt["active_fiber_force"] / (1000 * a * fl)
        for zeta, tag in ((1.5, "S1.5"), (1.0, "S1.0")):
            hAM, hSL, W, E = rates(u=pt["excitation"], a=a, lM=pt["norm_fiber_length"], VM=pt["fiber_velocity"],
                                   fL=fl, fV=fv, L0=0.1, Fiso=1000.0, fFT=0.5, zeta=zeta)
            pw = pt["probe_W"]
            assert hAM == pytest.approx(pw[f"{tag}_const_AM"], rel=1e-9, abs=1e-9)
            assert hSL == pytest.approx(pw[f"{tag}_const_S"], rel=1e-9, abs=1e-9)
            assert W == pytest.approx(pw[f"{tag}_const_W"], rel=1e-9, abs=1e-9)
        n += 1
    assert n > 100

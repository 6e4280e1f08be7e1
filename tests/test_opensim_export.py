"""OpenSim export: the written model checked by OpenSim itself (in a subprocess: OpenSim and
CasADi cannot share a process), and the parts that need no OpenSim."""

import json
import os
from xml.dom import minidom

import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES
from nmsk_ocp.export import opensim as ox
from nmsk_ocp.export.opensim_check import opensim_available, run_check

DEMO = os.path.join(os.path.dirname(nm.__file__), "data", "demo")
OPENSIM = opensim_available()
needs_opensim = [pytest.mark.allowed_skip(reason="opensim extra not installed"),
                 pytest.mark.skipif(not OPENSIM, reason="opensim extra not installed (pip install nmsk_ocp[opensim])")]


def opensim_test(f):
    for mark in needs_opensim:
        f = mark(f)
    return f


@pytest.fixture(scope="module")
def gradient_model():
    return nm.build_model("consistent", height=1.75, mass=75.0, moment_arms="length_gradient")


@pytest.fixture(scope="module")
def trial():
    return nm.load_trial(os.path.join(DEMO, "S1", "S1_surge_chirp.csv.gz")).slice(0.0, 10.0)


@pytest.fixture(scope="module")
def exported(tmp_path_factory, gradient_model, trial):
    """subject.osim of both muscle classes, the Thelen one with the trial's motion and activations."""
    out = {}
    for mm in ox.MUSCLE_CLASSES:
        folder = tmp_path_factory.mktemp(mm)
        out[mm] = ox.export(gradient_model, str(folder), trial=trial if mm == "thelen2003" else None,
                            muscle_model=mm)
    return out


# ----------------------------------------------------------------------------- without OpenSim

def test_length_polynomial_in_radians_is_menegaldos_in_degrees(gradient_model, rng):
    """Each exported coefficient vector, evaluated in OpenSim's term order at q [rad], is the
    model's LMT at the same posture (the degree -> radian rewrite and the term order)."""
    f = gradient_model.geometry.functions["LMT"]
    for _ in range(20):
        q_deg = np.array([rng.uniform(*JOINT_RANGES_DEG[j]) for j in JOINTS])
        ours = np.array(f(q_deg)).ravel()
        for i, m in enumerate(MUSCLES):
            coords, dim, order, coef = ox.length_polynomial(m)
            x = np.radians([q_deg[JOINTS.index(c)] for c in coords])
            assert ox.evaluate_length_polynomial(coef, dim, order, x) == pytest.approx(ours[i], abs=1e-12)


def test_exponent_order_is_opensims():
    # MultivariatePolynomialFunction: ascending powers starting from the last variable
    assert ox._exponents(3, 3)[:11] == [(0, 0, 0), (0, 0, 1), (0, 0, 2), (0, 0, 3), (0, 1, 0), (0, 1, 1),
                                        (0, 1, 2), (0, 2, 0), (0, 2, 1), (0, 3, 0), (1, 0, 0)]
    assert len(ox._exponents(2, 3)) == 10


def test_model_file_carries_the_models_numbers(exported, gradient_model):
    doc = minidom.parse(exported["thelen2003"]["model"])
    bodies = {b.getAttribute("name"): b for b in doc.getElementsByTagName("Body")}
    assert list(bodies) == ["platform", "feet", "shank", "thigh", "hat"]
    seg = ox.model_numbers(gradient_model)["segments"]
    for s in ("shank", "thigh", "hat"):
        b = bodies[s]
        mass = float(b.getElementsByTagName("mass")[0].firstChild.data)
        com = [float(v) for v in b.getElementsByTagName("mass_center")[0].firstChild.data.split()]
        izz = float(b.getElementsByTagName("inertia")[0].firstChild.data.split()[2])
        assert mass == seg[s]["mass"] and com[1] == seg[s]["com"] and izz == seg[s]["inertia"]
    # the skeleton doubles shank and thigh (both legs lumped): 2 x 0.0465 x 75 kg
    assert seg["shank"]["mass"] == pytest.approx(2 * 0.0465 * 75.0)
    forces = {e.getAttribute("name"): e for e in doc.getElementsByTagName("Thelen2003Muscle")}
    assert list(forces) == list(MUSCLES)
    fiso = float(forces["VAS"].getElementsByTagName("max_isometric_force")[0].firstChild.data)
    assert fiso == pytest.approx(2 * gradient_model.values()["VAS.Fiso"])
    # the moment-arm option does not change the file: OpenSim's arms are -dL/dq of the length
    poly = nm.build_model("consistent", height=1.75, mass=75.0)
    assert ox.osim_text(poly) == ox.osim_text(gradient_model)


def test_export_cli_writes_the_files(tmp_path):
    from nmsk_ocp.cli import main
    trial = os.path.join(DEMO, "S1", "S1_squat.csv.gz")
    assert main(["export-opensim", os.path.join(DEMO, "S1", "S1_truth_model.yaml"), "--out", str(tmp_path),
                 "--trial", trial]) == 0
    assert sorted(os.listdir(tmp_path)) == ["activations.sto", "export.json", "motion.mot", "subject.osim"]
    info = json.loads((tmp_path / "export.json").read_text())
    assert info["coordinates"] == list(ox.COORDINATES)


# ----------------------------------------------------------------------------- OpenSim's answers

@opensim_test
@pytest.mark.parametrize("muscle_model", list(ox.MUSCLE_CLASSES))
def test_opensim_loads_the_model_without_warnings(exported, muscle_model):
    answer = run_check("load", exported[muscle_model]["model"])
    assert answer["error"] is None
    assert answer["warnings"] == [], "\n".join(answer["log"])
    assert answer["log"], "OpenSim's log was not captured"
    assert sorted(answer["coordinates"]) == sorted(ox.COORDINATES)
    assert answer["joints"] == ["platform", "feet", "ankle", "knee", "hip"]
    assert answer["muscles"] == list(MUSCLES)
    assert answer["total_mass"] == pytest.approx(0.971 * 75.0)


@opensim_test
@pytest.mark.parametrize("muscle_model", list(ox.MUSCLE_CLASSES))
def test_opensim_lengths_moment_arms_and_markers_are_ours(exported, gradient_model, tmp_path, rng, muscle_model):
    """At 20 random postures (and deck poses): OpenSim's path lengths are our LMT and its moment
    arms (-dL/dq) our length_gradient arms to 1e-6 m; the fitted moment-arm polynomials differ by
    about a centimetre at most; the markers sit where our points Function puts the joints."""
    n = 20
    Q = np.radians([rng.uniform(*JOINT_RANGES_DEG[j], n) for j in JOINTS])
    D = np.zeros((9, n))
    D[0], D[1], D[2] = rng.uniform(-0.3, 0.3, n), rng.uniform(-0.2, 0.2, n), rng.uniform(-0.3, 0.3, n)
    postures = [dict(zip(ox.COORDINATES, map(float, np.r_[Q[:, k], D[:3, k]]))) for k in range(n)]
    (tmp_path / "postures.json").write_text(json.dumps(postures))
    paths = exported[muscle_model]
    shift = json.loads(open(paths["manifest"]).read())["length_shift_m"]
    answer = run_check("geometry", paths["model"], tmp_path / "postures.json")
    LMT = gradient_model.evaluate("musculotendon", q=Q, qdot=0 * Q, a=np.zeros((7, n)))["LMT"]
    points = gradient_model.evaluate("points", q=Q, deck=D)
    r_gradient = gradient_model.geometry.functions["r_gradient"]
    r_fitted = nm.build_model("consistent").geometry.functions["r"]
    worst_fitted = 0.0
    for k, post in enumerate(answer["postures"]):
        lengths = np.array([post["lengths"][m] - shift.get(m, 0.0) for m in MUSCLES])
        np.testing.assert_allclose(lengths, LMT[:, k], atol=1e-6, rtol=0)
        arms = np.array([[post["moment_arms"][m][j] for j in JOINTS] for m in MUSCLES])
        np.testing.assert_allclose(arms, np.array(r_gradient(np.degrees(Q[:, k]))), atol=1e-6, rtol=0)
        worst_fitted = max(worst_fitted, np.abs(arms - np.array(r_fitted(np.degrees(Q[:, k])))).max())
        # no muscle acts on the deck's coordinates
        assert all(post["moment_arms"][m][c] == 0.0 for m in MUSCLES for c in ox.DECK[:3])
        for j in ("knee", "hip", "head"):
            np.testing.assert_allclose(post["markers"][j][:2], points[j][:, k], atol=1e-9)
        np.testing.assert_allclose(post["markers"]["ankle"][:2], D[:2, k], atol=1e-9)
    assert 1e-3 < worst_fitted < 0.012


@opensim_test
def test_opensim_inverse_dynamics_matches_ours(exported, gradient_model, trial):
    """OpenSim's InverseDynamicsTool on the exported motion (deck motion included in the .mot)
    gives our inverse_dynamics joint moments (both legs lumped on both sides) to 0.5 N m RMS."""
    from nmsk_ocp.signals.processing import kinematics
    paths = exported["thelen2003"]
    answer = run_check("inverse-dynamics", paths["model"], paths["motion"])
    kin = kinematics(trial, cutoff_hz=6.0)
    tau = gradient_model.evaluate("inverse_dynamics", q=kin.q, qdot=kin.qdot, qddot=kin.qddot, deck=kin.deck)["tau"]
    np.testing.assert_allclose(answer["time"], trial.time, atol=1e-9)
    for i, j in enumerate(JOINTS):
        theirs = np.array(answer["columns"][f"{j}_moment"])
        rms = float(np.sqrt(np.mean((theirs - tau[i]) ** 2)))
        assert rms < 0.5, f"{j}: RMS difference {rms:.3f} N m"
        assert np.sqrt(np.mean(tau[i] ** 2)) > 5.0      # a real load, not two zeros


@opensim_test
def test_motion_and_activations_open_as_time_series_tables(exported, gradient_model, trial, tmp_path):
    paths = exported["thelen2003"]
    mot = run_check("table", paths["motion"])
    assert mot["labels"] == list(ox.COORDINATES)
    assert mot["metadata"]["inDegrees"] == "yes" and mot["rows"] == trial.n_samples
    sto = run_check("table", paths["activations"])
    assert sto["labels"] == [f"/forceset/{m}/activation" for m in MUSCLES]
    # an optimal-control result exports the same way (here a made-up one: no solve needed)
    from nmsk_ocp.ocp.result import Result
    t = np.linspace(0.0, 1.0, 21)
    traj = {j: np.radians(v) + 0 * t for j, v in zip(JOINTS, (20.0, -40.0, 30.0))}
    traj.update({c: 0.01 * np.sin(t) for c in ox.DECK[:3]})
    traj.update({f"activation_{m}": 0.1 + 0 * t for m in MUSCLES})
    out = ox.export(gradient_model, str(tmp_path / "ocp"), result=Result(t, traj, {}))
    table = run_check("table", out["motion"])
    assert table["labels"] == list(ox.COORDINATES) and table["rows"] == 21
    knee = np.loadtxt(out["motion"], skiprows=7)[:, 2]
    np.testing.assert_allclose(knee, -40.0)

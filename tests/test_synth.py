"""The synthetic data generator: its trials, re-solved by inverse dynamics and the truth model,
give back their torques; truth-side effects; reproducibility; the CLI."""

import json

import numpy as np
import pytest
import yaml

import nmsk_ocp as nm
from nmsk_ocp.estimation.calibration import prepare_trial, rmse_table, trial_series
from nmsk_ocp.model.subject import Subject
from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, static_optimization, truth_model

S = Subject(name="T", sex="F", height=1.65, mass=60.0)
CLEAN = NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0)


@pytest.mark.parametrize("effects", [{}, {"tendon_compliance": {}}, {"activation_dynamics": {}}])
def test_noise_free_trial_resolved_by_truth_model_gives_its_torques(effects):
    truth = truth_model(S, "consistent", effects=effects, fiso_scale={"VAS": 1.2, "SOL": 0.9})
    trial, rec = generate_trial(truth, TrialSpec("sq", "squat", duration=5.0), noise=CLEAN, seed=5)
    ct = prepare_trial(trial, truth)
    rms = trial_series(truth, ct)["tau_target"]
    err = rmse_table(truth, [ct])["sq"]
    # torques of tens of N m come back to within a few percent (the residual is the
    # kinematics pipeline's filtering plus the generator's inversion error)
    for j, v in err.items():
        assert v < 0.03 * np.sqrt(np.mean(rms[["ankle", "knee", "hip"].index(j)] ** 2)) + 0.3, (j, v)
    assert rec["static_optimization_max_slack_Nm"] < 0.1


def test_added_noise_is_what_separates_model_and_data():
    truth = truth_model(S, "consistent")
    spec = TrialSpec("sw", "sway", duration=8.0, deck={"profile": "surge_chirp"}, deck_start=60.0)
    clean, _ = generate_trial(truth, spec, noise=CLEAN, seed=2)
    noisy, _ = generate_trial(truth, spec, noise=NoiseSpec(emg=0.05, angle_deg=0.02), seed=2)
    e_clean = rmse_table(truth, [prepare_trial(clean, truth)])["sw"]
    e_noisy = rmse_table(truth, [prepare_trial(noisy, truth)])["sw"]
    # the truth model fits clean data almost exactly; noise raises the error, by an amount
    # of the size inverse dynamics amplifies 0.02 deg of angle noise to (docs/model.md section 7)
    for j in e_clean:
        assert e_clean[j] < 1.0
        assert e_noisy[j] > 2 * e_clean[j]
        assert e_noisy[j] < 15.0


def test_static_optimization_reproduces_torques_with_floor():
    model = nm.build_model("consistent", S)
    q = np.tile(np.radians([[20.0], [-40.0], [30.0]]), (1, 20))
    q[1] += np.linspace(0, 0.2, 20)
    qd = np.zeros_like(q)
    tau = model.evaluate("inverse_dynamics", q=q, qdot=qd, qddot=qd, deck=np.zeros((9, 20)))["tau"]
    a, slack = static_optimization(model, q, qd, floor=0.03)(tau)
    assert a.min() >= 0.03 - 1e-7 and a.max() <= 1 + 1e-7
    back = model.evaluate("joint_torques", q=q, qdot=qd, a=a)["tau"]
    np.testing.assert_allclose(back, tau, atol=1e-3)
    assert np.abs(slack).max() < 1e-3


def test_seeded_and_recorded(tmp_path):
    from nmsk_ocp.synth.generator import synthesize
    cfg = {"out": str(tmp_path / "d"), "seed": 11, "subjects": [
        {"subject": "S3", "fiso_scale": "random", "effects": {"activation_dynamics": {}}}],
        "trials": [{"name": "squat", "kind": "squat", "duration": 3.0}]}
    synthesize(cfg, progress=lambda *a: None)
    a = (tmp_path / "d" / "S3" / "S3_squat.csv.gz").read_bytes()
    rec = json.loads((tmp_path / "d" / "S3" / "S3_squat.truth.json").read_text())
    synthesize({**cfg, "out": str(tmp_path / "e")}, progress=lambda *a: None)
    b = (tmp_path / "e" / "S3" / "S3_squat.csv.gz").read_bytes()
    import gzip
    assert gzip.decompress(a) == gzip.decompress(b)
    assert "activation_dynamics" in rec["truth_effects"]
    assert set(rec["fiso_scale"]) == set(nm.MUSCLES) and all(0.75 <= v <= 1.25 for v in rec["fiso_scale"].values())
    truth = nm.load_parameters(str(tmp_path / "d" / "S3" / "S3_truth_model.yaml"))
    assert "activation_dynamics" in truth.effects
    assert abs(truth["VAS.Fiso"] - 4530.0 * rec["fiso_scale"]["VAS"]) < 1e-6


def test_cli_synth_and_bad_trajectory_error(tmp_path):
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.cli import main
    cfg = {"out": "o", "subjects": ["S1"], "trials": [{"name": "sq", "kind": "squat", "duration": 2.0}]}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert main(["synth", str(path)]) == 0
    nm.load_trial(str(tmp_path / "o" / "S1" / "S1_sq.csv.gz"))
    truth = truth_model(S, "consistent")
    with pytest.raises(DataError, match="ankle trajectory .* leaves the geometry.s range"):
        generate_trial(truth, TrialSpec("deep", "squat", depth_deg=-118.0), seed=0)

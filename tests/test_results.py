"""One result protocol for every command (nmsk_ocp.base.result): each command's result, from a
small real run through ``run_job``, follows it; saved and loaded back it gives the same summary
and tables; its status says what happened; and a run that failed says so (``success`` False).

The runs are small: a 2 s synthetic squat and sway (synth, then calibrated, and diagnosed with
one candidate), the bracing strategies on 6 intervals of 0.6 s (one stopped after 2
iterations), a 6 s synthetic lab recording, a one-second identification on 8 intervals and a
study of two calibration cases (one of them without its data).
"""

from __future__ import annotations

import gzip
import json
import os

import numpy as np
import pytest
import yaml

from nmsk_ocp.base.errors import SolverError
from nmsk_ocp.base.jsonio import jsonable
from nmsk_ocp.base.result import Summary, follows_protocol

ROOT = os.path.join(os.path.dirname(__file__), "..")
CONFIGS = os.path.join(ROOT, "configs")


def assert_round_trip(result, loaded):
    """``loaded`` (read back from ``result``'s files) has its summary, text and tables."""
    assert follows_protocol(loaded) == []
    assert isinstance(loaded.summary, Summary) and dict(loaded.summary) == json.loads(json.dumps(result.summary))
    assert loaded.summary() == result.summary()
    assert loaded.tables == result.tables and result.tables
    for name in result.tables:
        assert loaded.table(name) == result.table(name), name
    assert (loaded.success, loaded.status) == (result.success, result.status)


def write_yaml(path, document) -> str:
    with open(path, "w") as f:
        yaml.safe_dump(document, f, sort_keys=False)
    return str(path)


# ---------------------------------------------------------------------------- synth, then calibrate


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """``nmsk synth`` through run_job: one subject, a 2 s squat and a 2 s sway on a surge chirp."""
    from nmsk_ocp.jobs import load_job_config, run_job
    folder = tmp_path_factory.mktemp("synth")
    trials = [{"name": "squat", "kind": "squat", "duration": 2.0},
              {"name": "sway", "kind": "sway", "duration": 2.0, "deck": {"profile": "surge_chirp"}}]
    path = write_yaml(folder / "synth.yaml", {"out": "data", "seed": 3, "subjects": [{"subject": "S1"}],
                                              "trials": trials})
    return folder, run_job("synth", load_job_config("synth", path), progress=False)


def test_synth_result(synthetic, tmp_path):
    from nmsk_ocp.synth.result import SynthResult
    folder, res = synthetic
    assert type(res) is SynthResult and follows_protocol(res) == []
    assert res.success and res.status == "wrote 2 trials for 1 subject"
    assert res["subjects"]["S1"]["trials"] == [r["path"] for r in res.table("trials")]
    assert [r["trial"] for r in res.table("trials")] == ["S1_squat", "S1_sway"]
    assert all(os.path.exists(r["path"]) for r in res.table("trials"))
    assert res.table("subjects")[0]["fiso_scale_SOL"] == 1.0
    # the file the job wrote, unchanged, reads back as the same result; so does a saved copy
    on_disk = json.loads((folder / "data" / "synth_summary.json").read_text())
    assert set(on_disk) == {"out", "subjects"} and on_disk == dict(res.summary)
    assert_round_trip(res, SynthResult.load(folder / "data"))
    res.save(tmp_path)
    assert_round_trip(res, SynthResult.load(tmp_path))


def test_a_diagnosis_through_run_job(synthetic):
    from nmsk_ocp.diagnosis.result import DiagnosisResult
    from nmsk_ocp.jobs import load_job_config, run_job
    folder, data = synthetic
    squat, sway = (r["path"] for r in data.table("trials"))
    path = write_yaml(folder / "diagnose.yaml", {
        "subject": "data/S1/S1.yaml", "model": "consistent", "calibration": [squat], "validation": [sway],
        "candidates": {"effects": ["joint_damping"], "parameters": "none"}, "workers": 1, "out": "diagnosis"})
    res = run_job("diagnose", load_job_config("diagnose", path), progress=False)
    # the data hold no hidden effect: the one candidate does not explain anything
    assert type(res) is DiagnosisResult and follows_protocol(res) == [] and res.success
    assert res.status == "verdict: none" and [r["effect"] for r in res.table("ranking")] == ["joint_damping"]
    assert_round_trip(res, DiagnosisResult.load(folder / "diagnosis"))


def calibrate_config(synthetic, out, **changes):
    folder, res = synthetic
    return {"subject": str(folder / "data" / "S1" / "S1.yaml"), "model": "consistent",
            "trials": [res.table("trials")[0]["path"]], "out": str(out),
            "calibrate": [{"parameter": "Fiso", "muscles": ["VAS", "SOL"], "bounds": [0.5, 1.5]},
                          {"parameter": "delay", "per_muscle": False, "bounds": [0.0, 0.15]}], **changes}


@pytest.fixture(scope="module")
def calibration(synthetic, tmp_path_factory):
    """``nmsk calibrate`` through run_job: two Fiso scales and the shared electromechanical delay."""
    from nmsk_ocp.jobs import load_job_config, run_job
    folder = tmp_path_factory.mktemp("calibrate")
    path = write_yaml(folder / "calibrate.yaml", calibrate_config(synthetic, folder / "out"))
    return folder / "out", run_job("calibrate", load_job_config("calibrate", path), progress=False)


def test_calibration_result_is_driven_by_its_free_parameters(calibration, tmp_path):
    from nmsk_ocp.estimation.calibration import CalibrationResult
    out, res = calibration
    assert type(res) is CalibrationResult and follows_protocol(res) == []
    assert res.success and res.status == "Solve_Succeeded"
    rows = {r["name"]: r for r in res.table("parameters")}
    assert list(rows) == ["VAS.Fiso", "SOL.Fiso", "delay"]
    delay = rows["delay"]
    assert delay["kind"] == "value" and delay["unit"] == "s" and len(delay["targets"]) == 7
    assert delay["calibrated"] == pytest.approx(res.x["delay"]) and delay["calibrated_value"] == delay["calibrated"]
    assert (delay["lower"], delay["upper"], delay["at_bound"]) == (0.0, 0.15, False)
    assert delay["standard_error"] == pytest.approx(res.standard_error["delay"]) and delay["standard_error"] > 0
    sol = rows["SOL.Fiso"]
    assert sol["kind"] == "scale" and sol["nominal"] == 1.0 and sol["unit"] == "N"
    assert sol["calibrated_value"] == pytest.approx(sol["calibrated"] * sol["nominal_value"])
    assert sol["calibrated"] == pytest.approx(res.scale["SOL"])
    assert "delay" in res.summary() and "Table 4.1" in res.summary()
    # summary.json as the job wrote it is the summary, its keys of before kept
    written = json.loads((out / "summary.json").read_text())
    assert written == json.loads(json.dumps(dict(res.summary)))
    assert {"status", "scale", "fiso", "fiso_nominal", "rmse", "rmse_nominal", "rmse_per_kg", "at_bounds",
            "not_identifiable", "standard_error", "model", "history", "cutoff_hz", "priors",
            "total_time_s"} <= set(written)
    rmse = res.table("rmse")
    assert [(r["trial"], r["joint"]) for r in rmse] == [("S1_squat", j) for j in ("ankle", "knee", "hip")]
    # the least squares lower the pooled squared error (a single joint may give a little back)
    assert sum(r["rmse_calibrated_Nm"] ** 2 for r in rmse) <= sum(r["rmse_nominal_Nm"] ** 2 for r in rmse)
    # read back from the job's folder, and saved elsewhere and read back: same summary, tables, model
    assert_round_trip(res, CalibrationResult.load(out))
    res.save(tmp_path)
    again = CalibrationResult.load(tmp_path)
    assert_round_trip(res, again)
    assert (tmp_path / "model_calibrated.yaml").read_text() == (out / "model_calibrated.yaml").read_text()
    back = again.calibrated_model()
    assert back.values()["SOL.Fiso"] == pytest.approx(sol["calibrated_value"], rel=1e-9)
    assert back.values()["TA.delay"] == pytest.approx(delay["calibrated_value"], rel=1e-9)
    # a summary.json written before free_parameters still gives each parameter's name, value and error
    written.pop("free_parameters")
    (tmp_path / "before").mkdir()
    (tmp_path / "before" / "summary.json").write_text(json.dumps(written))
    columns = ("name", "calibrated", "standard_error", "at_bound", "identifiable")
    assert [tuple(r[c] for c in columns) for r in CalibrationResult.load(tmp_path / "before").table("parameters")] \
        == [tuple(r[c] for c in columns) for r in res.table("parameters")]


def test_a_calibration_stopped_early_is_not_a_success(synthetic, tmp_path):
    from nmsk_ocp.estimation.calibration import CalibrationResult
    from nmsk_ocp.estimation.calibration_job import normalize_config, run_calibration
    cfg = normalize_config(calibrate_config(synthetic, tmp_path, solver={"max_iter": 1}), str(tmp_path), "test")
    with pytest.raises(SolverError, match="did not converge") as caught:
        run_calibration(cfg, progress=False, show_summary=False)
    res = caught.value.result
    assert not res.success and res.status == "Maximum_Iterations_Exceeded" and follows_protocol(res) == []
    assert_round_trip(res, CalibrationResult.load(tmp_path))


# ---------------------------------------------------------------------------- optimal control


@pytest.fixture(scope="module")
def strategies(tmp_path_factory):
    """``nmsk ocp`` through run_job: two bracing strategies; min_effort stopped after 2 iterations,
    so the run fails."""
    from nmsk_ocp.jobs import load_job_config, run_job
    cfg = yaml.safe_load(open(os.path.join(CONFIGS, "bracing_surge.yaml")))
    cfg.update(horizon=0.6, transcription={"scheme": "hermite-simpson", "n_intervals": 6},
               deck={"profile": "chirp", "axis": "surge", "amplitude": 0.02, "f0": 1.0, "kf": 0.0, "duration": 0.6})
    cfg["strategies"] = {k: cfg["strategies"][k] for k in ("min_effort", "head_stability")}
    cfg["strategies"]["min_effort"]["solver"] = {"max_iter": 2}
    out = tmp_path_factory.mktemp("ocp")
    path = write_yaml(out / "bracing.yaml", cfg)
    with pytest.raises(SolverError, match="1 of 2 solve") as caught:
        run_job("ocp", load_job_config("ocp", path), progress=False, out_dir=str(out), plots=False, workers=1)
    return out, caught.value.result


def test_an_ocp_result_follows_the_protocol(strategies, tmp_path):
    from nmsk_ocp.ocp.result import Result
    _, run = strategies
    good, stopped = run["head_stability"], run["min_effort"]
    for res in (good, stopped):
        assert follows_protocol(res) == [] and res.tables == ("trajectories", "metrics")
    assert good.success and good.status.startswith("Solve")
    assert not stopped.success and stopped.status == "Maximum_Iterations_Exceeded"
    assert stopped.summary().startswith("Maximum_Iterations_Exceeded in 2 iterations")
    rows = good.table("trajectories")
    assert len(rows) == good.time.size and rows[3]["time"] == good.time[3]
    assert rows[3]["knee"] == pytest.approx(np.degrees(good.trajectory("knee")[3]))
    metrics = {(r["metric"], r["of"]): r["value"] for r in good.table("metrics")}
    assert metrics[("energy_J", "")] == pytest.approx(good.metrics()["energy_J"])
    assert metrics[("peak_muscle_force_N", "SOL")] == pytest.approx(good.metrics()["peak_muscle_force_N"]["SOL"])
    good.save(str(tmp_path), plot=False)
    back = Result.load(str(tmp_path))
    # summary.json writes an unbounded bound as +-1e308 (docs/data-formats.md)
    assert follows_protocol(back) == [] and dict(back.summary) == jsonable(good.summary, infinity=1e308)
    assert back.summary() == good.summary() and back.table("metrics") == good.table("metrics")
    # the CSV holds every float exactly; the angles pass through degrees and back
    for a, b in zip(back.table("trajectories"), rows):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_a_strategy_run_follows_the_protocol(strategies, tmp_path):
    from nmsk_ocp.ocp.strategies import StrategyRun
    out, run = strategies
    assert type(run) is StrategyRun and follows_protocol(run) == [] and list(run) == ["min_effort", "head_stability"]
    assert not run.success
    assert run.status == "1 of 2 solve(s) did not converge: min_effort (Maximum_Iterations_Exceeded)"
    assert dict(run.summary) == json.loads((out / "comparison.json").read_text())
    table = run.table("comparison")
    assert [r["strategy"] for r in table] == ["min_effort", "head_stability"]
    assert table[1]["energy_J"] == pytest.approx(run["head_stability"].metrics()["energy_J"])
    assert table[0]["status"] == "Maximum_Iterations_Exceeded" and "min_effort" in run.summary()
    assert_round_trip(run, StrategyRun.load(out))
    run.save(str(tmp_path / "copy"))
    assert_round_trip(run, StrategyRun.load(tmp_path / "copy"))
    # a config without strategies: its one result is the folder itself
    single = StrategyRun({"hold": run["head_stability"]}, single=True)
    single.save(str(tmp_path / "single"))
    assert not (tmp_path / "single" / "comparison.json").exists()
    back = StrategyRun.load(tmp_path / "single")
    assert back.success and back.status == run["head_stability"].status and back.table("comparison")[0]["strategy"]


# ---------------------------------------------------------------------------- import, identify, study


def test_an_import_result_follows_the_protocol(model, tmp_path):
    from nmsk_ocp.jobs import load_job_config, run_job
    from nmsk_ocp.recording.pipeline import ImportResult
    from nmsk_ocp.synth import lab_demo as demo
    s = demo.analytic_session(6.0, seed=1, deck_phase=0.0)
    lab = str(tmp_path / "lab.c3d")
    truth = demo.write_lab_recording(lab, s["time"], s["angles_deg"], s["deck"], s["envelopes"], model, seed=1)
    tm, e = demo.mvc_envelopes()
    mvc = str(tmp_path / "mvc.c3d")
    demo.write_lab_recording(mvc, tm, np.tile([[5.0], [-10.0], [10.0]], (1, tm.size)), np.zeros((3, tm.size)), e,
                             model, gains_v=truth["gains_v"], dead_channels=(), markers=False, seed=101)
    cmap = tmp_path / "map.yaml"
    cmap.write_text(demo.channel_map_text())
    path = write_yaml(tmp_path / "import.yaml", {"c3d": lab, "mvc": [mvc], "map": str(cmap), "out": "out/lab.csv.gz",
                                                 "emg": {"notch_hz": 50, "mvc_window_s": 4.0}, "figures": False})
    res = run_job("import", load_job_config("import", path), progress=False)
    assert type(res) is ImportResult and follows_protocol(res) == [] and res.success
    assert res.status == f"imported lab: {res.trial.n_samples} samples at 100 Hz"
    channels = {r["label"]: r for r in res.table("channels")}
    assert set(channels) == set(res.quality) and channels["Soleus.EMG7"]["mains"] is True   # the 50 Hz hum
    assert {r["muscle"] for r in res.table("mvc_peaks")} == set(res.mvc_peaks)
    assert [r["stage"] for r in res.table("stages")] == list(res.seconds)
    path = res.save(tmp_path / "saved")
    assert path.endswith("lab.import_result.json")
    back = ImportResult.load(tmp_path / "saved")
    assert_round_trip(res, back)
    np.testing.assert_allclose(back.trial.time, res.trial.time)


def test_an_identification_follows_the_protocol(model, tmp_path):
    from nmsk_ocp.deck.motion import DeckMotion
    from nmsk_ocp.jobs import load_job_config, run_job
    from nmsk_ocp.ocp import goals
    from nmsk_ocp.ocp.inverse.data import simulate_measurement
    from nmsk_ocp.ocp.inverse.identify import Identification
    from nmsk_ocp.trials.trial import save_trial
    deck = DeckMotion.chirp("surge", 0.042, f0=0.6, kf=0.3, duration=1.0)
    trial, _ = simulate_measurement(model, deck, [goals.Effort(exponent=2), goals.PostureTracking(weight=10.0)],
                                    1.0, 8)
    save_trial(trial, tmp_path / "trial.csv")
    cfg = {"name": "identify_test", "trial": str(tmp_path / "trial.csv"), "transcription": {"n_intervals": 8},
           "model": {"parameters": "consistent", "height": 1.75, "mass": 75.0},
           "goals": [{"type": "effort", "exponent": 2}, {"type": "posture_tracking", "label": "posture"}],
           "bounds": {"knee": {"path_deg": [-90, -5]}}}
    found = run_job("identify-strategy", load_job_config("identify-strategy", write_yaml(tmp_path / "id.yaml", cfg)),
                    progress=False, out_dir=str(tmp_path / "out"), plots=False)
    assert type(found) is Identification and follows_protocol(found) == [] and found.success
    weights = {r["goal"]: r for r in found.table("weights")}
    assert weights["effort"]["weight"] == pytest.approx(found.weights["effort"]) and weights["effort"]["determined"]
    assert found.status.startswith(f"effort {found.weights['effort']:.3f}, posture") and "Solve" in found.status
    assert {r["goal"] for r in found.table("pure")} == {"effort", "posture"}
    assert dict(found.summary) == json.loads((tmp_path / "out" / "strategy.json").read_text())
    assert_round_trip(found, Identification.load(tmp_path / "out"))
    found.save(tmp_path / "copy")
    assert_round_trip(found, Identification.load(tmp_path / "copy"))


def slice_trial(subject, trial, folder, n=300):
    """The first ``n`` samples of a demo trial, as ``folder/<subject>_<trial>.csv.gz``."""
    demo = os.path.join(ROOT, "nmsk_ocp", "data", "demo")
    with gzip.open(os.path.join(demo, subject, f"{subject}_{trial}.csv.gz"), "rt") as f:
        lines = [next(f) for _ in range(n + 1)]
    os.makedirs(folder, exist_ok=True)
    with gzip.open(os.path.join(folder, f"{subject}_{trial}.csv.gz"), "wt") as f:
        f.writelines(lines)


def test_a_study_run_follows_the_protocol(tmp_path):
    from nmsk_ocp.jobs import load_job_config, run_job
    from nmsk_ocp.study.scheduling import StudyRun
    slice_trial("S1", "squat", tmp_path / "data")
    demo = os.path.join(ROOT, "nmsk_ocp", "data", "demo")
    path = write_yaml(tmp_path / "study.yaml", {
        "command": "calibrate", "out": "out",
        "base": {"model": "consistent", "calibrate": [{"parameter": "Fiso", "muscles": ["SOL"], "bounds": [0.5, 1.5]}],
                 "solver": {"max_iter": 30}},
        "sweep": {"subject": ["S1", "S2"]},           # S2's data is not there: its case fails
        "set": {"subject": demo + "/{subject}/{subject}.yaml", "trials": ["data/{subject}_squat.csv.gz"]}})
    run = run_job("study", load_job_config("study", path), progress=False, sequential=True)
    assert type(run) is StudyRun and follows_protocol(run) == [] and not run.success
    assert run.status == "1 of 2 cases failed" and run.failed == ["S2"]
    assert [(r["case"], r["outcome"]) for r in run.table("cases")] == [("S1", "done"), ("S2", "failed")]
    assert "failed: S2" in run.summary() and run.summary["counts"] == {"done": 1, "failed": 1, "pending": 0}
    run.save(tmp_path / "saved")
    assert_round_trip(run, StudyRun.load(tmp_path / "saved"))
    # the study folder's own table reads back as the same cases and status
    table = StudyRun.load(tmp_path / "out")
    assert follows_protocol(table) == [] and table.table("cases") == run.table("cases")
    assert (table.success, table.status, table.failed) == (run.success, run.status, run.failed)

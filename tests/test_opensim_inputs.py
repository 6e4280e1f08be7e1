"""OpenSim's outputs in: IK, ID and EMG-envelope files through ``nmsk import``, with a map, and
what is wrong with the input said (OpenSim's own example files, tests/data/opensim)."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.recording import import_opensim, import_recording
from nmsk_ocp.recording.opensim_map import opensim_map_from_dict
from nmsk_ocp.trials.storage import read_storage, write_storage
from nmsk_ocp.trials.trial import load_trial

DATA = Path(__file__).parent / "data" / "opensim"

MOCO_EMG = {"GLU": "gluteus", "RF": "rectus_femoris", "VAS": "vastus", "BF": ["hamstrings", "biceps_femoris"],
            "TA": "tibialis_anterior", "GAS": "gastrocnemius", "SOL": "soleus"}
#: gait2354 and gait10dof18musc: knee_angle_r negative in flexion, as the model's knee.
GAIT2354_MAP = {"coordinates": {"ankle": "ankle_angle_r", "knee": "knee_angle_r", "hip": "hip_flexion_r"},
                "moments": {"ankle": "ankle_angle_r_moment", "knee": "knee_angle_r_moment",
                            "hip": "hip_flexion_r_moment"},
                "legs": 1, "emg": {m: f"emg_{m}" for m in MUSCLES}}


def write_map(folder, d):
    path = folder / "map.yaml"
    path.write_text(yaml.safe_dump(d))
    return str(path)


def envelopes(t, peak=0.8):
    """Smooth MVC-normalised bursts that fall to zero, one channel per muscle."""
    return {f"emg_{m}": peak * np.clip(np.sin(2 * np.pi * (0.7 + 0.1 * k) * t + k), 0, None) ** 2
            for k, m in enumerate(MUSCLES)}


def test_moco_walk_imports_with_a_rajagopal_knee(tmp_path):
    """The Moco example's IK (OpenSim 4 Storage, Rajagopal knee positive in flexion) and its
    peak-normalised envelopes (OpenSim 4.3 table) import without conversion; both faults are said."""
    cfg = {"opensim_ik": str(DATA / "moco_coordinates.mot"), "opensim_emg": str(DATA / "moco_emg.sto"),
           "map": {"coordinates": {"ankle": "ankle_angle_r", "knee": "-knee_angle_r", "hip": "hip_flexion_r"},
                   "emg": MOCO_EMG},
           "window_s": [0.97, 1.85], "out": str(tmp_path / "walk.csv.gz")}
    res = import_opensim(cfg, progress=None)
    trial = load_trial(res.trial_path)
    assert trial.n_samples == 89 and trial.rate == pytest.approx(100.0)
    _, labels, data = read_storage(DATA / "moco_coordinates.mot")
    rows = (data[:, 0] >= 0.9699) & (data[:, 0] <= 1.8501)
    np.testing.assert_allclose(trial.angles_deg[JOINTS.index("knee")], -data[rows, labels.index("knee_angle_r")])
    np.testing.assert_allclose(trial.angles_deg[JOINTS.index("hip")], data[rows, labels.index("hip_flexion_r")])
    assert trial.torque is None
    # BF is the mean of two channels; at the EMG file's own sample times the value is exact.
    _, el, ed = read_storage(DATA / "moco_emg.sto")
    k = int(np.flatnonzero(np.isclose(ed[:, 0], 1.28))[0])
    i = int(np.flatnonzero(np.isclose(trial.time, 1.28))[0])
    bf = 0.5 * (ed[k, el.index("hamstrings")] + ed[k, el.index("biceps_femoris")])
    assert trial.emg[MUSCLES.index("BF"), i] == pytest.approx(bf, rel=1e-9)
    assert len(res.warnings) == 2
    assert "peak-normalised" in res.warnings[0] and "emg_scale" in res.warnings[0]
    assert "'rectus_femoris' never falls near zero" in res.warnings[1]
    report = Path(res.report_path).read_text()
    assert "peak-normalised" in report and "| knee | -knee_angle_r |" in report


def test_range_error_names_column_row_and_the_window_to_use(tmp_path):
    """A knee of the wrong sign (up to 70 deg past the range) is refused with its fix; a hip up to
    6.7 deg past it, within the span where the extended muscle paths are trusted, is imported with
    a warning of how much of the walk is there and the window that keeps to the fitted range."""
    cfg = {"opensim_ik": str(DATA / "moco_coordinates.mot"), "opensim_emg": str(DATA / "moco_emg.sto"),
           "map": {"coordinates": {"ankle": "ankle_angle_r", "knee": "knee_angle_r", "hip": "hip_flexion_r"},
                   "emg": MOCO_EMG}, "out": str(tmp_path / "walk.csv.gz")}
    with pytest.raises(DataError) as e:
        import_opensim(cfg, progress=None)
    msg = str(e.value)
    # the knee sign left as it is: positive in flexion, outside [-120, 0]; the fix is named.
    assert "moco_coordinates.mot: column 'knee_angle_r'" in msg and "data row" in msg
    assert "knee: -knee_angle_r" in msg
    assert "more than 10 deg outside the model's range [-120, 0] deg" in msg
    cfg["map"]["coordinates"]["knee"] = "-knee_angle_r"
    res = import_opensim(cfg, progress=None)
    hip = [w for w in res.warnings if "hip outside the geometry's fitted range" in w]
    assert len(hip) == 1 and "24.6 % of the samples" in hip[0] and "--window 0.970 1.850" in hip[0], res.warnings
    trial = load_trial(res.trial_path)
    assert trial.n_samples == 118 and trial.angles_deg[JOINTS.index("hip")].min() == pytest.approx(-16.67, abs=0.01)


def test_gait2354_ik_and_id_give_measured_torques(tmp_path):
    """gait2354's IK and ID files (OpenSim 3 Storage, ID times 0.24 us off the IK's): the trial's
    torques are the right leg's moments times the model's legs (2) over the map's (1)."""
    _, il, ik = read_storage(DATA / "gait2354_subject01_walk1_ik.mot")
    t = np.arange(0.4, 1.6 + 1e-9, 0.001)
    emg = tmp_path / "emg.sto"
    write_storage(emg, t, envelopes(t), in_degrees=False, name="envelopes")
    cfg = {"opensim_ik": str(DATA / "gait2354_subject01_walk1_ik.mot"),
           "opensim_id": str(DATA / "gait2354_inverse_dynamics.sto"), "opensim_emg": str(emg),
           "map": write_map(tmp_path, GAIT2354_MAP), "window_s": [0.61, 1.07], "out": str(tmp_path / "walk.csv.gz")}
    res = import_opensim(cfg, progress=None)
    trial = load_trial(res.trial_path)
    _, ml, md = read_storage(DATA / "gait2354_inverse_dynamics.sto")
    rows = slice(13, 41)                      # 0.617-1.067 s: the stance part inside the model's knee range
    assert trial.n_samples == 28 and trial.time[0] == pytest.approx(0.4 + 13 / 60)
    for j in JOINTS:
        col = GAIT2354_MAP["moments"][j]
        # the ID rows are 2.4e-7 s before the IK's: the interpolation moves them by < 0.02 N m
        np.testing.assert_allclose(trial.torque[JOINTS.index(j)], 2.0 * md[rows, ml.index(col)], atol=0.02)
    np.testing.assert_array_equal(trial.angles_deg[JOINTS.index("knee")], ik[rows, il.index("knee_angle_r")])
    assert res.warnings == []
    report = Path(res.report_path).read_text()
    assert "multiplied by 2" in report and "measured torques" in report and "Body-weight check: not made" in report


def squat_files(tmp_path, model, legs_in_file):
    """A slow squat: IK angles and ID moments equal to the model's gravity moments, per leg."""
    t = np.arange(0, 4.0 + 1e-9, 0.01)
    knee = -20 - 25 * (1 - np.cos(2 * np.pi * 0.25 * t))
    q = np.array([5 - 0.3 * knee, knee, 15 - 0.6 * knee])
    z = np.zeros_like(q)
    G = model.evaluate("inverse_dynamics", q=np.radians(q), qdot=z, qddot=z, deck=np.zeros((9, t.size)))["tau"]
    G = np.asarray(G) / (2.0 / legs_in_file)
    ik, id_, emg = tmp_path / "squat_ik.mot", tmp_path / "squat_id.sto", tmp_path / "squat_emg.sto"
    write_storage(ik, t, {"ankle_angle_r": q[0], "knee_angle_r": q[1], "hip_flexion_r": q[2]}, in_degrees=True,
                  name="Coordinates")
    write_storage(id_, t, {"ankle_angle_r_moment": G[0], "knee_angle_r_moment": G[1], "hip_flexion_r_moment": G[2]},
                  in_degrees=False, name="Inverse Dynamics Generalized Forces")
    write_storage(emg, t, envelopes(t), in_degrees=False)
    return str(ik), str(id_), str(emg), G


@pytest.fixture(scope="module")
def subject(tmp_path_factory):
    from nmsk_ocp.model.assembly import build_model
    folder = tmp_path_factory.mktemp("subject")
    path = folder / "S1.yaml"
    path.write_text("name: S1\nsex: M\nheight: 1.75\nmass: 70.0\nmodel: consistent\n")
    return str(path), build_model("consistent", height=1.75, mass=70.0)


def test_one_leg_moments_against_two_legs_are_detected(tmp_path, subject):
    path, model = subject
    ik, id_, emg, G = squat_files(tmp_path, model, legs_in_file=1)
    m = {**GAIT2354_MAP, "legs": 2}
    cfg = {"opensim_ik": ik, "opensim_id": id_, "opensim_emg": emg, "map": write_map(tmp_path, m), "subject": path,
           "out": str(tmp_path / "out" / "squat.csv.gz")}
    res = import_opensim(cfg, progress=None)
    assert len(res.warnings) == 1
    w = res.warnings[0]
    assert "squat_id.sto" in w and "0.50 x the model's gravity moments" in w and "Set legs: 1" in w
    assert "look like one leg's moments" in Path(res.report_path).read_text()
    # Told the truth (legs: 1), the moments are doubled onto the two-leg model: no warning.
    cfg["map"] = write_map(tmp_path, GAIT2354_MAP)
    res = import_opensim(cfg, progress=None)
    assert res.warnings == []
    np.testing.assert_allclose(res.trial.torque, 2.0 * G, rtol=1e-9, atol=1e-12)


def test_two_legs_sum_declared_as_one_leg_is_detected(tmp_path, subject):
    path, model = subject
    ik, id_, emg, _ = squat_files(tmp_path, model, legs_in_file=2)
    cfg = {"opensim_ik": ik, "opensim_id": id_, "opensim_emg": emg, "map": write_map(tmp_path, GAIT2354_MAP),
           "subject": path, "out": str(tmp_path / "squat.csv.gz")}
    res = import_opensim(cfg, progress=None)
    assert len(res.warnings) == 1 and "2.00 x the model's gravity moments" in res.warnings[0]


def test_walking_moments_are_not_judged_by_body_weight(tmp_path, subject):
    path, _ = subject
    t = np.arange(0.4, 1.6 + 1e-9, 0.001)
    emg = tmp_path / "emg.sto"
    write_storage(emg, t, envelopes(t), in_degrees=False)
    cfg = {"opensim_ik": str(DATA / "gait2354_subject01_walk1_ik.mot"),
           "opensim_id": str(DATA / "gait2354_inverse_dynamics.sto"), "opensim_emg": str(emg),
           "map": write_map(tmp_path, GAIT2354_MAP), "window_s": [0.61, 1.07], "subject": path,
           "out": str(tmp_path / "walk.csv.gz")}
    res = import_opensim(cfg, progress=None)
    assert res.warnings == []
    assert "not conclusive" in Path(res.report_path).read_text()


def test_map_errors_name_the_fix():
    base = {"coordinates": {"ankle": "ankle_angle_r", "knee": "knee_angle_r", "hip": "hip_flexion_r"},
            "emg": {m: m for m in MUSCLES}}
    with pytest.raises(DataError, match="'legs' is missing"):
        opensim_map_from_dict({**base, "moments": {j: f"{j}_m" for j in JOINTS}})
    with pytest.raises(DataError, match="opposite signs"):
        opensim_map_from_dict({**base, "legs": 1, "moments": {"ankle": "ankle_angle_r_moment",
                                                             "knee": "-knee_angle_r_moment",
                                                             "hip": "hip_flexion_r_moment"}})
    with pytest.raises(DataError, match="legs must be 1 or 2"):
        opensim_map_from_dict({**base, "legs": 3})
    with pytest.raises(DataError, match="emg_scale.TA must be a positive number"):
        opensim_map_from_dict({**base, "emg_scale": {"TA": 0}})
    with pytest.raises(DataError, match="did you mean 'coordinates'"):
        opensim_map_from_dict({**base, "coordinate": {}})
    m = opensim_map_from_dict({**base, "legs": 2, "moments": {"ankle": ["ankle_angle_r_moment", "ankle_angle_l_moment"],
                                                             "knee": "knee_angle_r_moment",
                                                             "hip": "hip_flexion_r_moment"}, "emg_scale": 0.01})
    assert m.moments["ankle"] == (("ankle_angle_r_moment", 1.0), ("ankle_angle_l_moment", 1.0))
    assert m.emg_scale["SOL"] == 0.01
    assert m.describe("ankle", "moments") == "ankle_angle_r_moment + ankle_angle_l_moment"


def test_missing_column_is_named_with_the_nearest(tmp_path):
    cfg = {"opensim_ik": str(DATA / "gait2354_subject01_walk1_ik.mot"), "opensim_emg": str(DATA / "moco_emg.sto"),
           "map": {"coordinates": {"ankle": "ankle_angle_r", "knee": "knee_angle", "hip": "hip_flexion_r"},
                   "emg": MOCO_EMG}, "out": str(tmp_path / "x.csv.gz")}
    with pytest.raises(DataError) as e:
        import_opensim(cfg, progress=None)
    msg = str(e.value)
    assert "gait2354_subject01_walk1_ik.mot: no column 'knee_angle' (coordinates.knee in map)" in msg
    assert "nearest match 'knee_angle_r'" in msg


def test_files_that_do_not_overlap(tmp_path):
    t = np.arange(5.0, 6.0, 0.001)
    emg = tmp_path / "late.sto"
    write_storage(emg, t, envelopes(t), in_degrees=False)
    cfg = {"opensim_ik": str(DATA / "gait2354_subject01_walk1_ik.mot"), "opensim_emg": str(emg),
           "map": {**GAIT2354_MAP, "moments": None}, "out": str(tmp_path / "x.csv.gz")}
    cfg["map"].pop("moments")
    with pytest.raises(DataError, match="do not overlap in time: IK 0.400-1.600 s; EMG 5.000-5.999 s"):
        import_opensim(cfg, progress=None)


def test_cli_flags_form(tmp_path, capsys):
    from nmsk_ocp.cli import main
    m = write_map(tmp_path, {"coordinates": {"ankle": "ankle_angle_r", "knee": "-knee_angle_r",
                                             "hip": "hip_flexion_r"}, "emg": MOCO_EMG})
    out = tmp_path / "walk.csv.gz"
    rc = main(["import", "--opensim-ik", str(DATA / "moco_coordinates.mot"), "--opensim-emg",
               str(DATA / "moco_emg.sto"), "--map", m, "--window", "1.0", "1.5", "--out", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert rc == 0 and out.exists() and "2 warning(s) about the input" in text
    assert load_trial(str(out)).n_samples == 51
    rc = main(["import", "--opensim-ik", str(DATA / "moco_coordinates.mot"), "--c3d", "x.c3d", "--map", m,
               "--out", str(out)])
    assert rc == 2 and "--c3d belong to the lab-recording form" in capsys.readouterr().err


def test_lab_import_refuses_an_opensim_config(tmp_path):
    with pytest.raises(DataError, match="imported by nmsk_ocp.recording.import_opensim"):
        import_recording({"opensim_ik": "ik.mot", "opensim_emg": "e.sto", "map": {}, "out": "x.csv.gz"})


# ------------------------------------------------------------------ the kinematics cut-off


def test_auto_cutoff_by_residual_analysis_on_a_real_walk(tmp_path):
    from nmsk_ocp.signals.residual_analysis import auto_cutoff, cutoff_reason, cutoff_rule
    cfg = {"opensim_ik": str(DATA / "moco_coordinates.mot"), "opensim_emg": str(DATA / "moco_emg.sto"),
           "map": {"coordinates": {"ankle": "ankle_angle_r", "knee": "-knee_angle_r", "hip": "hip_flexion_r"},
                   "emg": MOCO_EMG}, "window_s": [0.97, 1.85], "out": str(tmp_path / "walk.csv.gz")}
    trial = import_opensim(cfg, progress=None).trial
    a = auto_cutoff(trial)
    # OpenSim's IK of a walk at 100 Hz: Winter's analysis asks for about 12 Hz (the thesis's rule: 3 Hz)
    assert a["method"] == "residual analysis" and 10.0 < a["cutoff_hz"] < 14.0
    assert a["cutoff_hz"] == round(max(v["suggested_hz"] for v in a["per_joint"].values()), 2)
    assert cutoff_rule(trial) == a["cutoff_hz"]
    assert a["reason"].startswith(f"{a['cutoff_hz']:g} Hz by Winter's residual analysis")
    assert cutoff_reason(trial, 3.0).startswith("3 Hz as given") and "suggests" in cutoff_reason(trial, 3.0)


def test_auto_cutoff_falls_back_on_the_deck_rule_when_every_derivative_is_given():
    from nmsk_ocp.signals.residual_analysis import auto_cutoff
    from nmsk_ocp.trials.trial import Trial
    t = np.arange(500) / 100.0
    q = np.array([10 + np.sin(t), -40 + 2 * np.sin(t), 30 + np.sin(t)])
    deriv = {f"{j}_{k}": np.cos(t) * (180 / np.pi) for j in JOINTS for k in ("vel", "acc")}
    trial = Trial.from_arrays(t, np.zeros((3, t.size)), q, np.zeros((7, t.size)), derivatives=deriv)
    a = auto_cutoff(trial)
    assert a["method"] == "derivatives given" and a["cutoff_hz"] == 3.0 and "not used on the angles" in a["reason"]


def test_calibrate_cutoff_flag_is_checked(capsys):
    from nmsk_ocp.cli import main
    trial = str(DATA.parent.parent.parent / "nmsk_ocp" / "data" / "demo" / "S1" / "S1_squat.csv.gz")
    rc = main(["calibrate", "--trial", trial, "--cutoff", "six", "--out", "x"])
    assert rc == 2 and "kinematics.cutoff_hz = 'six' is not a number" in capsys.readouterr().err
    from nmsk_ocp.cli.calibrate import checked_cutoff
    assert checked_cutoff("14") == {"cutoff_hz": 14.0} and checked_cutoff("auto") == {"cutoff_hz": "auto"}


# ------------------------------------------------------------------ calibrating on measured moments


def test_calibration_on_measured_moments_reports_r2_and_nrmse(tmp_path, subject):
    """An imported trial with measured moments: the calibration calls them measured (.sto columns,
    figure legend) and gives R^2 and NRMSE beside the RMSE per trial and joint."""
    from nmsk_ocp.estimation.calibration_job import normalize_config, run_calibration
    from nmsk_ocp.trials.storage import read_storage as read
    path, model = subject
    ik, id_, emg, _ = squat_files(tmp_path, model, legs_in_file=1)
    trial = tmp_path / "squat.csv.gz"
    import_opensim({"opensim_ik": ik, "opensim_id": id_, "opensim_emg": emg, "subject": path,
                    "map": write_map(tmp_path, GAIT2354_MAP), "out": str(trial)}, progress=None)
    out = tmp_path / "cal"
    cfg = normalize_config({"subject": path, "trials": [str(trial)], "out": str(out),
                            "calibrate": [{"parameter": "Fiso", "muscles": ["VAS", "SOL"], "bounds": [0.2, 3.0]}],
                            "solver": {"max_iter": 30}}, str(tmp_path), "test")
    s = run_calibration(cfg, progress=False, show_summary=False)
    s = getattr(s, "summary", s[1] if isinstance(s, tuple) else s)
    assert s["torque_target"] == {"squat": "measured"}
    measured = load_trial(str(trial)).torque
    for i, j in enumerate(JOINTS):
        r2, nrmse, rmse = s["r2"]["squat"][j], s["nrmse"]["squat"][j], s["rmse"]["squat"][j]
        # NRMSE is the RMSE over the measured moment's range; R^2 at most 1
        assert nrmse * np.ptp(measured[i]) == pytest.approx(rmse, rel=1e-9)
        assert r2 <= 1.0 and s["r2_nominal"]["squat"][j] <= 1.0
    _, labels, _ = read(out / "squat_torques.sto")
    assert "knee_measured" in labels and not any("inverse_dynamics" in lab for lab in labels)
    report = (out / "report.md").read_text()
    assert "## R^2 and NRMSE" in report and "| squat | measured |" in report


# ------------------------------------------------------------------ docs/tutorial_opensim.md


def tutorial_blocks(kind):
    text = (DATA.parent.parent.parent / "docs" / "tutorial_opensim.md").read_text()
    import re
    return re.findall(rf"```{kind}\n(.*?)```", text, re.S)


def test_tutorial_maps_and_config_are_valid():
    from nmsk_ocp.recording.config import normalize_opensim_config
    blocks = [yaml.safe_load(b) for b in tutorial_blocks("yaml")]
    maps = [b for b in blocks if "coordinates" in b]
    assert len(maps) == 2
    moco, gait = (opensim_map_from_dict(m) for m in maps)
    assert moco.coordinates["knee"] == ("knee_angle_r", -1.0) and gait.coordinates["knee"] == ("knee_angle_r", 1.0)
    assert gait.legs == 1 and gait.moments["knee"] == (("knee_angle_r_moment", 1.0),)
    # the worked gait2354 map's signs are those of the shipped gait2354 and gait10dof18musc files
    for name in ("gait2354_subject01_walk1_ik.mot", "gait10dof18musc_subject01_walk_IK.mot"):
        _, labels, data = read_storage(DATA / name)
        assert data[:, labels.index("knee_angle_r")].min() < -60.0
    (config,) = [b for b in blocks if "opensim_ik" in b]
    assert normalize_opensim_config(config, "/lab")["window_s"] == [0.62, 1.06]


def test_every_tutorial_command_runs_as_shown(tmp_path):
    """Each ``$`` command of the tutorial runs, with its outputs in results/opensim_walk moved to a
    temporary folder; a shown error is an error, and every shown output line (``...`` elides)
    appears."""
    import os
    import subprocess
    import sys
    root = DATA.parent.parent.parent
    here = str(tmp_path / "opensim_walk")
    env = {**os.environ, "PATH": os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")}
    steps = []
    for block in tutorial_blocks("console"):
        for line in block.splitlines():
            if line.startswith("$ "):
                steps.append([line[2:], []])
            elif line.strip():
                steps[-1][1].append(line)
    assert len(steps) == 6
    for cmd, shown in steps:
        cmd = cmd.replace("results/opensim_walk", here)
        run = subprocess.run(["bash", "-c", cmd], cwd=root, env=env, capture_output=True, text=True, timeout=900)
        got = run.stdout + run.stderr
        failing = any("error:" in s for s in shown)
        assert (run.returncode != 0) == failing, (cmd, got)
        for s in shown:
            for piece in s.replace("results/opensim_walk", here).split("..."):
                assert piece.strip() in got, (cmd, piece)
    summary = json.loads((tmp_path / "opensim_walk" / "cal" / "summary.json").read_text())
    assert summary["cutoff_hz"] == {"walk": 12.42} and "residual analysis" in summary["cutoff_reason"]["walk"]
    assert set(summary["r2"]["walk"]) == set(JOINTS) and set(summary["nrmse"]["walk"]) == set(JOINTS)


def test_diagnosis_reports_r2_and_nrmse_per_held_out_trial(tmp_path):
    from nmsk_ocp.diagnosis.ranking import diagnose
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.synth.generator import MODERATE_NOISE, TrialSpec, generate_trial, hidden_truth
    subject, truth, _ = hidden_truth([], [], 3)
    specs = [TrialSpec("cal_squat", "squat", duration=4.0), TrialSpec("val_squat", "squat", duration=4.0, period=3.0)]
    cal, val = (prepare_trial(generate_trial(truth, s, noise=MODERATE_NOISE, seed=30 + i)[0], truth)
                for i, s in enumerate(specs))
    d = diagnose("consistent", subject, [cal], [val], effects=["joint_damping"], candidate_parameters="none",
                 measurement="none", progress=None, workers=1, out=str(tmp_path))
    fit = d["baseline"]["fit"]["val_squat"]
    for j in JOINTS:
        # one held-out trial: its RMSE is the pooled one; R^2 at most 1; NRMSE the RMSE over the range
        assert fit[j]["rmse"] == pytest.approx(d["baseline"]["rmse"][j], rel=1e-6)
        assert fit[j]["r2"] <= 1.0 and fit[j]["nrmse"] > 0.0
    entry = d["ranking"][0]
    assert set(entry["fit"]["val_squat"]) == set(JOINTS)
    report = (tmp_path / "report.md").read_text()
    assert "| held-out trial | model | ankle R^2 / NRMSE |" in report and "| val_squat | baseline |" in report


def test_yaml_config_form_through_the_cli(tmp_path, capsys):
    from nmsk_ocp.cli import main
    m = write_map(tmp_path, {"coordinates": {"ankle": "ankle_angle_r", "knee": "-knee_angle_r",
                                             "hip": "hip_flexion_r"}, "emg": MOCO_EMG})
    cfg = tmp_path / "import.yaml"
    cfg.write_text(yaml.safe_dump({"opensim_ik": str(DATA / "moco_coordinates.mot"),
                                   "opensim_emg": str(DATA / "moco_emg.sto"), "map": "map.yaml",
                                   "window_s": [1.0, 1.2], "out": "walk.csv.gz"}))
    assert m.endswith("map.yaml")
    assert main(["import", str(cfg), "--quiet"]) == 0
    assert load_trial(str(tmp_path / "walk.csv.gz")).n_samples == 21
    cfg.write_text(yaml.safe_dump({"opensim_ik": "ik.mot", "opensim_emg": "e.sto", "map": "map.yaml",
                                   "out": "w.csv.gz", "windows_s": [1, 2]}))
    assert main(["import", str(cfg)]) == 2
    assert "did you mean 'window_s'" in capsys.readouterr().err


def test_calibration_says_when_measured_torques_look_like_one_legs(tmp_path, subject):
    """A trial converted with one leg's moments against a two-leg model: the calibration warns
    (summary.json input_warnings) instead of putting the scales on their bounds silently."""
    from nmsk_ocp.estimation.calibration_job import normalize_config, run_calibration
    path, model = subject
    ik, id_, emg, _ = squat_files(tmp_path, model, legs_in_file=1)
    trial = tmp_path / "squat.csv.gz"
    import_opensim({"opensim_ik": ik, "opensim_id": id_, "opensim_emg": emg, "subject": path,
                    "map": write_map(tmp_path, {**GAIT2354_MAP, "legs": 2}), "out": str(trial)}, progress=None)
    cfg = normalize_config({"subject": path, "trials": [str(trial)], "out": str(tmp_path / "cal"),
                            "calibrate": [{"parameter": "Fiso", "muscles": ["VAS"], "bounds": [0.2, 3.0]}],
                            "solver": {"max_iter": 30}}, str(tmp_path), "test")
    s = run_calibration(cfg, progress=False, show_summary=False)
    s = getattr(s, "summary", s[1] if isinstance(s, tuple) else s)
    (w,) = s["input_warnings"]
    assert w.startswith("trial squat: the measured moments are 0.50 x the model's gravity moments")
    assert "Multiply them by 2" in w


def test_opensim4_state_paths_are_found_by_coordinate_name(tmp_path):
    """An OpenSim 4 states table (radians, /jointset/... paths): the map's coordinate names find
    their /value columns; the speeds are not taken."""
    t = np.arange(0, 1.0 + 1e-9, 0.01)
    q = {"ankle_angle_r": np.radians(10 + 0 * t), "knee_angle_r": np.radians(-40 - 10 * t),
         "hip_flexion_r": np.radians(30 + 0 * t)}
    path = tmp_path / "states.sto"
    cols = {}
    for name, v in q.items():
        joint = {"ankle_angle_r": "ankle_r", "knee_angle_r": "knee_r", "hip_flexion_r": "hip_r"}[name]
        cols[f"/jointset/{joint}/{name}/value"] = v
        cols[f"/jointset/{joint}/{name}/speed"] = np.gradient(v, t)
    lines = ["inDegrees=no", "DataType=double", "version=3", "OpenSimVersion=4.5", "endheader",
             "\t".join(["time", *cols])]
    lines += ["\t".join(repr(x) for x in row) for row in np.column_stack([t, *cols.values()]).tolist()]
    path.write_text("\n".join(lines) + "\n")
    emg = tmp_path / "emg.sto"
    write_storage(emg, t, envelopes(t), in_degrees=False)
    res = import_opensim({"opensim_ik": str(path), "opensim_emg": str(emg), "out": str(tmp_path / "s.csv.gz"),
                          "map": {**GAIT2354_MAP, "moments": None, "legs": None}}, progress=None)
    np.testing.assert_allclose(res.trial.angles_deg[JOINTS.index("knee")], -40 - 10 * t, atol=1e-12)


def test_import_refuses_degrees_under_a_radians_header(tmp_path):
    t = np.arange(0, 1.0 + 1e-9, 0.01)
    ik = tmp_path / "q.sto"
    write_storage(ik, t, {"ankle_angle_r": 5 + 0 * t, "knee_angle_r": -30 + 0 * t, "hip_flexion_r": 20 + 0 * t},
                  in_degrees=False, name="Coordinates")
    emg = tmp_path / "emg.sto"
    write_storage(emg, t, envelopes(t), in_degrees=False)
    m = {**GAIT2354_MAP, "moments": None, "legs": None}
    with pytest.raises(DataError, match="q.sto: the header says inDegrees=no .radians. but column 'knee_angle_r' "
                                        "reaches -30"):
        import_opensim({"opensim_ik": str(ik), "opensim_emg": str(emg), "map": m,
                        "out": str(tmp_path / "x.csv.gz")}, progress=None)


def test_mvc_envelope_files_normalise_each_channel(tmp_path, capsys):
    """Envelopes in volts (peak 0.8 mV) with MVC trials' envelopes of the same channels: each channel
    is divided by its peak over the MVC files, the highest of them (here 2 mV in the second file)."""
    from nmsk_ocp.cli import main
    _, il, ik = read_storage(DATA / "gait2354_subject01_walk1_ik.mot")
    t = np.arange(0.4, 1.6 + 1e-9, 0.01)
    env = {k: 1e-3 * v for k, v in envelopes(t).items()}
    emg, mvc1, mvc2 = tmp_path / "emg.sto", tmp_path / "mvc1.sto", tmp_path / "mvc2.sto"
    write_storage(emg, t, env, in_degrees=False)
    tm = np.arange(0, 2.0, 0.01)
    write_storage(mvc1, tm, {k: 1.5e-3 * np.sin(np.pi * tm / 2) for k in env}, in_degrees=False)
    write_storage(mvc2, tm, {k: 2.0e-3 * np.sin(np.pi * tm / 2) for k in env}, in_degrees=False)
    m = {**GAIT2354_MAP}
    m.pop("moments"), m.pop("legs")
    out = tmp_path / "walk.csv.gz"
    rc = main(["import", "--opensim-ik", str(DATA / "gait2354_subject01_walk1_ik.mot"), "--opensim-emg", str(emg),
               "--opensim-emg-mvc", str(mvc1), str(mvc2), "--map", write_map(tmp_path, m), "--window", "0.62",
               "1.06", "--out", str(out), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    trial = load_trial(str(out))
    peak = 2.0e-3 * np.sin(np.pi * 1.0 / 2)          # the second file's peak, at t = 1.0 s
    # a sample where the IK's 60 Hz and the envelopes' 100 Hz meet (0.7 s), where the value is exact
    n = int(np.flatnonzero(np.isclose(trial.time, 0.7))[0])
    k = int(np.flatnonzero(np.isclose(t, 0.7))[0])
    for i, mm in enumerate(MUSCLES):
        assert trial.emg[i, n] == pytest.approx(env[f"emg_{mm}"][k] / peak, rel=1e-9)
    assert "mvc2.sto at 1.00 s" in (tmp_path / "import_report.md").read_text()

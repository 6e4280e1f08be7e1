"""Batch studies (nmsk_ocp.study): expansion of sweeps, Dask vs sequential, contained failures, resuming.

The calibration cases run on the first 3 s of demo trials (sliced into
temporary files) so that the whole file stays well under a minute.
"""

import dataclasses
import gzip
import json
import os
import signal
import subprocess
import sys
import time
from importlib import resources

import numpy as np
import pytest

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.study import command_module, load_study, run_study, study_from_dict

DEMO = str(resources.files("nmsk_ocp") / "data" / "demo")
SAMPLES = 300       # 3 s at 100 Hz


def slice_trial(subject, trial, folder, n=SAMPLES):
    """The first ``n`` samples of a demo trial, as ``folder/<subject>_<trial>.csv.gz``."""
    with gzip.open(os.path.join(DEMO, subject, f"{subject}_{trial}.csv.gz"), "rt") as f:
        lines = [next(f) for _ in range(n + 1)]
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{subject}_{trial}.csv.gz")
    with gzip.open(path, "wt") as f:
        f.writelines(lines)
    return path


def write_study(folder, subjects, trials=("squat", "surge_chirp")):
    """A calibration study over subjects x trials, data in folder/data (a missing file fails its case)."""
    text = f"""
command: calibrate
base:
  model: consistent
  calibrate: [{{parameter: Fiso, bounds: [0.5, 1.5]}}]
  solver: {{max_iter: 50}}
sweep:
  subject: [{", ".join(subjects)}]
  trial: [{", ".join(trials)}]
set:
  subject: {DEMO}/{{subject}}/{{subject}}.yaml
  trials: ["data/{{subject}}_{{trial}}.csv.gz"]
out: out
"""
    path = os.path.join(folder, "study.yaml")
    with open(path, "w") as f:
        f.write(text)
    return path


def make_study_dir(folder):
    """S1 and S2 sliced; S3 has no data, so its two cases fail (missing file)."""
    for s in ("S1", "S2"):
        for t in ("squat", "surge_chirp"):
            slice_trial(s, t, os.path.join(folder, "data"))
    write_study(folder, ["S1", "S2", "S3"])
    return folder


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    """:func:`make_study_dir` in a folder the module's tests share (one of them adds S3's data)."""
    return make_study_dir(str(tmp_path_factory.mktemp("study")))


def numbers(row):
    """The numbers a calibration case produced (what must not depend on where it ran)."""
    return {"iterations": row["iterations"], "rmse_training_norm": row["rmse_training_norm"],
            **{f"scale.{m}": v for m, v in row["scale"].items()},
            **{f"rmse.{r}.{j}": v for r, d in row["rmse"].items() for j, v in d.items() if j != "trial"}}


# --------------------------------------------------------------------------- expansion
def test_sweep_expansion_ids_templates_and_keys(tmp_path):
    s = study_from_dict({
        "command": "calibrate", "base": {"trials": ["x.csv"], "solver": {"tol": 1e-8}},
        "sweep": {"subject": ["S1", "S2"], "solver.max_iter": [20, 100],
                  "effects": {"base": [], "delay": ["electromechanical_delay"]}},
        "set": {"subject": "demo/{subject}/{subject}.yaml", "trials": ["demo/{subject}_squat.csv.gz"],
                "note": "{effects}"},
        "out": "out"}, str(tmp_path))
    assert len(s.cases) == 8
    assert [c.id for c in s.cases[:3]] == ["S1_20_base", "S1_20_delay", "S1_100_base"]
    c = s.cases[1]
    assert c.config["subject"] == "demo/S1/S1.yaml" and c.config["trials"] == ["demo/S1_squat.csv.gz"]
    # a variable no 'set' entry mentions sets the key of its name (dotted: nested, siblings kept)
    assert c.config["solver"] == {"tol": 1e-8, "max_iter": 20}
    # a whole-string placeholder keeps the value's type; the variable is then set only there
    assert c.config["note"] == ["electromechanical_delay"] and "effects" not in c.config
    assert c.labels == {"subject": "S1", "solver.max_iter": "20", "effects": "delay"}
    assert s.out == os.path.join(str(tmp_path), "out") and s.config_dir == str(tmp_path)


def test_explicit_cases_and_list_indices(tmp_path):
    s = study_from_dict({
        "command": "ocp", "base": {"goals": [{"type": "effort", "weight": 1.0}]},
        "cases": [{"weight": 2.0}, {"id": "heavy", "weight": 10.0, "set": {"horizon": 3.0}}],
        "set": {"goals.0.weight": "{weight}"}, "out": str(tmp_path)})
    assert [c.id for c in s.cases] == ["2.0", "heavy"]
    assert s.cases[0].config["goals"][0]["weight"] == 2.0 and "weight" not in s.cases[0].config
    assert s.cases[1].config["horizon"] == 3.0


@pytest.mark.parametrize("d, match", [
    ({"command": "calibrate", "base": {}, "sweep": {"a": [1]}, "out": "o", "sweeps": 1}, "did you mean 'sweep'"),
    ({"command": "calibrat", "base": {}, "sweep": {"a": [1]}, "out": "o"}, "did you mean 'calibrate'"),
    ({"command": "calibrate", "base": {}, "sweep": {"a": [1]}, "cases": [{"a": 1}], "out": "o"}, "not both"),
    ({"command": "calibrate", "base": {}, "sweep": {"a": [1]}, "set": {"x": "{b}"}, "out": "o"}, r"\{b\}"),
    ({"command": "calibrate", "base": {}, "sweep": {"a": [1, "1"]}, "out": "o"}, "share the label"),
    ({"command": "calibrate", "base": {}, "cases": [{"id": "x"}, {"id": "x"}], "out": "o"}, "share the id"),
    ({"command": "calibrate", "base": {}, "cases": [{"id": "../x"}], "out": "o"}, "safe folder name"),
    ({"command": "calibrate", "base": {}, "sweep": {"a": [1]}}, "'out' is missing"),
])
def test_bad_study_configs_name_the_problem(d, match):
    with pytest.raises(DataError, match=match):
        study_from_dict(d, ".")


def test_demo_study_has_21_cases():
    s = load_study(os.path.join(os.path.dirname(__file__), "..", "configs", "study_demo.yaml"))
    assert len(s.cases) == 21 and len({c.id for c in s.cases}) == 21
    assert s.cases[4].id == "S2_surge_chirp"
    assert s.cases[4].config["trials"] == ["../nmsk_ocp/data/demo/S2/S2_surge_chirp.csv.gz"]
    assert s.cases[4].config["validation"] == []


def test_a_command_that_is_not_installed_fails_cleanly():
    with pytest.raises(DataError, match="'diagnose' command is not available"):
        command_module("diagnose", "nmsk_ocp.no_such_module")


# --------------------------------------------------------------------------- running
def test_dask_gives_the_sequential_numbers_and_contains_failures(study_dir):
    study = load_study(os.path.join(study_dir, "study.yaml"))
    seq = run_study(dataclasses.replace(study, out=os.path.join(study_dir, "seq")), sequential=True, echo=None)
    lines = []
    dsk = run_study(dataclasses.replace(study, out=os.path.join(study_dir, "dask")), workers=2, echo=lines.append,
                    local_cluster=True)
    assert dsk.workers == 2 and any("Dask cluster" in line for line in lines)
    good = ["S1_squat", "S1_surge_chirp", "S2_squat", "S2_surge_chirp"]
    bad = ["S3_squat", "S3_surge_chirp"]
    for run in (seq, dsk):
        assert run.counts == {"done": 4, "failed": 2, "pending": 0}
        assert sorted(run.ran) == sorted(good + bad) and sorted(run.failed) == bad
    rows_seq = {r["case"]: r for r in seq.rows}
    rows_dask = {r["case"]: r for r in dsk.rows}
    for cid in good:
        a, b = numbers(rows_seq[cid]), numbers(rows_dask[cid])
        assert a.keys() == b.keys()
        np.testing.assert_allclose([b[k] for k in a], [a[k] for k in a], rtol=1e-9, atol=1e-12)
        assert rows_seq[cid]["status"] == "Solve_Succeeded"
        # the Dask cases ran in the workers, not here
        assert rows_dask[cid]["worker"].split(":")[1] != str(os.getpid())
    # a failing case is recorded (type, message naming the file, traceback) and the others finished
    for cid in bad:
        folder = os.path.join(study_dir, "dask", "cases", cid)
        assert not os.path.exists(os.path.join(folder, "done.json"))
        with open(os.path.join(folder, "failed.json")) as f:
            rec = json.load(f)
        assert rec["error"]["type"] == "DataError" and "S3_" in rec["error"]["message"]
        assert "Traceback" in rec["error"]["traceback"]
        assert rows_dask[cid]["outcome"] == "failed" and "does not exist" in rows_dask[cid]["error"]
    assert any("FAILED (DataError" in line for line in lines)
    # the study table and figure
    out = os.path.join(study_dir, "dask")
    for name in ("study.csv", "study.json", "study.png"):
        assert os.path.getsize(os.path.join(out, name)) > 0
    with open(os.path.join(out, "study.csv")) as f:
        header, *body = f.read().splitlines()
    assert len(body) == 6
    for col in ("case", "outcome", "subject", "trial", "status", "iterations", "solve_time_s",
                "rmse_training_norm", "scale.VAS", "rmse.training1.knee", "rmse.training1.trial", "error"):
        assert col in header.split(",")
    # the calibration's own outputs are in the case folder, naming the model relative to it
    with open(os.path.join(out, "cases", "S1_squat", "summary.json")) as f:
        assert json.load(f)["model"] == "model_calibrated.yaml"
    assert os.path.exists(os.path.join(out, "cases", "S1_squat", "model_calibrated.yaml"))

    # rerunning skips everything; --retry-failed reruns the failed cases only, once their data exist
    seq_study = dataclasses.replace(study, out=os.path.join(study_dir, "seq"))
    again = run_study(seq_study, sequential=True, echo=None)
    assert again.ran == [] and again.counts["failed"] == 2
    for t in ("squat", "surge_chirp"):
        slice_trial("S3", t, os.path.join(study_dir, "data"))
    stamps = {c: os.path.getmtime(os.path.join(study_dir, "seq", "cases", c, "done.json")) for c in good}
    retried = run_study(seq_study, sequential=True, retry_failed=True, echo=None)
    assert sorted(retried.ran) == bad and retried.failed == []
    assert retried.counts == {"done": 6, "failed": 0, "pending": 0}
    assert not os.path.exists(os.path.join(study_dir, "seq", "cases", "S3_squat", "failed.json"))
    assert stamps == {c: os.path.getmtime(os.path.join(study_dir, "seq", "cases", c, "done.json")) for c in good}


def test_a_killed_study_resumes_with_the_remaining_cases(tmp_path):
    folder = str(tmp_path)
    for s in ("S1", "S2"):
        for t in ("squat", "surge_chirp", "combined"):
            slice_trial(s, t, os.path.join(folder, "data"))
    path = write_study(folder, ["S1", "S2"], ("squat", "surge_chirp", "combined"))
    cases = os.path.join(folder, "out", "cases")
    proc = subprocess.Popen([sys.executable, "-m", "nmsk_ocp.cli", "study", path, "--sequential"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 90
        while time.time() < deadline and proc.poll() is None:
            if os.path.isdir(cases) and any(os.path.exists(os.path.join(cases, c, "done.json"))
                                            for c in os.listdir(cases)):
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the study finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    # no half-written case: every case folder is complete, the rest are hidden temporary folders
    visible = [c for c in os.listdir(cases) if not c.startswith(".")]
    assert all(os.path.exists(os.path.join(cases, c, "done.json")) for c in visible)
    assert 1 <= len(visible) < 6
    stamps = {c: os.path.getmtime(os.path.join(cases, c, "done.json")) for c in visible}

    run = run_study(load_study(path), sequential=True, echo=None)
    all_ids = [c.id for c in load_study(path).cases]
    assert sorted(run.skipped) == sorted(visible)
    assert sorted(run.ran) == sorted(set(all_ids) - set(visible))
    assert run.counts == {"done": 6, "failed": 0, "pending": 0}
    assert stamps == {c: os.path.getmtime(os.path.join(cases, c, "done.json")) for c in visible}
    assert not [c for c in os.listdir(cases) if c.startswith(".")]      # leftovers cleaned


def test_local_worker_processes_give_the_sequential_numbers_and_contain_a_crash(tmp_path):
    """The default local executor: forked workers. A case that kills its worker (as a crash in
    compiled code would) fails alone, or with the case running beside it, and the study goes on."""
    from nmsk_ocp.study import register_runner
    study_dir = make_study_dir(str(tmp_path / "study"))
    study = load_study(os.path.join(study_dir, "study.yaml"))
    lines = []
    loc = run_study(dataclasses.replace(study, out=os.path.join(study_dir, "local")), workers=2, echo=lines.append)
    assert loc.workers == 2 and any("2 local worker processes" in line for line in lines)
    assert loc.counts == {"done": 4, "failed": 2, "pending": 0}
    seq = run_study(dataclasses.replace(study, out=os.path.join(study_dir, "seq")), sequential=True, echo=None)
    rows_seq = {r["case"]: r for r in seq.rows}
    for row in loc.rows:
        if row["outcome"] == "done":
            a, b = numbers(rows_seq[row["case"]]), numbers(row)
            np.testing.assert_allclose([b[k] for k in a], [a[k] for k in a], rtol=1e-9, atol=1e-12)
            assert row["worker"].split(":")[1] != str(os.getpid())

    register_runner("crash_on_three", _crash_on_three)
    crashing = study_from_dict({"command": "crash_on_three", "base": {}, "sweep": {"x": list(range(6))},
                                "out": str(tmp_path / "crash")})
    run = run_study(crashing, workers=2, echo=None)
    rows = {r["case"]: r for r in run.rows}
    lost = [c for c, r in rows.items() if r["outcome"] == "failed"]
    assert "3" in lost and len(lost) <= 2 and run.counts["done"] == 6 - len(lost)
    assert "worker process running this case died" in rows["3"]["error"]


def _crash_on_three(case_config, out_dir, config_dir):
    if case_config["x"] == 3:
        os._exit(1)
    return {"x": case_config["x"]}


def test_an_interrupted_dask_study_resumes(tmp_path):
    """A hook that raises after the first case stops the study (futures cancelled, cluster closed)."""
    folder = str(tmp_path)
    for t in ("squat", "surge_chirp", "combined"):
        slice_trial("S1", t, os.path.join(folder, "data"))
    study = load_study(write_study(folder, ["S1"], ("squat", "surge_chirp", "combined")))

    def stop(rec):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, workers=2, echo=None, on_case_done=stop)
    # the case that raised is done; one a worker was running may have finished before the cluster closed
    done = [c.id for c in study.cases if os.path.exists(os.path.join(study.cases_dir, c.id, "done.json"))]
    assert 1 <= len(done) <= 3
    with open(os.path.join(study.out, "study.json")) as f:       # the table says what is left
        assert json.load(f)["counts"] == {"done": len(done), "failed": 0, "pending": 3 - len(done)}
    run = run_study(study, sequential=True, echo=None)
    assert sorted(run.skipped) == sorted(done) and len(run.ran) == 3 - len(done)
    assert run.counts["done"] == 3


def test_cases_start_longest_data_first(tmp_path):
    """The local workers start the cases with the most data first, so no long case starts last."""
    from nmsk_ocp.study.scheduling import data_bytes
    study_dir = make_study_dir(str(tmp_path))
    study = load_study(os.path.join(study_dir, "study.yaml"))
    size = {c.id: data_bytes({"config": c.config, "config_dir": study.config_dir}) for c in study.cases}
    data = os.path.join(study_dir, "data")
    for cid in ("S1_squat", "S2_surge_chirp"):
        trial = os.path.getsize(os.path.join(data, f"{cid}.csv.gz"))
        subject = os.path.getsize(os.path.join(DEMO, cid[:2], f"{cid[:2]}.yaml"))
        assert size[cid] == trial + subject
    assert size["S3_squat"] == os.path.getsize(os.path.join(DEMO, "S3", "S3.yaml"))   # its trial is missing

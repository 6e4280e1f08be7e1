"""The command table: every command has its CLI subcommand, a loader that refuses an unknown key,
shipped configs that load, and a resolved config that loads back to itself."""

import os
import subprocess
import sys

import pytest
import yaml

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.jobs.commands import COMMANDS, command, function, load_config, write_resolved_config

ROOT = os.path.join(os.path.dirname(__file__), "..")
CONFIGS = os.path.join(ROOT, "configs")
#: each shipped config and the command it is for
SHIPPED = {"synth_demo": "synth", "synth_hidden": "synth", "calibrate_demo": "calibrate",
           "calibrate_lab_demo": "calibrate", "diagnose_demo": "diagnose", "diagnose_lab_demo": "diagnose",
           "ocp_hold_posture": "ocp", "ocp_compliant": "ocp", "bracing_surge": "ocp", "codegen_S1": "codegen",
           "study_demo": "study", "import_demo": "import", "identify_strategy_demo": "identify-strategy"}


def subcommands():
    from nmsk_ocp.cli import build_parser
    ap = build_parser()
    action = next(a for a in ap._actions if a.dest == "command")
    return list(action.choices)


def test_the_cli_registers_the_table_in_its_order():
    assert subcommands() == list(COMMANDS)
    assert list(COMMANDS) == ["check", "simulate", "synth", "import", "calibrate", "diagnose", "ocp",
                              "identify-strategy", "codegen", "study", "animate", "export-opensim"]


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_reference_of_the_table_names_a_function(name):
    cmd = COMMANDS[name]
    assert cmd.has_config_file == (cmd.config_loader is not None)
    for ref in (cmd.config_loader, cmd.runner, cmd.resolver):
        if ref is not None:
            assert callable(function(ref)), ref


def test_every_shipped_config_is_for_a_command_with_a_config_file():
    assert {f[:-5] for f in os.listdir(CONFIGS) if f.endswith(".yaml")} == set(SHIPPED)
    assert set(SHIPPED.values()) == {c.name for c in COMMANDS.values() if c.has_config_file}


def shipped(name, folder):
    """The path of ``configs/<name>.yaml``; a lab demo whose imported trial is absent gets a copy
    pointing at a shipped demo trial instead (in ``folder``)."""
    path = os.path.join(CONFIGS, f"{name}.yaml")
    if "lab_demo" not in name or os.path.exists(os.path.join(ROOT, "results", "import_demo", "S3_lab.csv.gz")):
        return path
    import shutil
    cfg = yaml.safe_load(open(path))
    trial = os.path.join(folder, "S3_lab.csv.gz")
    shutil.copy(os.path.join(ROOT, "nmsk_ocp", "data", "demo", "S3", "S3_squat.csv.gz"), trial)
    key = "trials" if "trials" in cfg else "calibration"
    cfg[key] = [trial]
    cfg["validation"] = [trial]
    cfg["subject"] = os.path.abspath(os.path.join(ROOT, "nmsk_ocp", "data", "demo", "S3", "S3.yaml"))
    out = os.path.join(folder, f"{name}.yaml")
    with open(out, "w") as f:
        yaml.safe_dump(cfg, f)
    return out


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_every_shipped_config_loads(name, tmp_path):
    cfg = load_config(SHIPPED[name], shipped(name, str(tmp_path)))
    assert cfg is not None


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_loader_refuses_an_unknown_key_naming_the_file_and_the_key(name, tmp_path):
    d = yaml.safe_load(open(shipped(name, str(tmp_path))))
    key = next(iter(d)) + "x"               # a typo of the file's first key
    d[key] = 1
    path = tmp_path / "typo.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(DataError) as e:
        load_config(SHIPPED[name], path)
    msg = str(e.value)
    assert str(path) in msg and f"'{key}'" in msg and ("did you mean" in msg or "known keys" in msg), msg


def test_an_unknown_command_names_the_nearest():
    with pytest.raises(DataError, match="did you mean 'calibrate'"):
        command("calibrat")
    with pytest.raises(DataError, match="reads no config file"):
        load_config("animate", "x.yaml")


def resolved(name, cfg, **options):
    return function(COMMANDS[name].resolver)(cfg, **options)


ROUND_TRIP = ["calibrate_demo", "diagnose_demo", "ocp_hold_posture", "ocp_compliant", "bracing_surge", "synth_demo",
              "synth_hidden", "codegen_S1", "identify_strategy_demo"]


@pytest.mark.parametrize("name", ROUND_TRIP)
def test_the_resolved_config_loads_back_to_itself(name, tmp_path):
    """load -> resolve -> write -> load -> resolve gives the same mapping, from another folder."""
    job = SHIPPED[name]
    cfg = load_config(job, shipped(name, str(tmp_path)))
    out = tmp_path / "out"
    options = {"out_dir": str(out)} if job in ("ocp", "identify-strategy") else {}
    if job in ("calibrate", "diagnose", "synth"):
        cfg["out"] = str(out)
    elif job == "codegen":
        import dataclasses
        cfg = dataclasses.replace(cfg, directory=str(out))
    folder, first = resolved(job, cfg, **options)
    path = write_resolved_config(job, cfg, **options)
    assert path == os.path.join(str(out), "config.yaml") and folder == str(out)
    again = load_config(job, path)
    assert resolved(job, again, **options)[1] == first
    # every path in it is absolute: the file means the same wherever it is read from
    text = open(path).read()
    assert "../" not in text


def test_the_resolved_calibration_config_fills_every_default(tmp_path):
    cfg = load_config("calibrate", os.path.join(CONFIGS, "calibrate_demo.yaml"))
    cfg["out"] = str(tmp_path)
    d = yaml.safe_load(open(write_resolved_config("calibrate", cfg)))
    assert d["solver"] == {"hessian": "gauss-newton", "max_iter": 100, "tol": 1e-8, "max_wall_time": None}
    assert d["target"] == "auto" and d["kinematics"] == {"cutoff_hz": "auto"}
    assert all(os.path.isabs(t) and os.path.exists(t) for t in d["trials"] + d["validation"] + [d["subject"]])
    assert "model_config" not in d and "cutoff_hz" not in d


def test_the_resolved_ocp_config_fills_the_transcription_and_solver(tmp_path):
    cfg = load_config("ocp", os.path.join(CONFIGS, "ocp_hold_posture.yaml"))
    d = yaml.safe_load(open(write_resolved_config("ocp", cfg, out_dir=str(tmp_path))))
    assert set(d["transcription"]) == {"scheme", "n_intervals", "degree"}
    assert d["solver"]["linear_solver"] == "mumps" and d["output"]["directory"] == str(tmp_path)
    assert load_config("ocp", tmp_path / "config.yaml").solver == cfg.solver


def test_the_resolved_import_config_is_written_beside_the_trial(tmp_path):
    from nmsk_ocp.recording.config import normalize_import_config
    cfg = normalize_import_config({"c3d": "t.c3d", "map": {"emg": {}}, "out": str(tmp_path / "T1.csv.gz"),
                                   "emg": {"normalize": "peak"}}, "/lab")
    path = write_resolved_config("import", cfg)
    assert path == str(tmp_path / "T1.import.yaml")
    d = yaml.safe_load(open(path))
    assert d["c3d"] == "/lab/t.c3d" and d["deck"]["source"] == "auto" and d["emg"]["normalize"] == "peak"
    assert normalize_import_config(d, "/elsewhere") == cfg


def test_the_shipped_import_config_and_an_opensim_one_load_back_to_themselves(tmp_path):
    from nmsk_ocp.recording.config import normalize_import_config, resolved_config
    cfg = load_config("import", os.path.join(CONFIGS, "import_demo.yaml"))
    cfg["out"] = str(tmp_path / "S3_lab.csv.gz")
    again = load_config("import", write_resolved_config("import", cfg))
    assert again == cfg and again.form == "recording" and again.to_yaml() == resolved_config(cfg)[1]
    osim = normalize_import_config({"opensim_ik": "ik.mot", "opensim_emg": "emg.sto", "map": "map.yaml",
                                    "out": str(tmp_path / "walk.csv.gz"), "window_s": [0, 1]}, "/lab")
    assert osim.form == "opensim" and "c3d" not in osim and osim.get("c3d") is None
    d = yaml.safe_load(open(write_resolved_config("import", osim)))
    assert set(d) == set(osim) and d["opensim_ik"] == "/lab/ik.mot" and d["window_s"] == [0.0, 1.0]
    assert normalize_import_config(d, "/elsewhere") == osim


def test_run_job_refuses_a_command_without_a_runner():
    from nmsk_ocp.jobs.run import JOBS, run_job
    assert "calibrate" in JOBS and "animate" not in JOBS
    with pytest.raises(DataError, match="unknown job 'animate'"):
        run_job("animate", {})


def test_nmsk_check_checks_a_config_file(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "nmsk_ocp.cli", "check", "--config", "calibrate",
                         os.path.join(CONFIGS, "calibrate_demo.yaml")], capture_output=True, text=True)
    assert ok.returncode == 0 and "a valid nmsk calibrate config" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "nmsk_ocp.cli", "check", "--config", "ocp",
                          os.path.join(CONFIGS, "calibrate_demo.yaml")], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown key 'subject'" in bad.stderr


def test_the_table_imports_nothing_heavy():
    code = ("import sys; from nmsk_ocp.cli import build_parser; build_parser(); "
            "print(','.join(m for m in ('casadi', 'scipy', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_run_job_writes_the_resolved_config_beside_the_results(tmp_path):
    """The runner path itself: nmsk import's job leaves <trial>.import.yaml beside the trial, and
    running that file again gives the same trial."""
    import numpy as np

    from nmsk_ocp.jobs.run import run_job
    from nmsk_ocp.trials.trial import load_trial
    cfg = load_config("import", os.path.join(CONFIGS, "import_demo.yaml"))
    cfg.update(out=str(tmp_path / "S3_lab.csv.gz"), figures=False)
    run_job("import", cfg, progress=False)
    first = load_trial(tmp_path / "S3_lab.csv.gz")
    again = load_config("import", tmp_path / "S3_lab.import.yaml")
    assert again == cfg
    run_job("import", again, progress=False)
    second = load_trial(tmp_path / "S3_lab.csv.gz")
    assert np.array_equal(first.angles_deg, second.angles_deg) and np.array_equal(first.emg, second.emg)

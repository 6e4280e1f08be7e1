"""The one config layer: every command's loader turns the same model section into the same
model, and the YAML reader refuses what a user could not have meant."""

from __future__ import annotations

import os

import numpy as np
import pytest
import yaml

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config import read_yaml
from nmsk_ocp.model.config import flat_model_config, model_config

DEMO = os.path.join(os.path.dirname(__file__), "..", "nmsk_ocp", "data", "demo", "S1")
SECTION = {"parameters": "thesis", "subject": os.path.join(DEMO, "S1.yaml"), "effects": ["activation_dynamics"],
           "muscle_model": "thesis"}


def _through_each_loader(tmp_path):
    """The model each command builds from the same section, by its own loader."""
    from nmsk_ocp.codegen import load_codegen_config
    from nmsk_ocp.diagnosis import ranking as diagnosis
    from nmsk_ocp.estimation import calibration_job as calibration_io
    from nmsk_ocp.ocp.build import build_model_from_config, config_from_dict
    trial = os.path.join(DEMO, "S1_squat.csv.gz")
    flat = {"model": SECTION["parameters"], "subject": SECTION["subject"], "effects": SECTION["effects"],
            "muscle_model": SECTION["muscle_model"]}
    models = {}
    cal = calibration_io.normalize_config({**flat, "trials": [trial]}, str(tmp_path))
    models["calibrate"] = calibration_io.build_from_config(cal)[0]
    dia = diagnosis.normalize_config({**{k: v for k, v in flat.items() if k != "effects"},
                                      "calibration": [trial], "validation": [trial]}, str(tmp_path))
    models["diagnose"] = dia["model_config"].with_effects(*SECTION["effects"]).build()
    ocp = config_from_dict({"model": SECTION, "horizon": 1.0, "goals": [{"type": "effort", "weight": 1.0}]},
                           base_dir=str(tmp_path))
    models["ocp"] = build_model_from_config(ocp)
    path = tmp_path / "codegen.yaml"
    path.write_text(f"model: {{parameters: thesis, subject: {SECTION['subject']}, effects: [activation_dynamics]}}\n")
    models["codegen"] = load_codegen_config(path).build_model()
    return models


def test_every_command_builds_the_same_model_from_one_section(tmp_path):
    models = _through_each_loader(tmp_path)
    ref = model_config(SECTION).build()
    for command, m in models.items():
        assert m.names == ref.names, command
        np.testing.assert_array_equal(np.asarray(m.p0), np.asarray(ref.p0), err_msg=command)
        assert m.function_names == ref.function_names, command
        assert [e.name for e in m.effects] == [e.name for e in ref.effects], command
        assert m.muscle_model == ref.muscle_model and m.fibre_velocity_form == ref.fibre_velocity_form, command


def test_calibrate_and_diagnose_take_every_model_key_of_the_one_section(tmp_path):
    # all nine keys of the model section, in the flat form, and a thesis subject by name: the
    # calibration's and the diagnosis's loaders build the model the ocp's nested section builds
    from nmsk_ocp.diagnosis.config import normalize_config as diagnosis_config
    from nmsk_ocp.estimation.calibration_job import build_from_config
    from nmsk_ocp.estimation.config import normalize_config as calibration_config
    from nmsk_ocp.ocp.build import build_model_from_config, config_from_dict
    trial = os.path.join(DEMO, "S1_squat.csv.gz")
    section = {"parameters": "consistent", "subject": "S2", "height": 1.8, "mass": 75.0,
               "effects": ["activation_dynamics"], "muscle_model": "degroote2016", "moment_arms": "length_gradient",
               "activation_smoothing": 0.05, "fibre_velocity": "thelen"}
    flat = {("model" if k == "parameters" else k): v for k, v in section.items()}
    ref = build_model_from_config(config_from_dict({"model": section, "horizon": 1.0,
                                                     "goals": [{"type": "effort", "weight": 1.0}]},
                                                    base_dir=str(tmp_path)))
    cal = build_from_config(calibration_config({**flat, "trials": [trial]}, str(tmp_path)))[0]
    dia_cfg = diagnosis_config({**{k: v for k, v in flat.items() if k != "effects"}, "calibration": [trial],
                                "validation": [trial]}, str(tmp_path))
    dia = dia_cfg["model_config"].with_effects("activation_dynamics").build()
    q = np.radians([[10.0], [-50.0], [40.0]])
    for m in (cal, dia):
        np.testing.assert_array_equal(np.asarray(m.p0), np.asarray(ref.p0))
        assert (m.muscle_model, m.fibre_velocity_form) == (ref.muscle_model, ref.fibre_velocity_form) == \
            ("degroote2016", "thelen")
        args = {"q": q, "qdot": np.full((3, 1), 0.3), "a": np.full((7, 1), 0.2)}
        np.testing.assert_array_equal(m.evaluate("joint_torques", **args)["tau"],
                                      ref.evaluate("joint_torques", **args)["tau"])


def test_a_saved_model_reloads_with_its_structure(tmp_path):
    from nmsk_ocp.model.assembly import build_model
    m = build_model("consistent", effects=["activation_dynamics"], activation_smoothing=0.05,
                    muscle_model="degroote2016")
    path = tmp_path / "m.yaml"
    m.to_parameters().save(path)
    again = model_config({"parameters": str(path)}).build()
    assert again.activation_smoothing == 0.05 and again.muscle_model == "degroote2016"
    np.testing.assert_array_equal(np.asarray(again.p0), np.asarray(m.p0))


def test_flat_and_nested_forms_agree():
    flat = flat_model_config({"model": "thesis", "subject": SECTION["subject"], "effects": ["activation_dynamics"],
                              "muscle_model": "thesis"})
    assert flat == model_config(SECTION)


@pytest.mark.parametrize("text, words", [
    ("a: 1\nb: 2\na: 3\n", ["'a'", "lines 1 and 3"]),
    ("a: [1, 2\n", ["not valid YAML"]),
    ("- 1\n- 2\n", ["mapping"]),
])
def test_bad_yaml_is_refused_naming_the_file(tmp_path, text, words):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(DataError) as e:
        read_yaml(path)
    assert str(path) in str(e.value)
    for w in words:
        assert w in str(e.value)


def test_binary_and_non_utf8_files_are_refused_and_a_bom_is_accepted(tmp_path):
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0")
    with pytest.raises(DataError, match="binary"):
        read_yaml(binary)
    latin = tmp_path / "l.yaml"
    latin.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(DataError, match="UTF-8"):
        read_yaml(latin)
    bom = tmp_path / "bom.yaml"
    bom.write_bytes("\ufeffmodel: thesis\n".encode("utf-8"))
    assert read_yaml(bom) == {"model": "thesis"}


def test_a_string_where_a_list_of_effects_is_expected_is_an_error():
    with pytest.raises(DataError, match="list of effect names"):
        model_config({"effects": "tendon_compliance"})


def test_model_section_values_are_checked_with_their_key_and_unit():
    with pytest.raises(DataError, match=r"model\.mass .*kg"):
        model_config({"mass": 5000})
    with pytest.raises(DataError, match="did you mean 'degroote2016'"):
        model_config({"muscle_model": "degrote2016"})
    with pytest.raises(DataError, match="did you mean 'effects'"):
        model_config({"efects": []})


def _calibrate_cfg(**changes):
    trial = os.path.join(DEMO, "S1_squat.csv.gz")
    return {"subject": os.path.join(DEMO, "S1.yaml"), "trials": [trial], **changes}


@pytest.mark.parametrize("changes, words", [
    ({"kinematics": {"cutoff_hz": "six"}}, ["kinematics.cutoff_hz", "not a number", "Hz"]),
    ({"kinematics": {"cutoff_hz": 0}}, ["kinematics.cutoff_hz", "out of range", "Hz"]),
    ({"kinematics": {"cutoff_hz": 80}}, ["kinematics.cutoff_hz", "[0.1, 40] Hz"]),
    ({"solver": {"max_iter": -1}}, ["solver.max_iter", "out of range"]),
    ({"solver": {"hesian": "exact"}}, ["solver.hesian", "did you mean 'hessian'"]),
    ({"target": "measurd"}, ["target", "did you mean 'measured'"]),
])
def test_calibration_config_values_are_checked_before_any_work(changes, words):
    from nmsk_ocp.estimation.calibration_job import normalize_config
    with pytest.raises(DataError) as e:
        normalize_config(_calibrate_cfg(**changes), ".", "cal.yaml")
    for w in words:
        assert w in str(e.value), str(e.value)


@pytest.mark.parametrize("changes, words", [
    ({"criterion": {"min_improvement": "big"}}, ["criterion.min_improvement", "not a number"]),
    ({"criterion": {"min_improvement": -1}}, ["criterion.min_improvement", "out of range"]),
    ({"greedy": "yes"}, ["greedy", "true or false"]),
    ({"effects": "tendon_compliance"}, ["effects", "list"]),
    ({"measurement": ["emg_ofset"]}, ["measurement", "unknown measurement hypothesis 'emg_ofset'",
                                      "did you mean 'emg_offset'", "emg_crosstalk"]),
    ({"detect": "joint_damping"}, ["detect", "all, none or a list", "[joint_damping]"]),
    ({"noise_floor": {"angle_drift_deg": -0.3}}, ["noise_floor.angle_drift_deg", "out of range", "deg"]),
    ({"noise_floor": {"drift_deg": 0.3}}, ["noise_floor.drift_deg", "did you mean 'angle_drift_deg'"]),
    ({"held_out": {"target": "trackng"}}, ["held_out.target", "tracking"]),
    ({"held_out": {"residual_sigma": 0.0}}, ["held_out.residual_sigma", "out of range", "N m"]),
])
def test_diagnosis_config_values_are_checked_before_any_work(changes, words):
    from nmsk_ocp.diagnosis.ranking import normalize_config
    trial = os.path.join(DEMO, "S1_squat.csv.gz")
    with pytest.raises(DataError) as e:
        normalize_config({"calibration": [trial], "validation": [trial], **changes}, ".", "dia.yaml")
    for w in words:
        assert w in str(e.value), str(e.value)


def test_diagnosis_config_reads_the_measurement_detect_and_noise_floor_keys():
    from nmsk_ocp.diagnosis.ranking import normalize_config
    trial = os.path.join(DEMO, "S1_squat.csv.gz")
    base = {"calibration": [trial], "validation": [trial]}
    c = normalize_config(base, ".", "dia.yaml")
    assert c["measurement"] is None and c["detect"] is None and c["noise_floor"] == {"angle_drift_deg": 0.0}
    assert c["held_out"] == {"target": "inverse_dynamics", "residual_sigma": 3.0}
    c = normalize_config({**base, "measurement": "none", "detect": ["emg_offset", "joint_damping"],
                          "noise_floor": {"angle_drift_deg": 0.3}}, ".", "dia.yaml")
    assert c["measurement"] == "none" and c["detect"] == ["emg_offset", "joint_damping"]
    assert c["noise_floor"]["angle_drift_deg"] == 0.3
    c = normalize_config({**base, "detect": "all", "measurement": ["emg_offset"]}, ".", "dia.yaml")
    assert c["detect"] == "all" and c["measurement"] == ["emg_offset"]


def _ocp_yaml(tmp_path, text):
    path = tmp_path / "ocp.yaml"
    path.write_text("model: {parameters: consistent}\nhorizon: 1.0\n" + text)
    return path


@pytest.mark.parametrize("text, words", [
    ("goals: [{type: effort, weight: -1}]\n", ["goals[0]", "weight", "out of range"]),
    ("goals: [{type: effort}]\nsolver: {max_iter: -1}\n", ["solver.max_iter", "out of range"]),
    ("goals: [{type: effort}]\ntranscription: {n_intervals: 0}\n", ["transcription.n_intervals"]),
    ("goals: [{type: effort}]\ntranscription: {scheme: hermit-simpson}\n", ["did you mean 'hermite-simpson'"]),
])
def test_ocp_config_values_are_checked_before_any_work(tmp_path, text, words):
    from nmsk_ocp.ocp.build import load_config
    with pytest.raises(DataError) as e:
        load_config(_ocp_yaml(tmp_path, text))
    for w in words:
        assert w in str(e.value), str(e.value)


def test_a_huge_ocp_is_refused_with_its_estimate_and_the_flag_that_lifts_it(tmp_path):
    from nmsk_ocp.cli import main
    path = _ocp_yaml(tmp_path, "goals: [{type: effort}]\ntranscription: {n_intervals: 10000000}\n")
    from nmsk_ocp.ocp.build import check_size, load_config
    with pytest.raises(DataError, match="--allow-large") as e:
        check_size(load_config(path))
    assert "NLP variables" in str(e.value) and "MB" in str(e.value)
    assert main(["ocp", str(path)]) == 2



@pytest.mark.parametrize("name", ["ocp_hold_posture", "ocp_compliant"])
def test_the_size_estimate_bounds_what_the_transcription_builds(name):
    from nmsk_ocp.ocp.build import build_problem, estimate_size, load_config
    cfg = load_config(os.path.join(os.path.dirname(__file__), "..", "configs", f"{name}.yaml"))
    nlp = build_problem(cfg).transcript.nlp
    est = estimate_size(cfg)
    assert nlp["x"].numel() <= est["variables"] <= 1.5 * nlp["x"].numel()


# ---------------------------------------------------------------------- checking a config is cheap

CONFIGS = os.path.join(os.path.dirname(__file__), "..", "configs")
#: every shipped config of a job, with the job that reads it
SHIPPED = {"synth_demo": "synth", "synth_hidden": "synth", "calibrate_demo": "calibrate",
           "calibrate_lab_demo": "calibrate", "diagnose_demo": "diagnose", "diagnose_lab_demo": "diagnose",
           "ocp_hold_posture": "ocp", "ocp_compliant": "ocp", "bracing_surge": "ocp", "codegen_S1": "codegen",
           "study_demo": "study", "import_demo": "import", "identify_strategy_demo": "identify-strategy"}
HEAVY = ("casadi", "scipy", "matplotlib")


def test_every_shipped_job_config_is_listed():
    jobs = {"synth", "calibrate", "diagnose", "ocp", "codegen", "study"}
    assert set(SHIPPED.values()) == jobs | {"import", "identify-strategy"}
    assert {f[:-5] for f in os.listdir(CONFIGS) if f.endswith(".yaml")} == set(SHIPPED)


def lab_demo_config(name, folder):
    """``configs/<name>.yaml`` as it is, but for the trial ``nmsk import configs/import_demo.yaml``
    writes (absent from a fresh clone): a shipped demo trial in its place, in ``folder``."""
    import shutil

    import yaml
    cfg = yaml.safe_load(open(os.path.join(CONFIGS, f"{name}.yaml")))
    trial = os.path.join(folder, "S3_lab.csv.gz")
    shutil.copy(os.path.join(CONFIGS, "..", "nmsk_ocp", "data", "demo", "S3", "S3_squat.csv.gz"), trial)
    key = "trials" if "trials" in cfg else "calibration"
    cfg[key] = [trial]
    cfg["subject"] = os.path.abspath(os.path.join(CONFIGS, cfg["subject"]))
    cfg["validation"] = [os.path.abspath(os.path.join(CONFIGS, v)) for v in cfg["validation"]]
    cfg["out"] = os.path.join(folder, "out")
    path = os.path.join(folder, f"{name}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(cfg, f)
    return path


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_checking_a_shipped_config_imports_no_casadi_scipy_or_matplotlib(name, tmp_path):
    """In a fresh process, validating a config must not pay for the physics' imports."""
    import subprocess
    import sys
    path = os.path.join(CONFIGS, f"{name}.yaml")
    if "lab_demo" in name and not os.path.exists(os.path.join(CONFIGS, "..", "results", "import_demo",
                                                              "S3_lab.csv.gz")):
        path = lab_demo_config(name, str(tmp_path))
    check = f"from nmsk_ocp.jobs import check_config; check_config({SHIPPED[name]!r}, {path!r}); "
    code = f"import sys; {check}print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"checking {name}.yaml imported {out.stdout.strip()}"


def test_a_model_with_a_measurement_effect_builds_in_a_fresh_process():
    # the measurement effects live outside the library; building a model registers them, so a model
    # file or config that switches one on needs nothing else imported first
    import subprocess
    import sys
    code = ("import nmsk_ocp as nm; m = nm.build_model('consistent', effects=['emg_offset', 'emg_crosstalk']); "
            "import numpy as np; E = np.full((7, 4), 0.2); "
            "p = m.pvector(**{'emg_offset.SOL': 0.05}); "
            "print(float(m.activations(E, 0.01, p)[6, -1] < m.activations(E, 0.01)[6, -1]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "1.0"


def test_name_registries_equal_the_classes_names():
    import inspect

    from nmsk_ocp.base import registry
    from nmsk_ocp.diagnosis.hypotheses import DEFAULT_PARAMETERS, PARAMETER_PREFIX
    from nmsk_ocp.model.effects import LIBRARY
    from nmsk_ocp.ocp.goals import GOAL_TYPES
    from nmsk_ocp.ocp.problem import TENDON_DYNAMICS

    assert tuple(c.name for c in LIBRARY) == registry.LIBRARY_EFFECTS
    assert registry.effect_names()[:len(LIBRARY)] == list(registry.LIBRARY_EFFECTS)
    from nmsk_ocp.model.measurement_effects import MEASUREMENT_EFFECTS
    assert tuple(c.name for c in MEASUREMENT_EFFECTS) == registry.MEASUREMENT_NAMES
    assert tuple(GOAL_TYPES) == registry.GOAL_NAMES
    extra = {"posture_tracking": ["reference_deg"], "kinematics_tracking": ["trial", "cutoff_hz"],
             "emg_tracking": ["trial"]}
    for name, cls in GOAL_TYPES.items():
        params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
        if name in ("kinematics_tracking", "emg_tracking"):
            params = [p for p in params if p not in ("time", "q", "emg")]     # given by the trial
        assert registry.GOAL_KEYS[name] == tuple(["type"] + params + extra.get(name, [])), name
    assert TENDON_DYNAMICS == registry.TENDON_DYNAMICS
    assert (DEFAULT_PARAMETERS, PARAMETER_PREFIX) == (registry.DEFAULT_PARAMETERS, registry.PARAMETER_PREFIX)


def test_lazy_packages_export_each_modules_names():
    import importlib

    for pkg in ("nmsk_ocp.codegen", "nmsk_ocp.study", "nmsk_ocp.recording"):
        package = importlib.import_module(pkg)
        for name, where in package.PUBLIC.items():
            assert getattr(package, name) is not None, (pkg, name)
        for mod in {m for m in package.PUBLIC.values() if not m.startswith(".")}:
            module = importlib.import_module(f"{pkg}.{mod}")
            if hasattr(module, "__all__"):
                assert set(module.__all__) <= set(package.PUBLIC), (pkg, mod)
        assert set(package.__all__) <= set(package.PUBLIC)


def test_the_checkers_names_are_one_copy():
    """The stage modules and ocp.identify_config hold the checkers' own objects, not copies."""
    from nmsk_ocp.ocp.inverse import candidates as identify_config
    from nmsk_ocp.ocp.inverse import config as identify
    from nmsk_ocp.recording import config, deck_pose, emg, markers, sync
    for name in ("IdentifyConfig", "load_identify_config", "identify_config_from_dict", "TOP_KEYS", "KKT"):
        assert getattr(identify_config, name) is getattr(identify, name), name
    for module, names in ((emg, ("EMG_DEFAULTS", "EMG_KEYS", "emg_config")), (markers, ("MARKER_DEFAULTS",)),
                          (deck_pose, ("DECK_DEFAULTS", "DECK_KEYS", "SOURCES")),
                          (sync, ("SYNC_DEFAULTS", "SYNC_KEYS", "METHODS"))):
        for name in names:
            assert getattr(module, name) is getattr(config, name), (module.__name__, name)


def test_identify_checker_checks_goal_keys_and_the_builder_their_values():
    import yaml

    from nmsk_ocp.ocp.inverse.candidates import candidate_goals
    from nmsk_ocp.ocp.inverse.config import identify_config_from_dict
    d = yaml.safe_load(open(os.path.join(CONFIGS, "identify_strategy_demo.yaml")))
    with pytest.raises(DataError, match="exponnt"):
        identify_config_from_dict({**d, "goals": [{"type": "effort", "exponnt": 2}]}, base_dir=CONFIGS)
    cfg = identify_config_from_dict({**d, "goals": [{"type": "effort", "exponent": -1}]}, base_dir=CONFIGS)
    with pytest.raises(DataError, match="exponent must be > 0"):
        candidate_goals(cfg)


def test_synth_config_keys_are_the_generators():
    from nmsk_ocp.synth import config as synth_config
    from nmsk_ocp.synth import generator as synth
    for key in ("SYNTH_KEYS", "SUBJECT_KEYS", "TRIAL_KEYS", "NOISE_KEYS"):
        assert getattr(synth, key) == getattr(synth_config, key), key


def test_an_unknown_effect_is_named_alike_by_the_config_layer_and_the_effects():
    from nmsk_ocp.base.registry import check_effect_name
    from nmsk_ocp.model.effects import get_effect
    with pytest.raises(DataError) as by_registry:
        check_effect_name("tendon_complance")
    with pytest.raises(DataError) as by_effects:
        get_effect("tendon_complance")
    assert str(by_registry.value) == str(by_effects.value)
    assert "did you mean 'tendon_compliance'" in str(by_registry.value)


def test_synth_noise_takes_one_emg_offset_per_channel():
    from nmsk_ocp.synth.config import check_synth_config
    cfg = yaml.safe_load(open(os.path.join(CONFIGS, "synth_demo.yaml")))
    cfg.setdefault("noise", {})["emg_offset"] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.02]      # SOL only
    check_synth_config(cfg, "synth.yaml")
    cfg["noise"]["emg_offset"] = [0.01, 0.02]
    with pytest.raises(DataError, match=r"synth.yaml: noise.emg_offset must be one number or a list of 7 \(GLU"):
        check_synth_config(cfg, "synth.yaml")


@pytest.mark.parametrize("flags, words", [
    (["--angle-drift-deg", "-0.3"], ["noise_floor.angle_drift_deg", "out of range"]),
    (["--measurement", "emg_ofset"], ["unknown measurement hypothesis 'emg_ofset'", "did you mean 'emg_offset'"]),
    (["--held-out", "tracking", "--residual-sigma", "-1"], ["held_out.residual_sigma", "out of range"]),
])
def test_diagnose_noise_flags_over_a_config_are_checked(flags, words, capsys):
    from nmsk_ocp.cli import main
    assert main(["diagnose", os.path.join(CONFIGS, "diagnose_demo.yaml"), *flags]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err, err

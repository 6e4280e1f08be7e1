"""Malformed inputs, thrown by the thousand: every loader answers with a DataError that names
a key, a column or the file, and never with another exception; valid inputs generated within
the schemas are accepted. Files that are not what they claim are refused by name."""

from __future__ import annotations

import copy
import gzip
import os
import string

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nmsk_ocp.base.errors import DataError, SolverError

ROOT = os.path.join(os.path.dirname(__file__), "..")
CONFIGS = os.path.join(ROOT, "configs")
DEMO = os.path.join(ROOT, "nmsk_ocp", "data", "demo", "S1")
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

#: values a user might type by mistake
JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10**9, 10**9), st.floats(allow_nan=True),
                 st.text(string.printable, max_size=12), st.lists(st.integers(-3, 3), max_size=3),
                 st.dictionaries(st.sampled_from(["x", "weight", "path"]), st.integers(-2, 2), max_size=2))


def _load(loader, path):
    from nmsk_ocp.codegen import load_codegen_config
    from nmsk_ocp.diagnosis.ranking import load_config as diagnose
    from nmsk_ocp.estimation.calibration_job import load_config as calibrate
    from nmsk_ocp.jobs.run import load_job_config
    from nmsk_ocp.model.parameters import load_parameters
    from nmsk_ocp.model.subject import load_subject
    from nmsk_ocp.ocp.build import load_config as ocp
    from nmsk_ocp.study import load_study
    return {"calibrate": calibrate, "diagnose": diagnose, "ocp": ocp, "codegen": load_codegen_config,
            "study": load_study, "model": load_parameters, "subject": load_subject,
            "synth": lambda p: load_job_config("synth", p)}[loader](path)


SHIPPED = {"calibrate": "calibrate_demo.yaml", "diagnose": "diagnose_demo.yaml", "ocp": "bracing_surge.yaml",
           "codegen": "codegen_S1.yaml", "study": "study_demo.yaml", "model": "models/benchmark_thesis.yaml",
           "subject": os.path.join("..", "nmsk_ocp", "data", "demo", "S1", "S1.yaml"), "synth": "synth_hidden.yaml"}


def _paths(d, prefix=()):
    """Every key path of a nested mapping (lists by index)."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _paths(v, prefix + (i,))


def _set(d, path, value):
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value


def _absolute(d, folder):
    # the mutated copy lives in a temporary folder: make the shipped relative paths absolute
    if isinstance(d, dict):
        return {k: _absolute(v, folder) for k, v in d.items()}
    if isinstance(d, list):
        return [_absolute(v, folder) for v in d]
    if isinstance(d, str) and (d.startswith("..") or d.endswith((".yaml", ".csv.gz"))) and "{" not in d:
        cand = os.path.normpath(os.path.join(folder, d))
        return cand if os.path.exists(cand) else d
    return d


def _assert_named(err, path, file):
    text = str(err)
    named = str(file) in text or any(str(k) in text for k in path if not isinstance(k, int))
    assert named, f"the message names neither the file nor the key {path}: {text}"


COUNT = {"cases": 0}


@pytest.mark.parametrize("loader", sorted(SHIPPED))
@SETTINGS
@given(data=st.data())
def test_a_mutated_config_is_loaded_or_refused_by_name(loader, data, tmp_path):
    src = os.path.join(CONFIGS, SHIPPED[loader])
    base = _absolute(yaml.safe_load(open(src)), os.path.dirname(src))
    d = copy.deepcopy(base)
    paths = list(_paths(d))
    path = data.draw(st.sampled_from(paths), label="key")
    mode = data.draw(st.sampled_from(["value", "unknown_key", "delete"]), label="mode")
    if mode == "value":
        _set(d, path, data.draw(JUNK, label="value"))
    elif mode == "unknown_key":
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        if isinstance(parent, dict):
            parent[str(path[-1]) + "x"] = 1
    else:
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        del parent[path[-1]]
    f = tmp_path / f"{loader}.yaml"
    f.write_text(yaml.safe_dump(d))
    COUNT["cases"] += 1
    try:
        _load(loader, f)
    except (DataError, SolverError) as e:
        _assert_named(e, path + ((str(path[-1]) + "x"),) if mode == "unknown_key" else path, f)


@pytest.mark.parametrize("loader", sorted(SHIPPED))
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.binary(min_size=1, max_size=200))
def test_bytes_as_a_config_are_refused_by_name(loader, blob, tmp_path):
    f = tmp_path / "junk.yaml"
    f.write_bytes(blob)
    try:
        _load(loader, f)
    except (DataError, SolverError) as e:
        assert str(f) in str(e), str(e)


@SETTINGS
@given(cutoff=st.floats(0.1, 40.0), max_iter=st.integers(1, 1000), tol=st.floats(1e-12, 0.1),
       hessian=st.sampled_from(["gauss-newton", "exact"]))
def test_valid_calibration_sections_within_the_schema_are_accepted(cutoff, max_iter, tol, hessian):
    from nmsk_ocp.estimation.calibration_job import normalize_config
    cfg = normalize_config({"subject": os.path.join(DEMO, "S1.yaml"), "trials": [os.path.join(DEMO, "S1_squat.csv.gz")],
                            "kinematics": {"cutoff_hz": cutoff},
                            "solver": {"max_iter": max_iter, "tol": tol, "hessian": hessian}}, ".", "c.yaml")
    assert cfg["kinematics"]["cutoff_hz"] == cutoff and cfg["solver"]["max_iter"] == max_iter


# ------------------------------------------------------------------ trials


def _small_trial_text():
    from nmsk_ocp.trials.trial import load_trial, save_trial
    tr = load_trial(os.path.join(DEMO, "S1_squat.csv.gz"))
    return tr, save_trial, load_trial


@SETTINGS
@given(data=st.data())
def test_a_mutated_trial_is_loaded_or_refused_naming_the_column(data, tmp_path):
    from nmsk_ocp.trials.trial import load_trial
    lines = gzip.open(os.path.join(DEMO, "S1_squat.csv.gz"), "rt").read().splitlines()[:200]
    header = lines[0].split(",")
    mode = data.draw(st.sampled_from(["cell", "drop_column", "truncate", "swap_rows"]), label="mode")
    col = data.draw(st.integers(0, len(header) - 1), label="column")
    row = data.draw(st.integers(1, len(lines) - 1), label="row")
    if mode == "cell":
        cells = lines[row].split(",")
        cells[col] = data.draw(st.sampled_from(["", "nan", "abc", "1e400", "-5", "1,5"]), label="cell")
        lines[row] = ",".join(cells)
    elif mode == "drop_column":
        lines = [",".join(c for j, c in enumerate(line.split(",")) if j != col) for line in lines]
    elif mode == "truncate":
        lines = lines[:data.draw(st.integers(1, 20), label="rows")]
    else:
        lines[row], lines[1] = lines[1], lines[row]
    f = tmp_path / "t.csv"
    f.write_text("\n".join(lines) + "\n")
    COUNT["cases"] += 1
    try:
        load_trial(f)
    except DataError as e:
        text = str(e)
        assert str(f) in text, text
        if mode in ("cell", "drop_column") and "rows" not in text:
            assert header[col] in text or "time" in text or "row" in text, text


def test_a_truncated_or_corrupted_gzip_trial_is_refused_by_name(tmp_path):
    from nmsk_ocp.trials.trial import load_trial
    raw = open(os.path.join(DEMO, "S1_squat.csv.gz"), "rb").read()
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(raw[: len(raw) // 2])
    bad = tmp_path / "bad.csv.gz"
    bad.write_bytes(raw[:20] + bytes(b ^ 0x5A for b in raw[20:200]) + raw[200:])
    for f in (cut, bad):
        with pytest.raises(DataError, match="truncated or corrupted") as e:
            load_trial(f)
        assert str(f) in str(e.value)


def test_a_bom_is_accepted_and_time_in_milliseconds_is_refused(tmp_path):
    from nmsk_ocp.trials.trial import load_trial
    text = gzip.open(os.path.join(DEMO, "S1_squat.csv.gz"), "rt").read()
    bom = tmp_path / "bom.csv"
    bom.write_text("\ufeff" + text, encoding="utf-8")
    assert load_trial(bom).rate == pytest.approx(100.0)
    lines = text.splitlines()
    ms = [lines[0]] + [",".join([repr(round(float(r.split(",")[0]) * 1000, 6))] + r.split(",")[1:])
                       for r in lines[1:]]
    f = tmp_path / "ms.csv"
    f.write_text("\n".join(ms) + "\n")
    with pytest.raises(DataError, match="milliseconds"):
        load_trial(f)


def test_a_trial_too_short_for_the_filter_says_the_minimum(tmp_path):
    from nmsk_ocp.trials.trial import MIN_SAMPLES, load_trial
    lines = gzip.open(os.path.join(DEMO, "S1_squat.csv.gz"), "rt").read().splitlines()
    f = tmp_path / "short.csv"
    f.write_text("\n".join(lines[:3]) + "\n")
    with pytest.raises(DataError, match=f"at least {MIN_SAMPLES}"):
        load_trial(f)
    from nmsk_ocp.signals.processing import butter_lowpass
    with pytest.raises(DataError, match="at least 10"):
        butter_lowpass(np.ones(5), 100.0, 6.0)


def test_the_property_tests_ran_cases():
    # hypothesis ran the generated cases above in this process (reported in the closing line)
    assert COUNT["cases"] > 0 or os.environ.get("PYTEST_XDIST_WORKER")


@pytest.mark.parametrize("changes, words", [
    ({"rate": -100}, ["rate", "out of range"]),
    ({"rate": 10_000_000}, ["rate", "out of range"]),
    ({"seed": -1}, ["seed", "out of range"]),
    ({"noise": {"emg": -0.05}}, ["noise.emg", "out of range"]),
    ({"trials": [{"name": "squat", "duration": 0}]}, ["trials[0].duration", "out of range"]),
    ({"subjects": [{"subject": "S1", "fiso_scale": "random", "fiso_scale_range": [1.2, 0.8]}]},
     ["fiso_scale_range", "reversed"]),
    ({"subjects": [{"subject": "S1", "effects": "tendon_compliance"}]}, ["effects", "string"]),
])
def test_synth_config_values_are_checked_before_generating(changes, words):
    from nmsk_ocp.synth.config import check_synth_config
    cfg = {"subjects": ["S1"], "trials": [{"name": "squat", "kind": "squat", "duration": 10.0}], **changes}
    with pytest.raises(DataError) as e:
        check_synth_config(cfg, "synth.yaml")
    for w in words:
        assert w in str(e.value), str(e.value)


def test_a_huge_synth_data_set_is_refused_with_its_size_and_the_flag():
    from nmsk_ocp.synth.config import MAX_SAMPLES, check_synth_config
    cfg = {"subjects": ["S1", "S2"], "trials": [{"name": "long", "kind": "sway", "duration": 3600.0}],
           "rate": 1000.0}
    with pytest.raises(DataError, match="--allow-large"):
        check_synth_config(cfg)
    assert check_synth_config(cfg, allow_large=True)["samples"] == 2 * (3600 * 1000 + 1) > MAX_SAMPLES

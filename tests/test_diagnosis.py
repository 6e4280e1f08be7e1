"""Diagnosis on data with a hidden effect: for every effect of the library, data made by a truth
model with that effect (random magnitude inside its realistic range, seeded, a different subject
each) and diagnosed with the base model against the library's effects: the verdict is that effect,
and adding it closes at least half of the gap between the base model and the truth model on the
held-out trials. Data with no hidden effect: the verdict is "none"."""

import json

import pytest

from nmsk_ocp.diagnosis.ranking import diagnose, pooled, residuals
from nmsk_ocp.estimation.calibration import prepare_trial
from nmsk_ocp.model.effects import LIBRARY
from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, hidden_effect_truth

NOISE = NoiseSpec(emg=0.03, angle_deg=0.01, metabolic=0.0)
CASES = [c.name for c in LIBRARY] + ["none"]


def hidden_effect_data(effect, seed):
    """Two calibration trials (squat, surge-chirp sway) and two validation trials (a slower squat,
    the combined multisine) of a thesis subject whose truth model hides ``effect``."""
    subject, truth, effects = hidden_effect_truth(effect, seed)
    # 10 s trials: fatigue needs time to accumulate, and a weak unmodelled muscle needs data not
    # to be absorbed by the Fiso scales (with 6 s trials both go undetected)
    specs = [TrialSpec("cal_squat", "squat", duration=10.0),
             TrialSpec("cal_sway", "sway", duration=10.0, deck={"profile": "surge_chirp"}, deck_start=60.0),
             TrialSpec("val_squat", "squat", duration=10.0, period=3.0),
             TrialSpec("val_sway", "sway", duration=20.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=NOISE, seed=seed * 10 + i)[0], truth)
              for i, s in enumerate(specs)]
    return subject, truth, effects, trials[:2], trials[2:]


@pytest.mark.slow
@pytest.mark.parametrize("effect", CASES)
def test_hidden_effect_is_found_and_closes_the_gap(effect, tmp_path):
    seed = CASES.index(effect) + 1
    subject, truth, effects, cal, val = hidden_effect_data(effect, seed)
    # The library's effects only: effects against parameter hypotheses is the next section's case
    # (eight parameter fits more per case would double this test's time). tendon_compliance competes
    # in its own case and in the control only: its fit (fibre lengths through a Newton solve at every
    # sample, 20 Ipopt iterations of a few seconds each) takes longer than the other nine together,
    # and benchmarks/bench_diagnosis.py ranks it in every case. These data have no EMG offsets or
    # crosstalk: the measurement hypotheses have their own cases (tests/test_noise_floor.py).
    candidates = [c.name for c in LIBRARY if c.name != "tendon_compliance" or effect in ("tendon_compliance", "none")]
    d = diagnose("consistent", subject, cal, val, effects=candidates, candidate_parameters="none", measurement="none",
                 progress=None, out=str(tmp_path))
    assert d["verdict"] == effect, (effect, [(e["effect"], e["improvement"], e["significant"])
                                             for e in d["ranking"]])
    saved = json.loads((tmp_path / "diagnosis.json").read_text())
    assert saved["verdict"] == effect and set(saved["baseline"]["rmse"]) == {"ankle", "knee", "hip"}
    assert (tmp_path / "report.md").exists() and (tmp_path / "ranking.png").exists()
    if effect == "none":
        return
    truth_norm = pooled(residuals(truth, val))["norm"]
    entry = next(e for e in d["ranking"] if e["effect"] == effect)
    gap = d["baseline"]["norm"] - truth_norm
    assert gap > 0
    assert (d["baseline"]["norm"] - entry["norm"]) >= 0.5 * gap, (entry["norm"], d["baseline"]["norm"], truth_norm)
    assert entry["evidence"].startswith(f"adding {effect} cuts the held-out error by")


# ----------------------------------------------------------------------------- the open vocabulary
# One small case per kind (a single effect, a pair of simultaneous causes, a parameter-level truth,
# a control), at the moderate noise level and magnitudes of nmsk_ocp.synth (MODERATE_NOISE,
# MODERATE_RANGES, PARAMETER_RANGES): short trials and a few candidates of both kinds each.

FEW_EFFECTS = ["electromechanical_delay", "activation_dynamics", "joint_damping", "passive_joint_moment"]
FEW_PARAMETERS = ["curves.vmax", "curves.gammaL", "curves.e0", "L0"]


def moderate_data(effects, parameters, seed, duration=6.0):
    """A squat and a surge-chirp sway to calibrate on, a slower squat and the combined multisine
    held out, of a thesis subject whose truth hides ``effects`` and ``parameters``."""
    from nmsk_ocp.synth.generator import MODERATE_NOISE, hidden_truth
    subject, truth, record = hidden_truth(effects, parameters, seed)
    specs = [TrialSpec("cal_squat", "squat", duration=duration),
             TrialSpec("cal_sway", "sway", duration=duration, deck={"profile": "surge_chirp"}, deck_start=60.0),
             TrialSpec("val_squat", "squat", duration=duration, period=3.0),
             TrialSpec("val_sway", "sway", duration=2 * duration, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=MODERATE_NOISE, seed=seed * 10 + i)[0], truth)
              for i, s in enumerate(specs)]
    return subject, truth, record, trials[:2], trials[2:]


def gap_closed(d, truth, val, norm):
    truth_norm = pooled(residuals(truth, val))["norm"]
    gap = d["baseline"]["norm"] - truth_norm
    assert gap > 0
    return (d["baseline"]["norm"] - norm) / gap


@pytest.mark.slow
def test_single_effect_among_effects_and_parameters(tmp_path):
    subject, truth, record, cal, val = moderate_data(["joint_damping"], [], seed=21)
    d = diagnose("consistent", subject, cal, val, effects=FEW_EFFECTS, candidate_parameters=FEW_PARAMETERS,
                 progress=None, out=str(tmp_path), workers=2)
    assert d["verdict"] == "joint_damping", [(e["effect"], e["improvement"], e["significant"]) for e in d["ranking"]]
    kinds = {e["kind"] for e in d["ranking"]}
    assert kinds == {"effect", "parameter"} and len(d["ranking"]) == len(FEW_EFFECTS) + len(FEW_PARAMETERS)
    entry = next(e for e in d["ranking"] if e["effect"] == "joint_damping")
    assert gap_closed(d, truth, val, entry["norm"]) >= 0.5
    assert set(entry["nominal"]) == set(entry["parameters"]) == {"ankle", "knee", "hip"}
    un = d["unexplained"]
    assert un["after"] == ["joint_damping"] and un["norm"] == pytest.approx(entry["norm"], rel=1e-3)
    assert 0 < un["fraction_of_baseline"] < 1 and un["joint"] in ("ankle", "knee", "hip") and un["hint"]
    report = (tmp_path / "report.md").read_text()
    assert report.splitlines()[2].startswith("**What stays unexplained:**")
    assert (tmp_path / "unexplained_state.png").exists()


@pytest.mark.slow
def test_greedy_finds_two_simultaneous_causes():
    subject, truth, record, cal, val = moderate_data(["passive_joint_moment", "joint_damping"], [], seed=22)
    # each cause with a look-alike among the candidates: L0 for the passive moment, vmax for damping
    d = diagnose("consistent", subject, cal, val, effects=["joint_damping", "passive_joint_moment"],
                 candidate_parameters=["L0", "curves.vmax"], greedy=True, progress=None, workers=2)
    g = d["greedy"]
    assert sorted(g["selected"]) == ["joint_damping", "passive_joint_moment"], (g, d["rank_together"])
    assert g["steps"][0]["added"] == d["verdict"] and all(s["significant"] for s in g["steps"])
    assert g["steps"][-1]["norm"] == g["norm"] and g["steps"][-1]["effects"] == g["selected"]
    assert gap_closed(d, truth, val, g["norm"]) >= 0.5
    assert d["unexplained"]["after"] == g["selected"]


@pytest.mark.slow
def test_parameter_level_truth_is_a_parameter_verdict():
    subject, truth, record, cal, val = moderate_data([], ["curves.vmax"], seed=23)
    d = diagnose("consistent", subject, cal, val, effects=["joint_damping", "passive_joint_moment"],
                 candidate_parameters=FEW_PARAMETERS, progress=None, workers=2)
    assert d["verdict"] == "parameter:curves.vmax", [(e["effect"], e["improvement"], e["significant"])
                                                     for e in d["ranking"]]
    entry = next(e for e in d["ranking"] if e["effect"] == d["verdict"])
    assert entry["kind"] == "parameter" and entry["nominal"]["curves.vmax"] == 10.0
    assert gap_closed(d, truth, val, entry["norm"]) >= 0.5
    # the calibrated value moves from nominal toward the truth
    assert abs(entry["parameters"]["curves.vmax"] - record["parameters"]["curves.vmax"]) < \
        abs(10.0 - record["parameters"]["curves.vmax"])


@pytest.mark.slow
def test_control_without_a_hidden_cause_says_none():
    subject, truth, record, cal, val = moderate_data([], [], seed=24)
    d = diagnose("consistent", subject, cal, val, effects=FEW_EFFECTS, candidate_parameters=FEW_PARAMETERS,
                 greedy=True, progress=None, workers=2)
    assert d["verdict"] == "none", [(e["effect"], e["improvement"], e.get("delta_bic")) for e in d["ranking"]]
    assert "greedy" not in d and d["unexplained"]["after"] == []
    assert d["unexplained"]["fraction_of_baseline"] == pytest.approx(1.0)


def test_parameter_hypotheses_are_named_and_bounded_by_the_specs():
    import nmsk_ocp as nm
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.diagnosis.ranking import parameter_hypothesis
    from nmsk_ocp.model.parameters import base_specs
    model = nm.build_model("consistent")
    h = parameter_hypothesis(model, "parameter:curves.vmax")
    spec = base_specs()["curves.vmax"]
    assert h.name == "parameter:curves.vmax" and h.kind == "parameter"
    assert [(f.targets, f.lower, f.upper, f.scale) for f in h.free] == [(("curves.vmax",), spec.lower, spec.upper,
                                                                         False)]
    ls = parameter_hypothesis(model, "Ls")
    assert len(ls.free) == 7 and all(f.upper - f.lower == pytest.approx(0.06) or f.lower == -0.5 for f in ls.free)
    hat = parameter_hypothesis(model, "anthropometry.hat")
    assert {f.name for f in hat.free} == {f"anthropometry.hat.{k}" for k in ("mass", "length", "com", "gyration")}
    with pytest.raises(DataError, match="unknown parameter hypothesis 'curves.vmx'.*curves.vmax"):
        parameter_hypothesis(model, "curves.vmx")


def test_a_detect_name_that_is_no_hypothesis_of_the_run_is_an_error_before_any_fit():
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.synth.generator import hidden_truth
    subject, truth, _ = hidden_truth([], [], seed=2)
    t = prepare_trial(generate_trial(truth, TrialSpec("squat", "squat", duration=3.0),
                                     noise=NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0))[0], truth)
    with pytest.raises(DataError, match="detect: passive_joint_moment not among.*emg_offset.*joint_damping"):
        diagnose("consistent", subject, [t], [t], effects=["joint_damping"], candidate_parameters="none",
                 detect=["passive_joint_moment"], progress=None, workers=1)


def test_candidates_config_key(tmp_path):
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.diagnosis.ranking import DEFAULT_PARAMETERS, normalize_config
    t = tmp_path / "t.csv"
    t.write_text("x")
    base = {"calibration": [str(t)], "validation": [str(t)]}
    cfg = normalize_config(dict(base), str(tmp_path))
    assert cfg["candidates"] == {"effects": "all", "parameters": list(DEFAULT_PARAMETERS)} and cfg["workers"] is None
    cfg = normalize_config({**base, "effects": ["joint_damping"], "candidates": {"parameters": ["curves.vmax"]},
                            "workers": 2}, str(tmp_path))
    assert cfg["candidates"] == {"effects": ["joint_damping"], "parameters": ["curves.vmax"]} and cfg["workers"] == 2
    assert normalize_config({**base, "candidates": {"parameters": "none"}}, str(tmp_path))["candidates"][
        "parameters"] == []
    with pytest.raises(DataError, match="unknown parameter 'curves.vmx'"):
        normalize_config({**base, "candidates": {"parameters": ["curves.vmx"]}}, str(tmp_path))
    with pytest.raises(DataError, match="candidates"):
        normalize_config({**base, "candidates": {"effect": "all"}}, str(tmp_path))


def test_unexplained_names_the_regressor_the_rest_follows():
    import numpy as np

    from nmsk_ocp.diagnosis.ranking import analyse_unexplained, rank_together
    rng = np.random.default_rng(0)
    n = 4000
    vel = np.sin(np.linspace(0, 40, n))
    R = 0.1 * rng.standard_normal((3, n))
    R[1] += 2.0 * vel
    regs = {j: {"joint_angle": rng.standard_normal(n), "angular_velocity": vel if j == "knee" else
                rng.standard_normal(n)} for j in ("ankle", "knee", "hip")}
    u = analyse_unexplained({"t": R}, regs, baseline_norm=4.0)
    assert (u["joint"], u["follows"]) == ("knee", "angular_velocity") and u["r2"] > 0.9
    assert "damping" in u["hint"] and "knee" in u["hint"]
    noise = analyse_unexplained({"t": 0.1 * rng.standard_normal((3, n))}, regs, baseline_norm=4.0)
    assert "noise" in noise["hint"]
    e = [{"effect": "a", "improvement": 0.2}, {"effect": "b", "improvement": 0.1}, {"effect": "c", "improvement": 0.1}]
    together = rank_together({"a": vel, "b": 0.5 * vel + 0.01 * rng.standard_normal(n), "c": np.cos(vel * 9)}, e)
    assert [x[:2] for x in together] == [["a", "b"]]


def test_diagnose_flags_set_the_candidates_and_workers(tmp_path, monkeypatch):
    from nmsk_ocp.cli import build_parser
    from nmsk_ocp.diagnosis import ranking as diagnosis
    t = tmp_path / "t.csv"
    t.write_text("x")
    seen = {}

    def fake(cfg, progress=print):
        seen.update(cfg)
        raise SystemExit(0)
    monkeypatch.setattr(diagnosis, "run_diagnosis", fake)
    args = build_parser().parse_args(["diagnose", "--calibration", str(t), "--validation", str(t), "--effects",
                                      "joint_damping,fatigue", "--parameters", "curves.vmax,L0", "--workers", "1",
                                      "--out", str(tmp_path / "o")])
    with pytest.raises(SystemExit):
        args.func(args)
    assert seen["candidates"] == {"effects": ["joint_damping", "fatigue"], "parameters": ["curves.vmax", "L0"]}
    assert seen["workers"] == 1

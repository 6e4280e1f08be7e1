"""Diagnosis on data with a hidden effect: for every effect of the library, data made by a truth
model with that effect (random magnitude inside its realistic range, seeded, a different subject
each) and diagnosed with the base model: the verdict is that effect, and adding it closes at least
half of the gap between the base model and the truth model on the held-out trials. Data with no
hidden effect: the verdict is "none"."""

import json

import pytest

from nmsk_ocp.calibration import prepare_trial
from nmsk_ocp.diagnosis import diagnose, pooled, residuals
from nmsk_ocp.effects import LIBRARY
from nmsk_ocp.synth import NoiseSpec, TrialSpec, generate_trial, hidden_effect_truth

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
    d = diagnose("consistent", subject, cal, val, progress=None, out=str(tmp_path))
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

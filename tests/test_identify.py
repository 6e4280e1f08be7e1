"""Inverse optimal control of bracing (nmsk_ocp.ocp.inverse.identify, docs/inverse-optimal-control.md).

The measurements are the toolkit's own OCP solutions at known goal weights (effort, head stability,
posture) on a 2 s surge chirp with 20 Hermite-Simpson intervals, sampled at 100 Hz, without noise and
with the noise of synth.NoiseSpec (0.02 deg angle noise, 5 % EMG noise). The true normalized weights
are the raw ones times the identification's own scales (each goal's value at its pure optimum),
normalized to sum 1. The noisy case reuses the noise-free case's pure optima (same problem, same scales).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from nmsk_ocp.base.errors import DataError

T, N = 2.0, 20
#: The generating goals' raw weights.
RAW = {"effort": 1.0, "head_stability": 0.05, "posture": 10.0}
MODEL = {"parameters": "consistent", "height": 1.75, "mass": 75.0, "activation_smoothing": 0.2}
CANDIDATES = [{"type": "effort", "exponent": 2}, {"type": "head_stability"},
              {"type": "posture_tracking", "label": "posture"}]


def _config(trial, goals=CANDIDATES, **extra):
    return {"name": "identify_test", "trial": str(trial), "model": MODEL, "transcription": {"n_intervals": N},
            "goals": goals, "bounds": {"knee": {"path_deg": [-90, -5]}}, **extra}


def _true(found, raw=RAW):
    w = np.array([raw.get(k, 0.0) * found.scales[k] for k in found.labels])
    return w / w.sum()


def _got(found):
    return np.array([found.weights[k] for k in found.labels])


@pytest.fixture(scope="module")
def ident_model():
    import nmsk_ocp as nm
    return nm.build_model(**MODEL)


@pytest.fixture(scope="module")
def deck():
    from nmsk_ocp.deck.motion import DeckMotion
    return DeckMotion.chirp("surge", 0.042, f0=0.6, kf=0.3, duration=T)


@pytest.fixture(scope="module")
def generated(ident_model, deck, tmp_path_factory):
    """The truth (a Result at RAW) and its trials: noise-free and noisy (seed 0)."""
    from nmsk_ocp.ocp import goals
    from nmsk_ocp.ocp.inverse.data import excitation_delay, simulate_measurement, trial_from_result
    from nmsk_ocp.synth.generator import NoiseSpec
    from nmsk_ocp.trials.trial import save_trial
    folder = tmp_path_factory.mktemp("identify")
    gen = [goals.Effort(weight=RAW["effort"], exponent=2), goals.HeadStability(weight=RAW["head_stability"]),
           goals.PostureTracking(weight=RAW["posture"])]
    clean, truth = simulate_measurement(ident_model, deck, gen, T, N)
    save_trial(clean, folder / "clean.csv")
    noisy = trial_from_result(truth, deck, noise=NoiseSpec(emg=0.05, angle_deg=0.02), seed=0,
                              delay=excitation_delay(ident_model))
    save_trial(noisy, folder / "noisy.csv")
    return {"folder": folder, "truth": truth, "clean": folder / "clean.csv", "noisy": folder / "noisy.csv"}


@pytest.fixture(scope="module")
def clean(generated, ident_model):
    from nmsk_ocp.ocp import identify_strategy
    return identify_strategy(_config(generated["clean"]), out_dir=False, progress=None, model=ident_model)


def test_inverse_kkt_at_an_exact_optimum_gives_the_raw_weights(generated, ident_model, deck):
    from nmsk_ocp.ocp import goals, initial_guess
    from nmsk_ocp.ocp.inverse.data import bracing_problem
    from nmsk_ocp.ocp.inverse.kkt import inverse_kkt
    pr = bracing_problem(ident_model, deck, [goals.Effort(exponent=2), goals.HeadStability(), goals.PostureTracking()],
                         T, N)
    fit = inverse_kkt(pr, initial_guess(pr, generated["truth"]))
    raw = np.array(list(RAW.values()))
    assert np.allclose(fit.weights, raw / raw.sum(), rtol=1e-3)
    assert fit.residual < 1e-3 and fit.determined.all()


def test_noise_free_measurement_gives_the_weights_within_10_percent(clean):
    rel = np.abs(_got(clean) - _true(clean)) / _true(clean)
    assert rel.max() < 0.10, (clean.weights, _true(clean))
    assert clean.kkt.residual < 0.05
    assert all(clean.kkt.determined)
    assert abs(sum(clean.weights.values()) - 1) < 1e-9 and min(clean.weights.values()) >= 0


def test_noisy_measurement_gives_the_weights_within_25_percent(generated, clean, ident_model):
    from nmsk_ocp.ocp import identify_strategy
    found = identify_strategy(_config(generated["noisy"]), out_dir=False, progress=None, model=ident_model,
                              pure=clean)
    rel = np.abs(_got(found) - _true(found)) / _true(found)
    assert rel.max() < 0.25, (found.weights, _true(found))


def test_goals_the_trial_cannot_tell_apart_are_not_determined(generated, ident_model):
    """Effort on the excitations and on the activations differ only through the activation chain's
    lag (about 15 ms), which a trial at 0.6-1.2 Hz does not excite: their weights trade freely."""
    from nmsk_ocp.ocp import identify_strategy
    goals = [CANDIDATES[0], {"type": "effort", "exponent": 2, "target": "activation", "label": "effort_activation"},
             *CANDIDATES[1:]]
    found = identify_strategy(_config(generated["clean"], goals), out_dir=False, progress=None, model=ident_model)
    det = dict(zip(found.labels, found.kkt.determined))
    assert not det["effort"] and not det["effort_activation"]
    pairs = {(found.labels[i], found.labels[j]) for i, j, _ in found.kkt.indistinguishable}
    assert ("effort", "effort_activation") in pairs
    assert det["head_stability"] and det["posture"]


def test_one_goal_with_the_posture_term_is_identified(ident_model, deck, tmp_path):
    from nmsk_ocp.ocp import goals, identify_strategy
    from nmsk_ocp.ocp.inverse.data import simulate_measurement
    from nmsk_ocp.trials.trial import save_trial
    trial, _ = simulate_measurement(ident_model, deck, [goals.Effort(exponent=2), goals.PostureTracking(weight=10.0)],
                                    T, N)
    save_trial(trial, tmp_path / "effort.csv")
    found = identify_strategy(_config(tmp_path / "effort.csv"), out_dir=False, progress=None, model=ident_model)
    w = found.weights
    assert w["effort"] / (w["effort"] + w["head_stability"]) > 0.8, w


def test_forward_check_at_the_true_weights_reproduces_the_measurement(generated, clean):
    from nmsk_ocp.base.names import JOINTS
    from nmsk_ocp.ocp.inverse.identify import forward, prediction_errors
    scales = np.array([clean.scales[k] for k in clean.labels])
    res = forward(clean.setup, _true(clean), scales, guess=clean.results["reconstruction"])
    assert res.success
    truth = generated["truth"]
    rms = np.sqrt(np.mean([(np.degrees(res.trajectory(j) - truth.trajectory(j)) ** 2).mean() for j in JOINTS]))
    assert rms < 0.5
    assert prediction_errors(clean.setup, res)["angles_rmse_deg"]["all"] < 0.5
    # and the identified weights' own prediction beats every pure strategy
    best_pure = min(e["angles_rmse_deg"]["all"] for e in clean.pure.values())
    assert clean.prediction["angles_rmse_deg"]["all"] < best_pure


def test_outputs(clean, tmp_path):
    from nmsk_ocp.ocp.inverse.report import write_outputs
    paths = write_outputs(clean, clean.setup, str(tmp_path), plots=True)
    for name in ("strategy.json", "report.md", "angles.png", "emg.png", "head.png", "prediction"):
        assert os.path.exists(tmp_path / name), name
    assert len(paths) == 6
    s = json.loads((tmp_path / "strategy.json").read_text())
    assert {"weights", "kkt_residual", "determined", "prediction", "pure"} <= set(s)
    assert set(s["weights"]) == set(s["determined"]) == set(s["pure"]) == set(clean.labels)
    assert {"angles_rmse_deg", "emg_rmse", "head_rmse"} <= set(s["prediction"])
    assert {"angles_rmse_deg", "emg_rmse", "head_rmse"} <= set(s["pure"]["effort"])
    assert "| effort |" in (tmp_path / "report.md").read_text()


def test_refinement_starts_from_the_kkt_answer(generated, clean, ident_model):
    from nmsk_ocp.ocp import identify_strategy
    found = identify_strategy(_config(generated["noisy"], refine=True, refinement={"max_evaluations": 4}),
                              out_dir=False, progress=None, model=ident_model, pure=clean)
    r = found.refinement
    assert r["evaluations"] == 4
    assert r["history"][0]["weights"] == pytest.approx(list(found.kkt_weights.values()), abs=1e-9)
    assert r["error"] <= r["history"][0]["error"]
    assert found.weights == dict(zip(found.labels, r["weights"]))


def test_command_line(generated, tmp_path, capsys):
    import yaml

    from nmsk_ocp.cli import main
    cfg = tmp_path / "identify.yaml"
    cfg.write_text(yaml.safe_dump(_config(generated["clean"], output={"directory": str(tmp_path / "out")})))
    assert main(["identify-strategy", str(cfg), "--no-plots", "--quiet"]) == 0
    assert "weights: effort" in capsys.readouterr().out
    s = json.loads((tmp_path / "out" / "strategy.json").read_text())
    assert s["determined"]["effort"] and s["kkt_residual"] < 0.05


@pytest.mark.parametrize("change, message", [
    ({"goals": [{"type": "effort", "weight": 1.0}]}, "takes no weight"),
    ({"goals": [{"type": "efort"}]}, "effort"),
    ({"refine": "yes"}, "refine"),
    ({"horizon": {"start": 1.0, "duration": 5.0}}, "not inside the trial"),
    ({"kkt": {"rows": "some"}}, "kkt.rows"),
    ({"measurment": {}}, "measurement"),
])
def test_bad_config_names_the_key(generated, change, message):
    from nmsk_ocp.ocp.inverse.candidates import identify_config_from_dict
    from nmsk_ocp.ocp.inverse.identify import Setup
    with pytest.raises(DataError, match=message):
        Setup(identify_config_from_dict({**_config(generated["clean"]), **change}, source="bad.yaml"))


def test_a_small_weight_whose_interval_reaches_zero_is_not_determined():
    """Planted gradients (no OCP): goal 3's weight (0.064) is needed but its gradient is 0.9 collinear with
    goal 2's, so its interval runs from below 0 to 0.135. Clipped to [0, 0.135] its half-width is 0.068,
    under the absolute 0.1; taken before clipping and against the weight itself it is not determined.
    Goal 1 (0.63 +/- 0.02) stays determined."""
    from nmsk_ocp.ocp.inverse.kkt import Projection, fit_weights
    rng = np.random.default_rng(1)
    n = 40
    rng.normal(size=n)                     # the draw the planted numbers were found with
    d = rng.normal(size=n)
    r3 = 0.9 * d + np.sqrt(1 - 0.81) * rng.normal(size=n)
    R = np.column_stack([-(0.3 * d + 0.075 * r3) / 0.625 + 0.02 * rng.normal(size=n), d, r3])
    proj = Projection(gram=R.T @ R, raw_norms=10 * np.linalg.norm(R, axis=0), bound_rows=np.zeros((0, 3)),
                      bound_sign=np.zeros(0), counts={}, timing={})
    fit = fit_weights(proj)
    assert fit.weights[2] < 0.1 and fit.intervals[2, 0] == 0.0
    assert (fit.intervals[2, 1] - fit.intervals[2, 0]) / 2 < 0.1      # what the clipped width would have passed
    assert not fit.determined[2] and fit.determined[0]
    # the relative test is what decides here: with it switched off the goal would pass
    assert fit_weights(proj, determined_relative_width=np.inf).determined[2]

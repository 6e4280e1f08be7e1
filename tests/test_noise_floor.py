"""Measurement noise in the diagnosis: Winter's residual analysis on a closed-form signal, the
noise floor of the held-out error, and the generator's noise statistics."""

import numpy as np
import pytest

from nmsk_ocp.signals.residual_analysis import cutoff_check, winter_residual

FS = 100.0
SIGNAL_HZ = (0.3, 1.1, 2.0)


def sinusoids(n, fs=FS):
    t = np.arange(n) / fs
    return sum(a * np.sin(2 * np.pi * f * t + ph) for a, f, ph in zip((10.0, 4.0, 2.0), SIGNAL_HZ, (0.0, 1.0, 2.0)))


def _rms(x):
    return float(np.sqrt(np.mean(x ** 2)))


def test_the_noise_corrected_fall_takes_out_a_scaled_noise_and_keeps_an_explained_error():
    # a residual of a model error e plus independent noise n; a "fit" that only scales the noise (as a
    # lighter body scales the amplified angle noise in the target) explains nothing, one that removes
    # half of e explains that half: the closed form of norm^2 = error^2 + floor^2
    from nmsk_ocp.diagnosis.hypotheses import Criterion
    from nmsk_ocp.diagnosis.measurement import failed_test
    from nmsk_ocp.diagnosis.noise import noise_corrected_drop
    rng = np.random.default_rng(3)
    e = 2.0 * np.sin(np.linspace(0, 40 * np.pi, 200_000))
    n = 20.0 * rng.standard_normal(e.size)
    base = {"norm": _rms(e + n), "floor": _rms(n), "bic": 0.0}
    scaled = {"norm": _rms(e + 0.8 * n), "floor": _rms(0.8 * n), "bic": -50.0}
    explained = {"norm": _rms(0.5 * e + n), "floor": _rms(n), "bic": -50.0}
    assert (base["norm"] - scaled["norm"]) / base["norm"] > 0.15              # the raw fall fools the criterion
    assert abs(noise_corrected_drop(base, scaled)) < 0.02 * (base["norm"] - scaled["norm"])
    assert noise_corrected_drop(base, explained) == base["norm"] - explained["norm"]
    crit = Criterion(min_improvement=0.001)
    assert "noise floor's own fall" in failed_test(crit, base, scaled)
    assert failed_test(crit, base, explained) is None
    # the same error explained while the noise is scaled: the fall of the error is what is left
    both = {"norm": _rms(0.5 * e + 0.8 * n), "floor": _rms(0.8 * n), "bic": -50.0}
    want = np.sqrt(base["norm"] ** 2 - base["floor"] ** 2 + both["floor"] ** 2) - both["norm"]
    assert noise_corrected_drop(base, both) == pytest.approx(want)
    assert noise_corrected_drop(base, both) == pytest.approx(_rms(e + 0.8 * n) - _rms(0.5 * e + 0.8 * n), rel=0.05)


@pytest.mark.parametrize("sigma", [0.01, 0.05, 0.2])
def test_winter_intercept_recovers_the_white_noise_and_the_cutoff_lies_between_the_bands(sigma):
    # a sum of sinusoids up to 2 Hz plus white noise of known RMS: the noise line's intercept is the
    # noise's RMS, and the suggested cut-off lies above the signal's band and below the band where
    # the residual is noise alone (from 0.15 fs = 15 Hz)
    for seed in range(3):
        x = sinusoids(6000) + sigma * np.random.default_rng(seed).standard_normal(6000)
        r = winter_residual(x, FS)
        assert r["noise_rms"] == pytest.approx(sigma, rel=0.05)
        assert max(SIGNAL_HZ) < r["suggested_cutoff_hz"] < 0.15 * FS
        # the residual falls with the cut-off, and meets the intercept at the suggestion
        R = np.asarray(r["residual_rms"])
        fc = np.asarray(r["cutoff_hz"])
        assert np.interp(r["suggested_cutoff_hz"], fc, R) == pytest.approx(r["noise_intercept"], rel=1e-6)


def test_cutoff_check_warns_when_the_cutoff_in_use_is_far_from_winters():
    q = np.vstack([sinusoids(6000)] * 3) + 0.05 * np.random.default_rng(4).standard_normal((3, 6000))
    ok = cutoff_check(q, FS, used_hz=6.0)
    assert ok["warning"] is None and 4.0 < ok["winter_hz"] < 9.0
    far = cutoff_check(q, FS, used_hz=20.0)
    assert far["ratio"] > 1.5 and "noise passes" in far["warning"]


def test_noise_floor_is_what_angle_noise_alone_leaves_in_the_truth_models_error():
    # data from a truth model with white angle noise of 0.05 deg and nothing else (no EMG noise,
    # no hidden effect): the truth model's own held-out error is then the angle noise's image in
    # the torques (plus the 6 Hz filter's distortion of the motion, 0.8 N m here without noise), so
    # the floor estimated from the angles alone must match it, joint by joint
    from nmsk_ocp.diagnosis.noise import cutoff_checks, noise_floor
    from nmsk_ocp.diagnosis.ranking import pooled, residuals
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, hidden_truth
    subject, truth, _ = hidden_truth([], [], seed=5)
    noise = NoiseSpec(emg=0.0, angle_deg=0.05, metabolic=0.0)
    specs = [TrialSpec("val_squat", "squat", duration=6.0, period=3.0),
             TrialSpec("val_sway", "sway", duration=12.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=noise, seed=50 + i)[0], truth) for i, s in enumerate(specs)]
    checks = cutoff_checks(trials)
    for c in checks.values():
        for j in ("ankle", "knee", "hip"):
            assert c["per_joint"][j]["noise_deg"] == pytest.approx(0.05, rel=0.1)
    f = noise_floor(truth, trials, truth.p0, checks)
    measured = pooled(residuals(truth, trials))
    for j in ("ankle", "knee", "hip"):
        assert f["rmse"][j] == pytest.approx(measured[j], rel=0.1), (f["rmse"], measured)
    assert f["norm"] < measured["norm"]
    assert 0 < f["uncertainty"] < 0.1 * f["norm"] and f["draws"] >= 2
    assert f["emg"]["rmse"] is None and "no rest window" in f["emg"]["note"]


def test_a_declared_drift_widens_the_floor_to_cover_what_the_generators_drift_does():
    # white angle noise of 0.05 deg plus the generator's slow drift of 0.3 deg, nothing else: drift
    # lies in the movement's band, so Winter's intercept cannot see it. In quadrature it adds
    # little to the floor's mean (about 1.5 of 17 N m at the ankle), but it does not average out
    # over a trial, so it widens the floor's spread from one realization to the next. Declared,
    # the floor's uncertainty is 2-3 times larger, and the truth model's own held-out error lies
    # within 1.5 of it from the floor for three data sets (without it: 1.4-2.4 of the narrower one)
    from nmsk_ocp.diagnosis.noise import cutoff_checks, noise_floor
    from nmsk_ocp.diagnosis.ranking import pooled, residuals
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, hidden_truth
    subject, truth, _ = hidden_truth([], [], seed=5)
    noise = NoiseSpec(emg=0.0, angle_deg=0.05, metabolic=0.0, angle_drift_deg=0.3)
    specs = [TrialSpec("val_squat", "squat", duration=6.0, period=3.0),
             TrialSpec("val_sway", "sway", duration=12.0, deck={"profile": "combined"})]
    for seed in (50, 60, 70):
        trials = [prepare_trial(generate_trial(truth, s, noise=noise, seed=seed + i)[0], truth)
                  for i, s in enumerate(specs)]
        checks = cutoff_checks(trials)
        plain = noise_floor(truth, trials, truth.p0, checks)
        drift = noise_floor(truth, trials, truth.p0, checks, angle_drift_deg=0.3)
        measured = pooled(residuals(truth, trials))["norm"]
        assert drift["uncertainty"] > 1.8 * plain["uncertainty"]
        assert drift["norm"] == pytest.approx(plain["norm"], rel=0.05)
        assert abs(measured - drift["norm"]) < 1.5 * drift["uncertainty"], (seed, measured, drift["norm"])
        assert drift["drift"]["angle_drift_deg"] == 0.3 and "not in the floor" in plain["drift"]["note"]


def test_emg_noise_is_read_from_a_rest_window_when_there_is_one():
    # a trial standing still for its first 2 s, with envelopes there of 5% MVC plus 6 Hz noise of
    # RMS 0.01: the rest window is found and the envelope noise read from it
    import dataclasses

    from nmsk_ocp.diagnosis.noise import cutoff_checks, noise_floor, rest_window
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.signals.processing import butter_lowpass
    from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, hidden_truth
    subject, truth, _ = hidden_truth([], [], seed=6)
    t = prepare_trial(generate_trial(truth, TrialSpec("val_squat", "squat", duration=6.0),
                                     noise=NoiseSpec(emg=0.0, angle_deg=0.02, metabolic=0.0), seed=3)[0], truth)
    k = 200
    w = butter_lowpass(np.random.default_rng(0).standard_normal((7, t.n)), 100.0, 6.0)
    w /= w[:, :k].std(axis=1, keepdims=True)
    emg = np.array(t.emg, float)
    emg[:, :k] = 0.05 + 0.01 * w[:, :k]
    qdot = np.array(t.qdot)
    qdot[:, :k] = 0.0
    still = dataclasses.replace(t, emg=emg, qdot=qdot)
    assert rest_window(still) == (0, k) and rest_window(t) is None
    f = noise_floor(truth, [still], truth.p0, cutoff_checks([still]), draws=3)
    assert f["emg"]["rest_window"]["trial"] == "val_squat"
    assert all(v == pytest.approx(0.01, rel=0.02) for v in f["emg"]["envelope_rms"].values())
    assert f["emg"]["norm"] > 0 and f["norm"] > f["angles"]["norm"]


# ----------------------------------------------------------------------------- the generator's noise

def _pair(noise, spec=None, seed=7):
    """The same trial generated clean and with ``noise`` (the same seed, so the same random draws)."""
    from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, hidden_truth
    _, truth, _ = hidden_truth([], [], seed=3)
    spec = spec or TrialSpec("squat", "squat", duration=8.0)
    clean = generate_trial(truth, spec, noise=NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0), seed=seed)[0]
    return clean, generate_trial(truth, spec, noise=noise, seed=seed)[0]


def test_generated_noise_has_the_requested_statistics():
    from nmsk_ocp.base.names import EMG_NEIGHBOURS, MUSCLES
    from nmsk_ocp.synth.generator import NOISE_LEVELS, NoiseSpec
    lab = NOISE_LEVELS["lab"]
    assert (lab.angle_deg, lab.angle_drift_deg, lab.emg, lab.emg_offset, lab.emg_crosstalk) == (0.05, 0.3, 0.1, 0.01,
                                                                                               0.03)
    assert list(NOISE_LEVELS)[0] == "clean" and list(NOISE_LEVELS)[-1] == "lab"
    # angles: white noise of the requested RMS, and a drift whose largest excursion is the requested one,
    # all of it below 0.2 Hz
    clean, white = _pair(NoiseSpec(emg=0.0, angle_deg=0.05, metabolic=0.0))
    d = np.asarray(white.angles_deg) - np.asarray(clean.angles_deg)
    # 801 samples: the sample RMS has a relative standard error of 1 / sqrt(2 N) = 2.5%; 4 of them allowed
    assert np.std(d, axis=1) == pytest.approx([0.05] * 3, rel=0.1)
    _, drift = _pair(NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0, angle_drift_deg=0.3))
    d = np.asarray(drift.angles_deg) - np.asarray(clean.angles_deg)
    assert np.all(np.abs(d).max(axis=1) <= 0.3 + 1e-3) and np.all(np.abs(d).max(axis=1) > 0.1)
    P = np.abs(np.fft.rfft((d - d.mean(axis=1, keepdims=True)) * np.hanning(d.shape[1]), axis=1)) ** 2
    f = np.fft.rfftfreq(d.shape[1], 0.01)
    assert np.all(P[:, f > 0.5].sum(axis=1) < 1e-3 * P.sum(axis=1))        # (a Hann window against leakage)
    # EMG: multiplicative noise of the requested relative RMS
    _, emg = _pair(NoiseSpec(emg=0.1, angle_deg=0.0, metabolic=0.0))
    E0, E1 = np.asarray(clean.emg), np.asarray(emg.emg)
    ok = (E0 > 0.02) & (E0 < 1.0)
    assert np.std(E1[ok] / E0[ok] - 1) == pytest.approx(0.1, rel=0.1)
    # baselines: each channel shifted by its offset
    offsets = (0.01, 0.0, 0.02, 0.005, 0.0, 0.015, 0.01)
    _, off = _pair(NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0, emg_offset=offsets))
    assert np.median(np.asarray(off.emg) - E0, axis=1) == pytest.approx(offsets, abs=2e-6)
    # crosstalk: each channel gains 3% of each anatomical neighbour, which least squares recovers
    _, xt = _pair(NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0, emg_crosstalk=0.03))
    X = np.asarray(xt.emg) - E0
    for k, m in enumerate(MUSCLES):
        nb = [MUSCLES.index(n) for n in EMG_NEIGHBOURS[m]]
        coef, *_ = np.linalg.lstsq(E0[nb].T, X[k], rcond=None)
        assert coef == pytest.approx([0.03] * len(nb), abs=1e-3), m
    # neighbours by anatomy are mutual
    assert all(m in EMG_NEIGHBOURS[n] for m, ns in EMG_NEIGHBOURS.items() for n in ns)


# ----------------------------------------------------------------------------- measurement hypotheses

def test_measurement_effects_undo_the_generators_offsets_and_crosstalk():
    # the generator contaminates the envelopes in numpy (crosstalk matrix, then offsets); the
    # measurement effects, at the same values, undo it symbolically before the activation chain:
    # the activations are those of the clean envelopes
    import nmsk_ocp as nm
    import nmsk_ocp.model.measurement_effects  # noqa: F401  (registers the effects)
    from nmsk_ocp.base.names import MUSCLES
    from nmsk_ocp.synth.generator import NoiseSpec
    from nmsk_ocp.synth.specs import measured_envelopes
    rng = np.random.default_rng(0)
    E = 0.05 + 0.4 * rng.random((7, 300))
    offsets = (0.01, 0.0, 0.02, 0.005, 0.0, 0.015, 0.01)
    measured = measured_envelopes(E, NoiseSpec(emg_offset=offsets, emg_crosstalk=0.03))
    base = nm.build_model("consistent")
    corrected = nm.build_model("consistent", effects=["emg_offset", "emg_crosstalk"])
    p = corrected.pvector(**{"emg_crosstalk.c": 0.03, **{f"emg_offset.{m}": o for m, o in zip(MUSCLES, offsets)}})
    assert np.abs(corrected.activations(measured, 0.01, p) - base.activations(E, 0.01)).max() < 1e-12
    assert np.abs(base.activations(measured, 0.01) - base.activations(E, 0.01)).max() > 0.01


def test_a_measurement_hypothesis_injected_at_one_is_the_lab_level():
    # detectability's unit for the measurement hypotheses is the generator's lab level
    import nmsk_ocp as nm
    from nmsk_ocp.base.names import MUSCLES
    from nmsk_ocp.diagnosis.detect import effect_values
    from nmsk_ocp.synth.generator import NOISE_LEVELS
    lab = NOISE_LEVELS["lab"]
    m = nm.build_model("consistent", effects=["emg_offset", "emg_crosstalk"])
    off = effect_values(m, "emg_offset", 1.0)
    assert off == {f"emg_offset.{k}": pytest.approx(lab.emg_offset) for k in MUSCLES}
    assert effect_values(m, "emg_crosstalk", 1.0) == {"emg_crosstalk.c": pytest.approx(lab.emg_crosstalk)}
    assert effect_values(m, "emg_crosstalk", 0.0) == {"emg_crosstalk.c": 0.0}


FEW_EFFECTS = ["joint_damping", "electromechanical_delay", "passive_joint_moment"]
FEW_PARAMETERS = ["curves.vmax", "L0"]


def _diagnosed(noise, effects=(), seed=31, detect=None, **kw):
    """A squat and a surge-chirp sway to calibrate on, a slower squat and the combined multisine held
    out (6 s, 12 s), of a truth hiding ``effects`` and measured with ``noise``; diagnosed."""
    from nmsk_ocp.diagnosis.ranking import diagnose
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.synth.generator import TrialSpec, generate_trial, hidden_truth
    subject, truth, rec = hidden_truth(list(effects), [], seed=seed, **kw)
    specs = [TrialSpec("cal_squat", "squat", duration=6.0),
             TrialSpec("cal_sway", "sway", duration=6.0, deck={"profile": "surge_chirp"}, deck_start=60.0),
             TrialSpec("val_squat", "squat", duration=6.0, period=3.0),
             TrialSpec("val_sway", "sway", duration=12.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=noise, seed=10 * seed + i)[0], truth)
              for i, s in enumerate(specs)]
    return diagnose("consistent", subject, trials[:2], trials[2:], effects=FEW_EFFECTS,
                    candidate_parameters=FEW_PARAMETERS, progress=None, workers=2, detect=detect), rec


@pytest.mark.slow
def test_an_envelope_baseline_is_corrected_and_the_control_still_says_none():
    # a control (no hidden effect) whose SOL envelope carries a baseline of 0.03 MVC, at the moderate
    # noise level: the offset is found and corrected, and no physical hypothesis is then significant
    # (without the correction parameter:L0 absorbed part of the offset and was the verdict)
    import dataclasses

    from nmsk_ocp.synth.generator import MODERATE_NOISE
    d, _ = _diagnosed(dataclasses.replace(MODERATE_NOISE, emg_offset=(0.0,) * 6 + (0.03,)),
                      detect=["parameter:curves.vmax", "parameter:L0"])
    assert d["verdict"] == "none", [(e["effect"], e["improvement"], e["significant"]) for e in d["ranking"]]
    # detectability of a parameter hypothesis, on the corrected base model: a flatter force-velocity
    # curve injected from the calibrated value (s = 0) towards the middle of its realistic range
    # (s = 1) is visible from some magnitude on, the held-out improvement growing with it; L0 has
    # no realistic range and says so
    det = d["detectability"]["parameter:curves.vmax"]
    assert det["magnitude"] is not None and det["magnitude"] <= 2.0, det
    assert "would not be visible" in det["text"] and "curves.vmax" in det["parameters"]
    grid = sorted((t["s"], t["improvement"]) for t in det["tried"] if "improvement" in t)
    assert all(a[1] < b[1] for a, b in zip(grid, grid[1:])), grid
    assert "no realistic range" in d["detectability"]["parameter:L0"]["error"]
    m = {e["effect"]: e for e in d["measurement"]}
    assert set(m) == {"emg_offset", "emg_crosstalk"} and m["emg_offset"]["correction"]
    assert m["emg_offset"]["parameters"]["SOL"] == pytest.approx(0.03, abs=0.01)
    # the same entry keys as the ranking's (why_not only when not significant; ranks_with only there)
    assert set(d["ranking"][0]) - {"ranks_with", "why_not"} <= set(m["emg_offset"])
    assert m["emg_offset"]["kind"] == "measurement"
    cb = d["corrected_baseline"]
    assert set(d["baseline"]) <= set(cb) and cb["corrections"] == ["emg_offset"] and cb["norm"] < d["baseline"]["norm"]
    for e in d["ranking"]:
        assert e["improvement"] == pytest.approx((cb["norm"] - e["norm"]) / cb["norm"])


@pytest.mark.slow
def test_small_offsets_and_crosstalk_leave_the_control_at_none():
    # the moderate noise level plus baselines of 0.002 MVC on every channel and 1% crosstalk
    import dataclasses

    from nmsk_ocp.synth.generator import MODERATE_NOISE
    d, _ = _diagnosed(dataclasses.replace(MODERATE_NOISE, emg_offset=0.002, emg_crosstalk=0.01))
    assert d["verdict"] == "none", [(e["effect"], e["improvement"], e["significant"]) for e in d["ranking"]]
    assert {e["effect"] for e in d["measurement"]} == {"emg_offset", "emg_crosstalk"}


@pytest.mark.slow
def test_a_physical_effect_under_lab_offsets_and_crosstalk_is_still_named():
    # baselines of 0.01 MVC on every channel and 3% crosstalk (the lab level) over the moderate angle
    # and EMG noise, hiding a longer electromechanical delay: the verdict is still the delay. The
    # crosstalk's reported detectability is above the lab level (in the torques it looks like the
    # baselines and like the muscles' strengths), and the ranking agrees: it is no correction
    import dataclasses

    from nmsk_ocp.synth.generator import MODERATE_NOISE
    d, _ = _diagnosed(dataclasses.replace(MODERATE_NOISE, emg_offset=0.01, emg_crosstalk=0.03),
                      ["electromechanical_delay"], detect=["emg_offset", "emg_crosstalk"])
    assert d["verdict"] == "electromechanical_delay", [(e["effect"], e["improvement"], e["significant"])
                                                       for e in d["ranking"]]
    det = d["detectability"]["emg_crosstalk"]
    assert det["magnitude"] is None or det["magnitude"] > 1.0, det
    assert "lab-typical level" in det["text"]
    m = {e["effect"]: e for e in d["measurement"]}
    assert not m["emg_crosstalk"]["correction"]
    assert "emg_offset" in d["detectability"] and "tried" in d["detectability"]["emg_offset"]


@pytest.mark.slow
def test_baselines_well_above_their_detectability_are_found_and_corrected():
    # baselines of 0.03 MVC on every channel (three times the lab level, twice or three times what
    # such a recording reveals) and 3% crosstalk over the moderate noise, hiding a longer delay: the
    # baselines are found and corrected, and the delay is still the verdict. The torques see the
    # baselines' overall level, not how it splits between antagonists (GLU's and BF's trade at the
    # hip): the mean is found within 0.005, each channel within 0.02 RMS (no correction: 0.03)
    import dataclasses

    from nmsk_ocp.synth.generator import MODERATE_NOISE
    d, _ = _diagnosed(dataclasses.replace(MODERATE_NOISE, emg_offset=0.03, emg_crosstalk=0.03),
                      ["electromechanical_delay"])
    assert d["verdict"] == "electromechanical_delay", [(e["effect"], e["improvement"], e["significant"])
                                                       for e in d["ranking"]]
    m = {e["effect"]: e for e in d["measurement"]}
    assert m["emg_offset"]["correction"] and d["corrected_baseline"]["corrections"][0] == "emg_offset"
    b = np.array(list(m["emg_offset"]["parameters"].values()))
    assert abs(b.mean() - 0.03) < 0.005 and _rms(b - 0.03) < 0.02, m["emg_offset"]["parameters"]


def _lab_case(effect=None, magnitude=0.0, detect=None, candidates=("joint_damping", "electromechanical_delay"),
              parameters="none", noise=None, held_out="inverse_dynamics"):
    """Lab-typical noise (synth.NOISE_LEVELS["lab"], or ``noise``); a truth hiding ``effect`` at
    ``magnitude`` (in units of a moderate effect, diagnosis_detect.effect_values) or nothing;
    diagnosed with the ``candidates`` effects, the ``parameters`` hypotheses, no measurement
    hypotheses and the ``held_out`` comparison."""
    import nmsk_ocp as nm
    from nmsk_ocp.diagnosis.detect import effect_values
    from nmsk_ocp.diagnosis.ranking import diagnose
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.synth.generator import NOISE_LEVELS, TrialSpec, generate_trial, hidden_truth
    ranges, effects = None, []
    if effect:
        vals = effect_values(nm.build_model("consistent", effects=[effect]), effect, magnitude)
        ranges, effects = {effect: {k.split(".", 1)[1]: (v, v) for k, v in vals.items()}}, [effect]
    subject, truth, _ = hidden_truth(effects, [], seed=41, ranges=ranges)
    specs = [TrialSpec("cal_squat", "squat", duration=6.0),
             TrialSpec("cal_sway", "sway", duration=6.0, deck={"profile": "surge_chirp"}, deck_start=60.0),
             TrialSpec("val_squat", "squat", duration=6.0, period=3.0),
             TrialSpec("val_sway", "sway", duration=12.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=noise or NOISE_LEVELS["lab"], seed=410 + i)[0], truth)
              for i, s in enumerate(specs)]
    return diagnose("consistent", subject, trials[:2], trials[2:], effects=list(candidates),
                    candidate_parameters=parameters, measurement="none", progress=None, workers=2, detect=detect,
                    held_out=held_out)


@pytest.mark.slow
def test_at_lab_noise_the_floor_and_detectability_agree_with_the_ranking():
    # at lab-typical noise the angle noise alone leaves most of the held-out error; an effect injected
    # at half its reported detectability is not significant, one at three times it (within the
    # effect's bounds) is the verdict
    d = _lab_case(detect=["electromechanical_delay"])
    f = d["noise_floor"]
    assert 0.8 * d["baseline"]["norm"] < f["norm"] < d["baseline"]["norm"] and d["verdict"] == "none"
    det = d["detectability"]["electromechanical_delay"]
    s = det["magnitude"]
    assert s is not None and "would not be visible" in det["text"]
    below = _lab_case("electromechanical_delay", 0.5 * s)
    assert not next(e for e in below["ranking"] if e["effect"] == "electromechanical_delay")["significant"]
    above = _lab_case("electromechanical_delay", 3.0 * s)
    assert above["verdict"] == "electromechanical_delay", [(e["effect"], e["improvement"]) for e in above["ranking"]]


@pytest.mark.slow
def test_at_lab_noise_a_lighter_trunk_inertia_does_not_pass_for_an_explanation():
    # segment inertia enters the inverse dynamics, so a fit of it scales the angle noise that the
    # twice-differentiated angles put into the target: at lab noise, where that noise is most of the
    # held-out error, the raw held-out norm falls by more than the criterion's 3% without anything
    # being explained. Its own noise floor, drawn through the fit's model, takes that fall out, and
    # the control (no hidden effect) stays at none.
    d = _lab_case(candidates=("segment_inertia", "joint_damping"))
    assert d["verdict"] == "none", [(e["effect"], e["improvement"], e.get("why_not")) for e in d["ranking"]]
    e = next(e for e in d["ranking"] if e["effect"] == "segment_inertia")
    assert e["improvement"] > 0.03 and not e["significant"], e
    assert e["noise_floor"]["norm"] < d["noise_floor"]["norm"]
    assert e["noise_corrected_improvement"] < 0.03 and "noise floor's own fall" in e["why_not"]
    damping = next(e for e in d["ranking"] if e["effect"] == "joint_damping")
    assert "noise_floor" not in damping and "noise_corrected_improvement" not in damping


@pytest.mark.slow
def test_envelope_baselines_stay_under_the_envelopes_and_do_not_take_a_passive_moment():
    # no baseline in these data (moderate noise), a hidden passive joint moment, one 10 s squat to
    # calibrate on, two 60 s trials held out. Free within +-0.05 MVC, seven baselines took the passive
    # moment's residual: RF, TA and GAS went to 0.05 MVC, where their envelopes never fall below
    # 0.012 (negative excitations once subtracted), emg_offset became a correction and the passive
    # moment, refitted on top of it, was worse than the corrected base model. Bounded by the
    # envelopes' quietest level, the baselines are no correction and the passive moment is the verdict.
    from nmsk_ocp.diagnosis.hypotheses import envelope_floors
    from nmsk_ocp.diagnosis.ranking import diagnose
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.synth.generator import MODERATE_NOISE, TrialSpec, generate_trial, hidden_truth
    subject, truth, _ = hidden_truth(["passive_joint_moment"], [], seed=1008)
    specs = [TrialSpec("cal_squat", "squat", duration=10.0),
             TrialSpec("val_squat", "squat", duration=60.0, period=3.0),
             TrialSpec("val_combined", "sway", duration=60.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=MODERATE_NOISE, seed=10 + i)[0], truth)
              for i, s in enumerate(specs)]
    d = diagnose("consistent", subject, trials[:1], trials[1:], effects=["passive_joint_moment"],
                 candidate_parameters="none", progress=None, workers=2)
    m = {e["effect"]: e for e in d["measurement"]}
    floors = envelope_floors(trials[:1])
    assert all(v <= floors[ch] + 1e-9 for ch, v in m["emg_offset"]["parameters"].items()), (m["emg_offset"], floors)
    assert not m["emg_offset"]["correction"] and "corrected_baseline" not in d
    assert d["verdict"] == "passive_joint_moment", [(e["effect"], e["improvement"], e.get("why_not"))
                                                     for e in d["ranking"]]


@pytest.mark.slow
def test_tracking_sees_at_lab_angle_noise_a_damping_that_inverse_dynamics_cannot():
    # the lab's angle noise (0.05 deg white, 0.3 deg drift) over the moderate EMG noise, a hidden
    # joint damping of a moderate size: compared through inverse dynamics the angle noise is the
    # whole held-out error (floor 23.9 of 23.8 N m) and the damping improves it by 0.5 %; compared
    # by tracking (each model follows the measured angles with its own dynamics), the floor is
    # 0.8 N m, the damping improves the held-out error by 21 % and is the verdict. The control
    # (no hidden effect) still says none
    import dataclasses

    from nmsk_ocp.synth.generator import MODERATE_NOISE
    noise = dataclasses.replace(MODERATE_NOISE, angle_deg=0.05, angle_drift_deg=0.3)
    by_id = _lab_case("joint_damping", 1.0, noise=noise)
    assert by_id["verdict"] == "none" and by_id["noise_floor"]["norm"] > 0.9 * by_id["baseline"]["norm"]
    tracked = _lab_case("joint_damping", 1.0, noise=noise, held_out="tracking")
    assert tracked["verdict"] == "joint_damping", [(e["effect"], e["improvement"], e.get("why_not"))
                                                   for e in tracked["ranking"]]
    assert tracked["held_out"] == {"target": "tracking", "residual_sigma": 3.0}
    assert tracked["noise_floor"]["norm"] < 0.1 * by_id["noise_floor"]["norm"]
    control = _lab_case(noise=noise, held_out="tracking")
    assert control["verdict"] == "none", [(e["effect"], e["improvement"], e.get("why_not"))
                                          for e in control["ranking"]]

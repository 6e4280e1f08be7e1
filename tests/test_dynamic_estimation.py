"""The dynamic estimation: exact derivatives with time-invariant unknowns, recovery of muscle
strengths from noisy angles and EMG where inverse dynamics fails, the result, bad input.

Truth data come from the synthetic generator (nmsk_ocp.synth), which is independent code of the
estimator's discretisation: prescribed analytic angles, inverse dynamics by spline derivatives,
static optimisation, and the *sampled* EMG-to-activation chain inverted at 100 Hz, while the
estimator collocates the *continuous* chain and the skeleton's ODE by the trapezoidal rule. It
is the same model's equations, so the test shows that the estimator undoes lab-level sensor
noise, not that the model is right.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.base.result import follows_protocol
from nmsk_ocp.estimation.calibration import Calibration, prepare_trial
from nmsk_ocp.estimation.calibration_setup import free_parameters
from nmsk_ocp.estimation.dynamic import DynamicEstimation, EstimationSettings
from nmsk_ocp.estimation.dynamic_result import DynamicEstimate
from nmsk_ocp.estimation.joint_nlp import JointNLP
from nmsk_ocp.estimation.sensors import AngleSensor, EMGSensor, Priors
from nmsk_ocp.model.subject import THESIS_SUBJECTS
from nmsk_ocp.ocp import DirectCollocation, OptimalControlProblem, goals
from nmsk_ocp.ocp.estimated import EstimatedVariables
from nmsk_ocp.synth import NOISE_LEVELS, TrialSpec, generate_trial, truth_model

SUBJECT = THESIS_SUBJECTS["S1"]
SCALES = {"GLU": 1.15, "RF": 0.9, "VAS": 0.85, "BF": 1.1, "TA": 0.95, "GAS": 1.2, "SOL": 0.9}
#: The muscles a squat alone determines (the hip's three share two directions; README: five of seven
#: with inverse dynamics on clean data).
DETERMINED = ("VAS", "TA", "GAS", "SOL")


def small_problem(model, shift=0.0):
    """A 0.2 s problem whose estimated variables are VAS.Fiso (a scale) and the EMG gains and baselines."""
    t = np.linspace(0.0, 0.2, 11)
    q = np.radians([[20.0], [-40.0], [30.0]]) + 0.02 * np.sin(7 * t + shift)
    emg = 0.1 + 0.05 * np.cos(5 * t + shift) * np.ones((7, 1))
    gain = {f"emg_{k}_{m}": (1.0 if k == "gain" else 0.0) for m in MUSCLES for k in ("gain", "baseline")}
    ocp = OptimalControlProblem(model, duration=0.2, goals=[
        AngleSensor(t, q, np.radians(0.1), weight=50.0),
        EMGSensor(t, emg, 0.02, weight=50.0, crosstalk=False),
        goals.Effort(weight=0.1), Priors({"VAS.Fiso": (1.0, 0.2)})],
        transcription=DirectCollocation("trapezoidal", n_intervals=10))
    names = ("VAS.Fiso", *gain)
    A = np.zeros((model.p0.size, len(names)))
    A[model.index["VAS.Fiso"], 0] = model.p0[model.index["VAS.Fiso"]]
    init = [1.1] + [0.9 if k == "emg_gain_VAS" else v for k, v in gain.items()]
    ocp.estimated = EstimatedVariables(names, [0.5] + [-0.5] * len(gain), [1.5] + [3.0] * len(gain), init, A)
    return ocp


def test_estimated_variables_reproduce_the_fixed_parameter_problem():
    """At the estimated variables' values, the transcription is the problem with those values fixed."""
    model = nm.build_model("consistent", height=SUBJECT.height, mass=SUBJECT.mass)
    est = small_problem(model)
    tr = est.transcript
    rng = np.random.default_rng(0)
    w_traj = tr.pack(*tr.unpack(np.clip(rng.uniform(0.1, 0.3, tr.decision_layout.size), tr.lbx, tr.ubx))[::2])
    fixed_p = est.estimated.effective_parameters(model.p0, est.estimated.initial)
    plain = OptimalControlProblem(model, duration=0.2, goals=[goals.Effort(weight=0.1)], parameters=fixed_p,
                                  transcription=DirectCollocation("trapezoidal", n_intervals=10))
    X, _, Ud = tr.unpack(w_traj)
    g_est = np.array(tr.derivatives["jac_g"](w_traj, tr.parameter_values())[0]).ravel()
    g_fix = np.array(plain.transcript.derivatives["jac_g"](plain.transcript.pack(X, Ud),
                                                           plain.transcript.parameter_values())[0]).ravel()
    assert np.allclose(g_est, g_fix, rtol=1e-12, atol=1e-10), "the dynamics differ from the fixed-parameter ones"


def test_joint_nlp_derivatives_match_finite_differences():
    """Gradient, Jacobian and Hessian of the Lagrangian of two trials sharing VAS.Fiso and the EMG
    sensors against central differences (the assembled exact derivatives, estimated variables included)."""
    model = nm.build_model("consistent", height=SUBJECT.height, mass=SUBJECT.mass)
    probs = [small_problem(model), small_problem(model, shift=1.0)]
    shared = set(probs[0].estimated.names)
    nlp = JointNLP([p.transcript for p in probs], [p.estimated.names for p in probs], shared)
    assert len(nlp.theta_names) == len(shared)
    rng = np.random.default_rng(1)
    lbx, ubx = nlp.bounds()
    W = np.clip(rng.uniform(0.05, 0.4, nlp.n), lbx, ubx)
    W[nlp.theta_slice] = np.concatenate([[1.1], rng.uniform(0.0, 1.0, nlp.n - nlp.theta_slice.start - 1)])
    P = nlp.parameters([p.transcript.parameter_values() for p in probs])
    lam = rng.standard_normal(nlp.lbg.size)
    d = nlp.derivatives
    f = lambda w: float(d["grad_f"](w, P)[0])              # noqa: E731
    grad = np.array(d["grad_f"](W, P)[1]).ravel()
    J = np.array(d["jac_g"](W, P)[1])
    Ht = np.array(d["hess_lag"](W, P, 1.0, lam))
    H = Ht + Ht.T - np.diag(np.diag(Ht))
    cols = list(range(nlp.theta_slice.start, nlp.n)) + list(rng.choice(nlp.theta_slice.start, 12, replace=False))
    eps = 1e-5
    f0 = abs(f(W))                                      # the differences' round-off is ~1e-16 f0 / eps
    for c in cols:
        e = np.zeros(nlp.n)
        e[c] = eps
        fd_f = (f(W + e) - f(W - e)) / (2 * eps)
        assert abs(fd_f - grad[c]) <= 1e-6 * max(1.0, abs(grad[c])) + 1e-9 * f0, f"gradient column {c}"
        gp = np.array(d["jac_g"](W + e, P)[0]).ravel()
        gm = np.array(d["jac_g"](W - e, P)[0]).ravel()
        assert np.allclose((gp - gm) / (2 * eps), J[:, c], rtol=1e-5, atol=1e-6), f"Jacobian column {c}"
        Lp = np.array(d["grad_f"](W + e, P)[1]).ravel() + np.array(d["jac_g"](W + e, P)[1]).T @ lam
        Lm = np.array(d["grad_f"](W - e, P)[1]).ravel() + np.array(d["jac_g"](W - e, P)[1]).T @ lam
        assert np.allclose((Lp - Lm) / (2 * eps), H[:, c], rtol=1e-4, atol=1e-4 * max(1.0, np.abs(H[:, c]).max())), \
            f"Hessian column {c}"


def test_covariance_is_the_inverse_reduced_hessian():
    """covariance() against a dense null-space computation Z (Z' H Z)^-1 Z' on a small joint NLP."""
    import scipy.linalg as sl
    import scipy.sparse as sp

    from nmsk_ocp.estimation.joint_nlp import covariance
    model = nm.build_model("consistent", height=SUBJECT.height, mass=SUBJECT.mass)
    probs = [small_problem(model)]
    nlp = JointNLP([p.transcript for p in probs], [p.estimated.names for p in probs], set(probs[0].estimated.names))
    lbx, ubx = nlp.bounds()
    W = np.clip(np.random.default_rng(4).uniform(0.05, 0.3, nlp.n), lbx, ubx)
    P = nlp.parameters([probs[0].transcript.parameter_values()])
    lam = np.zeros(nlp.lbg.size)
    cols = np.arange(nlp.theta_slice.start, nlp.n)
    # at the estimated variables' initial values CasADi's MUMPS returns its right-hand side unchanged
    # (an identity that would pass for a covariance): the residual check redoes it by SuperLU
    for theta in (W[nlp.theta_slice].copy(), probs[0].estimated.initial):
        W[nlp.theta_slice] = theta
        cov, on_bound = covariance(nlp, W, P, lam, np.zeros(nlp.n), cols)
        Ht = nlp.derivatives["hess_lag"](W, P, 1.0, lam).sparse()
        H = (Ht + Ht.T - sp.diags(Ht.diagonal())).toarray()
        J = nlp.derivatives["jac_g"](W, P)[1].sparse().toarray()
        Z = sl.null_space(J)
        full = Z @ np.linalg.solve(Z.T @ H @ Z, Z.T)
        assert not on_bound.any()
        assert np.allclose(cov, full[np.ix_(cols, cols)], rtol=1e-6, atol=1e-12 * np.abs(full).max())


@pytest.fixture(scope="module")
def lab_squat():
    truth = truth_model(SUBJECT, fiso_scale=SCALES)
    trial, _ = generate_trial(truth, TrialSpec("squat", "squat", duration=6.0), noise=NOISE_LEVELS["lab"], seed=3)
    model = nm.build_model("consistent", height=SUBJECT.height, mass=SUBJECT.mass)
    start = Calibration(model, [prepare_trial(trial, model, cutoff_hz=6.0)]).solve()
    estimate = DynamicEstimation(model, [trial]).solve(progress=None)
    return model, trial, start, estimate


def test_dynamic_estimation_recovers_strengths_at_lab_noise(lab_squat):
    """Lab noise (0.05 deg white + 0.3 deg drift on the angles; 10 % EMG noise, 0.01 baselines,
    3 % crosstalk), one 6 s squat of S1, seed 3 (one case, not tuned): the four strengths a
    squat determines within 6 % of the truth, and at most half the inverse-dynamics fit's error."""
    model, trial, start, est = lab_squat
    assert est.success, est.status
    dyn = {m: abs(est.values[f"{m}.Fiso"] / SCALES[m] - 1) for m in DETERMINED}
    inv = {m: abs(start.scale[m] / SCALES[m] - 1) for m in DETERMINED}
    assert max(dyn.values()) < 0.06, dyn
    sd = {r["name"]: r["sd"] for r in est.table("parameters")}
    assert all(1e-4 < sd[f"{m}.Fiso"] < 0.2 for m in DETERMINED), sd      # a real covariance, not identity
    assert np.mean(list(dyn.values())) < 0.5 * np.mean(list(inv.values())), (dyn, inv)


def test_dynamic_estimation_finds_the_angle_noise(lab_squat):
    """The angles' residual is the white motion-capture noise the data carry (0.05 deg), and white."""
    _, _, _, est = lab_squat
    rows = [r for r in est.table("noise") if r["sensor"] == "angle_sensor"]
    for r in rows:
        assert 0.035 < np.degrees(r["rms"]) < 0.065, r
        assert r["white"], r


def test_estimate_saves_reopens_and_plots(lab_squat, tmp_path):
    _, _, _, est = lab_squat
    assert not follows_protocol(est)
    est.save(tmp_path)
    paths = est.plot(tmp_path)
    assert all(os.path.getsize(p) > 10_000 for p in paths)
    back = DynamicEstimate.load(tmp_path)
    assert back.values == pytest.approx(est.values)
    assert len(back.trajectories) == 1
    assert np.allclose(back.trajectories[0]["knee"], est.trajectories[0]["knee"], atol=1e-6)
    assert "noise" in back.tables and back.summary["bic"] == pytest.approx(est.document["bic"])


def test_bad_input_is_refused_with_a_reason():
    model = nm.build_model("consistent")
    trial = nm.load_trial("nmsk_ocp/data/demo/S1/S1_squat.csv.gz")
    with pytest.raises(DataError, match="at least 50"):
        DynamicEstimation(model, [trial.slice(0.0, 0.3)])
    delay = free_parameters(model, [{"parameter": "delay", "per_muscle": False, "bounds": [0.0, 0.1]}],
                            effects_free=False)
    with pytest.raises(DataError, match="delay"):
        DynamicEstimation(model, [trial], delay)
    with pytest.raises(DataError, match="emg_sensors"):
        EstimationSettings(emg_sensors="everywhere")
    from nmsk_ocp.estimation.config import normalize_config
    with pytest.raises(DataError, match="method"):
        normalize_config({"trials": ["nmsk_ocp/data/demo/S1/S1_squat.csv.gz"], "method": "dynamics"})
    with pytest.raises(DataError, match="bias_knot"):
        normalize_config({"trials": ["nmsk_ocp/data/demo/S1/S1_squat.csv.gz"], "estimation": {"bias_knots": 3}})
    with pytest.raises(DataError, match="non-finite"):
        EMGSensor(np.arange(3.0), np.array([[0.1, np.nan, 0.1]] * 7), 0.02)


def test_channel_warnings_name_the_channel_and_what_to_do():
    from nmsk_ocp.estimation.dynamic_result import channel_warnings
    assert channel_warnings("t", "angle_sensor", "knee", np.radians(0.05), np.radians(0.05), True, 0.1) == []
    emg = channel_warnings("t", "emg_sensor", "VAS", 0.08, 0.02, True, 0.9)
    assert len(emg) == 1 and "VAS" in emg[0] and "4.0 times" in emg[0]
    knee = channel_warnings("t", "angle_sensor", "knee", np.radians(0.9), np.radians(0.9), False, 0.8)
    assert len(knee) == 2 and "0.90 deg" in knee[0] and "not white" in knee[1]


def test_calibrate_method_dynamic_writes_and_reports(tmp_path, capsys):
    """``nmsk calibrate`` with method: dynamic on 2 s of the demo squat: the estimate's folder,
    the method and the noise per channel in summary.json and the report."""
    import json

    from nmsk_ocp.jobs.run import run_job
    from nmsk_ocp.trials.trial import save_trial
    short = nm.load_trial("nmsk_ocp/data/demo/S1/S1_squat.csv.gz").slice(0.0, 2.0)
    path = str(tmp_path / "squat2.csv")
    save_trial(short, path)
    cfg = {"subject": os.path.abspath("nmsk_ocp/data/demo/S1/S1.yaml"), "trials": [path], "method": "dynamic",
           "estimation": {"noise_iterations": 1}, "out": str(tmp_path / "out")}
    from nmsk_ocp.estimation.config import normalize_config
    run_job("calibrate", normalize_config(cfg), progress=False)
    printed = capsys.readouterr().out
    s = json.load(open(tmp_path / "out" / "summary.json"))
    assert s["method"] == "dynamic" and "dynamic" in s["method_reason"]
    assert {r["channel"] for r in s["estimation"]["noise"]} >= {"knee", "VAS"}
    assert os.path.exists(tmp_path / "out" / "estimation" / "estimation.json")
    report = open(tmp_path / "out" / "report.md").read()
    assert "## Method: dynamic" in report and "lag-1 autocorrelation" in report
    est = DynamicEstimate.load(tmp_path / "out" / "estimation")
    assert s["scale"]["VAS"] == pytest.approx(est.values["VAS.Fiso"], rel=1e-9)
    # what the estimation warns about is printed where the person running it looks, not only filed
    assert est["warnings"] and all(f"warning: {w}" in printed for w in est["warnings"])


def test_a_real_walk_is_reported_where_the_model_cannot_follow_it(tmp_path):
    """A real recording: OpenSim's Moco example walk (tests/data/opensim; IK and peak-normalised
    envelopes, 0.88 s of stance inside the geometry's range). The model stands on a deck and has no
    gait, so it cannot follow the walk: the report must say so per joint instead of returning quiet
    numbers, and the rectus femoris floor the import warns about (15 % of its peak) must land in
    that channel's baseline, not in a muscle strength."""
    from pathlib import Path

    from nmsk_ocp.recording import import_opensim
    data = Path(__file__).parent / "data" / "opensim"
    emg = {"GLU": "gluteus", "RF": "rectus_femoris", "VAS": "vastus", "BF": ["hamstrings", "biceps_femoris"],
           "TA": "tibialis_anterior", "GAS": "gastrocnemius", "SOL": "soleus"}
    res = import_opensim({"opensim_ik": str(data / "moco_coordinates.mot"), "opensim_emg": str(data / "moco_emg.sto"),
                          "map": {"coordinates": {"ankle": "ankle_angle_r", "knee": "-knee_angle_r",
                                                  "hip": "hip_flexion_r"}, "emg": emg},
                          "window_s": [0.97, 1.85], "out": str(tmp_path / "walk.csv.gz")}, progress=None)
    trial = nm.load_trial(res.trial_path)
    model = nm.build_model("consistent", height=1.80, mass=75.0)
    est = DynamicEstimation(model, [trial], settings=EstimationSettings(noise_iterations=1)).solve(progress=None)
    assert est.success, est.status
    text = " ".join(est["warnings"])
    assert "the ankle angle's residual" in text and "cannot follow that joint" in text
    baseline = {r["name"]: r["value"] for r in est.table("parameters")}["emg_baseline_RF"]
    assert baseline > 0.1, baseline
    # the whole walk, its hip 6.7 deg past the fitted range: followed there, as every command does
    res = import_opensim({"opensim_ik": str(data / "moco_coordinates.mot"), "opensim_emg": str(data / "moco_emg.sto"),
                          "map": {"coordinates": {"ankle": "ankle_angle_r", "knee": "-knee_angle_r",
                                                  "hip": "hip_flexion_r"}, "emg": emg},
                          "out": str(tmp_path / "walk_all.csv.gz")}, progress=None)
    whole = nm.load_trial(res.trial_path)
    est = DynamicEstimation(model, [whole])
    tr = est.problems[0].transcript
    hip = est.problems[0].layout("x").index("hip")
    assert np.degrees(tr.lbx[hip]) == pytest.approx(-20.0) and np.radians(whole.angles_deg[2]).min() > tr.lbx[hip]

"""State estimation by tracking (nmsk_ocp.estimation.tracking): the residual torque it leaves, against
the 6 Hz inverse-dynamics pipeline, on a truth model with and without a hidden effect."""

import dataclasses

import numpy as np
import pytest

from nmsk_ocp.diagnosis.analysis import held_out_torques
from nmsk_ocp.estimation.calibration import prepare_trial
from nmsk_ocp.estimation.tracking import track_states
from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, hidden_truth

SWAY = TrialSpec("val_sway", "sway", duration=12.0, deck={"profile": "combined"})
CLEAN = NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0)
NOISY = NoiseSpec(emg=0.0, angle_deg=0.05, metabolic=0.0)
DAMPING = 4.5                       # N m s/rad at every joint (the middle of the moderate range)


def _rms(x):
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=1))


@pytest.fixture(scope="module")
def truths():
    """A truth model, and one with joint damping plus its parameter vector with the damping off
    (the same model in every other number)."""
    _, truth, _ = hidden_truth([], [], seed=5)
    _, damped, _ = hidden_truth(["joint_damping"], [], seed=5,
                                ranges={"joint_damping": {j: (DAMPING, DAMPING) for j in ("ankle", "knee", "hip")}})
    undamped = damped.pvector(**{**damped.values(damped.p0), **{f"joint_damping.{j}": 0.0
                                                                for j in ("ankle", "knee", "hip")}})
    return truth, damped, undamped


def _trial(model, noise, seed=3):
    return prepare_trial(generate_trial(model, SWAY, noise=noise, seed=seed)[0], model)


def test_tracking_leaves_a_fraction_of_the_angle_noise_that_inverse_dynamics_leaves(truths):
    # data of the truth model itself, 0.05 deg of white angle noise, nothing else: the model could
    # have made the true motion exactly, so what either comparison leaves is the noise's. The 6 Hz
    # pipeline leaves 16 / 10 / 5 N m; tracking (sigma_r 3 N m) 0.4 / 0.6 / 0.7 N m
    truth, _, _ = truths
    noisy, clean = _trial(truth, NOISY), _trial(truth, CLEAN)
    A = np.array(truth.activation_series(noisy.n, noisy.dt)(noisy.emg, truth.p0)[2])
    tg, md = held_out_torques(truth, noisy, truth.p0, A)
    pipeline = _rms(tg - md)
    est = track_states(truth, noisy, truth.p0, A)
    assert np.linalg.norm(_rms(est.residual)) < np.linalg.norm(pipeline) / 15, (_rms(est.residual), pipeline)
    assert np.all(_rms(est.residual) < pipeline / 5), (_rms(est.residual), pipeline)
    assert all(0.6 * 0.05 < v < 1.2 * 0.05 for v in est.angle_misfit_deg.values()), est.angle_misfit_deg
    # the angles themselves are about as close to the true ones as the filtered angles (0.011-0.018
    # against 0.015 deg): a slow deviation costs the dynamics almost no torque, so there tracking
    # can only average the measurement, as the filter does
    assert np.all(_rms(est.q - clean.raw_q) < 1.25 * _rms(noisy.q - clean.raw_q))
    # the torque the tracking says the skeleton needs is the skeleton's inverse dynamics (its own
    # Function, not the tracking's stencil) along the tracked motion, at every interior sample
    m = noisy.n - 2
    tau_id = np.array(truth.function("inverse_dynamics").map(m)(
        est.q[:, 1:-1], est.qdot[:, 1:-1], est.qddot[:, 1:-1], np.asarray(noisy.deck)[:, 1:-1], truth.p0))
    assert np.allclose(est.target[:, 1:-1], tau_id, rtol=1e-9, atol=1e-7), np.abs(est.target[:, 1:-1] - tau_id).max()
    assert est.converged and est.iterations < 20, (est.iterations, est.last_step, est.decrement)


def test_tracking_says_when_it_stopped_before_converging(truths, monkeypatch):
    # one Gauss-Newton iteration from the filtered angles is not the minimum under angle noise: the
    # result says so instead of passing as converged
    import nmsk_ocp.estimation.tracking as tracking
    truth, _, _ = truths
    noisy = _trial(truth, NOISY)
    A = np.array(truth.activation_series(noisy.n, noisy.dt)(noisy.emg, truth.p0)[2])
    monkeypatch.setattr(tracking, "MAX_ITERATIONS", 1)
    one = track_states(truth, noisy, truth.p0, A)
    assert not one.converged and one.iterations == 1 and one.last_step > tracking.STEP_TOL


def test_tracking_recovers_a_hidden_damping_torque(truths):
    # data of a truth with joint damping c qdot, compared with the same model with the damping off:
    # the residual torque tracking needs is the damping torque, a closed form of the motion. On
    # clean data it is recovered whole (0.33 N m RMS at the ankle on this multisine, less than
    # the 0.9 N m the 6 Hz filter's own distortion leaves in inverse dynamics); under 0.05 deg of
    # angle noise, at the ankle, at 0.7-1.1 of its size (the angles absorb part of it)
    _, damped, undamped = truths
    for noise, lo, hi, min_corr in ((CLEAN, 0.98, 1.02, 0.99), (NOISY, 0.7, 1.1, 0.4)):
        t = _trial(damped, noise)
        A = np.array(damped.activation_series(t.n, t.dt)(t.emg, undamped)[2])
        est = track_states(damped, t, undamped, A)
        torque = -DAMPING * t.qdot                   # what the model with the damping off lacks [N m]
        r, d = est.residual[0, 50:-50], torque[0, 50:-50]   # the ankle, away from the trial's ends
        gain, corr = float(np.dot(r, d) / np.dot(d, d)), float(np.corrcoef(r, d)[0, 1])
        assert lo < gain < hi and corr > min_corr, (noise.angle_deg, gain, corr)
    tg, md = held_out_torques(damped, _trial(damped, CLEAN), undamped)
    assert _rms(tg - md)[0] > 2 * _rms(torque)[0]


def test_the_tracked_angles_minimise_the_tracking_cost(truths):
    # the Gauss-Newton solution is a minimum of the cost it states, evaluated here directly from the
    # model's inverse dynamics and joint torques with the same differences: perturbing the angles
    # in random smooth directions, by +-1e-4 deg, raises it (a wrong Jacobian would stop elsewhere)
    truth, damped, _ = truths
    noisy = _trial(damped, NOISY)
    A = np.array(truth.activation_series(noisy.n, noisy.dt)(noisy.emg, truth.p0)[2])
    est = track_states(truth, noisy, truth.p0, A, sigma_q_deg=0.05, sigma_r=3.0)
    dt = noisy.dt

    def cost(Q):
        qd = (Q[:, 2:] - Q[:, :-2]) / (2 * dt)
        qdd = (Q[:, 2:] - 2 * Q[:, 1:-1] + Q[:, :-2]) / dt ** 2
        idt = truth.evaluate("inverse_dynamics", q=Q[:, 1:-1], qdot=qd, qddot=qdd, deck=noisy.deck[:, 1:-1])["tau"]
        mus = truth.evaluate("joint_torques", q=Q[:, 1:-1], qdot=qd, a=A[:, 1:-1])["tau"]
        return (np.sum(((Q - noisy.raw_q) / np.radians(0.05)) ** 2) + np.sum(((idt - mus) / 3.0) ** 2))

    c0 = cost(est.q)
    rng = np.random.default_rng(0)
    t = np.arange(noisy.n) * dt
    for _ in range(4):
        shape = np.sin(2 * np.pi * rng.uniform(0.2, 3.0, (3, 1)) * t + rng.uniform(0, 6, (3, 1)))
        for step in (1e-4, -1e-4):
            assert cost(est.q + np.radians(step) * shape) > c0


def test_tracking_needs_the_measured_angles_and_a_positive_sigma(truths):
    from nmsk_ocp.base.errors import DataError
    truth, _, _ = truths
    t = _trial(truth, NOISY)
    with pytest.raises(DataError, match="needs the measured angles"):
        track_states(truth, dataclasses.replace(t, raw_q=None))
    with pytest.raises(DataError, match="sigma_r must be a positive torque"):
        track_states(truth, t, sigma_r=0.0)


def test_a_tracking_comparison_is_for_held_out_trials_with_measured_angles(truths):
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.diagnosis.ranking import held_out_trials
    from nmsk_ocp.estimation.calibration import Calibration, free_parameters
    truth, _, _ = truths
    t = _trial(truth, NOISY)
    tracked = held_out_trials([t], "tracking", 2.0)[0]
    assert tracked.target == "tracking" and tracked.residual_sigma == 2.0
    assert held_out_trials([t])[0] is t
    with pytest.raises(DataError, match="needs its measured angles"):
        held_out_trials([dataclasses.replace(t, raw_q=None)], "tracking")
    with pytest.raises(DataError, match="held_out.target must be one of"):
        held_out_trials([t], "kalman")
    with pytest.raises(DataError, match="a held-out comparison"):
        Calibration(truth, [tracked], free_parameters(truth, None)).solve()


@pytest.mark.slow
def test_with_measured_torques_to_calibrate_on_the_training_bic_stays_on_them(truths):
    # a calibration trial with measured torques cannot be tracked (there is no inverse dynamics to
    # replace); the held-out trials are still compared by tracking and the run says so
    from nmsk_ocp.diagnosis.ranking import diagnose
    from nmsk_ocp.synth.generator import hidden_truth
    subject, truth, _ = hidden_truth([], [], seed=5)
    raw, _ = generate_trial(truth, TrialSpec("cal_squat", "squat", duration=4.0), noise=NOISY, seed=1,
                            write_torques=True)
    cal = prepare_trial(raw, truth, target="measured")
    val = _trial(truth, NOISY)
    said = []
    d = diagnose("consistent", subject, [cal], [val], effects=["joint_damping"], candidate_parameters="none",
                 measurement="none", progress=said.append, workers=1, held_out="tracking")
    assert any("the training BIC stays on the calibration target" in s and "measured torques" in s for s in said)
    assert d["held_out"]["target"] == "tracking" and d["noise_floor"]["norm"] < 3.0

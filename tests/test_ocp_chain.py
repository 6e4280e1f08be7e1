"""One model everywhere: the calibration's EMG-to-activation chain is optimal control's dynamics
(docs/model.md section 1.5), what optimal control cannot carry is refused by name, and no
rootfinder's or integrator's failure is silent.

Sampling assumption of the comparisons: the envelopes are linear between their samples (as the
calibration's fractional delay assumes), and sample k of the calibration's chain stands for the
continuous chain at t_k (the discrete chain's lead is taken out of the control's clock)."""

import os

import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.ocp import IpoptOptions, OptimalControlProblem, goals, solve
from nmsk_ocp.trials.trial import load_trial

HERE = os.path.dirname(os.path.abspath(__file__))
DEMO = os.path.join(HERE, "..", "nmsk_ocp", "data", "demo")


def _rel_rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


def test_the_chain_driven_by_a_trials_emg_gives_the_calibrations_activations():
    """A measured squat's EMG as the fixed controls of the optimal-control dynamics, integrated
    (CVODES): the activations are ``activation_series``'s within 1% RMS (measured: 0.05%), also with
    activation dynamics and fatigue switched on; the chain's rows are ``ode_excitation``'s."""
    trial = load_trial(os.path.join(DEMO, "S1", "S1_squat.csv.gz"))
    model = nm.build_model("consistent")
    # the control's clock: 40 ms less the sampled chain's lead (2 poles at z = 0.5: 0.885 samples)
    lead = 2 * (-1 / np.log(0.5) - 1.0) * trial.dt
    np.testing.assert_allclose(model.excitation_delay(), 0.040 - lead, rtol=1e-12)
    run = model.chain_response(trial.time, trial.emg)
    A = model.activations(trial.emg, trial.dt)
    assert _rel_rms(run["a"], A) < 0.01
    for i in range(7):
        assert _rel_rms(run["a"][i], A[i]) < 0.01
    # the optimal-control problem's EMG tracking puts the envelopes on the same clock
    ocp = OptimalControlProblem(model, duration=1.0, start=2.0, goals=[goals.EMGTracking(trial.time, trial.emg)])
    ref = ocp.goals[0].reference_for(ocp, trial.time[200:300])
    np.testing.assert_allclose(ref, run["excitation"][:, 200:300], atol=1e-12)
    # ode_excitation's chain rows are the chain's (the same expressions)
    lay = model.layout("ode_excitation")
    x = np.concatenate([np.radians([20, -40, 30]), np.zeros(3), run["x"]["twitch1"][:, 400],
                        run["x"]["twitch2"][:, 400]])
    xdot = model.evaluate("ode_excitation", x=x, u=run["excitation"][:, 400], deck=np.zeros(9))["xdot"].ravel()
    rows = slice(lay.twitch1.start, lay.twitch2.stop)
    ch = model.evaluate("excitation_chain", x=x[rows], u=run["excitation"][:, 400])
    np.testing.assert_allclose(xdot[rows], ch["xdot"].ravel(), rtol=1e-13)
    np.testing.assert_allclose(ch["a"].ravel(), A[:, 400], rtol=0.02)
    # activation dynamics (half a sample more lead) and fatigue in the chain
    short = load_trial(os.path.join(DEMO, "S1", "S1_surge_chirp.csv.gz")).slice(0.0, 6.0)
    rich = nm.build_model("consistent", effects=["activation_dynamics", "fatigue"])
    p = rich.pvector(**{"fatigue.F": 0.05})
    assert rich.layout("excitation_chain").group_names == ("twitch1", "twitch2", "activation_dynamics", "fatigue")
    run = rich.chain_response(short.time, short.emg, p)
    assert _rel_rms(run["a"], rich.activations(short.emg, short.dt, p)) < 0.01
    assert run["x"]["fatigue"][:, -1].min() > 0


@pytest.fixture(scope="module")
def calibrated_S3(tmp_path_factory):
    """S3 calibrated with its diagnosed effect (the delay, free with the seven Fiso scales) on 4 s of
    its squat, written as ``nmsk calibrate`` writes ``model_calibrated.yaml``."""
    from nmsk_ocp.estimation.calibration import Calibration, free_parameters
    from nmsk_ocp.estimation.calibration_job import save_calibrated_model
    from nmsk_ocp.estimation.calibration_setup import prepare_trial
    from nmsk_ocp.model.subject import load_subject
    from nmsk_ocp.trials.trial import save_trial
    folder = tmp_path_factory.mktemp("S3")
    base = os.path.join(DEMO, "hidden", "S3")
    model = nm.build_model("consistent", load_subject(os.path.join(base, "S3.yaml")),
                           effects=["electromechanical_delay"])
    trial = load_trial(os.path.join(base, "S3_squat.csv.gz")).slice(0.0, 4.0)
    save_trial(trial, folder / "squat.csv")
    prepared = prepare_trial(trial, model, cutoff_hz=3.0)
    res = Calibration(model, [prepared], free_parameters(model, [{"parameter": "Fiso", "bounds": [0.5, 1.5]}]),
                      progress=False).solve(check=True)
    path = save_calibrated_model(res, [prepared], str(folder / "model_calibrated.yaml"))
    return path, folder, trial, prepared


def test_an_emg_tracking_ocp_on_a_calibrated_model_reproduces_its_torques(calibrated_S3):
    """The calibrated model file, unchanged, in an optimal-control config: tracking the squat's EMG
    (on the EMG clock) and angles over 0.8 s, from the chain's state under the measured EMG history,
    the joint torques are the calibration's model torques within the calibration's own RMSE."""
    from nmsk_ocp.estimation.calibration_report import trial_series
    from nmsk_ocp.ocp.build import build_problem, config_from_dict
    from nmsk_ocp.ocp.chain import start_from_emg
    path, folder, trial, prepared = calibrated_S3
    model = nm.build_model(path)
    assert [e.name for e in model.effects] == ["electromechanical_delay"] and model.emg_rate == 100.0
    delay = model.effective_values()["GLU.delay"]
    assert 0.08 < delay < 0.12                                       # the hidden truth: 100 ms
    s = trial_series(model, prepared)
    rmse_cal = np.sqrt(np.mean((s["tau_target"] - s["tau_model"]) ** 2, axis=1))
    cfg = config_from_dict({"model": {"parameters": path}, "horizon": {"start": 1.5, "duration": 0.8},
                            "initial": None, "deck": "squat.csv",
                            "transcription": {"scheme": "hermite-simpson", "n_intervals": 20},
                            "goals": [{"type": "emg_tracking", "weight": 10.0, "trial": "squat.csv"},
                                      {"type": "kinematics_tracking", "weight": 1e4, "trial": "squat.csv",
                                       "cutoff_hz": 3.0}]}, base_dir=str(folder))
    ocp = build_problem(cfg)
    start_from_emg(ocp, trial.time, trial.emg)
    res = solve(ocp, IpoptOptions(), check=True)
    t = res.time
    tau = np.vstack([res.trajectory(f"joint_torque_{j}") for j in nm.JOINTS])
    tau_cal = np.array([np.interp(t, prepared.time, v) for v in s["tau_model"]])
    rmse = np.sqrt(np.mean((tau - tau_cal) ** 2, axis=1))
    assert np.all(rmse < rmse_cal), (rmse, rmse_cal)
    A = np.vstack([res.trajectory(f"activation_{m}") for m in nm.MUSCLES])
    assert _rel_rms(A, np.array([np.interp(t, prepared.time, v) for v in s["activation"]])) < 0.05
    assert res.summary["problem"]["excitation_delay_s"]["VAS"] == pytest.approx(delay - 0.00885, abs=1e-4)


def test_what_optimal_control_cannot_carry_is_refused_by_name(tmp_path):
    # a twitch pole z = -g <= 0 has no continuous counterpart: named, in a model file or a changed p
    P = nm.load_parameters("consistent").copy(**{"GLU.g1": 0.2})
    P.save(tmp_path / "bad.yaml")
    model = nm.build_model(str(tmp_path / "bad.yaml"))
    with pytest.raises(DataError, match=r"GLU\.g1 = 0\.2"):
        OptimalControlProblem(model, duration=0.5, goals=[goals.Effort()])
    good = nm.build_model("consistent")
    ocp = OptimalControlProblem(good, duration=0.5, goals=[goals.Effort()])
    ocp.parameters = good.pvector(**{"SOL.g2": 0.0})
    with pytest.raises(DataError, match=r"SOL\.g2 = 0"):
        solve(ocp)
    with pytest.raises(DataError, match=r"SOL\.g2"):
        good.chain_response(np.linspace(0, 1, 11), np.zeros((7, 11)), ocp.parameters)
    # an effect on the chain that De Groote's muscle does not have is named, not dropped
    dg = nm.build_model("consistent", effects=["electromechanical_delay"], muscle_model="degroote2016")
    with pytest.raises(DataError, match="electromechanical_delay"):
        OptimalControlProblem(dg, duration=0.5, goals=[goals.Effort()])
    # an effect changing activations over a trial with no continuous form is named
    from nmsk_ocp.model.effects import Effect, register_effect

    class Potentiation(Effect):
        name = "test_potentiation"
        parameters = (("k", 0.0, 0.0, 1.0, "1", "gain"),)

        def activation_series(self, model, A, E, p, dt):
            return A

    register_effect(Potentiation, replace=True)
    with pytest.raises(DataError, match="test_potentiation"):
        OptimalControlProblem(nm.build_model("consistent", effects=["test_potentiation"]), duration=0.5,
                              goals=[goals.Effort()])
    # activations by name still bound the problem, through the chain (Lloyd's nonlinearity inverted)
    ocp = OptimalControlProblem(good, duration=0.5, goals=[goals.Effort()])
    ocp.bound("activation", path=(0.05, 0.9))
    lo = np.log1p(0.05 * np.expm1(-1.0)) / -1.0
    assert ocp.bounds("twitch1_VAS")["path"][0] == pytest.approx(lo)
    assert ocp.bounds("activation_VAS")["path"] == (0.05, 0.9)
    # by default only the state Lloyd's nonlinearity reads is bounded (activations in [0, 1])
    default = OptimalControlProblem(good, duration=0.5, goals=[goals.Effort()])
    assert default.bounds("twitch1_VAS")["path"] == (-np.inf, np.inf)
    assert default.bounds("twitch2_VAS")["path"] == pytest.approx((0.0, 1.0))
    ocp.set_periodic(["activation_SOL"])
    assert ocp.periodic_names == ["twitch1_SOL", "twitch2_SOL"]


def test_the_activation_floor_is_one_floor():
    """Below a = 0.01 a compliant fibre's velocity, force and work rate all use the floored
    activation: FM cos(alpha) = FT exactly at a = 0.005, and the static equilibrium is at rest."""
    model = nm.build_model("consistent", effects=["tendon_compliance"])
    q, z = np.radians([[20.0], [-40.0], [30.0]]), np.zeros((3, 1))
    a = np.full((7, 1), 0.005)
    LM0 = model.equilibrium_fibre_length(q.ravel(), a.ravel())
    np.testing.assert_allclose(model.evaluate("musculotendon", q=q, qdot=z, a=a, LM=LM0[:, None])["VM"], 0, atol=1e-9)
    LM = 1.003 * LM0[:, None]                              # off equilibrium: the fibre moves
    mt = model.evaluate("musculotendon", q=q, qdot=z, a=a, LM=LM)
    comp = [nm.MUSCLES.index(m) for m in model.compliant_muscles]
    assert np.abs(mt["VM"][comp]).min() > 1e-4
    np.testing.assert_allclose(mt["FM"] * np.cos(mt["alpha"]), mt["FT"], rtol=1e-12, atol=1e-9)
    en = model.evaluate("energetics", q=q, qdot=z, a=a, u=a, LM=LM)
    fiso = np.array([model.values()[f"{m}.Fiso"] for m in nm.MUSCLES])
    np.testing.assert_allclose(en["Wdot"][comp].ravel(),
                               (-fiso * 0.01 * (mt["fL"] * mt["fV"] * mt["VM"]).ravel())[comp], rtol=1e-12)


def test_rootfinder_and_integrator_failures_are_errors_with_their_time():
    from nmsk_ocp.model.series import compliant_fibre_series
    model = nm.build_model("consistent", effects=["tendon_compliance"])
    n = 20
    q = np.tile(np.radians([[20.0], [-40.0], [30.0]]), (1, n))
    A = np.full((7, n), 0.2)
    LM = compliant_fibre_series(model, q, np.zeros_like(q), A, 0.01)
    assert np.all(np.isfinite(LM))
    q[2, 12] = np.nan                                     # a step Newton cannot solve (a lost marker)
    with pytest.raises(SolverError, match=r"at 1 sample\(s\), first at t = 1\.12 s \(GLU, residual nan"):
        compliant_fibre_series(model, q, np.zeros_like(q), A, 0.01, t0=1.0)
    out = model.function("compliant_equilibrium")(q[:, 0], np.full(7, 0.2),
                                                  model.function("fibre_length_guess")(q[:, 0], model.p0), model.p0)
    assert len(out) == 2 and np.abs(np.array(out[1])).max() < 1e-8     # the residual, for the caller
    with pytest.raises(SolverError, match="simulation"):
        from nmsk_ocp.model.forward_simulation import simulate
        simulate(model, duration=0.2, rate=100.0, activations=np.full(7, np.nan))

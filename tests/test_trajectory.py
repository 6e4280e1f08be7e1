"""Trajectory: one container for simulations, OCP solutions and trials; one DeckMotion for every deck."""

import numpy as np
import pytest

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES
from nmsk_ocp.deck.motion import DeckMotion, still_if_none
from nmsk_ocp.model.forward_simulation import PostureController, simulate
from nmsk_ocp.trials.storage import read_storage
from nmsk_ocp.trials.trajectory import Trajectory, unit_of
from nmsk_ocp.trials.trial import Trial

#: The columns every container of a motion holds, under these names.
COMMON = (JOINTS + tuple(f"{j}_vel" for j in JOINTS) + DECK + tuple(f"joint_torque_{j}" for j in JOINTS))


def _random_trajectory(rng, n=37):
    t = 0.25 + np.cumsum(rng.uniform(0.001, 0.02, n))
    cols = {j: rng.uniform(-1.5, 1.5, n) for j in JOINTS}
    cols.update({f"{j}_vel": rng.normal(0, 3, n) for j in JOINTS})
    cols.update({f"activation_{m}": rng.uniform(0, 1, n) for m in MUSCLES})
    cols["platform_pitch"] = rng.normal(0, 0.05, n)
    cols["platform_x"] = rng.normal(0, 1e-3, n) * 1e-7          # tiny numbers keep their digits too
    cols["force_plate_fz"] = rng.normal(700, 50, n)
    return Trajectory(t, cols, units={"force_plate_fz": "N"}, name="random")


def test_sto_round_trip_is_exact(rng, tmp_path):
    tr = _random_trajectory(rng)
    back = Trajectory.read_sto(tr.write_sto(tmp_path / "motion.sto"), units={"force_plate_fz": "N"})
    assert back.names == tr.names and back.name == "random"
    assert np.array_equal(back.time, tr.time)
    for k in tr.names:                                  # radians and SI: the same doubles
        assert np.array_equal(back[k], tr[k]), k
        assert back.unit(k) == tr.unit(k)
    # in degrees (inDegrees=yes): the angular columns are written in deg, every digit kept
    path = tr.write_sto(tmp_path / "motion_deg.sto", in_degrees=True)
    header, labels, data = read_storage(path)
    assert header["inDegrees"] is True
    assert np.array_equal(data[:, labels.index("knee")], np.degrees(tr["knee"]))
    assert np.array_equal(data[:, labels.index("force_plate_fz")], tr["force_plate_fz"])   # not angular
    deg = Trajectory.read_sto(path)
    for k in ("knee", "hip_vel", "platform_pitch"):
        assert np.array_equal(deg[k], np.radians(np.degrees(tr[k]))), k
        np.testing.assert_array_max_ulp(deg[k], tr[k], maxulp=2)
    assert np.array_equal(deg["activation_VAS"], tr["activation_VAS"])


def test_columns_units_and_time_operations(rng):
    tr = _random_trajectory(rng)
    assert tr.unit("knee") == "rad" and tr.unit("knee_vel") == "rad/s" and tr.unit("force_plate_fz") == "N"
    assert unit_of("platform_y_acc") == "m/s^2" and unit_of("joint_torque_hip") == "N m"
    np.testing.assert_allclose(tr.column("knee", "deg"), np.degrees(tr["knee"]), rtol=0)
    with pytest.raises(DataError, match="cannot be read in"):
        tr.column("activation_VAS", "deg")
    with pytest.raises(DataError, match="nearest|no column 'kne'"):
        tr["kne"]
    with pytest.raises(DataError, match="is in rad"):
        Trajectory(tr.time, {"knee": tr["knee"]}, units={"knee": "deg"})
    part = tr.slice(tr.time[5], tr.time[20])
    assert np.array_equal(part.time, tr.time[5:21]) and np.array_equal(part["hip"], tr["hip"][5:21])
    # resampling: a cubic through a cubic polynomial is the polynomial, on the new grid
    t = np.linspace(0.0, 2.0, 41)
    poly = Trajectory(t, {"knee": -0.5 + 0.1 * t - 0.2 * t**3})
    fine = np.linspace(0.0, 2.0, 333)
    np.testing.assert_allclose(poly.resample(fine)["knee"], -0.5 + 0.1 * fine - 0.2 * fine**3, atol=1e-12)
    with pytest.raises(DataError, match="no extrapolation"):
        poly.resample([0.0, 2.5])


@pytest.fixture(scope="module")
def deck():
    return DeckMotion.chirp("surge", 0.04, f0=1.0, kf=1.0, duration=0.6, name="surge test")


@pytest.fixture(scope="module")
def ocp_result(model, deck):
    from nmsk_ocp.ocp import DirectCollocation, OptimalControlProblem, goals, solve
    q0 = np.radians([20.0, -40.0, 30.0])
    ocp = OptimalControlProblem(model, deck, duration=0.3, actuation="torque",
                                goals=[goals.PostureTracking(weight=100.0, reference=q0),
                                       goals.Effort(weight=1e-4, target="torque")],
                                transcription=DirectCollocation("hermite-simpson", 15))
    ocp.initial_posture(q0)
    return solve(ocp, check=True)


def test_simulation_ocp_result_and_trial_share_names_and_units(model, deck, ocp_result):
    res = ocp_result
    rate = 1000.0
    t = np.arange(int(round(0.3 * rate)) + 1) / rate
    tau = np.array([np.interp(t, res.time, res[f"joint_torque_{j}"]) for j in JOINTS])
    sim = simulate(model, 0.3, rate, q0_deg=np.degrees(res.q[:, 0]), qdot0=res.qdot[:, 0], torques=tau,
                   deck=deck, rtol=1e-10, atol=1e-10)
    trial = Trial.from_trajectory(sim, emg=np.zeros((len(MUSCLES), t.size))).to_trajectory()
    for k in COMMON:
        units = {res.unit(k), sim.unit(k), trial.unit(k)}
        assert units == {unit_of(k)}, (k, units)
    # the same motion under the same names: the simulation follows the optimal torques
    grid = res.resample(t)
    for j in JOINTS:
        assert np.abs(np.degrees(sim[j] - grid[j])).max() < 0.5, j
        assert np.abs(np.degrees(trial[j] - sim[j])).max() < 1e-10
    for k in DECK:                                    # one deck motion, exact in all three
        np.testing.assert_allclose(sim[k], deck.evaluate(t)[DECK.index(k)], atol=1e-12)
        np.testing.assert_allclose(res[k], deck.evaluate(res.time)[DECK.index(k)], atol=1e-12)
        np.testing.assert_array_equal(trial[k], sim[k])
    np.testing.assert_array_equal(trial.rows([f"joint_torque_{j}" for j in JOINTS]), sim.tau)


def test_still_deck_by_none_or_deck_motion_is_bitwise_the_same(model):
    kw = dict(q0_deg=[15.0, -35.0, 25.0], controller=PostureController(model), rtol=1e-10, atol=1e-10)
    a = simulate(model, 0.4, 200.0, deck=None, **kw)
    b = simulate(model, 0.4, 200.0, deck=DeckMotion.still(0.4), **kw)
    assert a.names == b.names and np.array_equal(a.time, b.time)
    assert np.ptp(a["knee_vel"]) > 1e-3                 # it moves towards the posture
    for k in a.names:
        assert np.array_equal(a[k], b[k]), k
    assert not np.any(a.deck)
    # the optimal-control problem: no deck is the still deck over the horizon
    from nmsk_ocp.ocp import DirectCollocation, OptimalControlProblem, goals, initial_guess
    def make(d):
        return OptimalControlProblem(model, d, duration=0.4, start=1.0, goals=[goals.Effort()],
                                     transcription=DirectCollocation("trapezoidal", 4))
    p_none, p_still = make(None), make(DeckMotion.still(0.4, start=1.0))
    assert (p_none.deck.name, p_none.deck.start, p_none.deck.end) == ("still", 1.0, 1.4)
    assert np.array_equal(p_none.transcript.parameter_values(), p_still.transcript.parameter_values())
    assert np.array_equal(initial_guess(p_none), initial_guess(p_still))
    assert still_if_none(None, 2.0, 3.0) == DeckMotion.still(2.0, start=3.0)


def test_simulation_through_sto_and_trial_gives_back_its_torques_by_inverse_dynamics(model, deck, tmp_path):
    """The inverse of a forward simulation: its Trajectory written to .sto, read back as a Trial and
    prepared for calibration, gives by inverse dynamics the torques that drove it."""
    from nmsk_ocp.estimation.calibration_report import target_torques
    from nmsk_ocp.estimation.calibration_setup import prepare_trial
    sim = simulate(model, 0.6, 200.0, q0_deg=[18.0, -42.0, 33.0], controller=PostureController(model),
                   deck=deck, rtol=1e-10, atol=1e-10)
    assert np.ptp(sim["platform_x_acc"]) > 1.0 and np.ptp(sim.tau[1]) > 5.0       # a real motion
    back = Trajectory.read_sto(sim.write_sto(tmp_path / "simulation.sto", in_degrees=True))
    trial = Trial.from_trajectory(back, emg=np.full((len(MUSCLES), sim.time.size), 0.05), name="sim")
    prepared = prepare_trial(trial, model, target="inverse_dynamics")
    assert prepared.target == "inverse_dynamics"
    np.testing.assert_allclose(prepared.to_trajectory().deck, sim.deck, rtol=0, atol=1e-12)
    tau = target_torques(model, prepared)
    np.testing.assert_allclose(tau, sim.tau, rtol=0, atol=1e-6 * np.abs(sim.tau).max())
    # and the torques travelled too, as the trial's measured torques
    np.testing.assert_allclose(trial.torque, sim.tau, rtol=1e-15, atol=0)


def test_deck_motion_from_and_to_trajectory_columns(deck):
    t = np.linspace(0.0, 0.6, 121)
    tr = Trajectory(t, deck=deck)
    assert tr.deck_motion is deck and tr.names == DECK
    back = DeckMotion.from_trajectory(tr)
    np.testing.assert_allclose(back.evaluate(t), deck.evaluate(t), atol=1e-12)
    assert set(deck.columns(t)) == set(DECK)
    # positions only: the splines' derivatives, close to the exact ones inside the span
    pos = DeckMotion.from_trajectory(Trajectory(t, {k: tr[k] for k in DECK[:3]}))
    inner = t[20:-20]
    vel = DECK.index("platform_x_vel")
    err = np.abs(pos.evaluate(inner)[vel] - deck.evaluate(inner)[vel]).max()
    assert err < 1e-3 * np.abs(tr["platform_x_vel"]).max()

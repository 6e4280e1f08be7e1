"""Optimal control: known answers (static optimization, LQ regulator), the transcription's
derivatives against finite differences, the re-simulation error, clear errors before solving,
results on disk, configs and the command line."""

import json
import os

import casadi as ca
import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

import nmsk_ocp as nm
from nmsk_ocp.deck import DeckMotion
from nmsk_ocp.errors import DataError
from nmsk_ocp.ocp import (DirectCollocation, Goal, IpoptOptions, OptimalControlProblem, Result, goals,
                          initial_guess, load_config, solve)
from nmsk_ocp.ocp.config import config_from_dict

Q_STAR = np.radians([20.0, -40.0, 30.0])
HERE = os.path.dirname(os.path.abspath(__file__))
CONFIGS = os.path.join(HERE, "..", "configs")


@pytest.fixture(scope="module")
def dg_model():
    return nm.build_model(os.path.join(CONFIGS, "models", "benchmark_moco.yaml"), muscle_model="degroote2016")


@pytest.fixture(scope="module")
def smooth_thesis():
    return nm.build_model("consistent", activation_smoothing=0.2)


# ---------------------------------------------------------------------- known answers


def test_holding_the_static_posture_is_the_static_optimization(smooth_thesis):
    """Posture held on a still deck, least squared activation: the activations (and the
    excitations, activation dynamics at rest) are constant and equal the static-optimization
    solution (least sum of squares that produce the holding torques), solved independently.

    (With the cost on the excitations instead, the asymmetric activation dynamics reward
    chattering the excitation about the activation, so there is no such closed answer.)"""
    model = smooth_thesis
    ocp = OptimalControlProblem(model, duration=0.3, goals=[goals.Effort(exponent=2, target="activation")],
                                transcription=DirectCollocation("hermite-simpson", 6))
    # angles and speeds fixed all along (a fixed angle alone leaves a spurious speed mode)
    ocp.bound("angle", path=Q_STAR)
    ocp.bound("velocity", path=0.0)
    res = solve(ocp, IpoptOptions(tol=1e-10), check=True)        # a flat optimum: converge it tightly
    # independently: a 7-variable static optimization with scipy
    z = np.zeros(3)
    tau_id = np.array(model.function("inverse_dynamics")(Q_STAR, z, z, np.zeros(9), model.p0)).ravel()
    tq = model.function("joint_torques")
    cons = {"type": "eq", "fun": lambda a: np.array(tq(Q_STAR, z, a, model.p0)).ravel() - tau_id}
    so = minimize(lambda a: a @ a, np.full(7, 0.1), jac=lambda a: 2 * a, bounds=[(0, 1)] * 7,
                  constraints=[cons], method="SLSQP", options={"ftol": 1e-14, "maxiter": 500})
    assert so.success
    for i, m in enumerate(nm.MUSCLES):
        np.testing.assert_allclose(res.trajectory(f"activation_{m}"), so.x[i], atol=2e-5)
        # u = a + tau da/dt: the excitations follow the activations' last small wiggles
        np.testing.assert_allclose(res.trajectory(f"excitation_{m}"), so.x[i], atol=2e-3)
    assert res.objective == pytest.approx(0.3 * so.x @ so.x, rel=1e-4)


class TorqueDeviation(Goal):
    """A user goal: squared joint-torque deviation from the static holding torque, (N m / scale)^2."""

    def __init__(self, tau0, scale, weight=1.0):
        super().__init__(weight)
        self.tau0, self.scale = np.asarray(tau0, float), float(scale)

    def integrand(self, s):
        return ca.sumsqr((s.torque_control - self.tau0) / self.scale)


def test_torque_driven_regulator_matches_the_riccati_solution():
    """A small push from the semi-squat, torque-driven, quadratic goals: the optimal cost and
    motion equal the finite-horizon LQ regulator of the linearized skeleton (Riccati ODE)."""
    model = nm.build_model("consistent")
    z = np.zeros(3)
    tau0 = np.array(model.function("inverse_dynamics")(Q_STAR, z, z, np.zeros(9), model.p0)).ravel()
    wq, scale, T = 100.0, 100.0, 1.5
    ocp = OptimalControlProblem(model, duration=T, actuation="torque",
                                goals=[goals.PostureTracking(weight=wq, reference=Q_STAR),
                                       TorqueDeviation(tau0, scale)],
                                transcription=DirectCollocation("hermite-simpson", 30))
    dq0 = np.radians([0.3, -0.2, 0.2])
    ocp.initial_posture(Q_STAR + dq0)
    res = solve(ocp, check=True)
    # linearization about the static equilibrium
    f = model.function("ode_torque")
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 3)
    rhs = f(x, u, np.zeros(9), model.p0)
    AB = ca.Function("AB", [x, u], [ca.jacobian(rhs, x), ca.jacobian(rhs, u)])
    A, B = (np.array(M) for M in AB(np.concatenate([Q_STAR, z]), tau0))
    Q = np.diag([wq] * 3 + [0.0] * 3)
    Rinv = np.eye(3) * scale**2

    def riccati(t, p):
        P = p.reshape(6, 6)
        return -(A.T @ P + P @ A - P @ B @ Rinv @ B.T @ P + Q).ravel()

    sol = solve_ivp(riccati, (T, 0.0), np.zeros(36), rtol=1e-11, atol=1e-12, dense_output=True)
    x0 = np.concatenate([dq0, z])
    J_lq = x0 @ sol.y[:, -1].reshape(6, 6) @ x0
    assert res.objective == pytest.approx(J_lq, rel=5e-3)
    # the closed-loop LQ motion is the optimal motion
    closed = solve_ivp(lambda t, xx: (A - B @ Rinv @ B.T @ sol.sol(t).reshape(6, 6)) @ xx, (0.0, T), x0,
                       t_eval=res.time, rtol=1e-10, atol=1e-12)
    dq = np.vstack([res.trajectory(j) for j in nm.JOINTS]) - Q_STAR[:, None]
    assert np.abs(dq - closed.y[:3]).max() < 0.03 * np.abs(dq0).max()


# ---------------------------------------------------------------------- derivatives


class KneeEnd(Goal):
    """A user endpoint goal (covers the endpoint derivatives)."""

    def endpoint(self, start, end):
        return (end["knee"] - start["knee"]) ** 2 + end["activation_VAS"] * start["ankle_vel"]


def _small_problem(model, scheme):
    deck = DeckMotion.chirp("surge", 0.03, f0=1.0, kf=0.5, duration=0.3)
    ocp = OptimalControlProblem(model, deck, duration=0.3,
                                goals=[goals.Effort(exponent=3, pcsa_weighting=True),
                                       goals.PostureTracking(weight=3.0),
                                       goals.HeadStability(weight=0.1, quantity="acceleration"),
                                       goals.CoContraction(weight=0.5), KneeEnd(weight=2.0)],
                                transcription=DirectCollocation(scheme, 3, degree=2))
    ocp.initial_posture()
    ocp.set_periodic(["activation"])
    ocp.start_steady()
    ocp.add_path_constraint(lambda s: ca.vertcat(s.points["hip"][1] - s.deck[1], s["knee"] * s["hip"]),
                            [0.5, -10.0], [2.0, 10.0], name="hip_height")
    return ocp


def _fd_jac(fun, w, h=1e-6):
    cols = []
    for i in range(w.size):
        d = np.zeros_like(w)
        d[i] = h
        cols.append((fun(w + d) - fun(w - d)) / (2 * h))
    return np.array(cols).T


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson", "radau"])
def test_gradient_jacobian_hessian_against_finite_differences(dg_model, scheme, rng):
    ocp = _small_problem(dg_model, scheme)
    tr = ocp.transcript
    P = tr.parameter_values()
    lo, hi = np.maximum(tr.lbx, -2.0), np.minimum(tr.ubx, 2.0)
    w = initial_guess(ocp)
    w = np.clip(w + rng.normal(0, 0.02, w.size), lo + 1e-3, hi - 1e-3)
    nlp = ca.Function("nlp", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]])
    d = tr.derivatives
    f0, grad = (np.array(v).ravel() for v in d["grad_f"](w, P))
    g0, J = d["jac_g"](w, P)
    J = np.array(ca.densify(J))
    assert f0[0] == pytest.approx(float(nlp(w, P)[0]), rel=1e-13)
    np.testing.assert_allclose(np.array(g0).ravel(), np.array(nlp(w, P)[1]).ravel(), rtol=1e-12, atol=1e-12)
    fd_grad = _fd_jac(lambda v: np.array(nlp(v, P)[0]).ravel(), w).ravel()
    np.testing.assert_allclose(grad, fd_grad, rtol=1e-5, atol=1e-7 * max(1, np.abs(fd_grad).max()))
    fd_J = _fd_jac(lambda v: np.array(nlp(v, P)[1]).ravel(), w)
    np.testing.assert_allclose(J, fd_J, rtol=1e-5, atol=1e-6 * max(1, np.abs(fd_J).max()))
    # Hessian of the Lagrangian: our triu against central differences of the exact gradient
    sigma, lam = 0.7, rng.normal(0, 1, g0.numel())
    H = np.array(ca.densify(d["hess_lag"](w, P, sigma, lam)))
    H = H + np.triu(H, 1).T
    gradL = lambda v: (sigma * np.array(d["grad_f"](v, P)[1]).ravel()
                       + np.array(ca.densify(d["jac_g"](v, P)[1])).T @ lam)
    fd_H = _fd_jac(gradL, w)
    np.testing.assert_allclose(H, 0.5 * (fd_H + fd_H.T), rtol=1e-4, atol=1e-5 * max(1, np.abs(fd_H).max()))
    # and the structured assembly equals CasADi differentiating the whole NLP graph
    L = sigma * tr.nlp["f"] + ca.dot(ca.DM(lam), tr.nlp["g"])
    Hc = ca.Function("Hc", [tr.nlp["x"], tr.nlp["p"]], [ca.hessian(L, tr.nlp["x"])[0]])
    np.testing.assert_allclose(H, np.array(ca.densify(Hc(w, P))), rtol=1e-9, atol=1e-9 * np.abs(H).max())


# ---------------------------------------------------------------------- re-simulation


def _p1(model, n, duration=0.5):
    ocp = OptimalControlProblem(model, duration=duration, goals=[goals.Effort(exponent=2)],
                                transcription=DirectCollocation("hermite-simpson", n))
    ocp.initial_posture(Q_STAR)
    ocp.final_posture(Q_STAR)
    return ocp


def test_resimulation_error_is_small_and_shrinks_with_the_mesh(dg_model):
    coarse = solve(_p1(dg_model, 8), check=True).summary["dynamics_error"]
    fine = solve(_p1(dg_model, 16), check=True).summary["dynamics_error"]
    assert fine["interval"]["angle_deg"] < 0.1 and fine["interval"]["activation"] < 1e-3
    # Hermite-Simpson's local error is O(h^5): halving h divides it by about 16 (8 at least)
    assert fine["interval"]["angle_deg"] < coarse["interval"]["angle_deg"] / 8
    assert set(fine["open_loop"]) == {"angle_deg", "velocity_deg_s", "activation"}


def test_solution_meets_bounds_and_reports_honestly(dg_model):
    res = solve(_p1(dg_model, 8))
    s = res.summary
    assert s["success"] and s["status"] == "Solve_Succeeded" and s["iterations"] > 0
    assert s["constraint_violation"]["max"] < 1e-6
    assert set(s["wall_time"]) >= {"build_nlp_s", "build_solver_s", "solve_s"}
    np.testing.assert_allclose([res.trajectory(j)[0] for j in nm.JOINTS], Q_STAR, atol=1e-9)
    np.testing.assert_allclose([res.trajectory(j)[-1] for j in nm.JOINTS], Q_STAR, atol=1e-9)
    # an iteration limit is reported as such, and check=True raises
    short = solve(_p1(dg_model, 8), IpoptOptions(max_iter=2))
    assert not short.success and short.status == "Maximum_Iterations_Exceeded"
    with pytest.raises(nm.SolverError, match="Maximum_Iterations_Exceeded"):
        solve(_p1(dg_model, 8), IpoptOptions(max_iter=2), check=True)
    with pytest.raises(DataError, match="No such IPOPT option: foo_bar"):
        solve(_p1(dg_model, 8), IpoptOptions(extra={"foo_bar": 1}))


def test_warm_start_from_a_previous_solution(dg_model):
    first = solve(_p1(dg_model, 8), check=True)
    ocp = _p1(dg_model, 12)
    X, U, _ = ocp.transcript.unpack(initial_guess(ocp, first))
    # the previous solution, interpolated by name onto the new grid (states and controls)
    np.testing.assert_allclose(X[1], np.interp(ocp.transcript.time, first.time, first.trajectory("knee")))
    np.testing.assert_allclose(U[2, ocp.transcript.is_node],
                               np.interp(ocp.transcript.control_time, first.time, first.trajectory("excitation_VAS")))
    again = solve(ocp, guess=first, check=True)
    cold = solve(_p1(dg_model, 12), check=True)
    assert again.objective == pytest.approx(cold.objective, rel=1e-6)
    static = initial_guess(_p1(dg_model, 12), {"activation": 0.05, "knee": -0.6})
    Xs, _, _ = ocp.transcript.unpack(static)
    assert np.all(Xs[6:13, 1:] == 0.05) and Xs[1, 5] == -0.6 and Xs[1, 0] == pytest.approx(Q_STAR[1])


# ---------------------------------------------------------------------- errors before solving


def test_infeasible_requests_fail_clearly_before_solving(smooth_thesis):
    model = smooth_thesis
    ocp = OptimalControlProblem(model, duration=0.5, goals=[goals.Effort()])
    ocp.initial_posture(np.radians([20.0, 10.0, 30.0]))           # knee hyperextended
    with pytest.raises(DataError, match=r"initial posture of 'knee' \[10, 10\] deg is outside"):
        solve(ocp)
    assert ocp._transcript is None                                # nothing was built
    ocp = OptimalControlProblem(model, duration=0.5, goals=[goals.Effort()])
    with pytest.raises(DataError, match="outside the geometry's valid range"):
        ocp.bound("knee", path=np.radians([-130.0, 0.0]))
        ocp.validate()
    with pytest.raises(DataError, match="lower bound .* exceeds upper bound"):
        ocp.bound("hip_vel", path=(1.0, -1.0))
    with pytest.raises(DataError, match="did you mean 'activation'"):
        ocp.bound("activaton", path=(0.0, 1.0))
    deck = DeckMotion.chirp("surge", 0.04, f0=0.5, kf=0.1, duration=1.0)
    with pytest.raises(DataError, match="not inside the deck motion"):
        OptimalControlProblem(model, deck, duration=2.0, goals=[goals.Effort()]).validate()
    bad = OptimalControlProblem(model, duration=0.5, goals=[goals.PostureTracking(reference=np.radians([40, -40, 30]))])
    with pytest.raises(DataError, match="reference ankle angle 40 deg is outside"):
        solve(bad)
    with pytest.raises(DataError, match="target='torque'"):
        OptimalControlProblem(model, duration=0.5, goals=[goals.Effort(target="torque")]).validate()
    per = OptimalControlProblem(model, duration=0.5, goals=[goals.Effort()])
    per.bound("knee", initial=np.radians(-40.0), final=np.radians(-60.0))
    per.set_periodic(["knee"])
    with pytest.raises(DataError, match="periodic but its initial"):
        per.validate()
    with pytest.raises(DataError, match="no goals"):
        OptimalControlProblem(model, duration=0.5).validate()


# ---------------------------------------------------------------------- results, configs, CLI


def test_result_save_and_reload(dg_model, tmp_path):
    res = solve(_p1(dg_model, 6), check=True)
    folder = res.save(str(tmp_path / "run"), plot=True)
    for f in ("trajectories.csv", "states.sto", "controls.sto", "outputs.sto", "summary.json", "trajectories.png"):
        assert os.path.exists(os.path.join(folder, f)), f
    back = Result.load(folder)
    np.testing.assert_allclose(back.time, res.time, rtol=0, atol=0)
    for k in ("knee", "knee_vel", "activation_VAS", "excitation_SOL", "muscle_force_GLU", "metabolic_power"):
        np.testing.assert_allclose(back.trajectory(k), res.trajectory(k), rtol=1e-13, atol=1e-13)
    assert back.status == res.status and back.metrics()["energy_J"] == pytest.approx(res.metrics()["energy_J"])
    with open(os.path.join(folder, "summary.json")) as f:
        summary = json.load(f)
    assert summary["problem"]["model"]["muscle_model"] == "degroote2016"
    assert "dynamics_error" in summary and summary["metrics"]["co_contraction_index"].keys() == {"ankle", "knee", "hip"}
    header = open(os.path.join(folder, "states.sto")).read().split("endheader")[0]
    assert "inDegrees=yes" in header


def test_config_unknown_keys_name_the_nearest():
    base = yaml.safe_load(open(os.path.join(CONFIGS, "ocp_hold_posture.yaml")))
    bad = dict(base, trancription={"scheme": "radau"})
    with pytest.raises(DataError, match="did you mean 'transcription'"):
        config_from_dict(bad)
    bad = dict(base, goals=[{"type": "efort", "weight": 1.0}])
    with pytest.raises(DataError, match="did you mean 'effort'"):
        config_from_dict(bad)
    bad = dict(base, goals=[{"type": "effort", "wieght": 1.0}])
    with pytest.raises(DataError, match="did you mean 'weight'"):
        config_from_dict(bad)
    with pytest.raises(DataError, match="did you mean 'max_iter'"):
        IpoptOptions.from_config({"max_iterr": 5})
    assert load_config(os.path.join(CONFIGS, "bracing_surge.yaml")).strategies.keys() >= {"min_effort",
                                                                                            "head_stability"}


def test_cli_runs_a_small_strategy_study(tmp_path):
    from nmsk_ocp.cli import main
    cfg = yaml.safe_load(open(os.path.join(CONFIGS, "bracing_surge.yaml")))
    cfg.update(horizon=0.6, transcription={"scheme": "hermite-simpson", "n_intervals": 6},
               deck={"profile": "chirp", "axis": "surge", "amplitude": 0.02, "f0": 1.0, "kf": 0.0, "duration": 0.6})
    cfg["strategies"] = {k: cfg["strategies"][k] for k in ("min_effort", "head_stability")}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "out"
    assert main(["ocp", str(path), "--out", str(out), "--no-plots"]) == 0
    table = json.load(open(out / "comparison.json"))
    assert set(table) == {"min_effort", "head_stability"}
    assert table["min_effort"]["energy_J"] > 0 and len(table["head_stability"]["peak_muscle_force_N"]) == 7
    assert (out / "min_effort" / "trajectories.csv").exists() and (out / "comparison.csv").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(dict(cfg, initial={"posture_deg": {"ankle": 50, "knee": -40, "hip": 30}})))
    assert main(["ocp", str(bad), "--out", str(out)]) == 2


def test_tracking_recovers_a_known_motion(dg_model, tmp_path):
    """Solve a bracing problem, then track its angles (from a trial CSV through the config) and
    its excitations: the tracking solutions reproduce the motion."""
    from nmsk_ocp.trial import Trial, save_trial
    deck = DeckMotion.chirp("surge", 0.03, f0=1.0, kf=0.0, duration=0.6)
    ocp = OptimalControlProblem(dg_model, deck, duration=0.6, transcription=DirectCollocation("hermite-simpson", 12),
                                goals=[goals.Effort(exponent=2), goals.PostureTracking(weight=10.0)])
    ocp.initial_posture()
    ref = solve(ocp, check=True)
    t = ref.time
    q = np.vstack([ref.trajectory(j) for j in nm.JOINTS])
    E = np.vstack([ref.trajectory(f"excitation_{m}") for m in nm.MUSCLES])
    kin = OptimalControlProblem(dg_model, deck, duration=0.6, transcription=DirectCollocation("hermite-simpson", 12),
                                goals=[goals.KinematicsTracking(t, q, weight=1e4),
                                       goals.Effort(exponent=2, weight=1e-3)])
    kin.initial_posture()
    rk = solve(kin, check=True)
    assert np.abs(np.vstack([rk.trajectory(j) for j in nm.JOINTS]) - q).max() < np.radians(0.05)
    emg = OptimalControlProblem(dg_model, deck, duration=0.6, transcription=DirectCollocation("hermite-simpson", 12),
                                goals=[goals.EMGTracking(t, E, weight=10.0), goals.PostureTracking(weight=1e-3)])
    emg.initial_posture()
    re = solve(emg, check=True)
    Er = np.vstack([re.trajectory(f"excitation_{m}") for m in nm.MUSCLES])
    assert np.abs(Er - E).max() < 0.01
    # the same kinematics tracking from a trial CSV through a config
    tr = Trial.from_arrays(t, deck.evaluate(t)[:3], np.degrees(q), np.clip(E, 0, 1), name="ref")
    save_trial(tr, tmp_path / "ref.csv")
    cfg = config_from_dict({"model": {"parameters": os.path.join(CONFIGS, "models", "benchmark_moco.yaml"),
                                      "muscle_model": "degroote2016"},
                            "deck": {"profile": "chirp", "axis": "surge", "amplitude": 0.03, "f0": 1.0, "kf": 0.0,
                                     "duration": 0.6},
                            "horizon": 0.6, "transcription": {"n_intervals": 12},
                            "goals": [{"type": "kinematics_tracking", "weight": 1e4, "trial": "ref.csv",
                                       "cutoff_hz": 12.0},
                                      {"type": "effort", "weight": 1e-3, "exponent": 2}]},
                           base_dir=str(tmp_path))
    from nmsk_ocp.ocp import build_problem
    rc = solve(build_problem(cfg), check=True)
    assert np.abs(np.vstack([rc.trajectory(j) for j in nm.JOINTS]) - q).max() < np.radians(0.3)

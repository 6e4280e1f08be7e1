"""Optimal control: known answers (static optimization, LQ regulator), the transcription's
derivatives against finite differences, the re-simulation error, clear errors before solving,
results on disk, configs and the command line."""

import json
import os
from dataclasses import replace as dataclasses_replace

import casadi as ca
import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

import nmsk_ocp as nm
from nmsk_ocp.base.errors import DataError
from nmsk_ocp.deck.motion import DeckMotion
from nmsk_ocp.ocp import (
    DirectCollocation,
    Goal,
    IpoptOptions,
    OptimalControlProblem,
    Result,
    goals,
    initial_guess,
    load_config,
    solve,
)
from nmsk_ocp.ocp.build import config_from_dict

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
    """Posture held on a still deck, least squared activation: the activations are constant and
    equal the static-optimization solution (least sum of squares that produce the holding
    torques), solved independently; the excitations hold the activation chain at rest there
    (Lloyd's nonlinearity inverted: the twitch filter's DC gain is 1)."""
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
        # the chain at rest: e = Lloyd^-1(a), G = -1
        np.testing.assert_allclose(res.trajectory(f"excitation_{m}"), np.log1p(so.x[i] * np.expm1(-1.0)) / -1.0,
                                   atol=2e-3)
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

    def gradL(v):
        return sigma * np.array(d["grad_f"](v, P)[1]).ravel() + np.array(ca.densify(d["jac_g"](v, P)[1])).T @ lam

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


def test_a_strategy_solves_with_its_own_solver_settings_and_the_flags_win(tmp_path):
    from nmsk_ocp.cli import main
    cfg = yaml.safe_load(open(os.path.join(CONFIGS, "bracing_surge.yaml")))
    cfg.update(horizon=0.6, transcription={"scheme": "hermite-simpson", "n_intervals": 6},
               deck={"profile": "chirp", "axis": "surge", "amplitude": 0.02, "f0": 1.0, "kf": 0.0, "duration": 0.6})
    cfg["strategies"] = {k: cfg["strategies"][k] for k in ("min_effort", "head_stability")}
    cfg["strategies"]["min_effort"]["solver"] = {"max_iter": 2}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "out"
    assert main(["ocp", str(path), "--out", str(out), "--no-plots"]) == 2      # min_effort stopped at 2
    table = json.load(open(out / "comparison.json"))
    assert table["min_effort"]["status"] == "Maximum_Iterations_Exceeded" and table["min_effort"]["iterations"] == 2
    assert table["head_stability"]["status"].startswith("Solve")
    assert main(["ocp", str(path), "--out", str(out), "--no-plots", "--max-iter", "200"]) == 0
    bad = dict(cfg, strategies={"a": {"goals": cfg["strategies"]["min_effort"]["goals"], "solver": {"max_itr": 5}}})
    with pytest.raises(DataError, match="strategies.a.solver.*max_iter"):
        config_from_dict(bad)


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


def test_strategies_in_worker_processes_equal_the_same_solves_one_after_the_other(tmp_path):
    """Each strategy is an independent problem: solving them side by side in worker processes
    (BLAS on one thread) gives the solutions of solving them here, in turn."""
    from nmsk_ocp.ocp.strategies import run_config
    cfg = yaml.safe_load(open(os.path.join(CONFIGS, "bracing_surge.yaml")))
    cfg.update(horizon=0.6, transcription={"scheme": "hermite-simpson", "n_intervals": 6},
               deck={"profile": "chirp", "axis": "surge", "amplitude": 0.02, "f0": 1.0, "kf": 0.0, "duration": 0.6})
    cfg["strategies"] = {k: cfg["strategies"][k] for k in ("min_effort", "head_stability", "co_contracted")}
    study = config_from_dict(cfg)
    lines = []
    apart = run_config(study, out_dir=str(tmp_path / "apart"), plots=False, echo=lines.append, workers=2)
    here = run_config(study, out_dir=str(tmp_path / "here"), plots=False, echo=None, workers=1)
    assert any("2 worker processes" in line for line in lines)
    assert list(apart) == list(here) == ["min_effort", "head_stability", "co_contracted"]
    for name in here:
        assert apart[name].success and here[name].success
        assert apart[name].objective == pytest.approx(here[name].objective, rel=1e-6)
        for var in ("knee", "activation_SOL", "muscle_force_VAS"):
            np.testing.assert_allclose(apart[name].trajectory(var), here[name].trajectory(var), rtol=1e-4, atol=1e-6)
        assert (tmp_path / "apart" / name / "summary.json").exists()
    assert json.load(open(tmp_path / "apart" / "comparison.json")).keys() == here.keys()


def test_tracking_recovers_a_known_motion(dg_model, tmp_path):
    """Solve a bracing problem, then track its angles (from a trial CSV through the config) and
    its excitations: the tracking solutions reproduce the motion."""
    from nmsk_ocp.trials.trial import Trial, save_trial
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


# ---------------------------------------------------------------------- compliant tendon (implicit form)


@pytest.fixture(scope="module")
def compliant_model():
    return nm.build_model("consistent", effects=["tendon_compliance"], activation_smoothing=0.2)


def _hold(model, p=None, scheme="hermite-simpson", n=12, floor=None):
    ocp = OptimalControlProblem(model, duration=1.0, goals=[goals.Effort(exponent=2), goals.PostureTracking()],
                                transcription=DirectCollocation(scheme, n), parameters=p)
    ocp.initial_posture(Q_STAR)
    ocp.final_posture(Q_STAR)
    ocp.start_steady()
    if floor is not None:                          # the compliant problem's default activation bounds
        ocp.bound("activation", path=(floor, 1.0))
        ocp.bound("excitation", path=(floor, 1.0))
    return ocp


def _muscle_inputs(res):
    q = np.vstack([res.trajectory(j) for j in nm.JOINTS])
    qd = np.vstack([res.trajectory(f"{j}_vel") for j in nm.JOINTS])
    a = np.vstack([res.trajectory(f"activation_{m}") for m in nm.MUSCLES])
    LM = np.vstack([res.trajectory(f"fibre_length_{m}") for m in nm.MUSCLES])
    vM = np.vstack([res.trajectory(f"fibre_velocity_{m}") if f"fibre_velocity_{m}" in res.trajectories
                    else np.zeros(res.time.size) for m in nm.MUSCLES])
    return q, qd, a, LM, vM


def test_compliant_tendon_hold_converges_to_the_rigid_optimum_as_the_tendon_stiffens(compliant_model):
    """The semi-squat held on a still deck with compliant tendons (implicit form): Ipopt
    converges; with a stiff tendon the optimum is within a few percent of the rigid one and
    nearer still with a stiffer one; the fibres satisfy the tendon-fibre equilibrium at every
    grid point and start in static equilibrium; the explicit compliant model re-simulated from
    the collocation states stays on the solution."""
    model = compliant_model
    assert model.compliant_muscles == ("GLU", "RF", "BF", "TA", "GAS", "SOL")       # VAS: Ls < 1 cm
    p = model.pvector(**{"tendon_compliance.e0T": 0.01})
    ocp = _hold(model, p)
    assert ocp.algebraic_names == [f"fibre_velocity_{m}" for m in model.compliant_muscles]
    assert ocp.bounds("fibre_velocity_SOL") == {"path": (-1.0, 1.0), "initial": (0.0, 0.0), "final": (-1.0, 1.0)}
    assert ocp.bounds("activation_SOL")["path"] == (0.01, 1.0)
    res = solve(ocp, IpoptOptions(constr_viol_tol=1e-10), check=True)
    s = res.summary
    assert s["status"] == "Solve_Succeeded" and s["constraint_violation"]["max"] < 1e-10
    assert "path:tendon_equilibrium" in s["constraint_violation"]
    # the rigid optimum of the same problem (same activation bounds); the compliant fibres are a
    # little shorter than optimal (the tendon stretches), so holding costs a little more
    rigid = solve(_hold(nm.build_model("consistent", activation_smoothing=0.2), floor=0.01), check=True)
    gap = res.objective / rigid.objective - 1
    assert 0 < gap < 0.04
    stiffer = solve(_hold(model, model.pvector(**{"tendon_compliance.e0T": 0.005})), check=True)
    assert 0 < stiffer.objective / rigid.objective - 1 < gap
    # the equilibrium holds at every grid point (the model's own residual, per Fiso)
    q, qd, a, LM, vM = _muscle_inputs(res)
    F = model.function("compliant_implicit").map(res.time.size)
    residual, tau = (np.array(v) for v in F(q, qd, a, LM, vM, p))
    assert np.abs(residual).max() < 1e-10
    np.testing.assert_allclose(tau, model.evaluate("joint_torques", p=p, q=q, qdot=qd, a=a, LM=LM)["tau"],
                               rtol=1e-12, atol=1e-9)
    # ... so the algebraic fibre velocities are the explicit form's (up to the rounded kink of fV)
    explicit = model.evaluate("musculotendon", p=p, q=q, qdot=qd, a=a, LM=LM)
    comp = [nm.MUSCLES.index(m) for m in model.compliant_muscles]
    assert np.abs(explicit["vM"][comp] - vM[comp]).max() < 3e-4
    # the fibres start in static equilibrium at the initial posture and activations
    LM0 = model.equilibrium_fibre_length(q[:, 0], a[:, 0], p)
    np.testing.assert_allclose(LM[:, 0], LM0, rtol=0, atol=1e-12)
    # the rigid-tendon VAS's state follows the rigid fibre length (exactly at the start, then up to
    # the collocation error of integrating its rate)
    assert LM[2, 0] == pytest.approx(explicit["LM"][2, 0], abs=1e-15)
    np.testing.assert_allclose(LM[2], explicit["LM"][2], rtol=0, atol=1e-5)
    de = s["dynamics_error"]
    assert "explicit compliant-tendon model" in de["method"]
    # (the local error of this coarse mesh: as small as the rigid problem's)
    assert de["interval"]["angle_deg"] < 1.5 * rigid.summary["dynamics_error"]["interval"]["angle_deg"] < 0.3
    assert de["interval"]["fibre_length_mm"] < 0.2 and de["interval"]["activation"] < 1e-2
    assert de["tendon_equilibrium"] < 1e-10 and de["fibre_velocity"] < 3e-4


@pytest.mark.parametrize("scheme, n, fibre_mm", [("trapezoidal", 16, 1.0), ("radau", 8, 0.05)])
def test_compliant_tendon_on_the_other_schemes(compliant_model, scheme, n, fibre_mm):
    res = solve(_hold(compliant_model, scheme=scheme, n=n), check=True)
    q, qd, a, LM, vM = _muscle_inputs(res)
    p = compliant_model.p0
    residual = np.array(compliant_model.function("compliant_implicit").map(res.time.size)(q, qd, a, LM, vM, p)[0])
    assert np.abs(residual).max() < 1e-6              # radau: also at the start, which is no collocation point
    np.testing.assert_allclose(LM[:, 0], compliant_model.equilibrium_fibre_length(q[:, 0], a[:, 0]), atol=1e-8)
    # the mesh's local error (trapezoidal: second order, as its angles' error shows)
    assert res.summary["dynamics_error"]["interval"]["fibre_length_mm"] < fibre_mm


def test_compliant_transcription_derivatives_against_finite_differences(compliant_model, rng):
    """The algebraic fibre velocities and the equilibrium path constraint in the structured
    derivatives: gradient, Jacobian and Hessian against central differences and CasADi's."""
    deck = DeckMotion.chirp("surge", 0.03, f0=1.0, kf=0.5, duration=0.3)
    ocp = OptimalControlProblem(compliant_model, deck, duration=0.3,
                                goals=[goals.Effort(exponent=3), goals.PostureTracking(weight=3.0),
                                       goals.HeadStability(weight=0.1, quantity="acceleration")],
                                transcription=DirectCollocation("hermite-simpson", 2))
    ocp.initial_posture()
    ocp.set_periodic(["fibre_velocity_SOL"])
    ocp.add_path_constraint(lambda s: s.fibre_velocity[1:3] * s["knee"], -10.0, 10.0, name="user")
    tr = ocp.transcript
    assert tr.nv == 6 and tr.nlp["x"].numel() == 27 * 5 + 7 * 3 + 6 * 5
    assert set(tr.blocks) >= {"dynamics", "periodic_and_start", "path:user", "path:tendon_equilibrium"}
    P = tr.parameter_values()
    w = initial_guess(ocp)
    nx, nu, npts = tr.nx, tr.nu, tr.n_points
    w[nx * npts + nu * 3:] = rng.uniform(-0.05, 0.05, 6 * npts)              # fibre velocities off the kink
    w = np.clip(w + rng.normal(0, 1e-3, w.size), tr.lbx + 1e-4, np.maximum(tr.ubx - 1e-4, tr.lbx + 1e-4))
    nlp = ca.Function("nlp", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]])
    d = tr.derivatives
    grad = np.array(d["grad_f"](w, P)[1]).ravel()
    J = np.array(ca.densify(d["jac_g"](w, P)[1]))
    fd_grad = _fd_jac(lambda v: np.array(nlp(v, P)[0]).ravel(), w, h=1e-7).ravel()
    np.testing.assert_allclose(grad, fd_grad, rtol=1e-5, atol=1e-6 * max(1, np.abs(fd_grad).max()))
    fd_J = _fd_jac(lambda v: np.array(nlp(v, P)[1]).ravel(), w, h=1e-7)
    np.testing.assert_allclose(J, fd_J, rtol=1e-4, atol=1e-5 * max(1, np.abs(fd_J).max()))
    sigma, lam = 0.7, rng.normal(0, 1, tr.lbg.size)
    H = np.array(ca.densify(d["hess_lag"](w, P, sigma, lam)))
    H = H + np.triu(H, 1).T
    L = sigma * tr.nlp["f"] + ca.dot(ca.DM(lam), tr.nlp["g"])
    Hc = ca.Function("Hc", [tr.nlp["x"], tr.nlp["p"]], [ca.hessian(L, tr.nlp["x"])[0]])
    np.testing.assert_allclose(H, np.array(ca.densify(Hc(w, P))), rtol=1e-9, atol=1e-9 * np.abs(H).max())


def test_compliant_config_warm_start_and_result_files(compliant_model, tmp_path):
    cfg = load_config(os.path.join(CONFIGS, "ocp_compliant.yaml"))
    assert cfg.tendon_dynamics == "implicit" and cfg.model["effects"] == ["tendon_compliance"]
    from nmsk_ocp.ocp import build_problem
    ocp = build_problem(dataclasses_replace(cfg, duration=1.0, transcription={"n_intervals": 10}),
                        model=compliant_model)
    assert ocp.implicit_tendon and ocp.members("fibre_velocity")[0] == "fibre_velocity_GLU"
    res = solve(ocp, check=True)
    assert set(res.trajectory("fibre_velocity")) == set(compliant_model.compliant_muscles)
    folder = res.save(str(tmp_path / "run"), plot=False)
    back = Result.load(folder)
    np.testing.assert_allclose(back.trajectory("fibre_velocity_SOL"), res.trajectory("fibre_velocity_SOL"),
                               rtol=1e-13, atol=1e-13)
    assert back.summary["problem"]["algebraics"][0] == "fibre_velocity_GLU"
    assert back.summary["problem"]["path_constraints"] == ["tendon_equilibrium"]
    # a previous solution (with its fibre velocities) starts a finer mesh near its optimum
    finer = build_problem(dataclasses_replace(cfg, duration=1.0, transcription={"n_intervals": 14}),
                          model=compliant_model)
    w0 = initial_guess(finer, res)
    V = finer.transcript.algebraics(w0)
    np.testing.assert_allclose(V[-1], np.interp(finer.transcript.time, res.time, res.trajectory("fibre_velocity_SOL")))
    again = solve(finer, guess=res, check=True)
    assert again.iterations < 40
    # the explicit form is still available; a bad choice is named
    explicit = OptimalControlProblem(compliant_model, duration=0.5, goals=[goals.Effort()], tendon_dynamics="explicit")
    assert explicit.algebraic_names == [] and not explicit.implicit_tendon
    assert explicit.bounds("activation_SOL")["path"] == (0.0, 1.0)
    with pytest.raises(DataError, match="did you mean 'implicit'"):
        OptimalControlProblem(compliant_model, duration=0.5, goals=[goals.Effort()], tendon_dynamics="implict")
    with pytest.raises(DataError, match="did you mean 'explicit'"):
        config_from_dict(dict(yaml.safe_load(open(os.path.join(CONFIGS, "ocp_compliant.yaml"))),
                              tendon_dynamics="explict"))

"""Inverse optimal control of bracing: which mix of goals explains a measured deck-driven trial.

:func:`identify_strategy` takes a measured trial (kinematics, EMG, deck; the
trial CSV format of :mod:`nmsk_ocp.trials.trial`), a model (a model YAML written by
``nmsk calibrate``, or any model section) and candidate goals (the bracing
study's goal types with their options) and returns non-negative goal weights,
unit-free (each goal divided by its value at its own pure optimum) and
summing to 1, under which the optimal-control prediction best explains the
measurement (docs/inverse-optimal-control.md):

1. **Inverse KKT** (:mod:`nmsk_ocp.ocp.inverse.kkt`): the measured trajectory on the
   OCP's grid (angles and speeds from the filtered kinematics, excitations from the EMG,
   activations by their own dynamics, made dynamically consistent by a tracking solve),
   and the weights minimizing the stationarity residual of the Lagrangian; the residual,
   the singular values and which weights the trial determines.
2. **Forward check**: the OCP solved at those weights from the measured initial state under
   the measured deck, and once per pure strategy; angle (deg), EMG and head-path (mm) RMSE.
3. **Refinement** (``refine: true``): a derivative-free search over the weights on the
   simplex minimizing the prediction error of step 2, from step 1's answer.

Example
-------
>>> from nmsk_ocp.ocp import identify_strategy
>>> found = identify_strategy("configs/identify_strategy_demo.yaml")       # doctest: +SKIP
>>> found.weights                                                           # doctest: +SKIP
{'effort': 0.65, 'head_stability': 0.12, 'posture': 0.23}
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass

import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.ocp.inverse.data import excitation_delay
from nmsk_ocp.ocp.inverse.identification import Identification

#: Scales at or below this fraction of the goal's value on the measurement count as zero.
ZERO_SCALE = 1e-9


@dataclass
class Measurement:
    """The measured trial over the horizon: the samples, their filtered kinematics, the deck and the head.

    ``time`` [s], ``angles_deg`` (3, n) as measured, ``emg`` (7, n), ``q``/``qdot`` (3, n) filtered
    [rad, rad/s], ``head`` (2, n) [m]: the model's head (HAT top) on the measured angles and deck;
    ``delay`` (7,) [s]: the excitation control at ``t`` is the EMG of ``t - delay`` (docs/model.md
    section 1.5).
    """

    trial: object
    time: np.ndarray
    angles_deg: np.ndarray
    emg: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    head: np.ndarray
    deck: object
    cutoff_hz: float
    delay: np.ndarray

    def emg_on_control_clock(self, t) -> np.ndarray:
        """The EMG (7, len(t)) the excitation controls at times ``t`` stand for: ``e(t - delay)``."""
        t = np.asarray(t, float)
        return np.array([np.interp(t - self.delay[i], self.time, self.emg[i]) for i in range(len(MUSCLES))])


class Setup:
    """Everything the identification's problems share: model, trial, deck, grid, bounds, end states.

    Built from an :class:`~nmsk_ocp.ocp.inverse.candidates.IdentifyConfig`; :meth:`problem` gives
    the optimal-control problem of any goals on the measurement's horizon, from the measured
    initial state (and to the measured final state with ``final: measured``).
    """

    def __init__(self, cfg, model=None):
        from nmsk_ocp.deck.motion import DeckMotion
        from nmsk_ocp.ocp.build import config_from_dict
        from nmsk_ocp.signals.processing import kinematics, resample
        from nmsk_ocp.signals.residual_analysis import cutoff_rule
        from nmsk_ocp.trials.trial import load_trial
        self.cfg = cfg
        where = cfg.source or "identification config"
        trial = load_trial(cfg.trial)
        t0 = trial.time[0] if cfg.start is None else cfg.start
        duration = trial.time[-1] - t0 if cfg.duration is None else cfg.duration
        tol = 1e-6 * trial.dt
        if t0 < trial.time[0] - tol or t0 + duration > trial.time[-1] + tol or duration <= 0:
            raise DataError(f"{where}: horizon [{t0:g}, {t0 + duration:g}] s is not inside the trial "
                            f"{os.path.basename(cfg.trial)} [{trial.time[0]:g}, {trial.time[-1]:g}] s")
        self.start, self.duration = float(t0), float(duration)
        cutoff = cfg.measurement["cutoff_hz"] or cutoff_rule(trial)
        kin = kinematics(trial, cutoff_hz=cutoff)
        deck = DeckMotion.from_trial(trial)
        keep = (trial.time >= t0 - tol) & (trial.time <= t0 + duration + tol)
        d = {"name": cfg.name, "model": cfg.model, "horizon": {"start": self.start, "duration": self.duration},
             "transcription": cfg.transcription, "goals": [{"type": "effort"}], "bounds": cfg.bounds,
             "solver": cfg.solver}
        self.ocp_config = config_from_dict(d, base_dir=cfg.base_dir, source=where)
        from nmsk_ocp.ocp.build import build_model_from_config
        self.model = model if model is not None else build_model_from_config(self.ocp_config)
        t = trial.time[keep]
        q = kin.q[:, keep]
        pts = self.model.evaluate("points", p=self.model.p0, q=q, deck=deck.evaluate(np.clip(t, deck.start, deck.end)))
        self.measurement = Measurement(trial=trial, time=t, angles_deg=trial.angles_deg[:, keep],
                                       emg=trial.emg[:, keep], q=q, qdot=kin.qdot[:, keep],
                                       head=np.asarray(pts["head"])[:2], deck=deck, cutoff_hz=float(cutoff),
                                       delay=excitation_delay(self.model))
        ends = resample(t, np.vstack([q, kin.qdot[:, keep]]), [self.start, self.start + self.duration])
        self.initial_state, self.final_state = ends[:, 0], ends[:, 1]
        from nmsk_ocp.ocp.solver import IpoptOptions
        self.options = IpoptOptions.from_config(cfg.solver)

    def candidates(self, weights=None) -> list:
        """Fresh Goal objects of the candidate goals (``weights``: their raw weights, default 1)."""
        from nmsk_ocp.ocp.inverse.candidates import candidate_goals
        return candidate_goals(self.cfg, weights)

    def problem(self, goals, name=None, ends=True):
        """The OCP of ``goals`` (Goal objects) on the measurement: its horizon, grid, bounds and deck, from
        the measured initial angles and speeds (activations as ``initial.activation`` says) and, with
        ``final: measured``, to the measured final ones. ``ends=False`` leaves the angles and speeds free
        at both ends (the reconstruction estimates them)."""
        from nmsk_ocp.ocp.build import build_problem
        pr = build_problem(self.ocp_config, goals=[], model=self.model, deck=self.measurement.deck,
                           name=name or self.cfg.name)
        for g in goals:
            pr.add_goal(g)
        if ends:
            pr.initial_posture(self.initial_state[:3], velocity=self.initial_state[3:])
        if self.cfg.initial_activation == "steady":
            pr.start_steady()
        if ends and self.cfg.final == "measured":
            pr.final_posture(self.final_state[:3], velocity=self.final_state[3:])
        return pr

    def set_ends(self, result):
        """Take the initial and final angles and speeds from a Result (the reconstruction)."""
        names = list(JOINTS) + [f"{j}_vel" for j in JOINTS]
        self.initial_state = np.array([result.trajectory(n)[0] for n in names])
        self.final_state = np.array([result.trajectory(n)[-1] for n in names])


# ---------------------------------------------------------------------- the measured trajectory


def _as_result(problem, w, summary=None):
    """A light Result of decision vector ``w`` (states and controls by name), e.g. as a guess."""
    from nmsk_ocp.ocp.result import Result
    tr = problem.transcript
    X, U, _ = tr.unpack(w)
    traj = {n: X[i] for i, n in enumerate(problem.state_names)}
    traj.update({n: U[i] for i, n in enumerate(problem.control_names)})
    if tr.nv:
        V = tr.algebraics(w)
        traj.update({n: V[i] for i, n in enumerate(problem.algebraic_names)})
    return Result(tr.time, traj, summary or {}, tr.quadrature_weights(), tr.is_node)


def measured_trajectory(setup, problem) -> np.ndarray:
    """The measured trajectory as ``problem``'s decision vector: angles and speeds from the filtered
    kinematics, excitations from the EMG on the control's clock (clipped to their bounds), and every
    other state (the activation chain's, fibre lengths and velocities) as the model's own dynamics give
    it on the grid (:func:`~nmsk_ocp.ocp.inverse.kkt.complete_states`)."""
    from nmsk_ocp.ocp.inverse.kkt import complete_states, decision_index
    from nmsk_ocp.ocp.solver import initial_guess
    from nmsk_ocp.signals.processing import resample
    if problem.actuation != "muscle":
        raise DataError("inverse optimal control needs a muscle-driven problem (the EMG gives the excitations)")
    tr = problem.transcript
    m = setup.measurement
    guess = initial_guess(problem)
    X0 = tr.unpack(guess)[0]
    Xl = problem.layout("x")
    X0[Xl.q] = resample(m.time, m.q, tr.time)
    X0[Xl.qdot] = resample(m.time, m.qdot, tr.time)
    Ud = m.emg_on_control_clock(tr.control_time)
    w = np.clip(tr.pack(X0, Ud, tr.algebraics(guess) if tr.nv else None), tr.lbx, tr.ubx)
    names = decision_index(tr)
    measured = set(problem.members("angle") + problem.members("velocity") + problem.members("excitation"))
    unknown = ~np.isin(names.astype(str), list(measured))
    return complete_states(problem, w, unknown)


def reconstruct(setup, problem, w_raw):
    """The measurement made dynamically consistent: the trajectory of the model under the measured
    deck closest to the measured angles and EMG (a tracking solve, weights ``1 / sd^2``; the angles and
    speeds at both ends free, so the reconstruction estimates them), from the raw measured trajectory.
    Returns the Result."""
    from nmsk_ocp.ocp.goals import EMGTracking, KinematicsTracking
    from nmsk_ocp.ocp.solver import solve
    m, ms = setup.measurement, setup.cfg.measurement
    T = setup.duration
    kt = KinematicsTracking(m.time, m.q,
                            weight=1.0 / (np.radians(ms["angle_sd_deg"]) ** 2 * T * len(JOINTS)))
    et = EMGTracking(m.time, m.emg, weight=1.0 / (ms["emg_sd"] ** 2 * T * len(MUSCLES)))
    pr = setup.problem([kt, et], name=f"{setup.cfg.name}:reconstruction", ends=False)
    return solve(pr, setup.options, guess=_as_result(problem, w_raw), resimulate=False)


# ---------------------------------------------------------------------- predictions


def prediction_errors(setup, result) -> dict:
    """RMSE of a prediction against the measurement on the trial's samples of the horizon: joint angles
    [deg] per joint and over all (``all``), excitation vs EMG on the control's clock [1] (``emg_rmse``,
    and per muscle), and the head (HAT top) path [mm] (``head_rmse``: RMS of the 2-D distance)."""
    from scipy.interpolate import make_interp_spline
    m = setup.measurement
    t = np.clip(m.time, result.time[0], result.time[-1])

    def smooth(name):
        return make_interp_spline(result.time, result.trajectory(name), k=3)(t)

    ang = {j: float(np.sqrt(np.mean((np.degrees(smooth(j)) - m.angles_deg[i]) ** 2))) for i, j in enumerate(JOINTS)}
    ang["all"] = float(np.sqrt(np.mean([v ** 2 for v in ang.values()])))
    e = m.emg_on_control_clock(t)
    emg = {mu: float(np.sqrt(np.mean((np.interp(t, result.time, result.trajectory(f"excitation_{mu}")) - e[i]) ** 2)))
           for i, mu in enumerate(MUSCLES)}
    out = {"angles_rmse_deg": ang, "emg_rmse": float(np.sqrt(np.mean([v ** 2 for v in emg.values()]))),
           "emg_rmse_by_muscle": emg}
    if "head_x" in result.trajectories:
        d2 = (smooth("head_x") - m.head[0]) ** 2 + (smooth("head_y") - m.head[1]) ** 2
        out["head_rmse"] = float(1e3 * np.sqrt(np.mean(d2)))
    return out


def _report(progress, label, res, t):
    progress(f"  {label}: {res.status} in {res.iterations} iterations, {t:.1f} s")


#: Ipopt settings the pure optima add unless the config's solver sets them: goals on their own (head
#: stability above all) are stiff problems, and their value (the scale) settles long before the dual
#: infeasibility; accepted as in configs/bracing_surge.yaml.
PURE_SOLVER_EXTRA = {"mu_strategy": "adaptive", "acceptable_tol": 1e-3, "acceptable_constr_viol_tol": 1e-4,
                     "acceptable_iter": 5, "acceptable_obj_change_tol": 1e-4}


def pure_optima(setup, w_measured, guess=None, progress=print) -> tuple:
    """Each candidate goal (nearly) alone, solved on the measurement's problem: goal ``i`` divided by its
    value on the measurement, plus ``kkt.pure_regularization`` (eps) times each other candidate and the
    squared excitations, each divided by its value on the measurement (which keeps a goal that leaves
    the muscles or the posture free, such as head stability, well posed).

    Returns ``(results, scales, sources)``: per label the Result, the goal's value there (its
    scale, made positive), and where the scale came from (``pure``, or ``measured`` when the pure
    optimum is zero: the goal's value on the measurement; ``unit`` when that is zero too).
    """
    from nmsk_ocp.ocp.goals import Effort
    from nmsk_ocp.ocp.solver import solve
    eps = setup.cfg.kkt["pure_regularization"]
    kkt_problem = setup.problem(setup.candidates(), name=f"{setup.cfg.name}:candidates")
    tr = kkt_problem.transcript
    _, U, _ = tr.unpack(w_measured)
    e2 = float(tr.quadrature_weights() @ np.sum(U ** 2, axis=0))
    measured = np.abs(np.array(tr.goal_values(w_measured, tr.parameter_values())).ravel())
    options = dataclasses.replace(setup.options, extra={**PURE_SOLVER_EXTRA, **setup.options.extra})
    results, scales, sources = {}, [], []
    k = len(setup.cfg.labels)
    for i, label in enumerate(setup.cfg.labels):
        raw = np.array([(1.0 if j == i else eps) / measured[j] if measured[j] > 0 else (1.0 if j == i else 0.0)
                        for j in range(k)])
        cands = setup.candidates(raw)
        goals = [cands[i]] + [g for j, g in enumerate(cands) if j != i and raw[j] > 0]     # goal i first
        if eps > 0 and e2 > 0:
            goals.append(Effort(weight=eps / e2, exponent=2))
        t = time.perf_counter()
        res = solve(setup.problem(goals, name=f"pure:{label}"), options, guess=guess, resimulate=False)
        _report(progress, f"pure {label}", res, time.perf_counter() - t)
        results[label] = res
        value = abs(float(list(res.summary["goal_values"].values())[0]))
        if value > ZERO_SCALE * measured[i] and value > 0:
            scales.append(value)
            sources.append("pure")
        elif measured[i] > 0:
            scales.append(float(measured[i]))
            sources.append("measured")
        else:
            scales.append(1.0)
            sources.append("unit")
    return results, np.array(scales), sources


def forward(setup, weights, scales, guess=None, name="identified"):
    """The OCP at normalized ``weights`` (goal ``i`` with raw weight ``weights[i] / scales[i]``), from
    the measured initial state under the measured deck; a Result."""
    from nmsk_ocp.ocp.solver import solve
    raw = np.asarray(weights, float) / np.asarray(scales, float)
    keep = raw > 0
    goals = [g for g, k in zip(setup.candidates(np.where(keep, raw, 1.0)), keep) if k]
    return solve(setup.problem(goals, name=name), setup.options, guess=guess, resimulate=False)


def refine(setup, weights, scales, guess=None, progress=print) -> dict:
    """Bilevel refinement: Nelder-Mead over the weights on the simplex (``theta = softmax(z)``, the largest
    starting weight the reference) minimizing ``(angle RMSE / angle_scale_deg)^2 + (EMG RMSE / emg_scale)^2``
    of the forward prediction, from ``weights`` (a weight below 0.001 starts at 0.001). Returns
    ``{"weights", "error", "evaluations", "history", "result"}``: the best weights evaluated, their error
    and Result."""
    from scipy.optimize import minimize
    opts = setup.cfg.refinement
    k = len(weights)
    theta0 = np.clip(np.asarray(weights, float), 1e-3, None)
    theta0 /= theta0.sum()
    ref = int(np.argmax(theta0))
    others = [i for i in range(k) if i != ref]

    def to_theta(z):
        logits = np.zeros(k)
        logits[others] = z
        e = np.exp(logits - logits.max())
        return e / e.sum()

    z0 = np.log(theta0[others] / theta0[ref])
    state = {"best": (np.inf, None, theta0), "guess": guess, "history": []}

    def objective(z):
        theta = to_theta(z)
        res = forward(setup, theta, scales, guess=state["guess"], name="refinement")
        if not res.success:
            err = np.inf
        else:
            e = prediction_errors(setup, res)
            err = ((e["angles_rmse_deg"]["all"] / opts["angle_scale_deg"]) ** 2
                   + (e["emg_rmse"] / opts["emg_scale"]) ** 2)
        state["history"].append({"weights": theta.tolist(), "error": err, "status": res.status})
        if err < state["best"][0]:
            state["best"] = (err, res, theta)
            state["guess"] = res
        progress(f"  refinement {len(state['history'])}: weights "
                 f"{', '.join(f'{w:.3f}' for w in theta)}; error {err:.4g}")
        return err if np.isfinite(err) else 1e30

    if k > 1:
        step = opts["initial_step"]
        simplex = np.vstack([z0] + [z0 + step * np.eye(k - 1)[j] for j in range(k - 1)])
        minimize(objective, z0, method="Nelder-Mead",
                 options={"maxfev": opts["max_evaluations"], "initial_simplex": simplex, "xatol": 1e-3,
                          "fatol": 1e-6})
    err, res, theta = state["best"]
    return {"weights": theta, "error": err, "evaluations": len(state["history"]), "history": state["history"],
            "result": res}


# ---------------------------------------------------------------------- the whole identification


def identify_strategy(config, out_dir=None, progress=print, plots=None, model=None, pure=None) -> Identification:
    """Identify the goal weights that explain a measured trial (module docstring).

    Parameters
    ----------
    config : str, IdentifyConfig or dict
        A config file (docs/inverse-optimal-control.md section 4), a loaded config, or its mapping.
    out_dir : str, optional
        Where ``strategy.json``, ``report.md`` and the figures go (default ``output.directory``, else
        ``results/<name>``); ``False`` writes nothing.
    progress : callable or None
        Where the progress lines go (``print``; ``None`` for silence).
    plots : bool, optional
        Draw the figures (default ``output.plots``).
    model : Model, optional
        Use this model instead of building the config's.
    pure : Identification, optional
        Reuse the pure optima (results and scales) of an earlier identification on the same problem.

    Returns
    -------
    Identification

    Raises
    ------
    DataError
        Bad config or data.
    SolverError
        After writing the outputs, when the forward solve at the identified weights did not converge.
    """
    from nmsk_ocp.ocp.inverse.candidates import (
        IdentifyConfig,
        candidate_goals,
        identify_config_from_dict,
        load_identify_config,
    )
    from nmsk_ocp.ocp.inverse.kkt import fit_weights, project_gradients
    progress = progress or (lambda *a, **k: None)
    if isinstance(config, IdentifyConfig):
        cfg = config
    elif isinstance(config, dict):
        cfg = identify_config_from_dict(config)
    else:
        cfg = load_identify_config(config)
    candidate_goals(cfg)                  # the goals' values are checked before the trial is read
    t_all = time.perf_counter()
    setup = Setup(cfg, model=model)
    m = setup.measurement
    progress(f"identify {cfg.name}: trial {os.path.basename(cfg.trial)}, {m.time.size} samples, horizon "
             f"[{setup.start:g}, {setup.start + setup.duration:g}] s, {len(cfg.labels)} candidate goals "
             f"({', '.join(cfg.labels)}), {cfg.transcription['scheme']} with {cfg.transcription['n_intervals']} "
             f"intervals")
    timing = {}
    t1 = time.perf_counter()
    kkt_problem = setup.problem(setup.candidates(), name=f"{cfg.name}:candidates")
    w = measured_trajectory(setup, kkt_problem)
    results = {}
    guess = _as_result(kkt_problem, w)
    if cfg.measurement["reconstruct"]:
        t = time.perf_counter()
        rec = reconstruct(setup, kkt_problem, w)
        _report(progress, "reconstruction of the measurement (tracking solve)", rec, time.perf_counter() - t)
        if not rec.success:
            raise SolverError(f"{cfg.source or cfg.name}: the reconstruction of the measurement did not converge "
                              f"({rec.status}); check the trial and measurement.angle_sd_deg / emg_sd")
        from nmsk_ocp.ocp.solver import initial_guess
        setup.set_ends(rec)         # the measured end states: the reconstruction's estimate
        kkt_problem = setup.problem(setup.candidates(), name=f"{cfg.name}:candidates")
        w = initial_guess(kkt_problem, rec)
        results["reconstruction"] = rec
        guess = rec
    timing["measurement_s"] = time.perf_counter() - t1
    k = cfg.kkt
    proj = project_gradients(kkt_problem, w, bound_tolerance=k["bound_tolerance"], rows=k["rows"])
    tr = kkt_problem.transcript
    measured_values = np.abs(np.array(tr.goal_values(w, tr.parameter_values())).ravel())
    first = fit_weights(proj, np.where(measured_values > 0, measured_values, 1.0), k["interval_margin"],
                        k["interval_floor"], k["determined_width"], k["determined_relative_width"])
    timing["step1_s"] = time.perf_counter() - t1
    timing["kkt_s"] = first.timing["gradients"] + first.timing["projection"] + first.timing["qp"]
    progress(f"inverse KKT: relative residual {first.residual:.3g}, {timing['step1_s']:.1f} s (the KKT itself "
             f"{timing['kkt_s']:.2f} s); weights with each goal in units of its value on the measurement: "
             f"{_fmt(cfg.labels, first.weights)}")
    t = time.perf_counter()
    if pure is not None:
        pure_results = {k_[len("pure:"):]: r for k_, r in pure.results.items() if k_.startswith("pure:")}
        scales = np.array([pure.scales[lab] for lab in cfg.labels])
        sources = [pure.scale_sources[lab] for lab in cfg.labels]
        progress("  pure optima reused from the earlier identification")
    else:
        progress("pure optima (each goal nearly alone; their values scale the goals):")
        pure_results, scales, sources = pure_optima(setup, w, guess=guess, progress=progress)
    timing["pure_optima_s"] = time.perf_counter() - t
    fit = fit_weights(proj, scales, k["interval_margin"], k["interval_floor"], k["determined_width"],
                      k["determined_relative_width"])
    progress(f"weights with each goal in units of its pure optimum: {_fmt(cfg.labels, fit.weights)}; "
             f"singular values {', '.join(f'{s_:.3g}' for s_ in fit.singular_values)}")
    undetermined = [lab for lab, d in zip(cfg.labels, fit.determined) if not d]
    if undetermined:
        progress(f"  not determined by this trial: {', '.join(undetermined)}")
    t = time.perf_counter()
    res = forward(setup, fit.weights, scales, guess=guess)
    _report(progress, "forward check at the identified weights", res, time.perf_counter() - t)
    timing["forward_s"] = time.perf_counter() - t
    timing["step2_s"] = timing["pure_optima_s"] + timing["forward_s"]
    results["identified"] = res
    prediction = prediction_errors(setup, res)
    pure_errors = {}
    for label, r in pure_results.items():
        results[f"pure:{label}"] = r
        pure_errors[label] = {**prediction_errors(setup, r), "status": r.status}
    _progress_errors(progress, "identified", prediction)
    for label, e in pure_errors.items():
        _progress_errors(progress, f"pure {label}", e)
    kkt_weights = dict(zip(cfg.labels, map(float, fit.weights)))
    first_raw = first.weights / np.where(measured_values > 0, measured_values, 1.0) * scales
    first_answer = {"weights": dict(zip(cfg.labels, map(float, first_raw / first_raw.sum()))),
                    "residual": float(first.residual), "scaled_by": "the goals' values on the measurement",
                    "measured_values": dict(zip(cfg.labels, map(float, measured_values)))}
    weights, refinement = dict(kkt_weights), None
    if cfg.refine and len(cfg.labels) > 1:
        t = time.perf_counter()
        progress("refinement (bilevel, Nelder-Mead on the simplex):")
        refinement = refine(setup, fit.weights, scales, guess=res, progress=progress)
        timing["step3_s"] = time.perf_counter() - t
        if refinement["result"] is not None:
            weights = dict(zip(cfg.labels, map(float, refinement["weights"])))
            results["refined"] = refinement["result"]
            prediction = prediction_errors(setup, refinement["result"])
            _progress_errors(progress, "refined", prediction)
    timing["total_s"] = time.perf_counter() - t_all
    found = Identification(labels=list(cfg.labels), weights=weights, kkt_weights=kkt_weights,
                           scales=dict(zip(cfg.labels, map(float, scales))),
                           scale_sources=dict(zip(cfg.labels, sources)), kkt=fit, prediction=prediction,
                           pure=pure_errors, results=results, refinement=refinement, timing=timing, config=cfg,
                           first_answer=first_answer, setup=setup)
    if out_dir is not False:
        from nmsk_ocp.ocp.inverse.report import write_outputs
        out = out_dir or cfg.output.get("directory") or os.path.join("results", cfg.name)
        plots = cfg.output.get("plots", True) if plots is None else plots
        for path in write_outputs(found, setup, out, plots=plots):
            progress(f"  wrote {path}")
    progress(f"total {timing['total_s']:.1f} s")
    final = results.get("refined", res)
    if not final.success:
        raise SolverError(f"{cfg.source or cfg.name}: the forward solve at the identified weights did not converge "
                          f"({final.status}); the outputs are written")
    return found


def _fmt(labels, values):
    return ", ".join(f"{lab} {v:.3f}" for lab, v in zip(labels, values))


def _progress_errors(progress, label, e):
    progress(f"  {label}: angles RMSE {e['angles_rmse_deg']['all']:.3f} deg, EMG RMSE {e['emg_rmse']:.4f}"
             + (f", head RMSE {e['head_rmse']:.2f} mm" if "head_rmse" in e else ""))


__all__ = ["identify_strategy", "Identification", "Setup", "Measurement", "measured_trajectory", "reconstruct",
           "pure_optima", "forward", "refine", "prediction_errors"]

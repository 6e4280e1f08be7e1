"""Dynamic estimation: the trajectories, the model's parameters and the sensors' parameters at once.

One problem, stated once, on the optimal-control transcription (same model Functions, same
collocation, exact Hessian, Ipopt). Unknowns, per trial on the trial's own sample grid
(trapezoidal collocation, one interval per sample step): the joint angles and rates, the
EMG-to-activation chain's states, the excitations; over all trials: the named model parameters
(:func:`~nmsk_ocp.estimation.calibration_setup.free_parameters`, with their priors) and the
sensors' parameters (:mod:`nmsk_ocp.estimation.sensors`): per EMG channel a gain and a
baseline and, optionally, the crosstalk from its declared neighbours (one set for all the trials,
recorded with the same electrodes, or one per trial), and per trial and joint a slow angle bias. The objective is
the negative log-likelihood of every measurement through its sensor (angles as angles, EMG as
EMG, measured torques where a trial has them) plus the priors; the model's dynamics are
constraints at every sample. The excitation is free at every sample: where the model and the
EMG disagree, the EMG residual carries it (the hybrid idea of EMG-informed tools, jointly with
the dynamics and the sensors).

Noise levels: each channel's ``sigma`` starts from Winter's residual analysis (angles) or the
settings (EMG, torques) and is re-estimated from the residuals (``noise_iterations`` solves,
warm-started; the objective's weights are NLP parameters, so nothing is rebuilt). The
residual's lag-1 autocorrelation gives each channel's effective sample count ``n_eff = n (1 -
rho) / (1 + rho)``; standard errors come from the KKT matrix at the estimate (the reduced
Hessian's inverse) and are widened by ``sqrt(n / n_eff)`` (the mean over channels) for the
correlation.

Example
-------
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.estimation.dynamic import DynamicEstimation
>>> model = nm.build_model("consistent", height=1.55, mass=46.0)
>>> trial = nm.load_trial("nmsk_ocp/data/demo/S1/S1_squat.csv.gz").slice(0.0, 2.0)       # doctest: +SKIP
>>> est = DynamicEstimation(model, [trial]).solve()                                        # doctest: +SKIP
>>> est.table("parameters")[0]["name"]                                                     # doctest: +SKIP
'GLU.Fiso'
"""

from __future__ import annotations

import time as clock
from dataclasses import asdict

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.deck.motion import DeckMotion
from nmsk_ocp.estimation.calibration_setup import free_parameters, initial_values, parameter_map
from nmsk_ocp.estimation.config import EstimationSettings
from nmsk_ocp.estimation.dynamic_result import assemble_estimate
from nmsk_ocp.estimation.joint_nlp import JointNLP, covariance
from nmsk_ocp.estimation.sensors import (
    AngleSensor,
    EMGSensor,
    Priors,
    TorqueSensor,
    angle_bias_names,
    emg_parameter_names,
)
from nmsk_ocp.ocp.estimated import EstimatedVariables
from nmsk_ocp.ocp.problem import OptimalControlProblem
from nmsk_ocp.ocp.sample import Sample
from nmsk_ocp.ocp.transcription import DirectCollocation, goal_reference

#: A trial shorter than this many samples is refused (the noise levels could not be estimated).
MIN_SAMPLES = 50
#: The smallest noise level an angle or torque channel is given [rad, N m]: clean data would
#: otherwise weight a channel without bound.
SIGMA_FLOOR = {"angle": np.radians(0.005), "torque": 0.05}


class DynamicEstimation:
    """The dynamic estimation of trials (see the module docstring); :meth:`solve` runs it.

    Parameters
    ----------
    model : Model
    trials : list of Trial
        Raw recordings (:func:`nmsk_ocp.load_trial`): angles [deg], envelopes, deck columns,
        torques when present. Fitted jointly.
    free : list of FreeParameter, optional
        The model parameters to estimate (default: the 7 Fiso scales in [0.5, 1.5]).
    settings : EstimationSettings, optional
    start : dict name -> value, optional
        Starting values of the free parameters (e.g. an inverse-dynamics calibration's).
    """

    def __init__(self, model, trials, free=None, settings=None, start=None):
        self.model = model
        self.trials = list(trials)
        if not self.trials:
            raise DataError("the dynamic estimation needs at least one trial")
        self.free = free_parameters(model, None, effects_free=False) if free is None else list(free)
        delays = [f.name for f in self.free if any(t.endswith(".delay") for t in f.targets)]
        if delays:
            raise DataError(f"the dynamic estimation does not free the electromechanical delay ({', '.join(delays)}): "
                            "the EMG's clock is fixed by it; calibrate it with method: inverse_dynamics")
        self.settings = settings or EstimationSettings()
        x0 = initial_values(model, self.free)
        for i, f in enumerate(self.free):
            if start and f.name in start:
                x0[i] = float(np.clip(start[f.name], f.lower, f.upper))
        self.x0 = x0
        for tr in self.trials:
            if tr.n_samples < MIN_SAMPLES:
                raise DataError(f"{tr.source or tr.name}: {tr.n_samples} samples; the dynamic estimation needs at "
                                f"least {MIN_SAMPLES} to estimate the noise levels (use a longer trial)")
        self.problems = [self._problem(k, tr) for k, tr in enumerate(self.trials)]
        self._residual_fns = {}                 # per trial, built once (the sensors' noise levels are data)
        shared = {f.name for f in self.free}
        if self.settings.emg_sensors == "shared":
            shared |= set(emg_parameter_names(self.settings.crosstalk))
        self.nlp = JointNLP([p.transcript for p in self.problems], [p.estimated.names for p in self.problems], shared)

    # ------------------------------------------------------------------ the problem
    def _variables(self, k, n_basis):
        """The trial's estimated variables: names, bounds, initial values, priors."""
        st = self.settings
        A_free = parameter_map(self.model, self.free)[1]
        rows = [(f.name, f.lower, f.upper, x, f.prior) for f, x in zip(self.free, self.x0)]
        for name in emg_parameter_names(st.crosstalk):
            if name.startswith("emg_gain_"):
                rows.append((name, 0.3, 3.0, 1.0, (1.0, st.gain_prior_sd)))
            elif name.startswith("emg_baseline_"):
                rows.append((name, -0.2, 0.2, 0.0, (0.0, st.baseline_prior_sd)))
            else:
                rows.append((name, 0.0, 0.5, 0.0, (0.0, st.crosstalk_prior_sd)))
        bias_sd = np.radians(st.bias_prior_sd_deg)
        rows += [(name, -10 * bias_sd, 10 * bias_sd, 0.0, (0.0, bias_sd)) for name in angle_bias_names(n_basis)]
        A = np.zeros((self.model.p0.size, len(rows)))
        A[:, :len(self.free)] = A_free
        names = [r[0] for r in rows]
        ev = EstimatedVariables(names, [r[1] for r in rows], [r[2] for r in rows], [r[3] for r in rows], A)
        # a shared variable's prior is counted once, in the first trial
        owned = {r[0]: r[4] for r in rows if r[4] is not None and (k == 0 or not self._is_shared(r[0]))}
        return ev, owned

    def _is_shared(self, name):
        if name in {f.name for f in self.free}:
            return True
        return self.settings.emg_sensors == "shared" and name in emg_parameter_names(self.settings.crosstalk)

    def _problem(self, k, trial):
        from nmsk_ocp.signals.residual_analysis import cutoff_check
        st = self.settings
        t = np.asarray(trial.time, float)
        h = float(np.mean(np.diff(t)))
        q_meas = np.radians(np.asarray(trial.angles_deg, float))
        emg = np.asarray(trial.emg, float)
        if st.angle_sigma_deg is None:
            noise = cutoff_check(np.asarray(trial.angles_deg, float), 1.0 / h, used_hz=6.0)["per_joint"]
            sig_q = np.radians([max(noise[j]["noise_deg"], 0.01) for j in JOINTS])
        else:
            sig_q = np.full(3, np.radians(st.angle_sigma_deg))
        goals = [AngleSensor(t, q_meas, sig_q, weight=1.0 / h, knot_s=st.bias_knot_s),
                 EMGSensor(t, emg, st.emg_relative_noise * np.sqrt(np.mean(emg ** 2, axis=1)) + st.emg_noise_floor,
                           weight=1.0 / h, crosstalk=st.crosstalk)]
        if trial.torque is not None:
            goals.append(TorqueSensor(t, np.asarray(trial.torque, float), st.torque_sigma, weight=1.0 / h))
        ev, priors = self._variables(k, goals[0].n_basis)
        goals.append(Priors(priors))
        ocp = OptimalControlProblem(self.model, DeckMotion.from_trial(trial), duration=float(t[-1] - t[0]),
                                    start=float(t[0]), goals=goals, name=trial.name,
                                    transcription=DirectCollocation("trapezoidal", n_intervals=t.size - 1))
        ocp.estimated = ev
        # recorded angles are followed as far past the fitted range as every command trusts the paths
        from nmsk_ocp.physics.geometry import EXTENSION_TRUSTED_DEG
        ocp.angle_margin_deg = EXTENSION_TRUSTED_DEG
        ocp.validate()
        return ocp

    # ------------------------------------------------------------------ numbers
    def initial_guess(self, k) -> np.ndarray:
        """Trial ``k``'s starting decision vector: the angles low-passed at 6 Hz and their spline
        rates, the chain driven by the envelopes (clipped to [0, 1]), the excitations those
        envelopes on the control's clock, the free parameters at their start, sensors nominal."""
        from nmsk_ocp.model.excitation_chain import chain_response
        from nmsk_ocp.ocp.solver import initial_guess
        from nmsk_ocp.signals.processing import kinematics
        pr, trial = self.problems[k], self.trials[k]
        tr = pr.transcript
        X, _, Ud = tr.unpack(initial_guess(pr))
        kin = kinematics(trial, cutoff_hz=6.0)
        L = pr.layout("x")
        p = pr.estimated.effective_parameters(pr.parameters, pr.estimated.initial)
        X[L.q] = [np.interp(tr.time, kin.time, r) for r in kin.q]
        X[L.qdot] = [np.interp(tr.time, kin.time, r) for r in kin.qdot]
        resp = chain_response(self.model, trial.time, np.clip(trial.emg, 0.0, 1.0), p)
        for g, rows in resp["x"].items():
            if L.get(g) is not None:
                X[L.slice(g)] = [np.interp(tr.time, resp["time"], r) for r in rows]
        Ud[:] = [np.interp(tr.control_time, resp["time"], r) for r in resp["excitation"]]
        w = tr.pack(X, Ud, tr.algebraics(initial_guess(pr)) if tr.nv else None)
        return np.clip(w, tr.lbx, tr.ubx)

    def residual_functions(self, k) -> list:
        """Per sensor of trial ``k``: ``(goal, F)`` with ``F(t, z, deck, ref, p) -> residuals``
        (the goal's own expressions, mapped over the grid to report; nothing re-typed)."""
        if k in self._residual_fns:
            return self._residual_fns[k]
        pr = self.problems[k]
        Z = pr.point_layout
        out = self._residual_fns[k] = []
        for g in pr.goals:
            if not hasattr(g, "residuals"):
                continue
            k_ref = np.atleast_2d(goal_reference(g, pr, pr.transcript.time[:1])).shape[0]
            t, z, dk = ca.SX.sym("t"), ca.SX.sym("z", Z.size), ca.SX.sym("deck", 9)
            ref, p = ca.SX.sym("ref", k_ref), ca.SX.sym("p", self.model.p0.size)
            e = z[Z.e]
            s = Sample(pr, t, z[Z.x], z[Z.u], dk, pr.estimated.effective_parameters(p, e), ref,
                       v=z[Z.v] if pr.algebraic_names else None, e=e)
            extra = [ca.vertcat(*g.predicted(s))] if hasattr(g, "predicted") else []
            out.append((g, ca.Function(g.name, [t, z, dk, ref, p], [ca.vertcat(*g.residuals(s)), *extra])))
        return out

    def solve(self, progress=print):
        """Run the estimation; returns a :class:`~nmsk_ocp.estimation.dynamic_result.DynamicEstimate`.

        ``progress``: a callable taking one line per stage (None: silent).
        """
        say = progress or (lambda *_: None)
        st = self.settings
        t0 = clock.perf_counter()
        nlp = self.nlp
        lbx, ubx = nlp.bounds()
        W = nlp.pack([self.initial_guess(k) for k in range(len(self.problems))])
        W = np.clip(W, lbx, ubx)
        # no gradient-based scaling: with the sensors' 1/sigma^2 weights it scaled the objective down so
        # far that the solve stopped short (6 s lab squat: 133 iterations and 54 s with it, 68 and 24 s
        # without, same estimate); a pass after the first starts from the last solution and its
        # multipliers with a small barrier (Ipopt's warm start)
        ip = {"tol": st.tol, "max_iter": int(st.max_iter), "print_level": 0, "sb": "yes", "linear_solver": "mumps",
              "mu_strategy": "adaptive", "nlp_scaling_method": "none", **st.ipopt}
        warm = {**ip, "warm_start_init_point": "yes", "mu_init": 1e-6, "warm_start_bound_push": 1e-9,
                "warm_start_mult_bound_push": 1e-9, **st.ipopt}
        opts = {"print_time": False, "error_on_fail": False, **nlp.derivatives}
        build_s = clock.perf_counter() - t0
        say(f"dynamic estimation: {len(self.trials)} trial(s), {nlp.n} unknowns "
            f"({len(nlp.theta_names)} time-invariant), {nlp.lbg.size} constraints; built in {build_s:.1f} s")
        solver = ca.nlpsol("dynamic_estimation", "ipopt", nlp.nlp, {**opts, "ipopt": ip})
        history, sol = [], None
        lam_x0 = lam_g0 = None
        for it in range(int(st.noise_iterations)):
            P = nlp.parameters([pr.transcript.parameter_values() for pr in self.problems])
            ts = clock.perf_counter()
            args = {"x0": W, "p": P, "lbx": lbx, "ubx": ubx, "lbg": nlp.lbg, "ubg": nlp.ubg}
            if lam_x0 is not None:
                args.update(lam_x0=lam_x0, lam_g0=lam_g0)
                if it == 1:
                    solver = ca.nlpsol("dynamic_estimation_warm", "ipopt", nlp.nlp, {**opts, "ipopt": warm})
            sol = solver(**args)
            stats = solver.stats()
            W = np.array(sol["x"]).ravel()
            lam_x0, lam_g0 = np.array(sol["lam_x"]).ravel(), np.array(sol["lam_g"]).ravel()
            history.append({"pass": it + 1, "status": stats["return_status"], "iterations": stats["iter_count"],
                            "objective": float(sol["f"]), "solve_s": clock.perf_counter() - ts})
            say(f"  pass {it + 1}: {stats['return_status']} in {stats['iter_count']} iterations, "
                f"{history[-1]['solve_s']:.1f} s, objective {float(sol['f']):.6g}")
            if it + 1 < st.noise_iterations and not self.update_noise(W, min_change=0.1):
                break
        return assemble_estimate(self, W, P, lam_g0, lam_x0, history, clock.perf_counter() - t0, covariance)

    def channel_residuals(self, W) -> list:
        """Per trial: ``{sensor name: (residuals (c, N), predicted or None)}`` at the estimate ``W``."""
        out = []
        for k, (pr, w) in enumerate(zip(self.problems, self.nlp.split(W))):
            tr = pr.transcript
            X, U, _ = tr.unpack(w)
            parts = [X, U] + ([tr.algebraics(w)] if tr.nv else [])
            Zs = np.vstack(parts + [np.repeat(tr.estimates(w)[:, None], tr.n_points, axis=1)])
            D = pr.deck.evaluate(tr.time)
            got = {}
            for g, F in self.residual_functions(k):
                R = np.atleast_2d(goal_reference(g, pr, tr.time))
                outs = F.map(tr.n_points)(tr.time[None, :], Zs, D, R, pr.parameters)
                outs = outs if isinstance(outs, (list, tuple)) else [outs]
                got[g.name] = (np.array(outs[0]), np.array(outs[1]) if len(outs) > 1 else None)
            out.append(got)
        return out

    def update_noise(self, W, min_change: float = 0.0) -> bool:
        """The angles' and torques' noise levels from their residual RMS at ``W`` (floored,
        :data:`SIGMA_FLOOR`; the EMG's are declared, see :class:`EstimationSettings`), set only when
        one of them moves by more than ``min_change`` (relative), so that the levels reported are
        the ones the last solve weighted with; returns whether they were set."""
        floors = {"angle_sensor": SIGMA_FLOOR["angle"], "torque_sensor": SIGMA_FLOOR["torque"]}
        new, change = [], 0.0
        for pr, res in zip(self.problems, self.channel_residuals(W)):
            for g in pr.goals:
                if g.name in res and g.name in floors:
                    level = np.maximum(np.sqrt(np.mean(res[g.name][0] ** 2, axis=1)), floors[g.name])
                    change = max(change, float(np.max(np.abs(level / g.sigma - 1.0))))
                    new.append((g, level))
        if change <= min_change:
            return False
        for g, level in new:
            g.sigma = level
        return True

    def describe(self) -> dict:
        """The settings and the free parameters, JSON-ready."""
        return {"settings": asdict(self.settings), "free": [f.name for f in self.free],
                "trials": [tr.source or tr.name for tr in self.trials], "muscles": list(MUSCLES)}

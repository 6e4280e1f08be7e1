"""Calibration: bounded nonlinear least squares on model parameters (docs/model.md section 8, docs/calibration.md).

The thesis's setup is the default: one scale per muscle on ``Fiso`` in
[0.5, 1.5], minimizing ``sqrt(JA^2 + JK^2 + JH^2)`` of the per-joint torque
RMSEs between inverse dynamics and the muscle model, pooled over all training
trials (the same minimizer as the total sum of squares). Any other parameter
of the model's vector ``p`` (``L0``, ``Ls``, ``delay``, ``g1``, ``g2``, ``G``,
effect parameters, ...) can be freed, per muscle or shared, as a value or a
scale, with bounds.

The problem is a CasADi NLP over the free parameters; Ipopt solves it with
the exact Jacobian of the residuals from CasADi and the Gauss-Newton Hessian
``J^T J`` (exact for the least-squares model part, always positive
semi-definite; ``solver: {hessian: exact}`` switches to CasADi's exact
Hessian of the Lagrangian). Nothing is differentiated numerically.

Example
-------
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.estimation.calibration import Calibration, prepare_trial
>>> model = nm.build_model("consistent", height=1.55, mass=46.0)
>>> trial = prepare_trial(nm.load_trial("nmsk_ocp/data/demo/S1/S1_squat.csv.gz"), model)  # doctest: +SKIP
>>> result = Calibration(model, [trial]).solve()                                       # doctest: +SKIP
>>> result.scale["VAS"]                                                                 # doctest: +SKIP
1.07
"""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import JOINTS
from nmsk_ocp.estimation.calibration_report import (
    CalibrationResult,
    ProgressCallback,
    identifiability,
    independent_samples,
    pooled_rmse,
    rmse_table,
    target_torques,
    torque_series,
    trial_series,
)
from nmsk_ocp.estimation.calibration_setup import (
    FREE_KEYS,
    CalibrationTrial,
    FreeParameter,
    free_parameters,
    initial_values,
    load_calibration_trial,
    parameter_map,
    prepare_trial,
    specialized,
    trial_residual,
)
from nmsk_ocp.estimation.gauss_newton import GaussNewtonTerms

__all__ = ["Calibration", "CalibrationResult", "CalibrationTrial", "FreeParameter", "FREE_KEYS", "calibrate",
           "free_parameters", "identifiability", "initial_values", "load_calibration_trial", "parameter_map",
           "pooled_rmse", "prepare_trial", "rmse_table", "specialized", "target_torques", "torque_series",
           "trial_residual", "trial_series"]

#: Former private names, kept for scripts that import them from here.
_parameter_map, _initial, _identifiability, _Progress = parameter_map, initial_values, identifiability, ProgressCallback


class Calibration:
    """A calibration problem: a model, training trials and the free parameters.

    Describes, never solves on construction (call :meth:`solve`).

    Parameters
    ----------
    model : Model
    trials : list of CalibrationTrial
        Fitted jointly (all samples pooled).
    free : list of FreeParameter, optional
        Default :func:`free_parameters` (7 Fiso scales and the effects' parameters).
    hessian : {"gauss-newton", "exact"}
    max_iter, tol : Ipopt options.
    max_wall_time : float, optional
        Stop Ipopt after this many seconds [s] (status ``Maximum_WallTime_Exceeded``); default: no limit.
    progress : bool
        Print one line per iteration (cost and per-joint RMSE).
    fast_core : bool, optional
        Evaluate the per-sample residuals and Jacobians as compiled C (cached; see
        :mod:`nmsk_ocp.codegen`). Default: :func:`nmsk_ocp.codegen.fast_core_enabled`.
    ridge : float
        Weight of ``0.5 ridge |z - z0|^2`` on the variables scaled to [0, 1] (a
        Levenberg-style regularization, so that flat directions do not stall Ipopt).

    Attributes
    ----------
    gauss_newton_terms : GaussNewtonTerms
        After the first :meth:`solve`: the cost, gradient and Gauss-Newton Hessian from one
        evaluation of the residual and its Jacobian per point (``evaluations`` counts them).
    """

    def __init__(self, model, trials, free=None, hessian="gauss-newton", max_iter=100, tol=1e-8,
                 progress=False, stream=None, fast_core=None, ridge=1e-4, max_wall_time=None):
        if not trials:
            raise DataError("a calibration needs at least one training trial")
        if hessian not in ("gauss-newton", "exact"):
            raise DataError(f"solver.hessian must be 'gauss-newton' or 'exact', got {hessian!r}")
        self.model = model
        self.trials = list(trials)
        self.free = free_parameters(model) if free is None else list(free)
        if not self.free:
            raise DataError("nothing to calibrate: the list of free parameters is empty")
        self.hessian = hessian
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.max_wall_time = None if max_wall_time is None else float(max_wall_time)
        self.progress = progress
        self.stream = stream or sys.stdout
        if fast_core is None:
            from nmsk_ocp.codegen import fast_core_enabled
            fast_core = fast_core_enabled()
        self.fast_core = bool(fast_core)
        self.ridge = float(ridge)
        self._built = None

    @property
    def n_samples(self):
        return sum(t.n for t in self.trials)

    def _build(self):
        if self._built is not None:
            return self._built
        # Ipopt works in z in [0, 1]: x = lower + (upper - lower) z, so that parameters of very
        # different units (a scale near 1, a length shift of millimetres) are equally conditioned
        x = ca.MX.sym("z", len(self.free))
        base_x, A_x = parameter_map(self.model, self.free)
        lo, w = self._scaling()
        base, A = base_x + A_x @ lo, A_x * w[None, :]
        x0 = (initial_values(self.model, self.free) - lo) / w
        Rs, JTs = [], []
        for tr in self.trials:
            R_, JT_ = trial_residual(self.model, tr, x, base, A, x0, self.fast_core)
            Rs.append(R_)
            JTs.append(JT_)
        R = ca.horzcat(*Rs)                          # 3 x N_total
        N = self.n_samples
        # scaled residual: cost = 0.5 |r|^2 = 0.5 (JA^2 + JK^2 + JH^2), J_j the pooled RMSEs
        r = ca.vec(R) / np.sqrt(N)
        JT = ca.horzcat(*JTs) / np.sqrt(N)           # nx x 3N_total: the Jacobian of r, transposed
        resid = ca.Function("residual", [x], [r, R], ["x"], ["r", "R"])
        jac = ca.Function("residual_jacobian", [x], [JT.T], ["x"], ["J"])
        # a tiny ridge on the scaled variables: flat directions (parameters the data barely
        # constrain) get curvature, so Ipopt converges instead of wandering along them; a
        # well-determined parameter moves by about ridge / curvature (~1e-8 here)
        nz = len(self.free)
        dz = x - ca.DM(x0)
        # Gaussian priors (MAP): 0.5 lam sum ((z - mean) / sd)^2 in the scaled variables, with the
        # weight lam an NLP parameter (set in solve() from the data's own residual variance)
        lam = ca.MX.sym("prior_weight")
        pm, ps = self._prior_arrays(lo, w)
        dp = (x - ca.DM(pm)) / ca.DM(ps)
        f = 0.5 * ca.sumsqr(r) + 0.5 * self.ridge * ca.sumsqr(dz) + 0.5 * lam * ca.sumsqr(dp)
        nlp = {"x": x, "f": f, "p": lam}
        # no NLP parameters, and our own gradient: nothing needs CasADi's reverse mode through the
        # (possibly compiled) residual
        opts = {"ipopt.max_iter": self.max_iter, "ipopt.tol": self.tol, "ipopt.print_level": 0,
                "print_time": False, "ipopt.sb": "yes", "calc_lam_p": False, "calc_lam_x": False,
                # kinks of the model (a tendon reaching slack, the force-velocity kink at zero
                # velocity) can keep the optimality measure from settling while the cost has
                # converged: then stop at Ipopt's acceptable level (reported as such) once the cost
                # changes by less than 1e-6 relative over 10 iterations (seen: muscle_geometry's 21
                # parameters with a tendon near slack, cost settled to 3e-7 at iteration 20 while
                # the dual infeasibility oscillated between 7e-4 and 5e-3 for 180 more)
                "ipopt.acceptable_tol": 1e-2, "ipopt.acceptable_iter": 10,
                "ipopt.acceptable_obj_change_tol": 1e-6}
        if self.max_wall_time is not None:
            opts["ipopt.max_wall_time"] = self.max_wall_time
        # the gradient J^T r and the Gauss-Newton Hessian J^T J from one evaluation of (r, J) per
        # point: Ipopt asks for them in two calls at the same x (GaussNewtonTerms keeps the last)
        self.gauss_newton_terms = GaussNewtonTerms(ca.Function("residual_and_jacobian", [x], [r, JT]))
        data_f, data_grad, data_hess = self.gauss_newton_terms(x)
        f_terms = data_f + 0.5 * self.ridge * ca.sumsqr(dz) + 0.5 * lam * ca.sumsqr(dp)
        opts["grad_f"] = ca.Function("nlp_grad_f", [x, lam],
                                     [f_terms, data_grad + self.ridge * dz + lam * dp / ca.DM(ps)],
                                     ["x", "p"], ["f", "grad"])
        if self.hessian == "gauss-newton":
            sigma = ca.MX.sym("sigma")
            H = ca.triu(data_hess + self.ridge * ca.DM.eye(nz) + lam * ca.diag(ca.DM(1.0 / ps**2)))
            opts["hess_lag"] = ca.Function("nlp_hess_l", {"x": x, "p": lam, "lam_f": sigma,
                                                          "hess_gamma_x_x": sigma * H},
                                           ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
        self._history = []
        if self.progress:
            # CasADi holds callbacks by a weak reference: keep ours alive with the problem
            self._callback = ProgressCallback(self, resid)
            opts["iteration_callback"] = self._callback
            opts["iteration_callback_step"] = 1
        solver = ca.nlpsol("calibration", "ipopt", nlp, opts)
        self._built = (solver, resid, jac, base, A)
        return self._built

    def _rmse_by_trial(self, R) -> dict:
        """Per trial and joint RMSE [N m] of the residual rows R (3 x all samples, trial after trial)."""
        out, k = {}, 0
        for tr in self.trials:
            out[tr.name] = dict(zip(JOINTS, map(float, np.sqrt(np.mean(R[:, k:k + tr.n] ** 2, axis=1)))))
            k += tr.n
        return out

    def _rmse_at_nominal(self, resid, base, A) -> dict:
        """The nominal model's RMSE table, from the residual Function itself when the nominal
        parameters lie on the calibration's parameter map (they do for scales and shared values)."""
        lo, w = self._scaling()
        x_nom = np.array([1.0 if f.scale else float(np.mean([self.model.p0[self.model.index[t]] for t in f.targets]))
                          for f in self.free])
        z_nom = (x_nom - lo) / w
        if np.allclose(base + A @ z_nom, np.asarray(self.model.p0, float), rtol=1e-12, atol=1e-12):
            return self._rmse_by_trial(np.array(resid(z_nom)[1]))
        return rmse_table(self.model, self.trials)

    def _prior_arrays(self, lo, w):
        """Prior means and sds in the scaled variables z (sd = inf: no prior on that variable)."""
        mean = np.zeros(len(self.free))
        sd = np.full(len(self.free), np.inf)
        for j, fp in enumerate(self.free):
            if fp.prior is not None:
                mean[j] = (fp.prior[0] - lo[j]) / w[j]
                sd[j] = fp.prior[1] / w[j]
        return mean, sd

    @property
    def has_priors(self) -> bool:
        return any(fp.prior is not None for fp in self.free)

    def _scaling(self):
        lo = np.array([f.lower for f in self.free], float)
        return lo, np.array([f.upper for f in self.free], float) - lo

    def solve(self, check: bool = True) -> CalibrationResult:
        """Run Ipopt. With ``check`` (default) a failed or stopped solve raises
        :class:`~nmsk_ocp.base.errors.SolverError` with Ipopt's status and the reason."""
        t0 = time.perf_counter()
        solver, resid, jac, base, A = self._build()
        x0 = initial_values(self.model, self.free)
        before = self._rmse_at_nominal(resid, base, A)
        if self.progress:
            print(f"calibrating {len(self.free)} parameters on {len(self.trials)} trial(s), "
                  f"{self.n_samples} samples; Ipopt, {self.hessian} Hessian", file=self.stream)
            print(f"{'iter':>4s} {'cost':>12s} " + " ".join(f"{j + ' RMSE':>11s}" for j in JOINTS)
                  + f" {'norm':>8s}  [N m]", file=self.stream)
        lo, w = self._scaling()
        sol = solver(x0=(x0 - lo) / w, lbx=0.0, ubx=1.0, p=0.0)
        stats = solver.stats()
        prior_weight = 0.0
        if self.has_priors:
            # MAP: the prior's weight against the data is the data's residual variance over its
            # independent samples (the likelihood of correlated residuals counts N_eff samples);
            # both come from the fit without the prior, which also warm-starts this one
            r0 = np.array(resid(np.clip(np.array(sol["x"]).ravel(), 0, 1))[0]).ravel()
            prior_weight = float(r0 @ r0) / max(independent_samples(r0, self.trials), 1.0)
            sol = solver(x0=sol["x"], lbx=0.0, ubx=1.0, p=prior_weight)
            stats = solver.stats()
        # Ipopt relaxes bounds by 1e-8 (bound_relax_factor): report values inside them
        zs = np.clip(np.array(sol["x"]).ravel(), 0.0, 1.0)
        xs = lo + w * zs
        p = base + A @ zs
        wall = time.perf_counter() - t0
        status = stats["return_status"]
        success = bool(stats["success"])
        after = self._rmse_by_trial(np.array(resid(zs)[1]))
        Jn = np.array(jac(zs)) / w[None, :]       # Jacobian with respect to x itself
        rn = np.array(resid(zs)[0]).ravel()
        at_bounds, not_id, se = identifiability(self.free, xs, Jn, rn, self.trials, self.model)
        self.prior_weight = prior_weight
        result = CalibrationResult(self.model, self.free, {f.name: float(v) for f, v in zip(self.free, xs)}, p,
                                   status, success, int(stats["iter_count"]), wall, float(sol["f"]), before, after,
                                   at_bounds, not_id, se, list(getattr(self, "_history", [])))
        if check and not success:
            raise SolverError(f"calibration did not converge: Ipopt status '{status}' after "
                              f"{result.iterations} iterations (cost {result.cost:.4g}). "
                              f"Raise solver.max_iter, check the bounds, or free fewer parameters")
        return result



def calibrate(model, trials, free=None, **options) -> CalibrationResult:
    """Calibrate ``model`` on ``trials`` (CalibrationTrial or paths); see :class:`Calibration`.

    Example
    -------
    >>> result = calibrate(model, ["S1_squat.csv.gz"], progress=True)    # doctest: +SKIP
    >>> result.scale                                                    # doctest: +SKIP
    """
    prepared = [t if isinstance(t, CalibrationTrial) else load_calibration_trial(t, model) for t in trials]
    return Calibration(model, prepared, free, **options).solve()


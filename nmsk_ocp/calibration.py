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
>>> from nmsk_ocp.calibration import Calibration, prepare_trial
>>> model = nm.build_model("consistent", height=1.55, mass=46.0)
>>> trial = prepare_trial(nm.load_trial("nmsk_ocp/data/demo/S1/S1_squat.csv.gz"), model)  # doctest: +SKIP
>>> result = Calibration(model, [trial]).solve()                                       # doctest: +SKIP
>>> result.scale["VAS"]                                                                 # doctest: +SKIP
1.07
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .config.keys import check_keys
from .errors import DataError, SolverError
from .names import JOINTS, MUSCLES

# ----------------------------------------------------------------------------- trials


@dataclass
class CalibrationTrial:
    """A trial prepared for fitting: kinematics (SI), envelopes and the target torques.

    ``target`` is ``"inverse_dynamics"`` (computed from the kinematics by the
    model, so segment parameters can be calibrated too) or ``"measured"``
    (the trial's torque columns).
    """

    name: str
    time: np.ndarray
    dt: float
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    deck: np.ndarray
    emg: np.ndarray
    measured_torque: np.ndarray | None = None
    metabolic_power: np.ndarray | None = None
    target: str = "inverse_dynamics"
    source: str | None = None

    @property
    def n(self):
        return self.time.size


def prepare_trial(trial, model=None, cutoff_hz: float = 6.0, target: str | None = None) -> CalibrationTrial:
    """Kinematics by the spline pipeline (docs/model.md section 7) and the fitting target of a Trial.

    ``target`` defaults to the measured torques when the trial has them,
    else inverse dynamics. Angles outside the geometry's range are an error
    naming the joint, the sample and the time.
    """
    from .geometry import out_of_range
    from .processing import kinematics
    kin = kinematics(trial, cutoff_hz=cutoff_hz)
    bad = out_of_range(np.degrees(kin.q))
    if bad:
        raise DataError(f"{trial.source or trial.name}: after filtering, " + "; ".join(bad)
                        + ". The geometry polynomials are not valid there (docs/model.md section 5)")
    if target is None:
        target = "measured" if trial.torque is not None else "inverse_dynamics"
    if target == "measured" and trial.torque is None:
        raise DataError(f"{trial.source or trial.name}: target 'measured' but the trial has no torque_* columns")
    if target not in ("measured", "inverse_dynamics"):
        raise DataError(f"target must be 'measured' or 'inverse_dynamics', got {target!r}")
    return CalibrationTrial(trial.name, kin.time, trial.dt, kin.q, kin.qdot, kin.qddot, kin.deck,
                            np.asarray(trial.emg, float), trial.torque, trial.metabolic_power, target,
                            trial.source)


def load_calibration_trial(path, model=None, cutoff_hz: float = 6.0, target=None) -> CalibrationTrial:
    """:func:`prepare_trial` of :func:`nmsk_ocp.trial.load_trial` (``.csv`` or ``.csv.gz``)."""
    from .trial import load_trial
    return prepare_trial(load_trial(path), model, cutoff_hz, target)


# ----------------------------------------------------------------------------- free parameters


@dataclass(frozen=True)
class FreeParameter:
    """One decision variable of a calibration.

    ``targets`` are the flat parameter names it sets (several: shared);
    ``scale=True`` multiplies their nominal values, else it is their value.
    ``lower``/``upper`` bound the decision variable (scale or value).
    """

    name: str
    targets: tuple
    scale: bool
    lower: float
    upper: float
    initial: float | None = None


FREE_KEYS = ("parameter", "muscles", "per_muscle", "scale", "bounds", "initial")


def free_parameters(model, spec=None, effects_free: bool = True) -> list[FreeParameter]:
    """The decision variables from a config list (the ``calibrate`` section).

    Each entry: ``parameter`` (a per-muscle key such as ``Fiso``, ``L0``,
    ``Ls``, ``delay``, ``G``; or a flat name such as ``activation.tau_act`` or
    ``joint_damping.knee``), ``muscles`` (``all`` or a list), ``per_muscle``
    (default true), ``scale`` (default true for ``Fiso``, ``L0``, ``Ls``, false
    otherwise), ``bounds`` ([lower, upper] of the scale or value), ``initial``.
    ``None`` gives the thesis's default: 7 ``Fiso`` scales in [0.5, 1.5]. With
    ``effects_free``, every parameter of the model's effects is added (its
    value within its own bounds), unless the list already names it.

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> fp = free_parameters(nm.build_model(), [{"parameter": "delay", "per_muscle": False,
    ...                                          "bounds": [0.0, 0.15]}])
    >>> fp[0].name, len(fp[0].targets)
    ('delay', 7)
    """
    spec = [{"parameter": "Fiso", "bounds": [0.5, 1.5]}] if spec is None else list(spec)
    out = []
    per_muscle_keys = {n.split(".", 1)[1] for n in model.names if n.split(".", 1)[0] in MUSCLES}
    for i, e in enumerate(spec):
        where = f"calibrate[{i}]"
        check_keys(e, FREE_KEYS, where)
        if "parameter" not in e:
            raise DataError(f"{where}: needs 'parameter' (e.g. Fiso, delay, joint_damping.knee)")
        par = str(e["parameter"])
        if par in per_muscle_keys:
            muscles = MUSCLES if e.get("muscles", "all") == "all" else tuple(e["muscles"])
            for m in muscles:
                if m not in MUSCLES:
                    raise DataError(f"{where}: unknown muscle '{m}'; muscles: {', '.join(MUSCLES)}")
            scale = bool(e.get("scale", par in ("Fiso", "L0", "Ls")))
            groups = [(f"{m}.{par}", (f"{m}.{par}",)) for m in muscles] if e.get("per_muscle", True) \
                else [(par, tuple(f"{m}.{par}" for m in muscles))]
        elif par in model.index:
            scale = bool(e.get("scale", False))
            groups = [(par, (par,))]
        else:
            from .config.keys import nearest_hint
            raise DataError(f"{where}: unknown parameter '{par}'"
                            f"{nearest_hint(par, sorted(per_muscle_keys) + model.names)}")
        if "bounds" in e:
            b = e["bounds"]
            if not (isinstance(b, (list, tuple)) and len(b) == 2):
                raise DataError(f"{where}: bounds must be [lower, upper], got {b!r}")
            lo, hi = float(b[0]), float(b[1])
        elif scale:
            lo, hi = 0.5, 1.5
        else:
            s = model.specs[groups[0][1][0]]
            lo, hi = s.lower, s.upper
        if not lo < hi:
            raise DataError(f"{where}: bounds [{lo:g}, {hi:g}] are empty: lower must be below upper")
        for name, targets in groups:
            if not scale:
                s = model.specs[targets[0]]
                if lo < s.lower or hi > s.upper:
                    raise DataError(f"{where}: bounds [{lo:g}, {hi:g}] of {name} leave its physical range "
                                    f"[{s.lower:g}, {s.upper:g}] {s.unit}")
            elif lo <= 0:
                raise DataError(f"{where}: a scale's lower bound must be positive, got {lo:g}")
            out.append(FreeParameter(name, targets, scale, lo, hi, e.get("initial")))
    if effects_free:
        named = {t for f in out for t in f.targets}
        for eff in model.effects:
            for s in eff.parameter_specs():
                if s.name not in named:
                    out.append(FreeParameter(s.name, (s.name,), False, s.lower, s.upper, None))
    seen = {}
    for f in out:
        for t in f.targets:
            if t in seen:
                raise DataError(f"parameter {t} is freed twice (by '{seen[t]}' and '{f.name}')")
            seen[t] = f.name
    return out


def _parameter_map(model, free):
    """``p(x) = base + A x`` (linear): A's column j puts x_j (or x_j * nominal) into its targets."""
    base = model.p0.copy()
    A = np.zeros((model.p0.size, len(free)))
    for j, f in enumerate(free):
        for t in f.targets:
            i = model.index[t]
            A[i, j] = model.p0[i] if f.scale else 1.0
            base[i] = 0.0
    return base, A


def _initial(model, free):
    x0 = []
    for f in free:
        if f.initial is not None:
            x0.append(float(f.initial))
        elif f.scale:
            x0.append(1.0)
        else:
            x0.append(float(np.mean([model.p0[model.index[t]] for t in f.targets])))
    x0 = np.clip(np.array(x0), [f.lower for f in free], [f.upper for f in free])
    return x0


# ----------------------------------------------------------------------------- residuals


def specialized(model, name, base, A):
    """``model.function(name)`` with ``p = base + A x`` substituted: inputs (its own, without p) + ``x``.

    Parameters that are not freed become constants folded into the SX graph,
    so the specialized function is smaller and its derivatives with respect to
    ``x`` touch only what the free parameters reach.
    """
    key = ("specialized", name, base.tobytes(), A.tobytes())
    if key not in model._fcache:
        f = model.function(name)
        x = ca.SX.sym("x", A.shape[1])
        ins = f.sx_in()[:-1]
        out = f.call(ins + [ca.DM(base) + ca.mtimes(ca.DM(A), x)])
        model._fcache[key] = ca.Function(f"{name}_specialized", ins + [x], out, f.name_in()[:-1] + ["x"],
                                         f.name_out())
    return model._fcache[key]


def trial_residual(model, trial: CalibrationTrial, x, base, A, x0, fast_core=False):
    """Torque residual (target minus model, 3 x N, MX) of one trial as a function of the free
    parameters ``x`` (MX), with ``p = base + A x``, and its transposed Jacobian (nx x 3N).

    The envelopes pass through the model's activation chain; with
    ``tendon_compliance`` the fibre lengths are integrated along the trial.
    Parts that do not depend on ``x`` (the activations when no activation
    parameter is free, the fibre lengths, inverse dynamics when no segment
    parameter is) are evaluated once, numerically, at ``x0``. When the
    time-series parts are constant, the residual is separable by sample and one
    mapped SX function returns each sample's residual and exact Jacobian rows;
    otherwise the Jacobian comes from CasADi's MX differentiation of the whole.
    """
    n = trial.n
    p = ca.DM(base) + ca.mtimes(ca.DM(A), x)

    def constant_if_free_of_x(expr):
        if ca.depends_on(expr, x):
            return expr
        return ca.DM(ca.Function("c", [x], [expr])(x0))

    act = model.activation_series(n, trial.dt)(ca.DM(trial.emg), p)[2]
    freed = {i for i in np.nonzero(A.any(axis=1))[0]}
    if not any(model.index[nm_] in freed for nm_ in model.activation_parameter_names):
        act = ca.DM(ca.Function("c", [x], [act])(x0))      # (depends_on through mapaccum is conservative)
    lm = None
    if model.compliant:
        from .series import fibre_series_function
        guess = model._rigid_guess_fn(trial.q[:, 0], model.p0)
        LM0 = model.function("compliant_equilibrium")(ca.DM(trial.q[:, 0]), act[:, 0], guess, p)
        lm = constant_if_free_of_x(fibre_series_function(model, n, trial.dt)(LM0, ca.DM(trial.q), act, p))
    jt = specialized(model, "joint_torques", base, A)
    idf = specialized(model, "inverse_dynamics", base, A)
    series_const = isinstance(act, ca.DM) and (lm is None or isinstance(lm, ca.DM))
    if series_const:
        target_mode = trial.target
        xs_probe = ca.SX.sym("x", A.shape[1])
        id_probe = idf(*[ca.SX.sym(k, d) for k, d in (("q", 3), ("qd", 3), ("qdd", 3), ("deck", 9))], xs_probe)
        if target_mode != "measured" and not ca.depends_on(id_probe, xs_probe):
            target_mode = "given"      # inverse dynamics independent of x: evaluated once, below
        key = ("sample_residual", target_mode, base.tobytes(), A.tobytes())
        if key not in model._fcache:
            q, qd, qdd, dk, a, lms, tgt = (ca.SX.sym(k, d) for k, d in (
                ("q", 3), ("qd", 3), ("qdd", 3), ("deck", 9), ("a", 7), ("LM", 7), ("target", 3)))
            xs = ca.SX.sym("x", A.shape[1])
            tau_m = jt(*([q, qd, a] + ([lms] if model.compliant else []) + [xs]))
            tau_t = idf(q, qd, qdd, dk, xs) if target_mode == "inverse_dynamics" else tgt
            r = tau_t - tau_m
            model._fcache[key] = ca.Function("sample_residual", [q, qd, qdd, dk, a, lms, tgt, xs],
                                             [r, ca.jacobian(r, xs).T])
        f = model._fcache[key]
        if fast_core:
            # the fast core: the per-sample residual and Jacobian as compiled C, independent of the
            # trial data, so one cached library serves every trial of this model
            from .codegen import compiled
            ckey = key + ("compiled",)
            if ckey not in model._fcache:
                model._fcache[ckey] = compiled(f, {"flags": ("-O1",), "derivatives": 1})
            f = model._fcache[ckey]
        f = f.map(n)
        if target_mode == "measured":
            target = ca.DM(trial.measured_torque)
        elif target_mode == "given":
            target = idf.map(n)(ca.DM(trial.q), ca.DM(trial.qdot), ca.DM(trial.qddot), ca.DM(trial.deck), x0)
        else:
            target = ca.DM.zeros(3, n)
        R, JT = f(ca.DM(trial.q), ca.DM(trial.qdot), ca.DM(trial.qddot), ca.DM(trial.deck), act,
                  lm if lm is not None else ca.DM.zeros(7, n), target, x)
        return R, JT
    args = [ca.DM(trial.q), ca.DM(trial.qdot), act] + ([lm] if model.compliant else [])
    tau_model = jt.map(n)(*args, x)
    if trial.target == "measured":
        tau_target = ca.DM(trial.measured_torque)
    else:
        tau_target = constant_if_free_of_x(idf.map(n)(ca.DM(trial.q), ca.DM(trial.qdot), ca.DM(trial.qddot),
                                                      ca.DM(trial.deck), x))
    R = tau_target - tau_model
    return R, ca.jacobian(ca.vec(R), x).T


def trial_series(model, trial: CalibrationTrial, p=None) -> dict:
    """Numeric time series of a trial at ``p`` (default ``p0``): target and model torques,
    activations, musculotendon forces and energetics. Arrays have samples as columns."""
    p = model.p0 if p is None else np.asarray(p, float)
    n = trial.n
    Ed, U, A = (np.array(v) for v in model.activation_series(n, trial.dt)(trial.emg, p))
    args = {"q": trial.q, "qdot": trial.qdot, "a": A}
    if model.compliant:
        from .series import compliant_fibre_series
        args["LM"] = compliant_fibre_series(model, trial.q, trial.qdot, A, trial.dt, p)
    mt = model.evaluate("musculotendon", p=p, **args)
    tau_model = model.evaluate("joint_torques", p=p, **args)["tau"]
    if trial.target == "measured":
        tau_target = np.asarray(trial.measured_torque, float)
    else:
        tau_target = model.evaluate("inverse_dynamics", p=p, q=trial.q, qdot=trial.qdot, qddot=trial.qddot,
                                    deck=trial.deck)["tau"]
    ener = model.evaluate("energetics", p=p, **{**args, "u": U})
    joint_power = np.sum(np.abs(tau_target * trial.qdot), axis=0)
    return {"time": trial.time, "tau_target": tau_target, "tau_model": tau_model, "activation": A,
            "excitation": U, "FT": mt["FT"], "lM": mt["lM"], "VM": mt["VM"], "VMT": mt["VMT"],
            "energy_rate": ener["total"].ravel(),
            "Edot": ener["Edot"], "joint_power": joint_power}


def rmse_table(model, trials, p=None) -> dict:
    """Per trial and joint RMSE [N m] between target and model torques: ``{trial: {joint: value}}``."""
    out = {}
    for tr in trials:
        s = trial_series(model, tr, p)
        r = np.sqrt(np.mean((s["tau_target"] - s["tau_model"]) ** 2, axis=1))
        out[tr.name] = dict(zip(JOINTS, map(float, r)))
    return out


def pooled_rmse(model, trials, p=None) -> dict:
    """Per joint RMSE [N m] pooling every sample of ``trials``, and its norm: ``{joint: value, "norm": ..}``."""
    ss, n = np.zeros(3), 0
    for tr in trials:
        s = trial_series(model, tr, p)
        ss += np.sum((s["tau_target"] - s["tau_model"]) ** 2, axis=1)
        n += tr.n
    r = np.sqrt(ss / n)
    return {**dict(zip(JOINTS, map(float, r))), "norm": float(np.linalg.norm(r))}


# ----------------------------------------------------------------------------- the problem


@dataclass
class CalibrationResult:
    """The outcome of a calibration: a plain object that can be saved and reopened.

    ``x`` decision values by name; ``scale`` and ``fiso`` per muscle [N];
    ``p`` the full calibrated parameter vector; ``rmse_before`` / ``rmse_after``
    per training trial and joint [N m]; ``status`` Ipopt's return status;
    ``success``; ``iterations``; ``wall_time`` [s]; ``at_bounds`` and
    ``not_identifiable`` (name -> reason); ``history`` (per-iteration cost and
    per-joint RMSE).
    """

    model: object
    free: list
    x: dict
    p: np.ndarray
    status: str
    success: bool
    iterations: int
    wall_time: float
    cost: float
    rmse_before: dict
    rmse_after: dict
    at_bounds: dict = field(default_factory=dict)
    not_identifiable: dict = field(default_factory=dict)
    standard_error: dict = field(default_factory=dict)
    history: list = field(default_factory=list)

    @property
    def scale(self) -> dict:
        """Fiso scale per muscle (calibrated value / nominal value of the model)."""
        v = self.model.values(self.p)
        return {m: v[f"{m}.Fiso"] / self.model.p0[self.model.index[f"{m}.Fiso"]] for m in MUSCLES}

    @property
    def fiso(self) -> dict:
        """Calibrated Fiso per muscle [N] (one leg)."""
        v = self.model.values(self.p)
        return {m: v[f"{m}.Fiso"] for m in MUSCLES}

    def calibrated_parameters(self):
        """The calibrated :class:`~nmsk_ocp.parameters.ModelParameters` (effects included)."""
        P = self.model.to_parameters(self.p)
        P.name = f"{self.model.parameters.name}-calibrated"
        return P

    def calibrated_model(self):
        """A model built from the calibrated parameters (same structure and effects: the
        parameters carry the muscle model, fibre velocity and activation smoothing)."""
        from .model import build_model
        return build_model(self.calibrated_parameters())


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
    progress : bool
        Print one line per iteration (cost and per-joint RMSE).
    fast_core : bool, optional
        Evaluate the per-sample residuals and Jacobians as compiled C (cached; see
        :mod:`nmsk_ocp.codegen`). Default: :func:`nmsk_ocp.codegen.fast_core_enabled`.
    ridge : float
        Weight of ``0.5 ridge |z - z0|^2`` on the variables scaled to [0, 1] (a
        Levenberg-style regularization, so that flat directions do not stall Ipopt).
    """

    def __init__(self, model, trials, free=None, hessian="gauss-newton", max_iter=100, tol=1e-8,
                 progress=False, stream=None, fast_core=None, ridge=1e-4):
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
        self.progress = progress
        self.stream = stream or sys.stdout
        if fast_core is None:
            from .codegen import fast_core_enabled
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
        base_x, A_x = _parameter_map(self.model, self.free)
        lo, w = self._scaling()
        base, A = base_x + A_x @ lo, A_x * w[None, :]
        x0 = (_initial(self.model, self.free) - lo) / w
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
        f = 0.5 * ca.sumsqr(r) + 0.5 * self.ridge * ca.sumsqr(dz)
        nlp = {"x": x, "f": f}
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
        # the gradient J^T r and the Gauss-Newton Hessian J^T J from one evaluation of (r, J)
        p_ = ca.MX.sym("p", 0)
        opts["grad_f"] = ca.Function("nlp_grad_f", [x, p_], [f, ca.mtimes(JT, r) + self.ridge * dz], ["x", "p"],
                                     ["f", "grad"])
        if self.hessian == "gauss-newton":
            sigma = ca.MX.sym("sigma")
            H = ca.triu(ca.mtimes(JT, JT.T) + self.ridge * ca.DM.eye(nz))
            opts["hess_lag"] = ca.Function("nlp_hess_l", {"x": x, "lam_f": sigma, "hess_gamma_x_x": sigma * H},
                                           ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
        self._history = []
        if self.progress:
            # CasADi holds callbacks by a weak reference: keep ours alive with the problem
            self._callback = _Progress(self, resid)
            opts["iteration_callback"] = self._callback
            opts["iteration_callback_step"] = 1
        solver = ca.nlpsol("calibration", "ipopt", nlp, opts)
        self._built = (solver, resid, jac, base, A)
        return self._built

    def _scaling(self):
        lo = np.array([f.lower for f in self.free], float)
        return lo, np.array([f.upper for f in self.free], float) - lo

    def solve(self, check: bool = True) -> CalibrationResult:
        """Run Ipopt. With ``check`` (default) a failed or stopped solve raises
        :class:`~nmsk_ocp.errors.SolverError` with Ipopt's status and the reason."""
        t0 = time.perf_counter()
        before = rmse_table(self.model, self.trials)
        solver, resid, jac, base, A = self._build()
        x0 = _initial(self.model, self.free)
        if self.progress:
            print(f"calibrating {len(self.free)} parameters on {len(self.trials)} trial(s), "
                  f"{self.n_samples} samples; Ipopt, {self.hessian} Hessian", file=self.stream)
            print(f"{'iter':>4s} {'cost':>12s} " + " ".join(f"{j + ' RMSE':>11s}" for j in JOINTS)
                  + f" {'norm':>8s}  [N m]", file=self.stream)
        lo, w = self._scaling()
        sol = solver(x0=(x0 - lo) / w, lbx=0.0, ubx=1.0)
        stats = solver.stats()
        # Ipopt relaxes bounds by 1e-8 (bound_relax_factor): report values inside them
        zs = np.clip(np.array(sol["x"]).ravel(), 0.0, 1.0)
        xs = lo + w * zs
        p = base + A @ zs
        wall = time.perf_counter() - t0
        status = stats["return_status"]
        success = bool(stats["success"])
        after = rmse_table(self.model, self.trials, p)
        Jn = np.array(jac(zs)) / w[None, :]       # Jacobian with respect to x itself
        rn = np.array(resid(zs)[0]).ravel()
        at_bounds, not_id, se = _identifiability(self.free, xs, Jn, rn, self.trials, self.model)
        result = CalibrationResult(self.model, self.free, {f.name: float(v) for f, v in zip(self.free, xs)}, p,
                                   status, success, int(stats["iter_count"]), wall, float(sol["f"]), before, after,
                                   at_bounds, not_id, se, list(getattr(self, "_history", [])))
        if check and not success:
            raise SolverError(f"calibration did not converge: Ipopt status '{status}' after "
                              f"{result.iterations} iterations (cost {result.cost:.4g}). "
                              f"Raise solver.max_iter, check the bounds, or free fewer parameters")
        return result


class _Progress(ca.Callback):
    """Ipopt iteration callback: one line per iteration with the cost and per-joint RMSE."""

    def __init__(self, cal, resid):
        ca.Callback.__init__(self)
        self.cal, self.resid, self.k = cal, resid, 0
        self.nx = len(cal.free)
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("f",):
            return ca.Sparsity.scalar()
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        x = np.array(arg[0]).ravel()
        R = np.array(self.resid(x)[1])
        rm = np.sqrt(np.mean(R**2, axis=1))
        cost = float(arg[1])
        self.cal._history.append({"iteration": self.k, "cost": cost, **dict(zip(JOINTS, map(float, rm)))})
        print(f"{self.k:4d} {cost:12.6g} " + " ".join(f"{v:11.3f}" for v in rm)
              + f" {np.linalg.norm(rm):8.3f}", file=self.cal.stream, flush=True)
        self.k += 1
        return [0]


def _identifiability(free, x, J, r, trials, model):
    """Parameters at their bounds, parameters the data do not constrain, standard errors.

    ``J`` is the Jacobian of the scaled residual (cost = 0.5 |r|^2). A parameter is
    not identifiable when, with each variable measured in units of its bound range,
    its Jacobian column carries less than 1e-3 of the largest column's squared norm,
    or it dominates (|component| > 0.5) an eigenvector of J^T J whose eigenvalue is
    below 1e-6 of the largest (a flat direction), or when its standard error (from
    the Gauss-Newton covariance) exceeds 10% of its bound range. Muscles whose
    envelope is near zero in every training trial are named with that reason.
    """
    rng = np.array([f.upper - f.lower for f in free])
    at_bounds = {}
    for f, v, w in zip(free, x, rng):
        if v - f.lower < 1e-3 * w:
            at_bounds[f.name] = f"at its lower bound {f.lower:g}"
        elif f.upper - v < 1e-3 * w:
            at_bounds[f.name] = f"at its upper bound {f.upper:g}"
    Js = J * rng[None, :]
    col = np.sum(Js**2, axis=0)
    not_id = {}
    cmax = col.max() if col.size else 0.0
    for f, c in zip(free, col):
        if cmax == 0 or c < 1e-3 * cmax:
            not_id[f.name] = (f"flat direction: its effect on the torques is {np.sqrt(c / cmax) if cmax else 0:.1e} "
                              f"of the strongest parameter's over its bound range")
    H = Js.T @ Js
    w_, V = np.linalg.eigh(H)
    for k in range(len(w_)):
        if w_[k] < 1e-6 * w_.max():
            for j in np.nonzero(np.abs(V[:, k]) > 0.5)[0]:
                not_id.setdefault(free[j].name, f"flat direction of the Jacobian (eigenvalue "
                                                f"{w_[k] / w_.max():.1e} of the largest)")
    emg_rms = np.sqrt(np.mean(np.hstack([t.emg for t in trials]) ** 2, axis=1))
    for i, m in enumerate(MUSCLES):
        if emg_rms[i] < 0.005:
            for f in free:
                if any(t.startswith(f"{m}.") for t in f.targets) and len(f.targets) == 1:
                    not_id[f.name] = (not_id.get(f.name, "") + ("; " if f.name in not_id else "")
                                      + f"{m}'s EMG is near zero in every training trial (RMS {emg_rms[i]:.4f}): "
                                        f"only passive force depends on it")
    # standard errors from the Gauss-Newton covariance sigma^2 (J^T J)^-1 (residual r = R / sqrt(N))
    N = r.size
    s2 = float(r @ r) * N / max(N - len(free), 1)     # variance of one torque residual [N m]^2
    try:
        cov = np.linalg.pinv(J.T @ J * N) * s2
        se = {f.name: float(np.sqrt(max(cov[j, j], 0))) for j, f in enumerate(free)}
    except np.linalg.LinAlgError:
        se = {}
    for f, w in zip(free, rng):
        if f.name in se and se[f.name] > 0.1 * w and f.name not in not_id:
            not_id[f.name] = (f"poorly determined: standard error {se[f.name]:.3g} is "
                              f"{100 * se[f.name] / w:.0f}% of its bound range")
    return at_bounds, not_id, se


def calibrate(model, trials, free=None, **options) -> CalibrationResult:
    """Calibrate ``model`` on ``trials`` (CalibrationTrial or paths); see :class:`Calibration`.

    Example
    -------
    >>> result = calibrate(model, ["S1_squat.csv.gz"], progress=True)    # doctest: +SKIP
    >>> result.scale                                                    # doctest: +SKIP
    """
    prepared = [t if isinstance(t, CalibrationTrial) else load_calibration_trial(t, model) for t in trials]
    return Calibration(model, prepared, free, **options).solve()

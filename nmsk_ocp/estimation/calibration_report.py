"""Calibration results and reporting: time series, RMSE tables, identifiability (docs/calibration.md).

:func:`trial_series` evaluates a trial through the model at a parameter
vector (target and model torques, activations, musculotendon forces,
energetics, joint power), :func:`torque_series` only its target and model
torques; :func:`rmse_table` and :func:`pooled_rmse` the
torque errors; :class:`CalibrationResult` is what a calibration returns;
:func:`identifiability` names parameters at their bounds or not determined
by the data; :class:`ProgressCallback` prints Ipopt's iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.base.object_result import ObjectResult
from nmsk_ocp.estimation.calibration_setup import CalibrationTrial
from nmsk_ocp.signals.statistics import effective_sample_size


def _muscle_inputs(model, trial: CalibrationTrial, p, a) -> dict:
    """The inputs of the model's muscle Functions on a trial at activations ``a`` (7, N):
    ``q``, ``qdot``, ``a`` and, for a compliant tendon, the fibre lengths ``LM``."""
    args = {"q": trial.q, "qdot": trial.qdot, "a": a}
    if model.compliant:
        from nmsk_ocp.model.series import compliant_fibre_series
        args["LM"] = compliant_fibre_series(model, trial.q, trial.qdot, a, trial.dt, p)
    return args


def target_torques(model, trial: CalibrationTrial, p=None) -> np.ndarray:
    """The joint torques (3, N) [N m] a calibration fits on a trial: the measured ones
    (``trial.target == "measured"``), else inverse dynamics at ``p`` (default ``p0``).

    Examples
    --------
    >>> target_torques(model, trial).shape                 # doctest: +SKIP
    (3, 2001)
    """
    if trial.target == "measured":
        return np.asarray(trial.measured_torque, float)
    p = model.p0 if p is None else np.asarray(p, float)
    return model.evaluate("inverse_dynamics", p=p, q=trial.q, qdot=trial.qdot, qddot=trial.qddot,
                          deck=trial.deck)["tau"]


def torque_series(model, trial: CalibrationTrial, p=None):
    """``(target, model)`` joint torques (3, N) [N m] of a trial at ``p`` (default ``p0``):
    only what the torque error needs (cheaper than :func:`trial_series`).

    Examples
    --------
    >>> target, tau = torque_series(model, trial)          # doctest: +SKIP
    >>> float(np.sqrt(np.mean((target - tau) ** 2)))       # doctest: +SKIP
    4.2
    """
    p = model.p0 if p is None else np.asarray(p, float)
    a = np.array(model.activation_series(trial.n, trial.dt)(trial.emg, p)[2])
    return _torques(model, trial, p, _muscle_inputs(model, trial, p, a))


def _torques(model, trial, p, args):
    """``(target, model)`` torques of a trial given its muscle inputs ``args``; for a tracking
    target, the model's torques along the kinematics it tracked, and those plus the residual
    torque it needed (:func:`nmsk_ocp.estimation.tracking.track_states`)."""
    if trial.target == "tracking":
        from nmsk_ocp.estimation.tracking import track_states
        est = track_states(model, trial, p, args["a"], sigma_r=trial.residual_sigma, fibre_lengths=args.get("LM"))
        return est.target, est.muscle_torque
    return target_torques(model, trial, p), model.evaluate("joint_torques", p=p, **args)["tau"]


def trial_series(model, trial: CalibrationTrial, p=None) -> dict:
    """Numeric time series of a trial at ``p`` (default ``p0``): target and model torques,
    activations, musculotendon forces and energetics. Arrays have samples as columns."""
    p = model.p0 if p is None else np.asarray(p, float)
    Ed, U, A = (np.array(v) for v in model.activation_series(trial.n, trial.dt)(trial.emg, p))
    args = _muscle_inputs(model, trial, p, A)
    mt = model.evaluate("musculotendon", p=p, **args)
    tau_target, tau_model = _torques(model, trial, p, args)
    ener = model.evaluate("energetics", p=p, **{**args, "u": U})
    joint_power = model.evaluate("joint_power", p=p, tau=tau_target, qdot=trial.qdot)["power"].ravel()
    return {"time": trial.time, "tau_target": tau_target, "tau_model": tau_model, "activation": A,
            "excitation": U, "FT": mt["FT"], "lM": mt["lM"], "VM": mt["VM"], "VMT": mt["VMT"],
            "energy_rate": ener["total"].ravel(),
            "Edot": ener["Edot"], "joint_power": joint_power}


def rmse_table(model, trials, p=None) -> dict:
    """Per trial and joint RMSE [N m] between target and model torques: ``{trial: {joint: value}}``."""
    out = {}
    for tr in trials:
        target, tau = torque_series(model, tr, p)
        r = np.sqrt(np.mean((target - tau) ** 2, axis=1))
        out[tr.name] = dict(zip(JOINTS, map(float, r)))
    return out


def fit_metrics(target, tau) -> dict:
    """Per joint fit of model torques ``tau`` to ``target`` (both (3, N) [N m]): ``rmse`` [N m],
    ``r2`` (1 - SS_res / SS_tot, SS_tot about the target's mean: 1 is a perfect fit, 0 no better
    than the target's mean, negative worse) and ``nrmse`` (RMSE over the target's range
    max - min, a fraction).

    Example
    -------
    >>> t = np.array([[0.0, 1.0, 2.0, 3.0]] * 3)
    >>> m = fit_metrics(t, t + 0.5)["knee"]
    >>> m["rmse"], round(m["r2"], 3), round(m["nrmse"], 3)
    (0.5, 0.8, 0.167)
    """
    target, tau = np.asarray(target, float), np.asarray(tau, float)
    out = {}
    for i, j in enumerate(JOINTS):
        err = target[i] - tau[i]
        ss_res = float(np.sum(err ** 2))
        ss_tot = float(np.sum((target[i] - target[i].mean()) ** 2))
        span = float(np.ptp(target[i]))
        out[j] = {"rmse": float(np.sqrt(np.mean(err ** 2))),
                  "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"),
                  "nrmse": float(np.sqrt(np.mean(err ** 2))) / span if span > 0 else float("nan")}
    return out


def fit_metrics_table(model, trials, p=None) -> dict:
    """:func:`fit_metrics` of each trial at ``p`` (default ``p0``): ``{trial: {joint: {rmse, r2, nrmse}}}``.

    Example
    -------
    >>> fit_metrics_table(model, [trial], result.p)["S1_squat"]["knee"]["r2"]    # doctest: +SKIP
    0.97
    """
    return {tr.name: fit_metrics(*torque_series(model, tr, p)) for tr in trials}


def pooled_rmse(model, trials, p=None) -> dict:
    """Per joint RMSE [N m] pooling every sample of ``trials``, and its norm: ``{joint: value, "norm": ..}``."""
    ss, n = np.zeros(3), 0
    for tr in trials:
        target, tau = torque_series(model, tr, p)
        ss += np.sum((target - tau) ** 2, axis=1)
        n += tr.n
    r = np.sqrt(ss / n)
    return {**dict(zip(JOINTS, map(float, r))), "norm": float(np.linalg.norm(r))}


#: The columns of the ``parameters`` table of a :class:`CalibrationResult`, in order.
PARAMETER_COLUMNS = ("name", "targets", "kind", "nominal", "calibrated", "lower", "upper", "at_bound",
                     "standard_error", "identifiable", "nominal_value", "calibrated_value", "unit", "prior_mean",
                     "prior_sd", "note")


def parameter_rows(document) -> list:
    """The ``parameters`` table of a calibration's summary: its ``free_parameters`` rows (a
    summary.json written without them gives what it holds: name, calibrated value, at_bound,
    standard error, identifiable and notes; the rest None)."""
    rows = document.get("free_parameters")
    if rows is None:
        at, flat, se = (document.get(k, {}) for k in ("at_bounds", "not_identifiable", "standard_error"))
        rows = [{"name": n, "calibrated": v, "at_bound": n in at, "standard_error": se.get(n),
                 "identifiable": n not in flat, "note": "; ".join(x for x in (at.get(n), flat.get(n)) if x)}
                for n, v in document.get("parameters", {}).items()]
    return [{c: row.get(c) for c in PARAMETER_COLUMNS} for row in rows]


def rmse_rows(document) -> list:
    """The ``rmse`` table: per trial and joint, the nominal and calibrated torque RMSE [N m]."""
    roles = [(t, "training") for t in document.get("training", [])] + \
        [(t, "validation") for t in document.get("validation", [])]
    return [{"trial": t, "role": role, "joint": j, "rmse_nominal_Nm": document["rmse_nominal"][t][j],
             "rmse_calibrated_Nm": document["rmse"][t][j]} for t, role in roles for j in JOINTS]


@dataclass
class CalibrationResult(ObjectResult):
    """The outcome of a calibration: a plain object that can be saved and reopened.

    ``x`` decision values by name; ``free`` the free parameters (:class:`FreeParameter`);
    ``p`` the full calibrated parameter vector; ``rmse_before`` / ``rmse_after``
    per training trial and joint [N m]; ``status`` Ipopt's return status;
    ``success``; ``iterations``; ``wall_time`` [s]; ``at_bounds`` and
    ``not_identifiable`` (name -> reason); ``standard_error`` (name -> standard error, in the
    variable's unit); ``history`` (per-iteration cost and per-joint RMSE); ``emg_rate_hz`` the
    training trials' EMG rate [Hz] the calibrated model YAML records (None: not one rate).

    The result protocol (:mod:`nmsk_ocp.base.result`): ``summary`` is the ``summary.json``
    of the job (:func:`~nmsk_ocp.estimation.calibration_job.run_calibration`), or the result's
    own figures; tables ``parameters`` (one row per free parameter: :data:`PARAMETER_COLUMNS`)
    and ``rmse``; :meth:`save` writes ``summary.json`` and ``model_calibrated.yaml``, and
    :meth:`load` reads them back (a loaded result has no ``model`` or ``p``: its calibrated
    model is rebuilt from the YAML).

    Example
    -------
    >>> res = CalibrationResult.load("results/calibrate_demo")            # doctest: +SKIP
    >>> [(r["name"], r["calibrated"], r["at_bound"]) for r in res.table("parameters")][:1]  # doctest: +SKIP
    [('GLU.Fiso', 1.02, False)]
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
    emg_rate_hz: float | None = None
    #: the calibrated parameters of a loaded result (read from ``model_calibrated.yaml``)
    loaded_parameters: object = field(default=None, repr=False)

    FILENAME = "summary.json"
    TABLES = {"parameters": parameter_rows, "rmse": rmse_rows}

    @property
    def scale(self) -> dict:
        """Fiso scale per muscle (calibrated value / nominal value of the model)."""
        if self.model is None:
            return dict(self.document["scale"])
        v = self.model.values(self.p)
        return {m: v[f"{m}.Fiso"] / self.model.p0[self.model.index[f"{m}.Fiso"]] for m in MUSCLES}

    @property
    def fiso(self) -> dict:
        """Calibrated Fiso per muscle [N] (one leg)."""
        if self.model is None:
            return dict(self.document["fiso"])
        v = self.model.values(self.p)
        return {m: v[f"{m}.Fiso"] for m in MUSCLES}

    def parameters_table(self) -> list:
        """One row per free parameter (:data:`PARAMETER_COLUMNS`): its name and targets; ``kind``
        (``scale``: a factor on the targets' nominal values, ``value``: their value); the decision
        variable's ``nominal`` (1 for a scale), ``calibrated`` value, bounds ``lower``/``upper``;
        ``at_bound`` (within 1e-3 of the range of a bound); ``standard_error`` (None when the
        Jacobian gave none); ``identifiable``; the targets' mean ``nominal_value`` and
        ``calibrated_value`` in their own ``unit`` (the decision variable is in it too, unless a
        scale); the Gaussian prior; the notes."""
        if self.model is None:
            return parameter_rows(self.document)
        cal = self.model.values(self.p)
        rows = []
        for f in self.free:
            nominal_value = float(np.mean([self.model.p0[self.model.index[t]] for t in f.targets]))
            note = "; ".join(x for x in (self.at_bounds.get(f.name), self.not_identifiable.get(f.name)) if x)
            rows.append({"name": f.name, "targets": list(f.targets), "kind": "scale" if f.scale else "value",
                         "nominal": 1.0 if f.scale else nominal_value, "calibrated": float(self.x[f.name]),
                         "lower": float(f.lower), "upper": float(f.upper), "at_bound": f.name in self.at_bounds,
                         "standard_error": self.standard_error.get(f.name),
                         "identifiable": f.name not in self.not_identifiable, "nominal_value": nominal_value,
                         "calibrated_value": float(np.mean([cal[t] for t in f.targets])),
                         "unit": getattr(self.model.specs.get(f.targets[0]), "unit", None),
                         "prior_mean": None if f.prior is None else float(f.prior[0]),
                         "prior_sd": None if f.prior is None else float(f.prior[1]), "note": note})
        return rows

    def to_document(self) -> dict:
        """The figures of the result alone (the job's ``summary.json`` adds the validation
        trials, the subject and the files; see :func:`~nmsk_ocp.estimation.calibration_job.write_outputs`)."""
        nominal = {m: float(self.model.p0[self.model.index[f"{m}.Fiso"]]) for m in MUSCLES}
        return {"status": self.status, "success": bool(self.success), "iterations": int(self.iterations),
                "solve_time_s": float(self.wall_time), "cost": float(self.cost),
                "scale": {m: float(v) for m, v in self.scale.items()},
                "fiso": {m: float(v) for m, v in self.fiso.items()}, "fiso_nominal": nominal,
                "parameters": dict(self.x), "rmse": dict(self.rmse_after), "rmse_nominal": dict(self.rmse_before),
                "training": list(self.rmse_after), "validation": [],
                "at_bounds": dict(self.at_bounds), "not_identifiable": dict(self.not_identifiable),
                "standard_error": dict(self.standard_error),
                "effects": [e.name for e in self.model.effects] if self.model is not None else [],
                "history": list(self.history), "free_parameters": self.parameters_table()}

    def summary_text(self, figures) -> str:
        return format_summary(figures)

    def calibrated_parameters(self):
        """The calibrated :class:`~nmsk_ocp.model.parameters.ModelParameters` (effects included)."""
        if self.model is None:
            return self.loaded_parameters
        P = self.model.to_parameters(self.p)
        P.name = f"{self.model.parameters.name}-calibrated"
        return P

    def calibrated_model(self):
        """A model built from the calibrated parameters (same structure and effects: the
        parameters carry the muscle model, fibre velocity and activation smoothing)."""
        from nmsk_ocp.model.assembly import build_model
        return build_model(self.calibrated_parameters())

    def save_model(self, path) -> str:
        """Write the calibrated model YAML (``model_calibrated.yaml``): the calibrated parameters,
        effects and structure, with ``structure.emg_rate_hz`` when :attr:`emg_rate_hz` is known.
        Returns the path."""
        P = self.calibrated_parameters()
        if self.emg_rate_hz is not None:
            P.structure["emg_rate_hz"] = float(self.emg_rate_hz)
        P.save(path)
        return path

    def save(self, folder) -> str:
        """Write ``summary.json`` and ``model_calibrated.yaml`` in ``folder``; returns the summary's path."""
        import os
        path = super().save(folder)
        self.save_model(os.path.join(folder, "model_calibrated.yaml"))
        return path

    @classmethod
    def from_document(cls, document, folder):
        import os

        from nmsk_ocp.estimation.calibration_setup import FreeParameter
        from nmsk_ocp.model.parameters import load_parameters
        free = [FreeParameter(r["name"], tuple(r["targets"]), r["kind"] == "scale", r["lower"], r["upper"],
                              prior=None if r.get("prior_mean") is None else (r["prior_mean"], r["prior_sd"]))
                for r in document.get("free_parameters", [])]
        training = document.get("training", [])
        model_path = os.path.join(folder, "model_calibrated.yaml")
        P = load_parameters(model_path) if os.path.exists(model_path) else None
        rate = (P.structure.get("emg_rate_hz") if P is not None else None)
        return cls(None, free, dict(document.get("parameters", {})), None, document["status"],
                   bool(document["success"]), document["iterations"], document["solve_time_s"], document["cost"],
                   {t: document["rmse_nominal"][t] for t in training}, {t: document["rmse"][t] for t in training},
                   document.get("at_bounds", {}), document.get("not_identifiable", {}),
                   document.get("standard_error", {}), document.get("history", []), rate, P)


def format_summary(s) -> str:
    """The terminal summary: Table 4.1 and 4.2 in brief, and what the data cannot determine."""
    lines = [f"status: {s['status']} ({s['iterations']} iterations, {s['solve_time_s']:.2f} s)",
             "Table 4.1  muscle   Fiso nominal [N]   scale   Fiso calibrated [N]"]
    for m in MUSCLES:
        lines.append(f"           {m:6s} {s['fiso_nominal'][m]:12.0f} {s['scale'][m]:11.3f} {s['fiso'][m]:14.0f}")
    lines.append("Table 4.2  trial                  role        RMSE ankle/knee/hip [N m]  nominal -> calibrated")
    for t in s["training"] + s["validation"]:
        role = "training" if t in s["training"] else "validation"
        a, b = s["rmse_nominal"][t], s["rmse"][t]
        lines.append(f"           {t:22s} {role:10s}  " + "  ".join(f"{a[j]:6.1f}->{b[j]:6.1f}" for j in JOINTS))
    others = [r for r in s.get("free_parameters", []) if not (r["kind"] == "scale" and r["targets"] == [r["name"]]
                                                             and r["name"].endswith(".Fiso"))]
    if others:
        lines.append("free parameters  name                     nominal  calibrated  bounds            std. error")
        for r in others:
            se = "-" if r["standard_error"] is None else f"{r['standard_error']:.3g}"
            lines.append(f"           {r['name']:28s} {r['nominal']:9.4g} {r['calibrated']:11.4g}  "
                         f"[{r['lower']:g}, {r['upper']:g}]{' (at bound)' if r['at_bound'] else '':11s} {se}")
    for k, v in s["at_bounds"].items():
        lines.append(f"note: {k} is {v}")
    for k, v in s["not_identifiable"].items():
        lines.append(f"note: the data do not determine {k}: {v}")
    for k, v in s.get("priors", {}).items():
        lines.append(f"prior: {k} ~ N({v['mean']:g}, {v['sd']:g}^2) -> posterior {v['posterior']:.3f} "
                     f"+- {v['posterior_standard_error']:.3f}")
    if s.get("cutoff_hz"):
        lines.append("kinematics cut-off [Hz]: " + ", ".join(f"{t} {c:g}" for t, c in s["cutoff_hz"].items()))
    return "\n".join(lines)


class ProgressCallback(ca.Callback):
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


#: A scale is called determined when two standard errors are within this fraction of its value.
DETERMINED_WITHIN = 0.05


def independent_samples(r, trials) -> float:
    """The independent samples in a calibration's scaled residual ``r`` = vec(R) / sqrt(N)
    (R: 3 joints x the trials' samples, trial after trial), per joint and trial."""
    R = np.asarray(r, float).reshape((3, -1), order="F")
    edges = np.cumsum([0] + [t.n for t in trials])
    blocks = [R[:, a:b] for a, b in zip(edges[:-1], edges[1:])] if edges[-1] == R.shape[1] else [R]
    return effective_sample_size(blocks)


def identifiability(free, x, J, r, trials, model):
    """Parameters at their bounds, parameters the data do not constrain, standard errors.

    ``J`` is the Jacobian of the scaled residual (cost = 0.5 |r|^2). A parameter is
    not identifiable when, with each variable measured in units of its bound range,
    its Jacobian column carries less than 1e-3 of the largest column's squared norm,
    or it dominates (|component| > 0.5) an eigenvector of J^T J whose eigenvalue is
    below 1e-6 of the largest (a flat direction), or when its standard error (from
    the Gauss-Newton covariance, counted over the residual's independent samples, and
    including any Gaussian prior) exceeds 10% of its bound range, or, for a scale, when
    two standard errors exceed :data:`DETERMINED_WITHIN` (5%) of its value. Muscles whose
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
    # standard errors from the Gauss-Newton covariance sigma^2 (J^T J)^-1 (residual r = R / sqrt(N)),
    # inflated by the residual's own autocorrelation: filtered torque residuals hold far fewer
    # independent samples than samples (nmsk_ocp.signals.statistics, shared with the diagnosis criterion)
    N = r.size
    s2 = float(r @ r) * N / max(N - len(free), 1)     # variance of one torque residual [N m]^2
    inflation = N / max(independent_samples(r, trials), 1.0)
    # the posterior precision: the data's, plus each Gaussian prior's 1 / sd^2
    prior_precision = np.diag([0.0 if f.prior is None else 1.0 / f.prior[1] ** 2 for f in free])
    try:
        cov = np.linalg.pinv(J.T @ J * N / (s2 * inflation) + prior_precision)
        se = {f.name: float(np.sqrt(max(cov[j, j], 0))) for j, f in enumerate(free)}
    except np.linalg.LinAlgError:
        se = {}
    for f, w, v in zip(free, rng, x):
        if f.name not in se or f.name in not_id:
            continue
        if se[f.name] > 0.1 * w:
            not_id[f.name] = (f"poorly determined: standard error {se[f.name]:.3g} is "
                              f"{100 * se[f.name] / w:.0f}% of its bound range")
        elif f.scale and 2 * se[f.name] > DETERMINED_WITHIN * abs(v):
            not_id[f.name] = (f"poorly determined: the data pin it to +-{200 * se[f.name] / abs(v):.0f}% "
                              f"(2 standard errors), not to {100 * DETERMINED_WITHIN:.0f}%")
    return at_bounds, not_id, se

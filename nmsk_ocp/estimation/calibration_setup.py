"""Calibration problem setup: training trials, free parameters and torque residuals (docs/calibration.md).

A :class:`CalibrationTrial` is a trial prepared for fitting (kinematics by
the spline pipeline of docs/model.md section 7, the target torques);
:func:`free_parameters` turns the ``calibrate`` config section into decision
variables; :func:`trial_residual` writes one trial's torque residual and its
exact Jacobian as CasADi expressions of the free parameters. Used by
:class:`nmsk_ocp.estimation.calibration.Calibration`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.config.keys import check_keys

# ----------------------------------------------------------------------------- trials


@dataclass
class CalibrationTrial:
    """A trial prepared for fitting: kinematics (SI), envelopes and the target torques.

    ``target`` is ``"inverse_dynamics"`` (computed from the kinematics by the
    model, so segment parameters can be calibrated too) or ``"measured"``
    (the trial's torque columns); a held-out trial of the diagnosis may be
    ``"tracking"`` (:mod:`nmsk_ocp.estimation.tracking`: the model tracks the raw
    angles with a residual torque of scale ``residual_sigma`` [N m]), which is
    compared with, never fitted.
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
    #: the joint angles as measured, before the low-pass [rad] (None when a joint's derivatives were
    #: given, so nothing was filtered), and the kinematics cut-off used [Hz]: what Winter's residual
    #: analysis and the noise floor of the diagnosis read
    raw_q: np.ndarray | None = None
    cutoff_hz: float | None = None
    #: with ``target == "tracking"``: the residual torque [N m] the model is expected to leave
    residual_sigma: float = 3.0
    #: per joint, the share of the filtered motion outside the geometry's fitted range
    #: (:func:`nmsk_ocp.physics.geometry.range_report`; None when not measured)
    geometry_range: dict | None = None

    @property
    def n(self):
        return self.time.size

    def to_trajectory(self):
        """The prepared trial as a :class:`~nmsk_ocp.trials.trajectory.Trajectory`: the kinematics
        ``knee`` [rad], ``knee_vel`` [rad/s], ``knee_acc`` [rad/s^2] (...), the nine deck columns,
        ``emg_<M>``, ``joint_torque_<joint>`` (the measured torques, when given) and
        ``metabolic_power`` [W] (when given); the names and units of every trajectory.

        Example
        -------
        >>> prepare_trial(load_trial("S1_pitch.csv.gz")).to_trajectory()["knee_acc"]   # doctest: +SKIP
        """
        from nmsk_ocp.trials.trajectory import Trajectory
        cols = {}
        for rows, pattern in ((self.q, "{}"), (self.qdot, "{}_vel"), (self.qddot, "{}_acc")):
            cols.update({pattern.format(j): rows[i] for i, j in enumerate(JOINTS)})
        cols.update({f"emg_{m}": self.emg[i] for i, m in enumerate(MUSCLES)})
        if self.measured_torque is not None:
            cols.update({f"joint_torque_{j}": self.measured_torque[i] for i, j in enumerate(JOINTS)})
        if self.metabolic_power is not None:
            cols["metabolic_power"] = self.metabolic_power
        return Trajectory(self.time, cols, deck=self.deck, name=self.name)


def prepare_trial(trial, model=None, cutoff_hz: float = 6.0, target: str | None = None) -> CalibrationTrial:
    """Kinematics by the spline pipeline (docs/model.md section 7) and the fitting target of a Trial.

    ``target`` defaults to the measured torques when the trial has them,
    else inverse dynamics. Filtered angles outside the geometry's fitted range are
    kept (the muscle paths are extended there) and reported in ``geometry_range``
    (:func:`nmsk_ocp.physics.geometry.range_report`); more than
    ``EXTENSION_TRUSTED_DEG`` beyond it they are an error naming the joint and the sample.
    """
    from nmsk_ocp.physics.geometry import EXTENSION_TRUSTED_DEG, out_of_range, range_report
    from nmsk_ocp.signals.processing import kinematics
    kin = kinematics(trial, cutoff_hz=cutoff_hz)
    bad = out_of_range(np.degrees(kin.q), margin_deg=EXTENSION_TRUSTED_DEG)
    if bad:
        raise DataError(f"{trial.source or trial.name}: after filtering, " + "; ".join(bad)
                        + f". The muscle paths are trusted only {EXTENSION_TRUSTED_DEG:g} deg past the geometry's "
                        "range (docs/model.md section 5)")
    if target is None:
        target = "measured" if trial.torque is not None else "inverse_dynamics"
    if target == "measured" and trial.torque is None:
        raise DataError(f"{trial.source or trial.name}: target 'measured' but the trial has no torque_* columns")
    if target not in ("measured", "inverse_dynamics"):
        raise DataError(f"target must be 'measured' or 'inverse_dynamics', got {target!r}")
    filtered = all(kin.sources[j] == "filtered+spline" for j in JOINTS)
    return CalibrationTrial(trial.name, kin.time, trial.dt, kin.q, kin.qdot, kin.qddot, kin.deck,
                            np.asarray(trial.emg, float), trial.torque, trial.metabolic_power, target,
                            trial.source, np.radians(np.asarray(trial.angles_deg, float)) if filtered else None,
                            float(cutoff_hz), geometry_range=range_report(np.degrees(kin.q)))


def load_calibration_trial(path, model=None, cutoff_hz: float = 6.0, target=None) -> CalibrationTrial:
    """:func:`prepare_trial` of :func:`nmsk_ocp.trials.trial.load_trial` (``.csv`` or ``.csv.gz``)."""
    from nmsk_ocp.trials.trial import load_trial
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
    #: a Gaussian prior ``(mean, sd)`` on the decision variable (scale or value), or None
    prior: tuple | None = None


FREE_KEYS = ("parameter", "muscles", "per_muscle", "scale", "bounds", "initial", "prior")


def _prior(prior, where):
    """``{mean, sd}`` -> ``(mean, sd)``, checked (sd > 0)."""
    if prior is None:
        return None
    check_keys(prior, ("mean", "sd"), f"{where}: prior")
    try:
        mean, sd = float(prior["mean"]), float(prior["sd"])
    except (KeyError, TypeError, ValueError):
        raise DataError(f"{where}: prior needs numbers 'mean' and 'sd' (e.g. {{mean: 1.0, sd: 0.2}}), "
                        f"got {prior!r}") from None
    if not sd > 0 or not np.isfinite(mean):
        raise DataError(f"{where}: prior sd must be positive and mean finite, got {prior!r}")
    return (mean, sd)


def free_parameters(model, spec=None, effects_free: bool = True) -> list[FreeParameter]:
    """The decision variables from a config list (the ``calibrate`` section).

    Each entry: ``parameter`` (a per-muscle key such as ``Fiso``, ``L0``,
    ``Ls``, ``delay``, ``G``; or a flat name such as ``activation.tau_act`` or
    ``joint_damping.knee``), ``muscles`` (``all`` or a list), ``per_muscle``
    (default true), ``scale`` (default true for ``Fiso``, ``L0``, ``Ls``, false
    otherwise), ``bounds`` ([lower, upper] of the scale or value), ``initial``,
    ``prior`` (``{mean, sd}``: a Gaussian prior on the scale or value, added to the
    least squares as a penalty; the fit is then the posterior mode, MAP).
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
            from nmsk_ocp.config.keys import nearest_hint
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
            out.append(FreeParameter(name, targets, scale, lo, hi, e.get("initial"), _prior(e.get("prior"), where)))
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


def parameter_map(model, free):
    """``p(x) = base + A x`` (linear): A's column j puts x_j (or x_j * nominal) into its targets."""
    base = model.p0.copy()
    A = np.zeros((model.p0.size, len(free)))
    for j, f in enumerate(free):
        for t in f.targets:
            i = model.index[t]
            A[i, j] = model.p0[i] if f.scale else 1.0
            base[i] = 0.0
    return base, A


def initial_values(model, free):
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
    def build():
        f = model.function(name)
        x = ca.SX.sym("x", A.shape[1])
        ins = f.sx_in()[:-1]
        out = f.call(ins + [ca.DM(base) + ca.mtimes(ca.DM(A), x)])
        return ca.Function(f"{name}_specialized", ins + [x], out, f.name_in()[:-1] + ["x"], f.name_out())
    return model.cached(("specialized", name, base.tobytes(), A.tobytes()), build)


#: A trial at least this long has its per-sample residual compiled (in the background) for later runs.
COMPILE_PAYS_FROM_SAMPLES = 3000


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
    if trial.target == "tracking":
        raise DataError(f"trial {trial.name}: a tracking target is a held-out comparison (nmsk diagnose "
                        f"held_out.target), not a fitting target; calibrate on inverse dynamics or measured "
                        f"torques")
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
        from nmsk_ocp.model.series import check_fibre_series, fibre_series_function
        from nmsk_ocp.model.tendon_functions import EQUILIBRIUM_TOL
        guess = model.function("fibre_length_guess")(trial.q[:, 0], model.p0)
        LM0, r0 = model.function("compliant_equilibrium")(ca.DM(trial.q[:, 0]), act[:, 0], guess, p)
        lm, res = fibre_series_function(model, n, trial.dt)(LM0, ca.DM(trial.q), act, p)
        # both rootfinders checked at the start point (once: with the fibre lengths when they are constant)
        lm_r = ca.Function("fibres", [x], [lm, r0, res])(x0)
        check_fibre_series(np.array(lm_r[2]), trial.dt, float(trial.time[0]), f"trial {trial.name}: fibre lengths")
        check_fibre_series(np.array(lm_r[1]), trial.dt, float(trial.time[0]),
                           f"trial {trial.name}: initial static equilibrium", tol=EQUILIBRIUM_TOL)
        lm = lm if ca.depends_on(lm, x) else ca.DM(lm_r[0])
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

        def build():
            q, qd, qdd, dk, a, lms, tgt = (ca.SX.sym(k, d) for k, d in (
                ("q", 3), ("qd", 3), ("qdd", 3), ("deck", 9), ("a", 7), ("LM", 7), ("target", 3)))
            xs = ca.SX.sym("x", A.shape[1])
            tau_m = jt(*([q, qd, a] + ([lms] if model.compliant else []) + [xs]))
            tau_t = idf(q, qd, qdd, dk, xs) if target_mode == "inverse_dynamics" else tgt
            r = tau_t - tau_m
            return ca.Function("sample_residual", [q, qd, qdd, dk, a, lms, tgt, xs], [r, ca.jacobian(r, xs).T])
        f = model.cached(key, build)
        if fast_core:
            # the fast core: the per-sample residual and Jacobian as compiled C, independent of the
            # trial data, so one cached library serves every trial of this model
            from nmsk_ocp.codegen import compiled
            # compile only where it pays: a short trial solves on the virtual machine in well under a
            # second, less than the compiler takes; a long one has its residual compiled in the
            # background for the next run (NMSK_COMPILE=wait compiles first, whatever the length)
            f = model.cached(key + ("compiled",), lambda: compiled(f, {"flags": ("-O1",), "derivatives": 1},
                                                                   background=True,
                                                                   spawn=n >= COMPILE_PAYS_FROM_SAMPLES))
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

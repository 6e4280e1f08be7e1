"""Synthetic trials that are physically consistent with a (truth) model: ``nmsk synth``.

For each trial: joint-angle trajectories (body-weight squats, or a semi-squat
swaying under the deck's motion) -> inverse-dynamics torques of the truth
model -> muscle redundancy solved by static optimization (minimum sum of
squared activations with a co-contraction floor; exact because the rigid-
tendon joint torque is affine in the activations) -> the EMG-to-activation
chain inverted (Lloyd's nonlinearity, activation dynamics if present, twitch
filter, delay) -> envelopes -> noise. With a compliant tendon the generator
stays kinematics-consistent by inverse muscle dynamics: the redundancy
solution's tendon forces give the tendon strain, the fibre length follows
from the pennation geometry, its velocity by differentiation, and the
activation from the force equation. Every inverse is the model's own
(``activation_series_inverse``, ``compliant_fibre_length``,
``compliant_activation``: closed forms or checked rootfinders built from the
expressions of :mod:`nmsk_ocp.physics.activation` and :mod:`nmsk_ocp.physics.contraction`),
so the data follow the equations the fitted model evaluates.

The truth model may carry **truth-side effects** (model extensions present in
the data, maybe not in the model that will be fitted). Everything put in is
recorded in ``<trial>.truth.json`` beside the CSV (and the truth model as
YAML), so tests can hide an effect in data and check what a fit finds.

Example
-------
>>> from nmsk_ocp.synth import TrialSpec, generate_trial
>>> import nmsk_ocp as nm
>>> truth = nm.build_model("consistent", height=1.75, mass=75.0)
>>> trial, record = generate_trial(truth, TrialSpec("squat", "squat", duration=4.0), seed=1)
>>> trial.emg.shape
(7, 401)
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict

import casadi as ca
import numpy as np
from scipy.interpolate import make_interp_spline

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import DECK_LAYOUT, Layout
from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES
from nmsk_ocp.physics import activation as act
from nmsk_ocp.physics import contraction as con
from nmsk_ocp.signals.processing import butter_lowpass, spline_derivatives
from nmsk_ocp.synth.specs import NoiseSpec, TrialSpec, angle_drift, measured_envelopes
from nmsk_ocp.synth.truths import (
    MODERATE_NOISE,
    MODERATE_RANGES,
    NOISE_LEVELS,
    PARAMETER_RANGES,
    hidden_effect_truth,
    hidden_truth,
    subject_from,
    truth_model,
)

#: the generator's public names, whichever of its modules defines them
__all__ = ["TrialSpec", "NoiseSpec", "generate_trial", "static_optimization", "invert_activation_chain",
           "synthesize", "truth_model", "hidden_effect_truth", "hidden_truth", "MODERATE_NOISE", "MODERATE_RANGES",
           "NOISE_LEVELS", "PARAMETER_RANGES", "SYNTH_KEYS", "SUBJECT_KEYS", "TRIAL_KEYS", "NOISE_KEYS", "PAD",
           "SMOOTHNESS", "INVERSE_TOL", "SQUAT_COM_FORWARD", "subject_from"]

#: Seconds generated before and after each trial and cropped, so the filters'
#: start-up and the delay's look-ahead leave no trace in the data.
PAD = 1.0






#: Forward distance [m] of the centre of mass from the ankle in the generated squats (over the mid-foot).
SQUAT_COM_FORWARD = 0.06


def _squat(t, spec, rng, model, p):
    """Body-weight squats: knee from -5 deg to the depth and back every period (smooth, zero
    velocity at the top), the ankle following (0.4 deg per deg of knee flexion), and the hip
    angle solved so that the model's centre of mass stays 6 cm in front of the ankle (over the
    mid-foot) on a still deck: Newton on the ``centre_of_mass`` Function, its residual checked."""
    T = spec.period * rng.uniform(0.92, 1.08)
    depth = spec.depth_deg * rng.uniform(0.92, 1.0)
    s = 0.5 * (1 - np.cos(2 * np.pi * t / T))
    knee = -5.0 + (depth + 5.0) * s
    ankle = 2.0 + 0.4 * (-knee - 5.0)
    hip, ok = _hip_for_com(model, p, np.radians(ankle), np.radians(knee), SQUAT_COM_FORWARD)
    if not ok:
        raise DataError(f"trial '{spec.name}': no trunk angle keeps the centre of mass over the feet "
                        f"at knee {depth:.0f} deg; use a shallower depth_deg")
    return np.vstack([ankle, knee, np.degrees(hip)])


def _hip_for_com(model, p, ankle, knee, x_com, tol=1e-10):
    """Hip angles [rad] putting the centre of mass ``x_com`` [m] in front of the ankle (still deck).

    Per sample, Newton's method on ``centre_of_mass(q)_x - x_com`` from the
    trunk upright; returns the angles and whether every residual is below
    ``tol`` [m] with the trunk within a right angle of the vertical.
    """
    P = Layout.sized("hip_for_com", ankle=1, knee=1, x_com=1, p=model.p.numel())

    def build():
        hip, prm = ca.SX.sym("hip"), ca.SX.sym("prm", P.size)
        q = ca.vertcat(prm[P.ankle], prm[P.knee], hip)
        com = model.function("centre_of_mass")(q, ca.DM.zeros(DECK_LAYOUT.size), prm[P.p])
        return con.newton_inverse("hip_for_com", com[0] - prm[P.x_com], hip, prm)
    solver = model.cached(("hip_for_com",), build)
    n = ankle.size
    parts = {"ankle": ankle[None, :], "knee": knee[None, :], "x_com": np.full((1, n), x_com),
             "p": np.repeat(np.asarray(p, float)[:, None], n, axis=1)}
    prm = np.vstack([parts[g] for g in P.group_names])
    upright = -(ankle + knee)                  # trunk vertical: hip = -(shank + thigh angle)
    hip, res = (np.array(v).ravel() for v in solver.map(n)(upright[None, :], prm))
    trunk = hip + ankle + knee
    return hip, bool(np.all(np.abs(res) <= tol) and np.all(np.abs(trunk) < np.pi / 2))


def _sway(t, spec, deck, rng, rate):
    base = np.asarray(spec.posture_deg, float).reshape(3, 1) * np.ones((1, t.size))
    # responses to the deck: lean with surge acceleration, follow pitch, flex with heave
    xa = butter_lowpass(deck[6], rate, 2.0)
    ya = butter_lowpass(deck[7], rate, 2.0)
    lag = int(round(0.08 * rate))
    shift = (lambda x: np.concatenate([np.full(lag, x[0]), x[:-lag]])) if lag else (lambda x: x)
    g = spec.sway_gain
    dq = np.vstack([g * shift(xa) - 0.8 * np.degrees(deck[2]),
                    -0.8 * g * shift(xa) - 0.6 * g * shift(ya),
                    0.5 * g * shift(xa) + 0.3 * g * shift(ya)])
    # slow postural wander: a few random sines between 0.05 and 0.5 Hz
    for j in range(3):
        for _ in range(4):
            f = rng.uniform(0.05, 0.5)
            dq[j] += rng.uniform(0.2, 0.6) * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    return base + dq


def static_optimization(model, q, qdot, floor=0.02, p=None, weights=None, smoothness=0.0, max_decay=None):
    """Muscle activations (7, N) reproducing joint torques, by static optimization.

    Solves, over all samples at once, ``min sum_k sum_i w_i a_ik^2 +
    smoothness sum_k |a_k - a_(k-1)|^2`` subject to ``joint_torques(q, qdot,
    a) = tau_target`` and ``floor <= a <= 1`` (the smoothness term keeps the
    activations free of corners the EMG chain cannot produce). ``max_decay``
    (0..1) adds ``a_k >= max_decay a_(k-1)``: activations fall no faster than
    activation dynamics allow, so inverting them needs no negative excitation. The
    torque is affine in ``a`` for a rigid tendon (``B a + c``, both from
    CasADi), so this is a convex QP; a heavily penalized slack keeps it
    feasible where the muscles cannot make the torque, and is reported.

    Returns a function of the target torques ``tau`` (3, N) giving
    ``(a, slack)`` (slack [N m] (3, N): torque the muscles could not make).
    """
    p = model.p0 if p is None else p
    if model.compliant:
        raise DataError("static_optimization needs a rigid-tendon model (use the rigid twin)")
    n = q.shape[1]
    f = model.function("joint_torques")
    qs, qds, a = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("a", 7)
    tau = f(qs, qds, a, p)
    Bf = ca.Function("B", [qs, qds], [ca.jacobian(tau, a), ca.substitute(tau, a, ca.DM.zeros(7))])
    B, c = (np.array(v) for v in Bf.map(n)(q, qdot))
    B = B.reshape(3, n, 7).transpose(1, 0, 2)          # (N, 3, 7)
    w = np.ones(7) if weights is None else np.asarray(weights, float)

    L = Layout.sized("static_optimization", a=7, slack=3)        # one sample's variables

    def solve(tau_target):
        r = np.asarray(tau_target, float) - c                # (3, N)
        x = ca.SX.sym("x", L.size)
        Bk, rk = ca.SX.sym("B", 3, 7), ca.SX.sym("r", 3)
        # slack penalty 1e4 per (N m)^2: torques the muscles can make are matched to ~1e-5 N m
        obj = ca.Function("o", [x], [ca.sum1(ca.DM(w) * x[L.a] ** 2) + 1e4 * ca.sumsqr(x[L.slack])])
        con = ca.Function("g", [x, Bk, rk], [ca.mtimes(Bk, x[L.a]) + x[L.slack] - rk])
        X = ca.MX.sym("X", L.size, n)
        Bp = ca.MX.sym("Bp", 3, 7 * n)
        Rp = ca.MX.sym("Rp", 3, n)
        J = ca.sum2(obj.map(n)(X))
        if smoothness > 0:
            J += smoothness * ca.sumsqr(X[L.a, 1:] - X[L.a, :-1])
        G = ca.vec(con.map(n)(X, Bp, Rp))
        n_eq = G.numel()
        if max_decay is not None:
            G = ca.vertcat(G, ca.vec(X[L.a, 1:] - max_decay * X[L.a, :-1]))
        nlp = {"x": ca.vec(X), "p": ca.vertcat(ca.vec(Bp), ca.vec(Rp)), "f": J, "g": G}
        solver = ca.nlpsol("so", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                                                 "ipopt.tol": 1e-10, "ipopt.max_iter": 200})
        lbx = np.tile(np.r_[np.full(7, floor), np.full(3, -np.inf)], n)
        ubx = np.tile(np.r_[np.ones(7), np.full(3, np.inf)], n)
        pval = np.concatenate([B.transpose(1, 0, 2).reshape(3, 7 * n).ravel(order="F"), r.ravel(order="F")])
        x0 = np.tile(np.r_[np.full(7, max(floor, 0.05)), np.zeros(3)], n)
        ubg = np.concatenate([np.zeros(n_eq), np.full(G.numel() - n_eq, np.inf)])
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=ubg, p=pval)
        st = solver.stats()
        if not st["success"]:
            raise DataError(f"static optimization failed: {st['return_status']}")
        Xs = np.array(sol["x"]).reshape(n, L.size).T
        return Xs[L.a], Xs[L.slack]

    return solve


def invert_activation_chain(model, A, dt, p=None):
    """Envelopes (7, N) that the model's EMG-to-activation chain turns into ``A``.

    Inverts, in order, Lloyd's nonlinearity, the activation dynamics' exact
    step (if the model has them) and the twitch filter (2.2), by the model's
    ``activation_series_inverse``, and the delay (advanced by spline
    interpolation). The last ``delay`` of the output repeats the last value
    (the caller pads its trials).
    """
    p = model.p0 if p is None else np.asarray(p, float)
    vals = model.effective_values(p)
    n = A.shape[1]
    E = np.empty_like(A)
    t = np.arange(n) * dt
    Ed = np.array(model.activation_series_inverse(n, dt)(np.clip(A, 0.0, 1.0), p)[0])
    for i, m in enumerate(MUSCLES):
        d = vals[f"{m}.delay"]
        ed = Ed[i]
        spline = make_interp_spline(t, ed, k=3)
        E[i] = np.where(t + d <= t[-1], spline(np.minimum(t + d, t[-1])), ed[-1])
    return E


#: Largest mismatch (per Vmax, or per Fiso) of the forward model at the activations the compliant
#: inverse finds, below which a sample counts as inverted exactly.
INVERSE_TOL = 1e-8


def _compliant_activation(truth, q, qdot, FT, dt, p):
    """Activations of a compliant-tendon model producing tendon forces ``FT`` along ``q(t)``.

    The model's inverses: fibre lengths from the tendon forces
    (``compliant_fibre_length``), their velocities by differentiating the
    fibre-length splines, activations from both (``compliant_activation``).
    Returns ``(A, LM, flags)``; ``flags`` counts the samples (per muscle)
    where the fibre length had to be floored at its height or the forward
    model misses the fibre velocity (an activation below the forward form's
    floor, or a rootfinder that did not converge).
    """
    n = q.shape[1]
    t = np.arange(n) * dt
    lengths = truth.evaluate("compliant_fibre_length", p=p, q=q, FT=FT)
    LM = lengths["LM"]
    VM = np.array([spline_derivatives(t, LM[i])[1] for i in range(len(MUSCLES))])
    out = truth.evaluate("compliant_activation", p=p, q=q, qdot=qdot, LM=LM, VM=VM, FT=FT)
    missed = ~(np.abs(out["residual"]) <= INVERSE_TOL)
    flags = {"fibre_floored": dict(zip(MUSCLES, map(int, lengths["floored"].sum(axis=1)))),
             "inverse_missed": dict(zip(MUSCLES, map(int, missed.sum(axis=1))))}
    return out["a"], LM, flags


def _slowest_activation_fall(model, dt, p):
    """``exp(-dt / tau)`` at the activation dynamics' longest time constant (falling, at ``a = 0``)."""
    a = ca.SX.sym("a")
    tau = act.activation_time_constant(a, a, model.P("activation.tau_act"), model.P("activation.tau_deact"))
    return float(ca.Function("slowest_fall", [a, model.p], [ca.exp(-dt / tau)])(0.0, p))


def _rigid_twin(truth):
    from nmsk_ocp.model.assembly import build_model
    effects = [e for e in truth.effects if getattr(e, "tendon", None) != "compliant"]
    P = truth.to_parameters()           # carries the truth's structure (muscle model, smoothing)
    P.effects = {e.name: P.effects.get(e.name, {}) for e in effects}
    return build_model(P, None, effects)


#: Weight of the activation-smoothness term of the generator's static optimization: with
#: it, inverting activation dynamics needs no negative excitation (inversion error 0.07
#: instead of 2.2 N m at the ankle on a squat; the torques are matched exactly either way).
SMOOTHNESS = 100.0


def generate_trial(truth, spec: TrialSpec, rate: float = 100.0, noise: NoiseSpec | None = None,
                   floor: float = 0.02, seed: int = 0, write_torques: bool = False, p=None,
                   smoothness: float = SMOOTHNESS):
    """Generate one trial from the truth model; returns ``(Trial, record)``.

    ``record`` (a JSON-able dict) holds what went in and diagnostics: the
    static-optimization slack, the share of envelope samples clipped, the
    RMS torque error of the truth model driven by the noise-free envelopes
    (the inversion's own error), and the spec.
    """
    from nmsk_ocp.deck.motion import DeckMotion
    from nmsk_ocp.trials.trial import Trial
    noise = NoiseSpec() if noise is None else noise
    rng = np.random.default_rng(seed)
    p = truth.p0 if p is None else np.asarray(p, float)
    dt = 1.0 / rate
    n_pad = int(round(PAD * rate))
    n = int(round(spec.duration * rate)) + 1
    N = n + 2 * n_pad
    t_full = (np.arange(N) - n_pad) * dt
    deck_start = spec.deck_start
    if spec.deck:
        deck_motion = DeckMotion.from_config(spec.deck)
        # the padding must lie inside the profile too (a profile is never extrapolated)
        deck_start = max(spec.deck_start, deck_motion.start + PAD)
        if deck_start + spec.duration + PAD > deck_motion.end + 1e-9:
            raise DataError(f"trial '{spec.name}': the deck profile '{deck_motion.name}' ends at "
                            f"{deck_motion.end:g} s; a {spec.duration:g} s trial from {deck_start:g} s "
                            f"(plus {PAD:g} s of padding) does not fit")
        deck = deck_motion.evaluate(t_full + deck_start)
    else:
        deck = np.zeros((9, N))
    if spec.kind == "squat":
        q_deg = _squat(np.maximum(t_full, 0.0), spec, rng, truth, p)
    elif spec.kind == "sway":
        q_deg = _sway(t_full, spec, deck, rng, rate)
    else:
        raise DataError(f"trial '{spec.name}': kind must be 'squat' or 'sway', got {spec.kind!r}")
    for i, j in enumerate(JOINTS):
        lo, hi = JOINT_RANGES_DEG[j]
        if q_deg[i].min() < lo or q_deg[i].max() > hi:
            raise DataError(f"trial '{spec.name}': the {j} trajectory ({q_deg[i].min():.1f} to "
                            f"{q_deg[i].max():.1f} deg) leaves the geometry's range [{lo:g}, {hi:g}]; "
                            f"reduce depth_deg or sway_gain")
    q = np.radians(q_deg)
    derivs = [spline_derivatives(t_full, q[i]) for i in range(3)]
    qd = np.array([d[1] for d in derivs])
    qdd = np.array([d[2] for d in derivs])
    tau_id = truth.evaluate("inverse_dynamics", p=p, q=q, qdot=qd, qddot=qdd, deck=deck)["tau"]
    rigid = _rigid_twin(truth) if truth.compliant else truth
    p_rigid = rigid.pvector(**{k: v for k, v in truth.values(p).items() if k in rigid.index})
    decay = None
    if truth.activation_dynamics:
        # the slowest fall of activation over one step is at low activation, where the deactivation
        # time constant is longest (exp(-0.5 dt / tau_deact)); the power 0.8 leaves a margin for
        # Lloyd's nonlinearity and the twitch filter, which sit around the dynamics
        decay = _slowest_activation_fall(truth, dt, p) ** 0.8
    A_so, slack = static_optimization(rigid, q, qd, floor, p=p_rigid, smoothness=smoothness,
                                      max_decay=decay)(tau_id)
    if truth.compliant:
        FT = rigid.evaluate("musculotendon", p=p_rigid, q=q, qdot=qd, a=A_so)["FT"]
        A, _, compliant_flags = _compliant_activation(truth, q, qd, FT, dt, p)
    else:
        A, compliant_flags = A_so, None
    # effects that change activations over the trial (fatigue): undo them, last first
    for eff in reversed(truth.effects):
        if hasattr(eff, "invert_activation_series"):
            A = eff.invert_activation_series(truth, A, dt, p)
    clipped_a = float(np.mean((A < 0) | (A > 1)))
    E = invert_activation_chain(truth, np.clip(A, 0, 1), dt, p)
    clipped_e = float(np.mean((E < 0) | (E > 1.5)))
    E = np.clip(E, 0.0, 1.5)
    # what the truth model makes of the noise-free envelopes: the data's own consistency
    A_fwd = truth.activations(E, dt, p)
    args = {"q": q, "qdot": qd, "a": A_fwd}
    if truth.compliant:
        args["LM"] = _simulate_fibres(truth, q, qd, A_fwd, dt, p)
    tau_model = truth.evaluate("joint_torques", p=p, **args)["tau"]
    keep = slice(n_pad, n_pad + n)
    inv_err = np.sqrt(np.mean((tau_model[:, keep] - tau_id[:, keep]) ** 2, axis=1))
    # noise
    white = rng.standard_normal((7, N))
    en = butter_lowpass(white, rate, 6.0)
    en /= en.std(axis=1, keepdims=True)
    E_noisy = measured_envelopes(E * (1 + noise.emg * en), noise)
    q_noisy = q_deg + noise.angle_deg * rng.standard_normal(q_deg.shape)
    time = np.arange(n) * dt
    torque = None
    if write_torques:
        torque = tau_id[:, keep] + noise.torque * rng.standard_normal((3, n))
    Edot = truth.evaluate("energetics", p=p, **{**args, "u": A_fwd})["total"].ravel()
    met = np.full(n, np.nan)
    breath = int(round(3.0 * rate))          # one respirometry value every ~3 s (a breath average)
    for k in range(breath, n, breath):
        met[k] = Edot[keep][k - breath:k].mean() * (1 + noise.metabolic * rng.standard_normal())
    # quantized far below the noise (angles 1e-4 deg vs 0.02 deg noise), so files stay small
    derivatives = {}
    D = DECK_LAYOUT
    for name in D.get("deck_position").names:
        derivatives[f"{name}_vel"] = np.round(deck[D.index(f"{name}_vel"), keep], 7)
        derivatives[f"{name}_acc"] = np.round(deck[D.index(f"{name}_acc"), keep], 6)
    if noise.angle_drift_deg > 0:
        # drawn after every other random number, so data without drift are as before
        q_noisy = q_noisy + angle_drift(rng, q_deg.shape, rate, noise.angle_drift_deg)
    lo = np.array([JOINT_RANGES_DEG[j][0] for j in JOINTS])[:, None]
    hi = np.array([JOINT_RANGES_DEG[j][1] for j in JOINTS])[:, None]
    trial = Trial.from_arrays(np.round(time, 9), np.round(deck[:3, keep], 8),
                              np.round(np.clip(q_noisy[:, keep], lo, hi), 4), np.round(E_noisy[:, keep], 6),
                              torque=None if torque is None else np.round(torque, 3),
                              metabolic_power=np.round(met, 2), derivatives=derivatives, name=spec.name)
    record = {"trial": spec.name, "spec": asdict(spec), "deck_start_used": deck_start, "rate": rate,
              "seed": seed, "noise": asdict(noise),
              "cocontraction_floor": floor, "smoothness": smoothness,
              "truth_effects": {e.name: {s.name.split(".", 1)[1]: truth.values(p)[s.name]
                                         for s in e.parameter_specs()} for e in truth.effects},
              "static_optimization_max_slack_Nm": float(np.abs(slack[:, keep]).max()),
              "activation_clipped_fraction": clipped_a, "envelope_clipped_fraction": clipped_e,
              "inversion_rmse_Nm": dict(zip(JOINTS, map(float, inv_err))),
              "compliant_inverse_flags": compliant_flags,
              "torque_rms_Nm": dict(zip(JOINTS, map(float, np.sqrt(np.mean(tau_id[:, keep] ** 2, axis=1)))))}
    return trial, record


def _simulate_fibres(model, q, qdot, A, dt, p):
    """Fibre lengths (7, N) of a compliant-tendon model along a trial, by implicit Euler steps."""
    from nmsk_ocp.model.series import compliant_fibre_series
    return compliant_fibre_series(model, q, qdot, A, dt, p)


# ---------------------------------------------------------------------------- configs and CLI

SYNTH_KEYS = ("out", "rate", "seed", "noise", "cocontraction_floor", "write_torques", "subjects", "trials")
SUBJECT_KEYS = ("subject", "model", "fiso_scale", "fiso_scale_range", "parameters", "effects", "trials")
TRIAL_KEYS = tuple(TrialSpec.__dataclass_fields__)
NOISE_KEYS = tuple(NoiseSpec.__dataclass_fields__)


def synthesize(config: dict, folder: str = ".", progress=print):
    """Generate a data set from a synth config (the ``nmsk synth`` YAML as a dict).

    Writes, per subject, ``<out>/<S>/<S>.yaml``, the trials ``<S>_<trial>.csv.gz``
    with their ``.truth.json`` records, and the truth model
    ``<S>_truth_model.yaml``; writes ``<out>/synth_summary.json`` and returns it as a
    :class:`~nmsk_ocp.synth.result.SynthResult` (``result["subjects"]``, ``result.table("trials")``).

    Example
    -------
    >>> res = synthesize({"out": "d", "subjects": ["S1"],
    ...                   "trials": [{"name": "squat", "kind": "squat", "duration": 3.0}]})   # doctest: +SKIP
    >>> res.status                                                                           # doctest: +SKIP
    'wrote 1 trial for 1 subject'
    """
    from nmsk_ocp.config.keys import check_keys
    from nmsk_ocp.model.subject import save_subject
    from nmsk_ocp.trials.trial import save_trial
    check_keys(config, SYNTH_KEYS, "synth config")
    out = config.get("out", "synth_out")
    out = out if os.path.isabs(out) else os.path.join(folder, out)
    rate = float(config.get("rate", 100.0))
    seed = int(config.get("seed", 0))
    noise_cfg = config.get("noise", {}) or {}
    check_keys(noise_cfg, NOISE_KEYS, "synth config: noise")
    noise = NoiseSpec(**noise_cfg)
    floor = float(config.get("cocontraction_floor", 0.02))
    write_torques = bool(config.get("write_torques", False))
    default_trials = config.get("trials", []) or []
    subjects = config.get("subjects") or []
    if not subjects:
        raise DataError("synth config: 'subjects' is empty; list at least one (e.g. '- subject: S1')")
    summary = {"out": out, "subjects": {}}
    rng = np.random.default_rng(seed)
    for si, entry in enumerate(subjects):
        entry = {"subject": entry} if isinstance(entry, str) else dict(entry)
        check_keys(entry, SUBJECT_KEYS, f"synth config: subjects[{si}]")
        subject = subject_from(entry["subject"], folder)
        fs = entry.get("fiso_scale")
        if fs == "random":
            lo, hi = entry.get("fiso_scale_range", (0.75, 1.25))
            fs = {m: float(rng.uniform(lo, hi)) for m in MUSCLES}
        model_spec = entry.get("model", "consistent")
        if isinstance(model_spec, str) and model_spec.endswith(".yaml") and not os.path.isabs(model_spec):
            model_spec = os.path.join(folder, model_spec)
        truth = truth_model(subject, model_spec, entry.get("effects"), fs, entry.get("parameters"))
        sdir = os.path.join(out, subject.name)
        os.makedirs(sdir, exist_ok=True)
        save_subject(subject, os.path.join(sdir, f"{subject.name}.yaml"))
        truth.to_parameters().save(os.path.join(sdir, f"{subject.name}_truth_model.yaml"))
        files = []
        for ti, tcfg in enumerate(entry.get("trials", default_trials)):
            check_keys(tcfg, TRIAL_KEYS, f"synth config: trials[{ti}]")
            spec = TrialSpec(**{**tcfg, "name": f"{subject.name}_{tcfg['name']}"})
            progress(f"[synth] {subject.name}: {spec.name} ({spec.kind}, {spec.duration:g} s)")
            trial, record = generate_trial(truth, spec, rate, noise, floor, seed=seed * 1000 + si * 37 + ti,
                                           write_torques=write_torques)
            record["subject"] = {"name": subject.name, "height": subject.height, "mass": subject.mass}
            record["fiso_scale"] = fs or {m: 1.0 for m in MUSCLES}
            record["truth_model"] = f"{subject.name}_truth_model.yaml"
            path = os.path.join(sdir, f"{spec.name}.csv.gz")
            save_trial(trial, path)
            with open(os.path.join(sdir, f"{spec.name}.truth.json"), "w") as f:
                json.dump(record, f, indent=1)
            files.append(path)
        summary["subjects"][subject.name] = {"trials": files, "fiso_scale": fs or {m: 1.0 for m in MUSCLES},
                                             "effects": {e.name: {} for e in truth.effects}}
    with open(os.path.join(out, "synth_summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    from nmsk_ocp.synth.result import SynthResult
    return SynthResult(summary, out)

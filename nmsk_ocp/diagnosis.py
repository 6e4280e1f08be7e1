"""Diagnosis: see where the model fails, learn what it is missing (``nmsk diagnose``).

The vocabulary is open: a **hypothesis** is either an effect of the library
(a mechanism the base model lacks, :mod:`nmsk_ocp.effects`) or a **parameter
hypothesis** ``parameter:<name>``, one named parameter or group of the model's
vector ``p`` freed in the fit (``parameter:curves.vmax``,
``parameter:anthropometry.hat.mass``; per-muscle groups ``parameter:L0``, one
scale per muscle, and ``parameter:Ls``, one shift per muscle). Both kinds are
ranked in one table.

1. Calibrate the base model on the calibration trial(s).
2. For each hypothesis, calibrate base + that hypothesis on the same trials
   and measure the error on the validation trials, which the fits never see
   (``rmse`` per joint and ``norm = sqrt(ankle^2 + knee^2 + hip^2)``, pooling
   all validation samples). The fits run in parallel worker processes.
3. Rank by held-out improvement (the fractional fall of ``norm``). A hypothesis
   is **significant** only if it also wins a penalized criterion, so that noise
   and extra parameters alone do not: it must cut the held-out norm by at
   least ``min_improvement`` (default 3%) *and* lower the Bayesian information
   criterion of the training fit by ``bic_margin`` (default 10), with
   ``BIC = n ln(RSS / n) + k ln(n)`` counted over the *independent* samples
   of the base model's training residual (:mod:`nmsk_ocp.statistics`).
   ``verdict`` is the top significant hypothesis, or ``"none"``. Hypotheses
   whose fits explain the same part of the residual **rank together**.
4. Residual analyses of the base model on the validation trials add evidence:
   the worst time windows, the residual spectrum against the deck's excitation
   band, the lag that best aligns model and measurement, and regressions of the
   residual on state (joint angle, angular velocity, time into the trial,
   activation level, musculotendon velocity, deck acceleration and velocity,
   the RF activation and each EMG channel).
5. Optionally, greedy forward selection adds the best hypothesis and repeats
   while the next one is significant on top of those already chosen.
6. What stays **unexplained** after the verdict (or the greedy set): the
   remaining residual's size, the state variable it follows, and a hint in
   plain words about which part of the model to look at.

Example
-------
>>> from nmsk_ocp.diagnosis import diagnose                                   # doctest: +SKIP
>>> d = diagnose("consistent", subject, ["S1_squat.csv.gz"], ["S1_chirp.csv.gz"])  # doctest: +SKIP
>>> d["verdict"], d["ranking"][0]["improvement"]                              # doctest: +SKIP
('electromechanical_delay', 0.43)
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from dataclasses import dataclass

import numpy as np

from .calibration import Calibration, CalibrationTrial, FreeParameter, free_parameters, prepare_trial, trial_series
from .effects import LIBRARY, get_effect
from .errors import DataError, SolverError
from .names import JOINTS, MUSCLES
from .statistics import effective_sample_size

#: Muscles crossing each joint (for the activation-level regressor).
CROSSING = {"ankle": ("TA", "GAS", "SOL"), "knee": ("RF", "VAS", "BF", "GAS"), "hip": ("GLU", "RF", "BF")}

#: The prefix of a parameter hypothesis's name.
PARAMETER_PREFIX = "parameter:"

#: The default parameter hypotheses: the muscle curves' shape parameters and the per-muscle
#: optimal fibre and tendon slack lengths. (Anthropometry is left out by default: it moves the
#: inverse-dynamics target itself, so its held-out error is measured against another target;
#: a lighter HAT shrinks every torque and with it every residual.)
DEFAULT_PARAMETERS = ("curves.vmax", "curves.gammaL", "curves.e0", "curves.kPE", "curves.Sf", "curves.Flen",
                      "L0", "Ls")

#: Per-muscle groups freed as a scale of the nominal value (bounds) or a shift from it (bounds [m]);
#: other per-muscle keys are freed as values within their specs' bounds.
GROUP_SCALE = {"L0": (0.7, 1.3)}
GROUP_SHIFT = {"Ls": (-0.03, 0.03)}
#: Anthropometric fractions are freed within this relative band around nominal (and their specs):
#: tables of segment parameters differ by 10-20% between sources (Winter; de Leva), and the
#: specs' own range (0 to 1 of body mass or height) would let a segment all but vanish.
ANTHROPOMETRY_BAND = 0.25

#: Greedy selection tries at most this many of the best single hypotheses at each step.
GREEDY_CANDIDATES = 6

#: Two hypotheses rank together when the parts of the held-out residual their fits explain
#: have at least this cosine similarity.
RANK_TOGETHER_SIMILARITY = 0.9


@dataclass
class Criterion:
    """When a hypothesis counts as significant (see the module docstring)."""

    min_improvement: float = 0.03
    bic_margin: float = 10.0
    cutoff_hz: float = 6.0


@dataclass(frozen=True)
class Hypothesis:
    """One candidate explanation: effects switched on and base parameters freed.

    ``name`` is the effect's name or ``parameter:<name>``; ``effects`` the effect names it
    switches on; ``free`` the extra :class:`~nmsk_ocp.calibration.FreeParameter` s (base
    parameters) it frees; ``kind`` ``"effect"`` or ``"parameter"``; ``signature`` the
    residual pattern it explains (as an effect's).
    """

    name: str
    effects: tuple = ()
    free: tuple = ()
    kind: str = "effect"
    signature: str = ""


#: The residual pattern a parameter hypothesis explains, by parameter (evidence text).
_PARAMETER_SIGNATURE = {"curves.vmax": "velocity", "curves.Sf": "velocity", "curves.Flen": "velocity",
                        "curves.gammaL": "angle", "curves.e0": "angle", "curves.kPE": "angle", "L0": "angle",
                        "Ls": "angle", "curves.e0T": "velocity", "delay": "lag", "G": "activation",
                        "activation.tau_act": "lag", "activation.tau_deact": "lag"}


def effect_hypothesis(name) -> Hypothesis:
    """The hypothesis "the model lacks effect ``name``"."""
    eff = get_effect(name)
    return Hypothesis(eff.name, (eff.name,), (), "effect", getattr(eff, "signature", ""))


def parameter_hypothesis(model, name) -> Hypothesis:
    """The hypothesis "parameter (group) ``name`` is wrong", freed in ``model`` (the base model).

    ``name`` (with or without the ``parameter:`` prefix) is a flat parameter name
    (``curves.vmax``, ``VAS.L0``), a per-muscle key (``L0``: 7 scales in [0.7, 1.3]; ``Ls``:
    7 shifts of +-3 cm; any other, e.g. ``delay``: 7 values within its spec) or a group
    prefix (``anthropometry.hat``: every parameter under it). Values are bounded by the
    parameter specs (:func:`nmsk_ocp.parameters.base_specs`).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> h = parameter_hypothesis(nm.build_model(), "L0")
    >>> h.name, len(h.free), h.free[0].scale
    ('parameter:L0', 7, True)
    """
    from .parameters import MUSCLE_KEYS
    key = name[len(PARAMETER_PREFIX):] if str(name).startswith(PARAMETER_PREFIX) else str(name)
    free = []
    if key in MUSCLE_KEYS:
        for m in MUSCLES:
            t = f"{m}.{key}"
            s = model.specs[t]
            nominal = float(model.p0[model.index[t]])
            if key in GROUP_SCALE:
                free.append(FreeParameter(t, (t,), True, *GROUP_SCALE[key]))
            elif key in GROUP_SHIFT:
                lo, hi = GROUP_SHIFT[key]
                free.append(FreeParameter(t, (t,), False, max(s.lower, nominal + lo), min(s.upper, nominal + hi)))
            else:
                free.append(FreeParameter(t, (t,), False, s.lower, s.upper))
    else:
        members = [key] if key in model.index else [n for n in model.names if n.startswith(key + ".")]
        if not members:
            from .config.keys import nearest_hint
            raise DataError(f"unknown parameter hypothesis '{name}'"
                            f"{nearest_hint(key, sorted(MUSCLE_KEYS) + model.names)}")
        for t in members:
            s = model.specs[t]
            lo, hi = s.lower, s.upper
            if t.startswith("anthropometry."):
                nominal = float(model.p0[model.index[t]])
                lo, hi = max(lo, nominal * (1 - ANTHROPOMETRY_BAND)), min(hi, nominal * (1 + ANTHROPOMETRY_BAND))
            free.append(FreeParameter(t, (t,), False, lo, hi))
    sig = _PARAMETER_SIGNATURE.get(key, _PARAMETER_SIGNATURE.get(key.split(".", 1)[-1], ""))
    if key.startswith("anthropometry."):
        sig = "acceleration"
    return Hypothesis(PARAMETER_PREFIX + key, (), tuple(free), "parameter", sig)


def _dependence(model, names) -> dict:
    """Which of ``names`` (flat parameter names) the model's parts depend on: ``"torques"``
    (joint torques), ``"target"`` (inverse dynamics), ``"activation"`` (the EMG-to-activation
    chain, effects' activation hooks included); each a set."""
    import casadi as ca
    out = {"activation": set(names) & set(model.activation_parameter_names)}
    for part, fname in (("torques", "joint_torques"), ("target", "inverse_dynamics")):
        f = model.function(fname)
        ins = f.sx_in()
        expr = f.call(ins)[0]
        out[part] = {n for n in names if ca.depends_on(expr, ins[-1][model.index[n]])}
    return out


def _enters(model, names) -> list[str]:
    """Those of ``names`` that the model's torques, inverse dynamics or activation chain depend on."""
    dep = _dependence(model, names)
    used = dep["activation"] | dep["torques"] | dep["target"]
    return [n for n in names if n in used]


def mapped_function(model, name, n):
    """``model.function(name)`` over ``n`` samples with ``p`` shared: with the fast core on, the
    compiled C from the cache (a missing library compiles in the background for the next run,
    the virtual machine serves meanwhile); else the virtual machine's map. ``p`` is an input, so
    one library serves every subject, parameter value and parameter hypothesis of a model."""
    def build():
        f = model.function(name)
        F = f.map(f"{name}_map{n}", "serial", n, [f.index_in("p")], [])
        from .codegen import compiled, fast_core_enabled
        return compiled(F, {"flags": ("-O1",)}, background=True) if fast_core_enabled() else F
    return model.cached(("diagnosis_map", name, int(n)), build)


def held_out_torques(model, trial, p, activation=None, target=None):
    """``(target, model)`` torques (3, N) [N m] of one trial at ``p``, reusing the activations
    and the target torques when given (when the free parameters do not change them)."""
    p = np.asarray(p, float)
    A = np.array(model.activation_series(trial.n, trial.dt)(trial.emg, p)[2]) if activation is None else activation
    args = [trial.q, trial.qdot, A]
    if model.compliant:
        from .series import compliant_fibre_series
        args.append(compliant_fibre_series(model, trial.q, trial.qdot, A, trial.dt, p))
    tau = np.array(mapped_function(model, "joint_torques", trial.n)(*args, p))
    if target is None:
        from .calibration_report import target_torques
        target = target_torques(model, trial, p)
    return target, tau


def residuals(model, trials, p=None) -> dict:
    """Per trial: ``{"time", "target", "model", "residual" (3, N) [N m], "activation", "VMT", "q", "qdot",
    "deck", "emg"}``."""
    out = {}
    for tr in trials:
        s = trial_series(model, tr, p)
        out[tr.name] = {"time": tr.time, "target": s["tau_target"], "model": s["tau_model"],
                        "residual": s["tau_target"] - s["tau_model"], "activation": s["activation"],
                        "VMT": s["VMT"], "q": tr.q, "qdot": tr.qdot, "deck": tr.deck, "emg": tr.emg}
    return out


def pooled(res: dict) -> dict:
    """Per-joint RMSE [N m] pooling every sample of the trials in ``res``, and its norm."""
    R = np.hstack([r["residual"] for r in res.values()])
    rm = np.sqrt(np.mean(R**2, axis=1))
    return {**dict(zip(JOINTS, map(float, rm))), "norm": float(np.linalg.norm(rm))}


def bic(cal_result, trials, criterion: Criterion, n_eff: float | None = None) -> float:
    """BIC of a calibration's training fit over ``n_eff`` independent samples.

    ``n_eff`` comes from the base model's training residual
    (:func:`nmsk_ocp.statistics.effective_sample_size`), the same count for every
    candidate; without it, the filter's rule of thumb 2 fc / fs per sample is used.
    """
    n_samples = sum(t.n for t in trials)
    rate = 1.0 / trials[0].dt
    if n_eff is None:
        n_eff = 3 * n_samples * min(1.0, 2 * criterion.cutoff_hz / rate)
    rss = 2 * cal_result.cost            # cost = 0.5 |r|^2 with r = R / sqrt(N): |r|^2 = RSS / N
    k = len(cal_result.free)
    return float(n_eff * np.log(rss / 3) + k * np.log(n_eff))


# ----------------------------------------------------------------------------- residual analyses


def analyse_residuals(res: dict, window_s: float = 2.0) -> dict:
    """Where the model fails: worst windows, spectrum vs the deck band, lag, regressions on state."""
    from scipy.signal import welch
    out = {"windows": [], "spectrum": {}, "lag": {}, "regression": {}}
    # worst windows (per trial, RMS of the residual norm in sliding windows)
    for name, r in res.items():
        t, R = r["time"], r["residual"]
        dt = t[1] - t[0]
        w = max(2, int(round(window_s / dt)))
        if R.shape[1] <= w:
            continue
        e2 = np.sum(R**2, axis=0)
        c = np.concatenate([[0.0], np.cumsum(e2)])
        rms = np.sqrt((c[w:] - c[:-w]) / w)
        picked = []
        for k in np.argsort(rms)[::-1]:
            if all(abs(k - j) >= w for j in picked):
                picked.append(int(k))
            if len(picked) == 3:
                break
        for k in picked:
            seg = R[:, k:k + w]
            out["windows"].append({"trial": name, "start_s": float(t[k]), "end_s": float(t[min(k + w, t.size - 1)]),
                                   "rms_norm": float(rms[k]),
                                   "rms": dict(zip(JOINTS, map(float, np.sqrt(np.mean(seg**2, axis=1)))))})
    out["windows"].sort(key=lambda d: -d["rms_norm"])
    # spectrum of the residual vs the deck's excitation band
    R = np.hstack([r["residual"] for r in res.values()])
    D = np.hstack([r["deck"] for r in res.values()])
    fs = 1.0 / (next(iter(res.values()))["time"][1] - next(iter(res.values()))["time"][0])
    nper = min(1024, R.shape[1])
    f, P = welch(R, fs=fs, nperseg=nper, axis=1)
    acc = np.sqrt(np.sum(D[6:9] ** 2, axis=0))
    band = (0.0, 0.0)
    if np.ptp(acc) > 1e-9:
        fd, Pd = welch(D[6:9], fs=fs, nperseg=nper, axis=1)
        Pd = Pd.sum(axis=0)
        cum = np.cumsum(Pd) / Pd.sum()
        band = (float(fd[np.searchsorted(cum, 0.05)]), float(fd[min(np.searchsorted(cum, 0.95), fd.size - 1)]))
    inband = (f >= band[0]) & (f <= band[1]) if band[1] > 0 else np.zeros_like(f, bool)
    out["spectrum"] = {"frequency_hz": f.tolist(), "psd": {j: P[i].tolist() for i, j in enumerate(JOINTS)},
                       "deck_band_hz": list(band),
                       "fraction_in_deck_band": {j: float(P[i, inband].sum() / max(P[i].sum(), 1e-30))
                                                 for i, j in enumerate(JOINTS)}}
    # lag that best aligns the model with the measurement (target(t) ~ model(t - lag))
    for i, j in enumerate(JOINTS):
        best = (0.0, 0.0)
        base_ss = sum(float(np.sum(r["residual"][i] ** 2)) for r in res.values())
        for L in range(-20, 21):
            ss = 0.0
            for r in res.values():
                tg, md = r["target"][i], r["model"][i]
                if L > 0:
                    ss += float(np.sum((tg[L:] - md[:-L]) ** 2)) * tg.size / (tg.size - L)
                elif L < 0:
                    ss += float(np.sum((tg[:L] - md[-L:]) ** 2)) * tg.size / (tg.size + L)
                else:
                    ss += float(np.sum((tg - md) ** 2))
            gain = 1 - ss / base_ss if base_ss > 0 else 0.0
            if gain > best[1]:
                best = (L / fs, gain)
        out["lag"][j] = {"lag_s": float(best[0]), "explained": float(best[1])}
    # regressions of the residual on state (R^2 of a quadratic fit)
    out["regression"] = regression_table(R, state_regressors(res))
    return out


def regression_table(R, regressors) -> dict:
    """Per joint and regressor, R^2 of a quadratic fit of the residual ``R`` (3, N) on it."""
    return {j: {k: _r2(x, R[JOINTS.index(j)]) for k, x in regs.items()} for j, regs in regressors.items()}


def state_regressors(res: dict) -> dict:
    """Per joint, the state variables the residual is regressed on (all trials pooled): joint
    angle [rad], angular velocity [rad/s], time into the trial [s], mean activation of the muscles
    crossing the joint, their mean musculotendon velocity [m/s], deck surge acceleration [m/s^2]
    and velocity [m/s], RF's activation (the channel an unmodelled hip flexor would follow), and
    each EMG channel (``EMG_<muscle>``, the envelopes as measured)."""
    t_into = np.concatenate([r["time"] - r["time"][0] for r in res.values()])
    A = np.hstack([r["activation"] for r in res.values()])
    V = np.hstack([r["VMT"] for r in res.values()])
    Q = np.hstack([r["q"] for r in res.values()])
    QD = np.hstack([r["qdot"] for r in res.values()])
    D = np.hstack([r["deck"] for r in res.values()])
    E = np.hstack([r["emg"] for r in res.values()]) if all("emg" in r for r in res.values()) else None
    out = {}
    for i, j in enumerate(JOINTS):
        idx = [MUSCLES.index(m) for m in CROSSING[j]]
        out[j] = {"joint_angle": Q[i], "angular_velocity": QD[i], "time_into_trial": t_into,
                  "activation_level": A[idx].mean(axis=0), "musculotendon_velocity": V[idx].mean(axis=0),
                  "deck_acceleration": D[6], "deck_velocity": D[3], "RF_activation": A[MUSCLES.index("RF")]}
        if E is not None:
            out[j].update({f"EMG_{m}": E[k] for k, m in enumerate(MUSCLES)})
    return out


def _r2(x, y):
    if np.ptp(x) < 1e-12 or np.var(y) < 1e-18:
        return 0.0
    X = np.vstack([np.ones_like(x), x, x**2]).T
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return float(max(0.0, 1 - np.var(y - X @ coef) / np.var(y)))


_SIGNATURE_REGRESSOR = {"angle": "joint_angle", "angular_velocity": "angular_velocity", "time": "time_into_trial",
                        "activation": "activation_level", "velocity": "musculotendon_velocity",
                        "acceleration": "deck_acceleration", "channel": "RF_activation"}


def evidence_text(effect, entry, baseline, analysis) -> str:
    """Plain words: what the hypothesis (an Effect or a :class:`Hypothesis`) explains, and the
    residual pattern that points to it."""
    imp = entry.get("improvement")
    if imp is None:
        return f"{effect.name}: calibration failed ({entry.get('error', 'unknown error')})"
    per = ", ".join(f"{j} {baseline['rmse'][j]:.1f}->{entry['rmse'][j]:.1f}" for j in JOINTS)
    verb = "freeing" if getattr(effect, "kind", "effect") == "parameter" else "adding"
    word = "cuts" if imp >= 0 else "raises"
    parts = [f"{verb} {effect.name} {word} the held-out error by {100 * abs(imp):.0f}% ({per} N m)"]
    sig = getattr(effect, "signature", "")
    if sig == "lag":
        j = max(JOINTS, key=lambda k: analysis["lag"][k]["explained"])
        lg = analysis["lag"][j]
        if lg["explained"] > 0.02 and lg["lag_s"] != 0:
            rel = "lags" if lg["lag_s"] > 0 else "leads"
            parts.append(f"the measured torque at the {j} {rel} the model by {abs(lg['lag_s']) * 1000:.0f} ms: "
                         f"shifting the model explains {100 * lg['explained']:.0f}% of the residual there")
    elif sig in _SIGNATURE_REGRESSOR:
        k = _SIGNATURE_REGRESSOR[sig]
        j = max(JOINTS, key=lambda jj: analysis["regression"][jj][k])
        r2 = analysis["regression"][j][k]
        if r2 > 0.02:
            parts.append(f"the residual at the {j} follows the {k.replace('_', ' ')} "
                         f"(R^2 = {r2:.2f})")
    if entry.get("parameters"):
        nom = entry.get("nominal") or {}
        shown = ", ".join(f"{k} = {v:.3g}" + (f" (nominal {nom[k]:.3g})" if k in nom else "")
                          for k, v in list(entry["parameters"].items())[:4])
        more = "" if len(entry["parameters"]) <= 4 else f" (+{len(entry['parameters']) - 4} more)"
        parts.append(f"calibrated {shown}{more}")
    if not entry.get("significant"):
        parts.append("not significant: " + entry.get("why_not", ""))
    return "; ".join(parts)




# ----------------------------------------------------------------------------- what stays unexplained

#: Below this R^2 the remaining residual follows no state variable.
UNEXPLAINED_R2 = 0.1

_HINTS = {
    "joint_angle": "it changes with the {joint} angle: look at what depends on posture: passive structures "
                   "(passive_joint_moment), the muscles' force-length curves and lengths (curves.gammaL, "
                   "curves.e0, curves.kPE, L0, Ls) and the moment arms",
    "angular_velocity": "it follows the {joint}'s angular velocity: look at velocity-dependent forces: joint "
                        "damping and the force-velocity curve (curves.vmax, curves.Sf, curves.Flen)",
    "time_into_trial": "it grows or drifts over the trial: look at fatigue, or at drift in the data (EMG "
                       "normalisation, electrodes, the angles)",
    "activation_level": "it scales with how active the {joint}'s muscles are: look at the EMG-to-activation "
                        "chain (Lloyd's nonlinearity, the envelopes' normalisation) and the muscles' strength",
    "musculotendon_velocity": "it follows the musculotendon velocity: look at the tendons' compliance and the "
                              "force-velocity curve",
    "deck_acceleration": "it follows the deck's acceleration: look at the segments' mass distribution and "
                         "inertia (segment_inertia, anthropometry) and at the deck's measured motion",
    "deck_velocity": "it follows the deck's velocity: look at velocity coupling with the deck (damping, "
                     "friction at the feet) and at the timing between the deck's and the body's recordings",
    "RF_activation": "it follows RF's activation: look for a muscle with no EMG of its own acting with RF "
                     "(unmodelled_muscle), and at RF's strength and moment arm",
    "EMG": "it follows the {muscle} EMG channel: look at {muscle}'s activation chain (delay, normalisation, "
           "strength) and for a muscle without EMG acting with it",
}


def unexplained_hint(joint, follows, r2, fraction) -> str:
    """Plain words about the residual left over: which part of the model to look at."""
    size = f"{100 * fraction:.0f}% of the base model's held-out error remains"
    if follows is None or r2 < UNEXPLAINED_R2:
        best = f" (best: {follows.replace('_', ' ')} at the {joint}, R^2 = {r2:.2f})" if follows else ""
        return (f"{size}; it follows no state variable{best}: it looks like measurement noise (angle noise "
                f"amplified by inverse dynamics, EMG noise), so these data hold little more to find")
    if follows.startswith("EMG_"):
        text = _HINTS["EMG"].format(muscle=follows[4:])
    else:
        text = _HINTS.get(follows, "it follows {follows}").format(joint=joint, follows=follows)
    return f"{size}, mostly at the {joint}; {text} (R^2 = {r2:.2f})"


def analyse_unexplained(residual: dict, regressors: dict, baseline_norm: float) -> dict:
    """The residual that stays after the verdict or the greedy set (``residual``: trial -> (3, N)).

    Returns ``norm`` [N m] (pooled over the validation trials), ``fraction_of_baseline``,
    ``rmse`` per joint, ``joint`` and ``follows`` (the joint and the regressor of
    :func:`state_regressors` explaining the most residual power, R^2 times the joint's mean
    square), its ``r2``, the ``hint`` and the whole ``regression`` table.
    """
    R = np.hstack([np.asarray(r, float) for r in residual.values()])
    rm = np.sqrt(np.mean(R**2, axis=1))
    norm = float(np.linalg.norm(rm))
    table = regression_table(R, regressors)
    best = (None, None, 0.0, -1.0)
    for i, j in enumerate(JOINTS):
        for k, r2 in table[j].items():
            score = r2 * rm[i] ** 2
            if score > best[3]:
                best = (j, k, r2, score)
    joint, follows, r2 = best[0] or JOINTS[int(np.argmax(rm))], best[1], float(best[2])
    frac = norm / baseline_norm if baseline_norm > 0 else 0.0
    return {"norm": norm, "fraction_of_baseline": float(frac), "rmse": dict(zip(JOINTS, map(float, rm))),
            "joint": joint, "follows": follows, "r2": r2, "hint": unexplained_hint(joint, follows, r2, frac),
            "regression": table}


def rank_together(explained: dict, entries, threshold: float = RANK_TOGETHER_SIMILARITY) -> list:
    """Pairs of hypotheses whose fits explain the same part of the held-out residual.

    ``explained``: name -> the part of the base residual a fit removes (model minus base
    model, all validation samples stacked). Returns ``[[a, b, cosine similarity], ...]``
    for pairs of the given ranking entries that both improve on the base model.
    """
    names = [e["effect"] for e in entries if (e.get("improvement") or 0) > 0 and e["effect"] in explained]
    out = []
    for a_i, a in enumerate(names):
        va = explained[a].ravel()
        na = np.linalg.norm(va)
        for b in names[a_i + 1:]:
            vb = explained[b].ravel()
            nb = np.linalg.norm(vb)
            if na > 0 and nb > 0:
                s = float(va @ vb / (na * nb))
                if s >= threshold:
                    out.append([a, b, s])
    return out


# ----------------------------------------------------------------------------- fits, in worker processes


@dataclass
class _Context:
    """What every fit needs; set once per worker process."""

    base: object
    P: object
    subject: object
    cal: list
    val: list
    free: object
    solver: dict
    criterion: Criterion
    n_eff: float
    #: per validation trial, the base fit's activations and target torques (reused by fits that
    #: free nothing they depend on)
    val_activation: dict = dataclasses.field(default_factory=dict)
    val_target: dict = dataclasses.field(default_factory=dict)


_CTX: _Context | None = None


def _set_context(ctx):
    global _CTX
    _CTX = ctx


def _fit_in_worker(hyps):
    return _fit(_CTX, hyps)


def _fit(ctx: _Context, hyps) -> dict:
    """Calibrate base + the hypotheses ``hyps`` on the calibration trials; the held-out error.

    Returns ``norm``, ``rmse``, ``x``, ``p``, ``bic``, ``k``, ``nominal`` (the free
    variables' starting values), ``series`` (per validation trial: target and model torques,
    float32) and ``seconds``; or ``error``.
    """
    t0 = time.perf_counter()
    try:
        effects = tuple(dict.fromkeys(e for h in hyps for e in h.effects))
        model = ctx.base.with_effects(*effects).build(ctx.P, ctx.subject)
        free = free_parameters(model, ctx.free)
        taken = {t: f.name for f in free for t in f.targets}
        overridden = set(getattr(model, "_overrides", {}))
        extra = [f for h in hyps for f in h.free]
        for f in extra:
            for t in f.targets:
                if t in taken:
                    raise DataError(f"{t} is freed twice (by '{taken[t]}' and '{f.name}')")
                if t in overridden:
                    raise DataError(f"{t} is re-expressed by an effect of the combination")
                taken[t] = f.name
        if extra:
            unused = sorted(set(t for f in extra for t in f.targets) - set(_enters(model, [t for f in extra
                                                                                    for t in f.targets])))
            if unused:
                raise DataError(f"{', '.join(unused)} does not enter the model (the base model has no part "
                                f"that uses it)")
        free = free + extra
        from .calibration import initial_values
        x0 = initial_values(model, free)
        r = Calibration(model, ctx.cal, free, **ctx.solver).solve(check=False)
        if not r.success:
            raise SolverError(f"Ipopt status '{r.status}'")
        # what the freed parameters change: the activations and the target are the base fit's otherwise
        freed = [t for f in free for t in f.targets]
        dep = _dependence(model, freed)
        series, ss, n = {}, np.zeros(3), 0
        for tr in ctx.val:
            tg, md = held_out_torques(model, tr, r.p,
                                      None if dep["activation"] else ctx.val_activation.get(tr.name),
                                      None if dep["target"] else ctx.val_target.get(tr.name))
            ss += np.sum((tg - md) ** 2, axis=1)
            n += tr.n
            series[tr.name] = (tg.astype(np.float32), md.astype(np.float32))
        rm = np.sqrt(ss / n)
        return {"norm": float(np.linalg.norm(rm)), "rmse": dict(zip(JOINTS, map(float, rm))), "x": r.x,
                "p": np.asarray(r.p, float), "bic": bic(r, ctx.cal, ctx.criterion, ctx.n_eff), "k": len(free),
                "nominal": {f.name: float(v) for f, v in zip(free, x0)}, "series": series,
                "iterations": r.iterations, "seconds": time.perf_counter() - t0}
    except (SolverError, DataError, RuntimeError, ValueError) as e:
        return {"error": f"{type(e).__name__}: {e}", "seconds": time.perf_counter() - t0}


def _cost_rank(hyps) -> int:
    """Expected cost of a fit, highest first (so the slow ones start first)."""
    score = 0
    for h in hyps:
        for e in h.effects:
            eff = get_effect(e)
            score += 100 if getattr(eff, "tendon", None) == "compliant" else 0
            score += 10 if (getattr(eff, "activation_dynamics", False) or hasattr(eff, "activation_series")
                            or hasattr(eff, "overrides")) else 1
            score += len(eff.parameters)
        score += len(h.free)
    return score


def default_workers() -> int:
    """Worker processes for the fits: ``$NMSK_DIAGNOSE_WORKERS``, else the machine's cores (at most 4)."""
    env = os.environ.get("NMSK_DIAGNOSE_WORKERS", "").strip()
    if env:
        return max(1, int(env))
    return max(1, min(4, os.cpu_count() or 1))


class _Runner:
    """Runs fits in a pool of worker processes (or in this process with one worker)."""

    def __init__(self, ctx, workers):
        self.ctx, self.workers, self.pool = ctx, int(workers), None

    def map(self, jobs, done=None):
        results = [None] * len(jobs)
        order = sorted(range(len(jobs)), key=lambda i: -_cost_rank(jobs[i]))
        if self.workers > 1 and len(jobs) > 1:
            from concurrent.futures import ProcessPoolExecutor, as_completed
            from concurrent.futures.process import BrokenProcessPool
            try:
                if self.pool is None:
                    import multiprocessing as mp
                    method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
                    self.pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context(method),
                                                    initializer=_set_context, initargs=(self.ctx,))
                futures = {self.pool.submit(_fit_in_worker, jobs[i]): i for i in order}
                for fut in as_completed(futures):
                    i = futures[fut]
                    results[i] = fut.result()
                    if done:
                        done(i, results[i])
                return results
            except (BrokenProcessPool, OSError):
                self.close()
                self.workers = 1                 # a worker died: finish in this process
        for i in order:
            if results[i] is None:
                results[i] = _fit(self.ctx, jobs[i])
                if done:
                    done(i, results[i])
        return results

    def close(self):
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


# ----------------------------------------------------------------------------- the ranking


def _entry(h, fit, baseline, criterion, analysis) -> dict:
    """A ranking entry (the ``diagnosis.json`` form) from a fit."""
    entry = {"effect": h.name, "kind": h.kind}
    if "error" in fit:
        entry.update(rmse=None, norm=None, improvement=None, significant=False, parameters={}, error=fit["error"])
    else:
        if h.kind == "effect":
            own = {k.split(".", 1)[1]: v for k, v in fit["x"].items() if k.startswith(f"{h.name}.")}
            nominal = {k.split(".", 1)[1]: v for k, v in fit["nominal"].items() if k.startswith(f"{h.name}.")}
        else:
            names = [f.name for f in h.free]
            own = {k: fit["x"][k] for k in names}
            nominal = {k: fit["nominal"][k] for k in names}
        entry.update(rmse=fit["rmse"], norm=fit["norm"],
                     improvement=(baseline["norm"] - fit["norm"]) / baseline["norm"],
                     parameters=own, nominal=nominal, bic=fit["bic"])
        d_bic = entry["bic"] - baseline["bic"]
        ok_imp = entry["improvement"] >= criterion.min_improvement
        ok_bic = d_bic <= -criterion.bic_margin
        entry["significant"] = bool(ok_imp and ok_bic)
        entry["delta_bic"] = d_bic
        if not entry["significant"]:
            entry["why_not"] = (f"held-out improvement {100 * entry['improvement']:.1f}% "
                                f"(needs >= {100 * criterion.min_improvement:.0f}%)" if not ok_imp else
                                f"training BIC falls by {-d_bic:.1f} (needs >= {criterion.bic_margin:g})")
    entry["seconds"] = fit["seconds"]
    entry["evidence"] = evidence_text(h, entry, baseline, analysis)
    return entry


def _candidate_names(effects, parameters, present):
    """The candidates' names: effects (``None``/``"all"``: the library; ``"none"``: no
    effect) and parameter hypotheses (``None``: :data:`DEFAULT_PARAMETERS`)."""
    if effects is None or effects == "all" or (isinstance(effects, (list, tuple)) and not effects):
        eff = [c.name for c in LIBRARY]
    elif effects == "none":
        eff = []
    else:
        eff = [get_effect(n).name for n in effects]
    eff = [n for n in eff if n not in present]
    if parameters is None:
        parameters = DEFAULT_PARAMETERS
    elif parameters == "none":
        parameters = ()
    par = [p[len(PARAMETER_PREFIX):] if str(p).startswith(PARAMETER_PREFIX) else str(p) for p in parameters]
    return eff, list(dict.fromkeys(par))


def diagnose(parameters, subject, calibration, validation, effects=None, free=None, criterion=None,
             greedy=False, muscle_model=None, cutoff_hz="auto", solver=None, progress=print, out=None,
             candidate_parameters=None, workers=None) -> dict:
    """Rank the candidate hypotheses by how much each explains; returns the ``diagnosis.json`` dict.

    Parameters
    ----------
    parameters : str, path, ModelParameters or ModelConfig
        The base model (its own effects stay on in every fit).
    subject : Subject or None
    calibration, validation : lists of paths or CalibrationTrial
        Trials fitted, and trials the fits never see.
    effects : list of names, "all" or "none", optional
        Candidate effects (default: the whole library, in the order of docs/effects.md section 2).
    free : list, optional
        The base free parameters (``calibrate`` config list; default 7 Fiso scales).
    criterion : Criterion, optional
    greedy : bool
        Also run greedy forward selection.
    candidate_parameters : list of names or "none", optional
        Parameter hypotheses (names as for :func:`parameter_hypothesis`; default
        :data:`DEFAULT_PARAMETERS`).
    workers : int, optional
        Worker processes for the fits (default :func:`default_workers`; 1: in this process).
    out : str, optional
        Folder for diagnosis.json, report.md and the figures.
    """
    from .config import ModelConfig
    t0 = time.perf_counter()
    criterion = criterion or Criterion(cutoff_hz=cutoff_hz if isinstance(cutoff_hz, (int, float)) else 6.0)
    solver_opts = {"max_iter": 200, "tol": 1e-8, **(solver or {})}
    base = parameters if isinstance(parameters, ModelConfig) else ModelConfig(muscle_model=muscle_model)
    if muscle_model is not None and base.muscle_model is None:
        base = dataclasses.replace(base, muscle_model=muscle_model)
    if not isinstance(parameters, ModelConfig):
        from .parameters import load_parameters
        P = load_parameters(parameters)
    else:
        P = base.load_parameters(subject)
    probe = base.build(P, subject)
    cutoffs = {}

    def prepare(t):
        if isinstance(t, CalibrationTrial):
            return t
        from .processing import cutoff_rule
        from .trial import load_trial
        trial = load_trial(t)
        cutoffs[trial.name] = cutoff_rule(trial) if cutoff_hz in (None, "auto") else float(cutoff_hz)
        return prepare_trial(trial, probe, cutoffs[trial.name])
    cal = [prepare(t) for t in calibration]
    val = [prepare(t) for t in validation]
    if not cal or not val:
        raise DataError("diagnose needs at least one calibration trial and one validation trial")
    present = set(P.effects) | {e.name for e in probe.effects}
    eff_names, par_names = _candidate_names(effects, candidate_parameters, present)
    hyps = [effect_hypothesis(n) for n in eff_names] + [parameter_hypothesis(probe, n) for n in par_names]
    say = progress or (lambda *a: None)
    say(f"[diagnose] base model: calibrating on {', '.join(t.name for t in cal)}")
    base_model, base_res = _calibrate(base, P, subject, [], cal, free, solver_opts)
    if not base_res.success:
        raise SolverError(f"the base model's calibration failed: Ipopt status '{base_res.status}'")
    base_val = residuals(base_model, val, base_res.p)
    # the independent samples of the training residual, counted once for every candidate
    n_eff = effective_sample_size([r["residual"] for r in residuals(base_model, cal, base_res.p).values()])
    bp = pooled(base_val)
    baseline = {"rmse": {j: v for j, v in bp.items() if j in JOINTS}, "norm": bp["norm"],
                "parameters": base_res.x, "bic": bic(base_res, cal, criterion, n_eff)}
    analysis = analyse_residuals(base_val)
    workers = default_workers() if workers is None else max(1, int(workers))
    ctx = _Context(base, P, subject, cal, val, free, solver_opts, criterion, n_eff,
                   {t: r["activation"] for t, r in base_val.items()}, {t: r["target"] for t, r in base_val.items()})
    runner = _Runner(ctx, min(workers, max(1, len(hyps))))
    say(f"[diagnose] {len(eff_names)} effects and {len(par_names)} parameter hypotheses, "
        f"{runner.workers} worker process{'es' if runner.workers > 1 else ''}")

    entries = [None] * len(hyps)

    def done(i, fit):
        entries[i] = _entry(hyps[i], fit, baseline, criterion, analysis)
        e = entries[i]
        say(f"[diagnose] {e['effect']:34s} " + (f"held-out norm {e['norm']:.2f} N m ({100 * e['improvement']:+.1f}%)"
                                                if e.get("norm") is not None else e.get("error", ""))
            + ("  significant" if e["significant"] else "") + f"  [{e['seconds']:.1f} s]")
    try:
        fits = runner.map([(h,) for h in hyps], done)
        base_R = {name: r["residual"] for name, r in base_val.items()}
        # the part of the base residual each fit removes: R_base - R_fit
        explained = {h.name: np.hstack([base_R[t] - (f["series"][t][0] - f["series"][t][1]) for t in base_R])
                     for h, f in zip(hyps, fits) if "series" in f}
        ranking = sorted(entries, key=lambda e: -(e["improvement"] if e.get("improvement") is not None
                                                  else -np.inf))
        together = rank_together(explained, ranking)
        for e in ranking:
            e["ranks_with"] = [b if a == e["effect"] else a for a, b, _ in together if e["effect"] in (a, b)]
        sig = [e for e in ranking if e["significant"]]
        verdict = sig[0]["effect"] if sig else "none"
        by_name = {h.name: (h, f) for h, f in zip(hyps, fits)}
        ranking_seconds = time.perf_counter() - t0
        result = {"baseline": baseline, "ranking": ranking, "verdict": verdict,
                  "criterion": {"min_improvement": criterion.min_improvement, "bic_margin": criterion.bic_margin,
                                "independent_samples_per_sample": n_eff / (3 * sum(t.n for t in cal)),
                                "independent_samples": n_eff},
                  "candidates": {"effects": eff_names, "parameters": [PARAMETER_PREFIX + n for n in par_names]},
                  "rank_together": together,
                  "calibration_trials": [t.name for t in cal], "validation_trials": [t.name for t in val],
                  "cutoff_hz": cutoffs,
                  "analysis": {k: v for k, v in analysis.items() if k != "spectrum"},
                  "spectrum_summary": {"deck_band_hz": analysis["spectrum"]["deck_band_hz"],
                                       "fraction_in_deck_band": analysis["spectrum"]["fraction_in_deck_band"]},
                  "workers": runner.workers, "ranking_seconds": ranking_seconds}
        final_series = by_name[verdict][1]["series"] if verdict != "none" else None
        final_names = [verdict] if verdict != "none" else []
        if greedy and verdict != "none":
            t1 = time.perf_counter()
            result["greedy"], g_series = _greedy(runner, hyps, by_name, ranking, verdict, baseline, criterion, say,
                                                 together)
            result["greedy"]["seconds"] = time.perf_counter() - t1
            final_names, final_series = result["greedy"]["selected"], g_series
    finally:
        runner.close()
    regs = state_regressors(base_val)
    if final_series is None:
        final_R = base_R
    else:
        final_R = {t: np.asarray(final_series[t][0], float) - np.asarray(final_series[t][1], float) for t in base_R}
    result["unexplained"] = {"after": final_names,
                             **analyse_unexplained(final_R, regs, baseline["norm"])}
    say(f"[diagnose] unexplained: {result['unexplained']['hint']}")
    result["seconds"] = time.perf_counter() - t0
    if out:
        verdict_fit = None
        if verdict != "none":
            verdict_fit = by_name[verdict][1]["series"]
        write_outputs(result, out, base_model, base_res, verdict_fit, val, analysis, base_val,
                      regressors=regs, final_residual=final_R)
    return result


def _calibrate(base, P, subject, effects, cal_trials, free_spec, solver_opts):
    model = base.with_effects(*effects).build(P, subject)
    free = free_parameters(model, free_spec)
    res = Calibration(model, cal_trials, free, **solver_opts).solve(check=False)
    return model, res


def _greedy(runner, hyps, by_name, ranking, verdict, baseline, criterion, say, together=()):
    """Forward selection from the verdict; returns the ``greedy`` dict and the final fit's series.

    After each addition, a chosen hypothesis that ranks together with another (``together``:
    the single fits' :func:`rank_together` pairs) is swapped for it when the swapped set's
    held-out norm is lower: with two causes at once, the best single explanation of one of them
    may be its look-alike (slower activation dynamics for a longer delay), which the second
    cause then exposes."""
    h0, f0 = by_name[verdict]
    chosen = [h0]
    cur_norm, cur_bic, cur_series = f0["norm"], f0["bic"], f0["series"]
    steps = [{"effects": [verdict], "norm": cur_norm, "added": verdict,
              "improvement": (baseline["norm"] - cur_norm) / baseline["norm"], "significant": True,
              "delta_bic": f0["bic"] - baseline["bic"]}]
    cands = [by_name[e["effect"]][0] for e in ranking if e["effect"] != verdict
             and e.get("improvement") is not None and e["improvement"] > 0][:GREEDY_CANDIDATES]
    rejected = None
    while cands:
        jobs = [tuple(chosen) + (c,) for c in cands]
        fits = runner.map(jobs)
        tried = []
        for c, f in zip(cands, fits):
            if "error" in f:
                continue
            imp = (cur_norm - f["norm"]) / cur_norm
            d_bic = f["bic"] - cur_bic
            tried.append((c, f, imp, d_bic, imp >= criterion.min_improvement and d_bic <= -criterion.bic_margin))
        sig = [t for t in tried if t[4]]
        if not sig:
            if tried:
                c, f, imp, d_bic, _ = min(tried, key=lambda t: t[1]["norm"])
                rejected = {"added": c.name, "effects": [h.name for h in chosen] + [c.name], "norm": f["norm"],
                            "improvement": imp, "delta_bic": d_bic, "significant": False,
                            "why_not": (f"held-out improvement {100 * imp:.1f}% on top "
                                        f"(needs >= {100 * criterion.min_improvement:.0f}%)"
                                        if imp < criterion.min_improvement else
                                        f"training BIC falls by {-d_bic:.1f} (needs >= {criterion.bic_margin:g})")}
            break
        c, f, imp, d_bic, _ = min(sig, key=lambda t: t[1]["norm"])
        chosen.append(c)
        cands.remove(c)
        cur_norm, cur_bic, cur_series = f["norm"], f["bic"], f["series"]
        steps.append({"effects": [h.name for h in chosen], "norm": cur_norm, "added": c.name, "improvement": imp,
                      "significant": True, "delta_bic": d_bic,
                      "parameters": {k: v for k, v in f["x"].items()
                                     if any(k.startswith(f"{e}.") for e in c.effects) or k in
                                     {fp.name for fp in c.free}}})
        say(f"[diagnose] greedy: + {c.name} -> held-out norm {cur_norm:.2f} N m ({100 * imp:+.1f}% on top)")
        # swaps: a chosen hypothesis for one it ranks together with
        partners = {}
        for a, b, _ in together:
            partners.setdefault(a, []).append(b)
            partners.setdefault(b, []).append(a)
        names = [h.name for h in chosen]
        trials = []
        for k, h in enumerate(chosen):
            for alt in partners.get(h.name, []):
                if alt not in names and alt in by_name:
                    trials.append((k, by_name[alt][0]))
        if trials:
            fits = runner.map([tuple(chosen[:k]) + (alt,) + tuple(chosen[k + 1:]) for k, alt in trials])
            best = min(((t, f) for t, f in zip(trials, fits) if "error" not in f), key=lambda tf: tf[1]["norm"],
                       default=None)
            if best is not None and best[1]["norm"] < cur_norm:
                (k, alt), f = best
                old = chosen[k]
                chosen[k] = alt
                if alt in cands:
                    cands.remove(alt)
                cands.append(old)
                steps.append({"effects": [h.name for h in chosen], "norm": f["norm"], "added": alt.name,
                              "removed": old.name, "improvement": (cur_norm - f["norm"]) / cur_norm,
                              "significant": True, "delta_bic": f["bic"] - cur_bic})
                cur_norm, cur_bic, cur_series = f["norm"], f["bic"], f["series"]
                say(f"[diagnose] greedy: {old.name} -> {alt.name} (they rank together) -> held-out norm "
                    f"{cur_norm:.2f} N m")
    return ({"selected": [h.name for h in chosen], "steps": steps, "norm": cur_norm,
             "improvement": (baseline["norm"] - cur_norm) / baseline["norm"], "rejected": rejected}, cur_series)


def format_ranking(d) -> str:
    """The short ranked table printed on the terminal."""
    lines = ["baseline held-out RMSE: " + ", ".join(f"{j} {d['baseline']['rmse'][j]:.2f}" for j in JOINTS)
             + f"  (norm {d['baseline']['norm']:.2f} N m)",
             f"{'rank':>4s}  {'hypothesis':34s} {'norm [N m]':>10s} {'improvement':>11s} {'dBIC':>8s}  significant"]
    for i, e in enumerate(d["ranking"], 1):
        if e.get("norm") is None:
            lines.append(f"{i:4d}  {e['effect']:34s} {'failed':>10s}")
            continue
        lines.append(f"{i:4d}  {e['effect']:34s} {e['norm']:10.2f} {100 * e['improvement']:10.1f}% "
                     f"{e['delta_bic']:8.1f}  {'yes' if e['significant'] else 'no'}")
    lines.append(f"verdict: {d['verdict']}")
    top = next((e for e in d["ranking"] if e["effect"] == d["verdict"]), None)
    if top is not None:
        lines.append("evidence: " + top["evidence"])
        if top.get("ranks_with"):
            lines.append(f"ranks together with {', '.join(top['ranks_with'])}: they explain the same residual")
    if "greedy" in d:
        lines.append(f"greedy selection: {' + '.join(d['greedy']['selected'])} "
                     f"({100 * d['greedy']['improvement']:.0f}% below the baseline)")
    if "unexplained" in d:
        lines.append("unexplained: " + d["unexplained"]["hint"])
    return "\n".join(x for x in lines if x)


# ----------------------------------------------------------------------------- outputs


def write_outputs(d, out, base_model, base_res, verdict_fit, val, analysis, base_val, regressors=None,
                  final_residual=None):
    """diagnosis.json, report.md and the figures. ``verdict_fit``: per validation trial the verdict's
    ``(target, model)`` torques (or None); ``final_residual``: per trial the residual left after the
    verdict or the greedy set."""
    from . import plots
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "diagnosis.json"), "w") as f:
        json.dump(d, f, indent=1)
    regressors = state_regressors(base_val) if regressors is None else regressors
    base_R = np.hstack([r["residual"] for r in base_val.values()])
    figs = [plots.residual_time(base_val, analysis["windows"], os.path.join(out, "residual_time.png")),
            plots.residual_spectrum(analysis["spectrum"], os.path.join(out, "residual_spectrum.png")),
            plots.residual_state(base_R, regressors, analysis["regression"], os.path.join(out, "residual_state.png")),
            plots.ranking(d, os.path.join(out, "ranking.png"))]
    un = d.get("unexplained")
    if final_residual is not None and un is not None and un.get("after"):
        figs.append(plots.residual_state(np.hstack([np.asarray(final_residual[t], float) for t in base_val]),
                                         regressors, un["regression"], os.path.join(out, "unexplained_state.png"),
                                         title=f"residual left after {' + '.join(un['after'])} (binned means)"))
    if verdict_fit is not None:
        for tr in val:
            figs.append(plots.before_after(tr.time, base_val[tr.name]["target"], base_val[tr.name]["model"],
                                           np.asarray(verdict_fit[tr.name][1], float), d["verdict"],
                                           os.path.join(out, f"before_after_{tr.name}.png")))
    with open(os.path.join(out, "report.md"), "w") as f:
        b = d["baseline"]
        f.write("# Diagnosis\n\n")
        if un is not None:
            f.write(f"**What stays unexplained:** {un['hint']}.\n\n")
        f.write(f"Calibrated on {', '.join(d['calibration_trials'])}; errors on the held-out "
                f"{', '.join(d['validation_trials'])}.\n\n**Verdict: {d['verdict']}**\n\n")
        if "greedy" in d:
            g = d["greedy"]
            f.write(f"Greedy selection: **{' + '.join(g['selected'])}**, held-out norm {g['norm']:.2f} N m "
                    f"({100 * g['improvement']:.0f}% below the baseline).\n\n")
            for s in g["steps"]:
                f.write(f"- + {s['added']}: norm {s['norm']:.2f} N m ({100 * s['improvement']:+.1f}%)\n")
            if g.get("rejected"):
                r = g["rejected"]
                f.write(f"- not added: {r['added']} ({r['why_not']})\n")
            f.write("\n")
        for a, bb, s in d.get("rank_together", []):
            if d["verdict"] in (a, bb):
                other = bb if a == d["verdict"] else a
                f.write(f"{d['verdict']} and {other} rank together: their fits explain the same residual "
                        f"(similarity {s:.2f}); the verdict is the one that explains more.\n\n")
        f.write("| rank | hypothesis | ankle | knee | hip | norm [N m] | improvement | significant |\n"
                "|---|---|---|---|---|---|---|---|\n")
        f.write(f"| - | baseline | {b['rmse']['ankle']:.2f} | {b['rmse']['knee']:.2f} | {b['rmse']['hip']:.2f} | "
                f"{b['norm']:.2f} | | |\n")
        for i, e in enumerate(d["ranking"], 1):
            if e.get("norm") is None:
                f.write(f"| {i} | {e['effect']} | failed | | | | | |\n")
                continue
            f.write(f"| {i} | {e['effect']} | {e['rmse']['ankle']:.2f} | {e['rmse']['knee']:.2f} | "
                    f"{e['rmse']['hip']:.2f} | {e['norm']:.2f} | {100 * e['improvement']:.1f}% | "
                    f"{'yes' if e['significant'] else 'no'} |\n")
        shown = [e for e in d["ranking"] if e.get("norm") is not None and (e["significant"] or e["effect"] ==
                                                                             d["verdict"])]
        if shown:
            f.write("\n## Calibrated values against nominal\n\n| hypothesis | parameter | nominal | calibrated |\n"
                    "|---|---|---|---|\n")
            for e in shown:
                for k, v in e["parameters"].items():
                    nom = e.get("nominal", {}).get(k)
                    f.write(f"| {e['effect']} | {k} | {'' if nom is None else f'{nom:.4g}'} | {v:.4g} |\n")
        if d.get("rank_together"):
            f.write("\n## Hypotheses that rank together\n\n")
            for a, bb, s in d["rank_together"]:
                f.write(f"- {a} and {bb}: their fits explain the same residual (similarity {s:.2f})\n")
        f.write("\n## Evidence\n\n")
        for e in d["ranking"]:
            f.write(f"- **{e['effect']}**: {e['evidence']}\n")
        f.write("\n## Where the base model fails\n\n")
        for w in analysis["windows"][:3]:
            f.write(f"- {w['trial']} {w['start_s']:.1f}-{w['end_s']:.1f} s: residual RMS "
                    + ", ".join(f"{j} {w['rms'][j]:.1f}" for j in JOINTS) + " N m\n")
        sp = d["spectrum_summary"]
        f.write(f"- deck excitation band {sp['deck_band_hz'][0]:.2f}-{sp['deck_band_hz'][1]:.2f} Hz holds "
                + ", ".join(f"{j} {100 * v:.0f}%" for j, v in sp["fraction_in_deck_band"].items())
                + " of the residual power\n")
        for j in JOINTS:
            lg = d["analysis"]["lag"][j]
            top = max(d["analysis"]["regression"][j].items(), key=lambda kv: kv[1])
            f.write(f"- {j}: best alignment at {1000 * lg['lag_s']:.0f} ms ({100 * lg['explained']:.0f}% of the "
                    f"residual); strongest state regressor {top[0].replace('_', ' ')} (R^2 {top[1]:.2f})\n")
        if un is not None:
            f.write(f"\n## What stays unexplained\n\nAfter {' + '.join(un['after']) or 'the base model'}: "
                    f"held-out norm {un['norm']:.2f} N m ({100 * un['fraction_of_baseline']:.0f}% of the "
                    f"baseline); per joint " + ", ".join(f"{j} {un['rmse'][j]:.2f}" for j in JOINTS)
                    + f" N m. Strongest pattern: the {un['joint']} residual follows "
                    f"{(un['follows'] or 'nothing').replace('_', ' ')} (R^2 {un['r2']:.2f}).\n\n{un['hint']}.\n")
        f.write("\n## Figures\n\n")
        for p in figs:
            f.write(f"![{os.path.basename(p)}]({os.path.basename(p)})\n\n")


# ----------------------------------------------------------------------------- config and CLI

CONFIG_KEYS = ("subject", "model", "calibration", "validation", "effects", "calibrate", "criterion", "greedy",
               "kinematics", "solver", "muscle_model", "out", "candidates", "workers")
CANDIDATE_KEYS = ("effects", "parameters")


def _schemas():
    from .config.schema import LEAST_SQUARES_SOLVER, Field, Section
    criterion = Section({"min_improvement": Field(float, 0.03, lo=0.0, hi=1.0, hi_open=True, unit="(fraction)"),
                         "bic_margin": Field(float, 10.0, lo=0.0, unit="(BIC units)")})
    solver = Section({**LEAST_SQUARES_SOLVER.fields, "max_iter": Field(int, 200, lo=1, hi=100000)})
    return criterion, solver


def load_config(path) -> dict:
    """Read and validate a diagnosis config (paths relative to its folder)."""
    from .config import read_yaml
    cfg = read_yaml(path, "diagnosis config")
    return normalize_config(cfg, os.path.dirname(os.path.abspath(path)), path)


def normalize_config(cfg, folder=".", where="diagnosis config"):
    """Validate keys, resolve paths, fill defaults; returns a new dict (``model_config`` added)."""
    from .config import check_keys, flat_model_config, resolve_path
    from .config.schema import KINEMATICS, Field
    check_keys(cfg, CONFIG_KEYS, where)
    out = dict(cfg)
    for key in ("calibration", "validation"):
        v = out.get(key) or []
        v = [v] if isinstance(v, str) else Field(list).check(v, key, where)
        out[key] = [resolve_path(t, folder, f"{key}[{i}]", where) for i, t in enumerate(v)]
        if not out[key]:
            raise DataError(f"{where}: '{key}' is missing or empty")
        for t in out[key]:
            if not os.path.exists(t):
                raise DataError(f"{where}: {key}: file {t} does not exist")
    if out.get("subject"):
        out["subject"] = resolve_path(out["subject"], folder, "subject", where)
    # the candidates are not switched on in the base model: they are tried one by one
    out["model_config"] = flat_model_config({k: v for k, v in out.items() if k != "effects"}, folder, where)
    effects = out.get("effects")
    if isinstance(effects, str):
        raise DataError(f"{where}: effects must be a list of effect names (e.g. [{effects}]), got a string")
    CRITERION, SOLVER = _schemas()
    out["criterion"] = CRITERION.check(out.get("criterion"), where, "criterion.")
    out["kinematics"] = KINEMATICS.check(out.get("kinematics"), where, "kinematics.")
    out["solver"] = SOLVER.check(out.get("solver"), where, "solver.")
    out["greedy"] = Field(bool, False).check(out.get("greedy", False), "greedy", where)
    out["candidates"] = _check_candidates(out.get("candidates"), effects, where)
    out["workers"] = Field(int, None, lo=1, hi=64, nullable=True).check(out.get("workers"), "workers", where)
    out["out"] = resolve_path(out.get("out", "results/diagnose"), folder, "out", where)
    return out


def _check_candidates(c, effects, where):
    """``candidates: {effects: all | none | [names], parameters: none | [names]}``, checked; the
    top-level ``effects`` list stands for ``candidates.effects`` when that is not given."""
    from .config import check_keys
    c = {} if c is None else c
    if not isinstance(c, dict):
        raise DataError(f"{where}: candidates must be a mapping {{effects: ..., parameters: ...}}, got {c!r}")
    check_keys(c, CANDIDATE_KEYS, f"{where}: candidates")
    eff = c.get("effects", effects if effects else "all")
    if isinstance(eff, str):
        if eff not in ("all", "none"):
            raise DataError(f"{where}: candidates.effects must be all, none or a list of effect names, got {eff!r}")
    else:
        from .config.schema import Field
        eff = Field(list).check(eff, "candidates.effects", where)
        for n in eff:
            try:
                get_effect(n)
            except DataError as e:
                raise DataError(f"{where}: candidates.effects: {e}") from None
    par = c.get("parameters", list(DEFAULT_PARAMETERS))
    if par is None or par == "none":
        par = []
    elif isinstance(par, str):
        raise DataError(f"{where}: candidates.parameters must be a list of parameter names (e.g. [{par}]) or none")
    else:
        from .config.schema import Field
        par = [str(p) for p in Field(list).check(par, "candidates.parameters", where)]
        from .parameters import MUSCLE_KEYS, base_specs
        names = list(base_specs())
        for p in par:
            key = p[len(PARAMETER_PREFIX):] if p.startswith(PARAMETER_PREFIX) else p
            if key not in MUSCLE_KEYS and key not in names and not any(n.startswith(key + ".") for n in names):
                from .config.keys import nearest_hint
                raise DataError(f"{where}: candidates.parameters: unknown parameter '{p}'"
                                f"{nearest_hint(key, sorted(MUSCLE_KEYS) + names)}")
    return {"effects": eff, "parameters": par}


def run_diagnosis(cfg: dict, progress=print) -> dict:
    """Run a normalized diagnosis config; writes ``cfg['out']/diagnosis.json`` and the report."""
    mc = cfg["model_config"]
    subject = mc.load_subject()
    cut = (cfg.get("kinematics") or {}).get("cutoff_hz", "auto")
    crit = Criterion(**(cfg.get("criterion") or {}), cutoff_hz=6.0 if cut == "auto" else float(cut))
    cand = cfg.get("candidates") or {"effects": cfg.get("effects") or "all", "parameters": None}
    params = cand.get("parameters")
    return diagnose(mc, subject, cfg["calibration"], cfg["validation"], cand.get("effects"),
                    cfg.get("calibrate"), crit, bool(cfg.get("greedy", False)), None,
                    cut, cfg.get("solver"), progress, cfg["out"],
                    candidate_parameters=None if params is None else (params or "none"),
                    workers=cfg.get("workers"))

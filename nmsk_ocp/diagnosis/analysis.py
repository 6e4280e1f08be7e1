"""Where a calibrated model fails: held-out residuals, their worst windows, spectrum, lag and
regressions on the state, the evidence text of a candidate, and what stays unexplained."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.diagnosis.hypotheses import CROSSING, RANK_TOGETHER_SIMILARITY, Criterion
from nmsk_ocp.estimation.calibration import trial_series


def mapped_function(model, name, n):
    """``model.function(name)`` over ``n`` samples with ``p`` shared: with the fast core on, the
    compiled C from the cache (a missing library compiles in the background for the next run,
    the virtual machine serves meanwhile); else the virtual machine's map. ``p`` is an input, so
    one library serves every subject, parameter value and parameter hypothesis of a model."""
    def build():
        f = model.function(name)
        F = f.map(f"{name}_map{n}", "serial", n, [f.index_in("p")], [])
        from nmsk_ocp.codegen import compiled, fast_core_enabled
        return compiled(F, {"flags": ("-O1",)}, background=True) if fast_core_enabled() else F
    return model.cached(("diagnosis_map", name, int(n)), build)


def held_out_torques(model, trial, p, activation=None, target=None):
    """``(target, model)`` torques (3, N) [N m] of one trial at ``p``, reusing the activations
    and the target torques when given (when the free parameters do not change them). A trial
    whose ``target`` is ``"tracking"`` is tracked by the model (:mod:`nmsk_ocp.estimation.tracking`):
    the model's torques along the kinematics it estimated, and those plus the residual torque it
    needed (``target`` is then not reused: it depends on the model)."""
    p = np.asarray(p, float)
    A = np.array(model.activation_series(trial.n, trial.dt)(trial.emg, p)[2]) if activation is None else activation
    args = [trial.q, trial.qdot, A]
    if model.compliant:
        from nmsk_ocp.model.series import compliant_fibre_series
        args.append(compliant_fibre_series(model, trial.q, trial.qdot, A, trial.dt, p))
    if getattr(trial, "target", None) == "tracking":
        from nmsk_ocp.estimation.tracking import track_states
        est = track_states(model, trial, p, A, sigma_r=trial.residual_sigma,
                           fibre_lengths=args[3] if model.compliant else None)
        return est.target, est.muscle_torque
    tau = np.array(mapped_function(model, "joint_torques", trial.n)(*args, p))
    if target is None:
        from nmsk_ocp.estimation.calibration_report import target_torques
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


def tracking_bic(model, trials, p, k: int, n_eff: float) -> float:
    """BIC of a fit from the residual torques [N m] its model leaves tracking ``trials`` (the
    calibration trials marked ``target = "tracking"``) at ``p``, with ``k`` free parameters
    over ``n_eff`` independent samples: the same form as :func:`bic`, ``n_eff ln(RSS / 3) +
    k ln(n_eff)`` with ``RSS`` the mean squared residual per sample summed over the joints. The
    fit itself stays on the calibration target; with angle noise that target's own noise would
    otherwise decide the BIC test.

    Example
    -------
    >>> tracking_bic(model, tracked_cal, res.p, len(res.free), 950.0)          # doctest: +SKIP
    2107.3
    """
    return residual_bic([np.subtract(*held_out_torques(model, t, p)) for t in trials], k, n_eff)


def residual_bic(residuals, k: int, n_eff: float) -> float:
    """:func:`bic`'s form from residual torques (each (3, N) [N m]) themselves: ``n_eff ln(RSS / 3)
    + k ln(n_eff)``, ``RSS`` the mean squared residual per sample summed over the joints.

    Example
    -------
    >>> round(residual_bic([np.ones((3, 10))], 2, 10.0), 3)
    4.605
    """
    ss = sum(float(np.sum(np.asarray(R) ** 2)) for R in residuals)
    n = sum(np.asarray(R).shape[1] for R in residuals)
    return float(n_eff * np.log(ss / n / 3) + k * np.log(n_eff))


def bic(cal_result, trials, criterion: Criterion, n_eff: float | None = None) -> float:
    """BIC of a calibration's training fit over ``n_eff`` independent samples.

    ``n_eff`` comes from the base model's training residual
    (:func:`nmsk_ocp.signals.statistics.effective_sample_size`), the same count for every
    candidate; without it, the filter's rule of thumb 2 fc / fs per sample is used.
    """
    n_samples = sum(t.n for t in trials)
    rate = 1.0 / trials[0].dt
    if n_eff is None:
        n_eff = 3 * n_samples * min(1.0, 2 * criterion.cutoff_hz / rate)
    rss = 2 * cal_result.cost            # cost = 0.5 |r|^2 with r = R / sqrt(N): |r|^2 = RSS / N
    k = len(cal_result.free)
    return float(n_eff * np.log(rss / 3) + k * np.log(n_eff))

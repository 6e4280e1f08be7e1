"""Diagnosis: see where the model fails, learn which physical effect is missing (``nmsk diagnose``).

1. Calibrate the base model on the calibration trial(s).
2. For each effect of the library, calibrate base + that effect on the same
   trials and measure the error on the validation trials, which the fits
   never see (``rmse`` per joint and ``norm = sqrt(ankle^2 + knee^2 + hip^2)``,
   pooling all validation samples).
3. Rank by held-out improvement (the fractional fall of ``norm``). An effect is
   **significant** only if it also wins a penalized criterion, so that noise
   and extra parameters alone do not: it must cut the held-out norm by at
   least ``min_improvement`` (default 3%) *and* lower the Bayesian information
   criterion of the training fit by ``bic_margin`` (default 10), with
   ``BIC = n ln(RSS / n) + k ln(n)`` counted over the *independent* samples:
   after the 6 Hz zero-lag filter, a 100 Hz signal carries about
   ``2 * 6 / 100`` independent samples per sample. ``verdict`` is the top
   significant effect, or ``"none"``.
4. Residual analyses of the base model on the validation trials add evidence:
   the worst time windows, the residual spectrum against the deck's excitation
   band, the lag that best aligns model and measurement, and regressions of the
   residual on joint angle, angular velocity, time into the trial, activation
   level, musculotendon velocity, deck acceleration and the RF channel.
5. Optionally, greedy forward selection adds the best effect and repeats while
   the next one is significant on top of those already chosen.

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

from .calibration import Calibration, CalibrationTrial, free_parameters, prepare_trial, trial_series
from .effects import LIBRARY, get_effect
from .errors import DataError, SolverError
from .names import JOINTS, MUSCLES
from .statistics import effective_sample_size

#: Muscles crossing each joint (for the activation-level regressor).
CROSSING = {"ankle": ("TA", "GAS", "SOL"), "knee": ("RF", "VAS", "BF", "GAS"), "hip": ("GLU", "RF", "BF")}


@dataclass
class Criterion:
    """When an effect counts as significant (see the module docstring)."""

    min_improvement: float = 0.03
    bic_margin: float = 10.0
    cutoff_hz: float = 6.0


def residuals(model, trials, p=None) -> dict:
    """Per trial: ``{"time", "target", "model", "residual" (3, N) [N m], "activation", "VMT", "q", "qdot", "deck"}``."""
    out = {}
    for tr in trials:
        s = trial_series(model, tr, p)
        out[tr.name] = {"time": tr.time, "target": s["tau_target"], "model": s["tau_model"],
                        "residual": s["tau_target"] - s["tau_model"], "activation": s["activation"],
                        "VMT": s["VMT"], "q": tr.q, "qdot": tr.qdot, "deck": tr.deck}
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
    for j, regs in state_regressors(res).items():
        out["regression"][j] = {k: _r2(x, R[JOINTS.index(j)]) for k, x in regs.items()}
    return out


def state_regressors(res: dict) -> dict:
    """Per joint, the state variables the residual is regressed on (all trials pooled): joint
    angle [rad], angular velocity [rad/s], time into the trial [s], mean activation of the muscles
    crossing the joint, their mean musculotendon velocity [m/s], deck surge acceleration [m/s^2],
    and RF's activation (the channel an unmodelled hip flexor would follow)."""
    t_into = np.concatenate([r["time"] - r["time"][0] for r in res.values()])
    A = np.hstack([r["activation"] for r in res.values()])
    V = np.hstack([r["VMT"] for r in res.values()])
    Q = np.hstack([r["q"] for r in res.values()])
    QD = np.hstack([r["qdot"] for r in res.values()])
    D = np.hstack([r["deck"] for r in res.values()])
    out = {}
    for i, j in enumerate(JOINTS):
        idx = [MUSCLES.index(m) for m in CROSSING[j]]
        out[j] = {"joint_angle": Q[i], "angular_velocity": QD[i], "time_into_trial": t_into,
                  "activation_level": A[idx].mean(axis=0), "musculotendon_velocity": V[idx].mean(axis=0),
                  "deck_acceleration": D[6], "RF_activation": A[MUSCLES.index("RF")]}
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
    """Plain words: what the effect explains, and the residual pattern that points to it."""
    imp = entry.get("improvement")
    if imp is None:
        return f"{effect.name}: calibration failed ({entry.get('error', 'unknown error')})"
    per = ", ".join(f"{j} {baseline['rmse'][j]:.1f}->{entry['rmse'][j]:.1f}" for j in JOINTS)
    parts = [f"adding {effect.name} cuts the held-out error by {100 * imp:.0f}% ({per} N m)"]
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
        shown = ", ".join(f"{k} = {v:.3g}" for k, v in list(entry["parameters"].items())[:4])
        more = "" if len(entry["parameters"]) <= 4 else f" (+{len(entry['parameters']) - 4} more)"
        parts.append(f"calibrated {shown}{more}")
    if not entry.get("significant"):
        parts.append("not significant: " + entry.get("why_not", ""))
    return "; ".join(parts)


# ----------------------------------------------------------------------------- the ranking


def _calibrate(base, P, subject, effects, cal_trials, free_spec, solver_opts):
    model = base.with_effects(*effects).build(P, subject)
    free = free_parameters(model, free_spec)
    res = Calibration(model, cal_trials, free, **solver_opts).solve(check=False)
    return model, res


def diagnose(parameters, subject, calibration, validation, effects=None, free=None, criterion=None,
             greedy=False, muscle_model=None, cutoff_hz="auto", solver=None, progress=print, out=None) -> dict:
    """Rank the library's effects by how much each explains; returns the ``diagnosis.json`` dict.

    Parameters
    ----------
    parameters : str, path, ModelParameters or ModelConfig
        The base model (its own effects stay on in every fit).
    subject : Subject or None
    calibration, validation : lists of paths or CalibrationTrial
        Trials fitted, and trials the fits never see.
    effects : list of names, optional
        Candidates (default: the whole library, in the order of docs/effects.md section 2).
    free : list, optional
        The base free parameters (``calibrate`` config list; default 7 Fiso scales).
    criterion : Criterion, optional
    greedy : bool
        Also run greedy forward selection.
    out : str, optional
        Folder for diagnosis.json, report.md and the figures.
    """
    from .config import ModelConfig
    t0 = time.perf_counter()
    criterion = criterion or Criterion(cutoff_hz=cutoff_hz)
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
    names = list(effects) if effects else [c.name for c in LIBRARY]
    present = set(P.effects)
    names = [n for n in names if n not in present]
    for n in names:
        get_effect(n)
    say = progress or (lambda *a: None)
    say(f"[diagnose] base model: calibrating on {', '.join(t.name for t in cal)}")
    base_model, base_res = _calibrate(base, P, subject, [], cal, free, solver_opts)
    if not base_res.success:
        raise SolverError(f"the base model's calibration failed: Ipopt status '{base_res.status}'")
    base_val = residuals(base_model, val, base_res.p)
    # the independent samples of the training residual, counted once for every candidate
    n_eff = effective_sample_size([r["residual"] for r in residuals(base_model, cal, base_res.p).values()])
    baseline = {"rmse": {j: v for j, v in pooled(base_val).items() if j in JOINTS}, "norm": pooled(base_val)["norm"],
                "parameters": base_res.x, "bic": bic(base_res, cal, criterion, n_eff)}
    analysis = analyse_residuals(base_val)
    ranking = []
    fits = {}
    for name in names:
        eff = get_effect(name)
        t1 = time.perf_counter()
        entry = {"effect": name}
        try:
            m, r = _calibrate(base, P, subject, [name], cal, free, solver_opts)
            if not r.success:
                raise SolverError(f"Ipopt status '{r.status}'")
            ev = pooled(residuals(m, val, r.p))
            own = {k: v for k, v in r.x.items() if k.startswith(f"{name}.")}
            entry.update(rmse={j: ev[j] for j in JOINTS}, norm=ev["norm"],
                         improvement=(baseline["norm"] - ev["norm"]) / baseline["norm"],
                         parameters={k.split(".", 1)[1]: v for k, v in own.items()},
                         bic=bic(r, cal, criterion, n_eff))
            d_bic = entry["bic"] - baseline["bic"]
            ok_imp = entry["improvement"] >= criterion.min_improvement
            ok_bic = d_bic <= -criterion.bic_margin
            entry["significant"] = bool(ok_imp and ok_bic)
            entry["delta_bic"] = d_bic
            if not entry["significant"]:
                entry["why_not"] = (f"held-out improvement {100 * entry['improvement']:.1f}% "
                                    f"(needs >= {100 * criterion.min_improvement:.0f}%)" if not ok_imp else
                                    f"training BIC falls by {-d_bic:.1f} (needs >= {criterion.bic_margin:g})")
            fits[name] = (m, r)
        except (SolverError, DataError, RuntimeError) as e:
            entry.update(rmse=None, norm=None, improvement=None, significant=False, parameters={},
                         error=f"{type(e).__name__}: {e}")
        entry["seconds"] = time.perf_counter() - t1
        entry["evidence"] = evidence_text(eff, entry, baseline, analysis)
        say(f"[diagnose] {name:24s} " + (f"held-out norm {entry['norm']:.2f} N m ({100 * entry['improvement']:+.1f}%)"
                                          if entry.get("norm") is not None else entry.get("error", ""))
            + ("  significant" if entry["significant"] else "") + f"  [{entry['seconds']:.1f} s]")
        ranking.append(entry)
    ranking.sort(key=lambda e: -(e["improvement"] if e.get("improvement") is not None else -np.inf))
    sig = [e for e in ranking if e["significant"]]
    verdict = sig[0]["effect"] if sig else "none"
    result = {"baseline": baseline, "ranking": ranking, "verdict": verdict,
              "criterion": {"min_improvement": criterion.min_improvement, "bic_margin": criterion.bic_margin,
                            "independent_samples_per_sample": n_eff / (3 * sum(t.n for t in cal)),
                            "independent_samples": n_eff},
              "calibration_trials": [t.name for t in cal], "validation_trials": [t.name for t in val],
              "cutoff_hz": cutoffs,
              "analysis": {k: v for k, v in analysis.items() if k != "spectrum"},
              "spectrum_summary": {"deck_band_hz": analysis["spectrum"]["deck_band_hz"],
                                   "fraction_in_deck_band": analysis["spectrum"]["fraction_in_deck_band"]}}
    if greedy and verdict != "none":
        result["greedy"] = _greedy(base, P, subject, cal, val, free, solver_opts, criterion, ranking,
                                   baseline, say, n_eff)
    result["seconds"] = time.perf_counter() - t0
    if out:
        write_outputs(result, out, base_model, base_res, fits.get(verdict), val, analysis, base_val)
    return result


def _greedy(base, P, subject, cal, val, free, solver_opts, criterion, ranking, baseline, say, n_eff=None):
    chosen = [ranking[0]["effect"]]
    cur_norm = ranking[0]["norm"]
    cur_bic = ranking[0]["bic"]
    steps = [{"effects": list(chosen), "norm": cur_norm}]
    candidates = [e["effect"] for e in ranking[1:] if e.get("improvement") is not None and e["improvement"] > 0]
    while candidates:
        best = None
        for name in candidates:
            try:
                m, r = _calibrate(base, P, subject, chosen + [name], cal, free, solver_opts)
            except (SolverError, DataError, RuntimeError):
                continue
            if not r.success:
                continue
            ev = pooled(residuals(m, val, r.p))
            imp = (cur_norm - ev["norm"]) / cur_norm
            b = bic(r, cal, criterion, n_eff)
            if imp >= criterion.min_improvement and b - cur_bic <= -criterion.bic_margin:
                if best is None or ev["norm"] < best[1]:
                    best = (name, ev["norm"], b)
        if best is None:
            break
        chosen.append(best[0])
        candidates.remove(best[0])
        cur_norm, cur_bic = best[1], best[2]
        steps.append({"effects": list(chosen), "norm": cur_norm})
        say(f"[diagnose] greedy: + {best[0]} -> held-out norm {cur_norm:.2f} N m")
    return {"selected": chosen, "steps": steps,
            "improvement": (baseline["norm"] - cur_norm) / baseline["norm"]}


def format_ranking(d) -> str:
    """The short ranked table printed on the terminal."""
    lines = ["baseline held-out RMSE: " + ", ".join(f"{j} {d['baseline']['rmse'][j]:.2f}" for j in JOINTS)
             + f"  (norm {d['baseline']['norm']:.2f} N m)",
             f"{'rank':>4s}  {'effect':24s} {'norm [N m]':>10s} {'improvement':>11s} {'dBIC':>8s}  significant"]
    for i, e in enumerate(d["ranking"], 1):
        if e.get("norm") is None:
            lines.append(f"{i:4d}  {e['effect']:24s} {'failed':>10s}")
            continue
        lines.append(f"{i:4d}  {e['effect']:24s} {e['norm']:10.2f} {100 * e['improvement']:10.1f}% "
                     f"{e['delta_bic']:8.1f}  {'yes' if e['significant'] else 'no'}")
    lines.append(f"verdict: {d['verdict']}")
    if d["verdict"] != "none":
        lines.append("evidence: " + d["ranking"][0]["evidence"] if d["ranking"][0]["effect"] == d["verdict"] else "")
    if "greedy" in d:
        lines.append(f"greedy selection: {' + '.join(d['greedy']['selected'])} "
                     f"({100 * d['greedy']['improvement']:.0f}% below the baseline)")
    return "\n".join(x for x in lines if x)


# ----------------------------------------------------------------------------- outputs


def write_outputs(d, out, base_model, base_res, verdict_fit, val, analysis, base_val):
    """diagnosis.json, report.md and the figures."""
    from . import plots
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "diagnosis.json"), "w") as f:
        json.dump(d, f, indent=1)
    figs = [plots.residual_time(base_val, analysis["windows"], os.path.join(out, "residual_time.png")),
            plots.residual_spectrum(analysis["spectrum"], os.path.join(out, "residual_spectrum.png")),
            plots.residual_state(base_val, analysis["regression"], os.path.join(out, "residual_state.png")),
            plots.ranking(d, os.path.join(out, "ranking.png"))]
    if verdict_fit is not None:
        m, r = verdict_fit
        after = residuals(m, val, r.p)
        for tr in val:
            figs.append(plots.before_after(tr.time, base_val[tr.name]["target"], base_val[tr.name]["model"],
                                           after[tr.name]["model"], d["verdict"],
                                           os.path.join(out, f"before_after_{tr.name}.png")))
    with open(os.path.join(out, "report.md"), "w") as f:
        b = d["baseline"]
        f.write("# Diagnosis\n\n")
        f.write(f"Calibrated on {', '.join(d['calibration_trials'])}; errors on the held-out "
                f"{', '.join(d['validation_trials'])}.\n\n**Verdict: {d['verdict']}**\n\n")
        f.write("| rank | effect | ankle | knee | hip | norm [N m] | improvement | significant |\n"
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
        f.write("\n## Figures\n\n")
        for p in figs:
            f.write(f"![{os.path.basename(p)}]({os.path.basename(p)})\n\n")


# ----------------------------------------------------------------------------- config and CLI

CONFIG_KEYS = ("subject", "model", "calibration", "validation", "effects", "calibrate", "criterion", "greedy",
               "kinematics", "solver", "muscle_model", "out")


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
    out["out"] = resolve_path(out.get("out", "results/diagnose"), folder, "out", where)
    return out


def run_diagnosis(cfg: dict, progress=print) -> dict:
    """Run a normalized diagnosis config; writes ``cfg['out']/diagnosis.json`` and the report."""
    mc = cfg["model_config"]
    subject = mc.load_subject()
    cut = (cfg.get("kinematics") or {}).get("cutoff_hz", "auto")
    crit = Criterion(**(cfg.get("criterion") or {}), cutoff_hz=6.0 if cut == "auto" else float(cut))
    return diagnose(mc, subject, cfg["calibration"], cfg["validation"], cfg.get("effects"),
                    cfg.get("calibrate"), crit, bool(cfg.get("greedy", False)), None,
                    cut, cfg.get("solver"), progress, cfg["out"])

"""Diagnosis: see where the model fails, learn what it is missing (``nmsk diagnose``).

The vocabulary is open: a **hypothesis** is either an effect of the library
(a mechanism the base model lacks, :mod:`nmsk_ocp.model.effects`) or a **parameter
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
   of the base model's training residual (:mod:`nmsk_ocp.signals.statistics`); and its
   held-out norm must fall by at least the **noise floor's uncertainty** [N m]
   (:func:`nmsk_ocp.diagnosis.noise.noise_floor`: the standard deviation, over
   Monte-Carlo draws of the measured angle noise, of the held-out norm that noise
   alone produces): ``norm_base - norm >= noise_floor.uncertainty``. A hypothesis
   whose parameters enter the inverse dynamics (segment inertia, anthropometry)
   scales the angle noise in the target: its floor is drawn again through its own
   model, and the tests count only the fall that is not the floor's own
   (:func:`nmsk_ocp.diagnosis.noise.noise_corrected_drop`).
   ``verdict`` is the top significant hypothesis, or ``"none"``. Hypotheses
   whose fits explain the same part of the residual **rank together**.
   **Measurement hypotheses** (``emg_offset``, ``emg_crosstalk``:
   :mod:`nmsk_ocp.model.measurement_effects`) are fitted alongside, reported apart in
   ``measurement``, and never the verdict; a significant one that explains more
   than the best physical hypothesis, or is significant on top of it, becomes a
   correction: every physical candidate is then fitted again on top of it and
   ranked against ``corrected_baseline`` (:mod:`nmsk_ocp.diagnosis.measurement`).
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
import time

import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import JOINTS
from nmsk_ocp.diagnosis.analysis import (
    UNEXPLAINED_R2,
    analyse_residuals,
    analyse_unexplained,
    bic,
    evidence_text,
    held_out_torques,
    mapped_function,
    pooled,
    rank_together,
    regression_table,
    residual_bic,
    residuals,
    state_regressors,
    unexplained_hint,
)
from nmsk_ocp.diagnosis.config import (
    CANDIDATE_KEYS,
    CONFIG_KEYS,
    FIT_WALL_SECONDS,
    HELD_OUT_TARGETS,
    TRACKING_RESIDUAL_SIGMA,
    check_candidates,
    load_config,
    normalize_config,
)
from nmsk_ocp.diagnosis.fits import FitContext, FitRunner, default_workers
from nmsk_ocp.diagnosis.hypotheses import (
    ANTHROPOMETRY_BAND,
    CROSSING,
    DEFAULT_PARAMETERS,
    GREEDY_CANDIDATES,
    GROUP_SCALE,
    GROUP_SHIFT,
    MEASUREMENT_HYPOTHESES,
    PARAMETER_PREFIX,
    RANK_TOGETHER_SIMILARITY,
    Criterion,
    Hypothesis,
    effect_hypothesis,
    measurement_hypothesis,
    parameter_hypothesis,
)
from nmsk_ocp.diagnosis.measurement import choose_corrections, corrected_baseline, failed_test
from nmsk_ocp.diagnosis.noise import cutoff_checks, noise_corrected_drop, noise_floor
from nmsk_ocp.diagnosis.report import format_ranking, improvement_text, write_outputs
from nmsk_ocp.diagnosis.result import DiagnosisResult
from nmsk_ocp.estimation.calibration import Calibration, CalibrationTrial, free_parameters, prepare_trial
from nmsk_ocp.estimation.calibration_report import fit_metrics
from nmsk_ocp.model.effects import LIBRARY, get_effect
from nmsk_ocp.signals.statistics import effective_sample_size

# ----------------------------------------------------------------------------- the ranking

#: the diagnosis's public names, whichever of its modules defines them
__all__ = ["diagnose", "run_diagnosis", "load_config", "normalize_config", "check_candidates", "Criterion",
           "Hypothesis", "effect_hypothesis", "parameter_hypothesis", "residuals", "pooled", "bic",
           "analyse_residuals", "analyse_unexplained", "state_regressors", "regression_table", "evidence_text",
           "rank_together", "held_out_torques", "mapped_function", "unexplained_hint", "format_ranking",
           "write_outputs", "CROSSING", "GROUP_SCALE", "GROUP_SHIFT", "ANTHROPOMETRY_BAND",
           "RANK_TOGETHER_SIMILARITY", "UNEXPLAINED_R2", "PARAMETER_PREFIX", "DEFAULT_PARAMETERS",
           "GREEDY_CANDIDATES", "CONFIG_KEYS", "CANDIDATE_KEYS", "default_workers",
           "MEASUREMENT_HYPOTHESES", "measurement_hypothesis"]


def _entry(h, fit, baseline, criterion, analysis, floor=None) -> dict:
    """A ranking entry (the ``diagnosis.json`` form) from a fit. ``floor``: the base model's noise
    floor (:func:`~nmsk_ocp.diagnosis.noise.noise_floor`); an improvement smaller than its
    uncertainty is never significant, and a fit with a floor of its own (it changes the target)
    is tested on the fall that is not its floor's (:func:`failed_test`)."""
    floor = floor or {}
    entry = {"effect": h.name, "kind": h.kind}
    if "error" in fit:
        entry.update(rmse=None, norm=None, improvement=None, significant=False, parameters={}, error=fit["error"])
    else:
        if h.kind in ("effect", "measurement"):
            own = {k.split(".", 1)[1]: v for k, v in fit["x"].items() if k.startswith(f"{h.name}.")}
            nominal = {k.split(".", 1)[1]: v for k, v in fit["nominal"].items() if k.startswith(f"{h.name}.")}
        else:
            names = [f.name for f in h.free]
            own = {k: fit["x"][k] for k in names}
            nominal = {k: fit["nominal"][k] for k in names}
        entry.update(rmse=fit["rmse"], norm=fit["norm"],
                     improvement=(baseline["norm"] - fit["norm"]) / baseline["norm"],
                     parameters=own, nominal=nominal, bic=fit["bic"])
        if fit.get("series"):            # R^2 and NRMSE per held-out trial and joint
            entry["fit"] = {t: fit_metrics(tg, md) for t, (tg, md) in fit["series"].items()}
        ref = {**baseline, "floor": floor.get("norm")}
        if fit.get("own_floor"):
            entry["noise_floor"] = fit["own_floor"]
            entry["noise_corrected_improvement"] = noise_corrected_drop(ref, fit) / baseline["norm"]
        why = failed_test(criterion, ref, fit, floor.get("uncertainty") or 0.0)
        entry["significant"] = why is None
        entry["delta_bic"] = entry["bic"] - baseline["bic"]
        if why is not None:
            entry["why_not"] = why
    entry["seconds"] = fit["seconds"]
    if fit.get("iterations") is not None:
        entry["iterations"] = fit["iterations"]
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
             candidate_parameters=None, workers=None, measurement=None, detect=None,
             angle_drift_deg: float = 0.0, held_out: str = "inverse_dynamics",
             residual_sigma: float = TRACKING_RESIDUAL_SIGMA) -> dict:
    """Rank the candidate hypotheses by how much each explains; returns a :class:`DiagnosisResult`
    (the ``diagnosis.json`` document, read as a mapping, with the result protocol).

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
    measurement : list of names or "none", optional
        Measurement hypotheses (default :data:`MEASUREMENT_HYPOTHESES`): fitted first and
        reported in ``measurement``; the significant ones correct every later fit.
    detect : list of hypothesis names or "all", optional
        Also estimate each named candidate's **detectability** (effects, parameter hypotheses
        such as ``"parameter:curves.vmax"`` and measurement hypotheses such as
        ``"emg_offset"``), the smallest magnitude these recordings
        could reveal (:mod:`nmsk_ocp.diagnosis.detect`; two calibrations per
        magnitude tried, so off by default); reported in ``detectability``.
    angle_drift_deg : float, optional
        The slow drift of the motion capture's angles [deg] (largest excursion), which no
        analysis of the data can measure: counted in the noise floor and the detectability
        when given (:func:`nmsk_ocp.diagnosis.noise.noise_floor`).
    held_out : str
        How the validation trials are compared with each fit: ``"inverse_dynamics"`` (the
        torques of the twice-differentiated, filtered angles) or ``"tracking"``: each fit's
        model tracks the raw angles with its own dynamics and a residual torque of scale
        ``residual_sigma`` [N m] (:mod:`nmsk_ocp.estimation.tracking`), and its held-out error is
        that residual torque. Fitting stays on the calibration trials' own target.
    out : str, optional
        Folder for diagnosis.json, report.md and the figures.
    """
    from nmsk_ocp.model.config import ModelConfig
    t0 = time.perf_counter()
    criterion = criterion or Criterion(cutoff_hz=cutoff_hz if isinstance(cutoff_hz, (int, float)) else 6.0)
    solver_opts = {"max_iter": 200, "tol": 1e-8, "max_wall_time": FIT_WALL_SECONDS, **(solver or {})}
    base = parameters if isinstance(parameters, ModelConfig) else ModelConfig(muscle_model=muscle_model)
    if muscle_model is not None and base.muscle_model is None:
        base = dataclasses.replace(base, muscle_model=muscle_model)
    if not isinstance(parameters, ModelConfig):
        from nmsk_ocp.model.parameters import load_parameters
        P = load_parameters(parameters)
    else:
        P = base.load_parameters(subject)
    probe = base.build(P, subject)
    cutoffs = {}

    def prepare(t):
        if isinstance(t, CalibrationTrial):
            return t
        from nmsk_ocp.signals.residual_analysis import cutoff_rule
        from nmsk_ocp.trials.trial import load_trial
        trial = load_trial(t)
        cutoffs[trial.name] = cutoff_rule(trial) if cutoff_hz in (None, "auto") else float(cutoff_hz)
        return prepare_trial(trial, probe, cutoffs[trial.name])
    cal = [prepare(t) for t in calibration]
    val = [prepare(t) for t in validation]
    if not cal or not val:
        raise DataError("diagnose needs at least one calibration trial and one validation trial")
    val = held_out_trials(val, held_out, residual_sigma)
    say = progress or (lambda *a: None)
    checks = cutoff_checks(cal + val)
    for name, c in checks.items():
        if c["warning"]:
            say(f"[diagnose] {name}: {c['warning']}")
    present = set(P.effects) | {e.name for e in probe.effects}
    eff_names, par_names = _candidate_names(effects, candidate_parameters, present)
    hyps = [effect_hypothesis(n) for n in eff_names] + [parameter_hypothesis(probe, n) for n in par_names]
    m_names = MEASUREMENT_HYPOTHESES if measurement is None else (() if measurement == "none" else measurement)
    if detect and detect != "all":
        known = list(m_names) + [h.name for h in hyps]
        unknown = [n for n in detect if n not in known]
        if unknown:
            raise DataError(f"detect: {', '.join(map(str, unknown))} not among this diagnosis's hypotheses "
                            f"({', '.join(known)}): name a candidate effect, a parameter:<name> "
                            f"hypothesis or a measurement hypothesis")
    say(f"[diagnose] base model: calibrating on {', '.join(t.name for t in cal)}")
    base_model, base_res = _calibrate(base, P, subject, [], cal, free, solver_opts)
    if not base_res.success:
        raise SolverError(f"the base model's calibration failed: Ipopt status '{base_res.status}'")
    base_val = residuals(base_model, val, base_res.p)
    # the independent samples of the training residual, counted once for every candidate
    # with a tracking comparison, the training trials are judged by tracking too (their BIC)
    cal_tracked = None
    if held_out == "tracking":
        try:
            cal_tracked = held_out_trials(cal, held_out, residual_sigma, "calibration")
        except DataError as e:
            say(f"[diagnose] the training BIC stays on the calibration target: {e}")
    train_R = [r["residual"] for r in residuals(base_model, cal_tracked or cal, base_res.p).values()]
    n_eff = effective_sample_size(train_R)
    bp = pooled(base_val)
    baseline = {"rmse": {j: v for j, v in bp.items() if j in JOINTS}, "norm": bp["norm"],
                "parameters": base_res.x,
                "bic": (residual_bic(train_R, len(base_res.free), n_eff) if cal_tracked
                        else bic(base_res, cal, criterion, n_eff)),
                "fit": {t: fit_metrics(r["target"], r["model"]) for t, r in base_val.items()}}
    analysis = analyse_residuals(base_val)
    floor = noise_floor(base_model, val, base_res.p, checks, {t: r["activation"] for t, r in base_val.items()},
                        angle_drift_deg=angle_drift_deg)
    floor_unc = floor["uncertainty"] or 0.0
    if floor["norm"] is not None:
        say("[diagnose] noise floor (measurement noise alone): " + ", ".join(
            f"{j} {floor['rmse'][j]:.2f}" for j in JOINTS) + f" (norm {floor['norm']:.2f} +- {floor_unc:.2f} N m)")
    workers = default_workers() if workers is None else max(1, int(workers))
    ctx = FitContext(base, P, subject, cal, val, free, solver_opts, criterion, n_eff,
                   {t: r["activation"] for t, r in base_val.items()}, {t: r["target"] for t, r in base_val.items()},
                   floor if floor.get("norm") is not None else None, cal_tracked)
    runner = FitRunner(ctx, min(workers, max(1, len(hyps))))
    say(f"[diagnose] {len(eff_names)} effects and {len(par_names)} parameter hypotheses, "
        f"{runner.workers} worker process{'es' if runner.workers > 1 else ''}")

    entries = [None] * len(hyps)
    m_hyps = [measurement_hypothesis(n, cal) for n in m_names]
    ref = baseline

    def done(i, fit):
        entries[i] = _entry(hyps[i], fit, ref, criterion, analysis, floor)
        e = entries[i]
        say(f"[diagnose] {e['effect']:34s} " + (f"held-out norm {e['norm']:.2f} N m, {improvement_text(e)}"
                                                if e.get("norm") is not None else e.get("error", ""))
            + ("  significant" if e["significant"] else "") + f"  [{e['seconds']:.1f} s]")
    try:
        # measurement and physical hypotheses, each alone against the base model
        fits = runner.map([(h,) for h in m_hyps + hyps],
                          lambda i, f: done(i - len(m_hyps), f) if i >= len(m_hyps) else None)
        m_fits, fits = fits[:len(m_hyps)], fits[len(m_hyps):]
        m_entries = [_entry(h, f, baseline, criterion, analysis, floor) for h, f in zip(m_hyps, m_fits)]
        for e in m_entries:
            say(f"[diagnose] measurement {e['effect']:22s} " + (
                f"held-out norm {e['norm']:.2f} N m ({100 * e['improvement']:+.1f}%)" if e.get("norm") is not None
                else e.get("error", "")) + ("  significant" if e["significant"] else ""))
        top = max((i for i, e in enumerate(entries) if e["significant"]), key=lambda i: entries[i]["improvement"],
                  default=None)
        corrections, corr_fit = choose_corrections(runner, m_hyps, m_fits, m_entries,
                                                   None if top is None else (hyps[top], fits[top]), criterion,
                                                   floor_unc, say)
        m_entries.sort(key=lambda e: -(e["improvement"] if e.get("improvement") is not None else -np.inf))
        base_R = {name: r["residual"] for name, r in base_val.items()}
        if corrections:
            # the physical candidates again, each on top of the corrections, against the corrected baseline
            ref = corrected_baseline(corr_fit, corrections)
            base_R = {t: np.asarray(s[0], float) - np.asarray(s[1], float) for t, s in corr_fit["series"].items()}
            fits = runner.map([tuple(corrections) + (h,) for h in hyps], done)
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
        result = {"baseline": baseline, "ranking": ranking, "verdict": verdict, "measurement": m_entries,
                  **({"corrected_baseline": ref} if corrections else {}),
                  "criterion": {"min_improvement": criterion.min_improvement, "bic_margin": criterion.bic_margin,
                                "independent_samples_per_sample": n_eff / (3 * sum(t.n for t in cal)),
                                "independent_samples": n_eff, "noise_floor_uncertainty": floor_unc},
                  "noise_floor": floor,
                  "held_out": {"target": held_out, **({"residual_sigma": float(residual_sigma)}
                                                      if held_out == "tracking" else {})},
                  "candidates": {"effects": eff_names, "parameters": [PARAMETER_PREFIX + n for n in par_names]},
                  "rank_together": together,
                  "calibration_trials": [t.name for t in cal], "validation_trials": [t.name for t in val],
                  "cutoff_hz": cutoffs, "kinematics_cutoffs": checks,
                  "analysis": {k: v for k, v in analysis.items() if k != "spectrum"},
                  "spectrum_summary": {"deck_band_hz": analysis["spectrum"]["deck_band_hz"],
                                       "fraction_in_deck_band": analysis["spectrum"]["fraction_in_deck_band"]},
                  "workers": runner.workers, "ranking_seconds": ranking_seconds}
        final_series = by_name[verdict][1]["series"] if verdict != "none" else None
        final_names = [verdict] if verdict != "none" else []
        if greedy and verdict != "none":
            t1 = time.perf_counter()
            result["greedy"], g_series = _greedy(runner, hyps, by_name, ranking, verdict, ref, criterion, say,
                                                 together, floor, tuple(corrections))
            result["greedy"]["seconds"] = time.perf_counter() - t1
            final_names, final_series = result["greedy"]["selected"], g_series
    finally:
        runner.close()
    if detect and held_out == "tracking":
        result["detectability"] = {
            h.name: {"magnitude": None, "error": "detectability is estimated for the inverse-dynamics comparison "
                                                 "only (its injected truths carry the noise through the filtered "
                                                 "angles); run once with held_out.target inverse_dynamics"}
            for h in m_hyps + hyps if detect == "all" or h.name in detect}
    elif detect:
        from nmsk_ocp.diagnosis.detect import detect_all
        chosen = [h for h in m_hyps + hyps if detect == "all" or h.name in detect]
        d_model, d_p = base_model, base_res.p
        if corrections:
            # the truth of the injections is the corrected base model; every fit carries the corrections
            d_model = base.with_effects(*[e for h in corrections for e in h.effects]).build(P, subject)
            d_p = corr_fit["p"]
        result["detectability"] = detect_all(ctx, chosen, d_model, d_p, checks, floor_unc, say,
                                             corrections=tuple(corrections), angle_drift_deg=angle_drift_deg)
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
    return DiagnosisResult(result, out or None)


def _calibrate(base, P, subject, effects, cal_trials, free_spec, solver_opts):
    model = base.with_effects(*effects).build(P, subject)
    free = free_parameters(model, free_spec)
    res = Calibration(model, cal_trials, free, **solver_opts).solve(check=False)
    return model, res


def _greedy(runner, hyps, by_name, ranking, verdict, baseline, criterion, say, together=(), floor=None,
            prefix=()):
    """Forward selection from the verdict; returns the ``greedy`` dict and the final fit's series.

    After each addition, a chosen hypothesis that ranks together with another (``together``:
    the single fits' :func:`rank_together` pairs) is swapped for it when the swapped set's
    held-out norm is lower: with two causes at once, the best single explanation of one of them
    may be its look-alike (slower activation dynamics for a longer delay), which the second
    cause then exposes. ``prefix``: the measurement corrections, in every fit. ``floor``: the base
    model's noise floor; each addition passes the tests of :func:`failed_test` against the set
    before it."""
    floor_unc = (floor or {}).get("uncertainty") or 0.0
    h0, f0 = by_name[verdict]
    chosen = [h0]
    cur_norm, cur_bic, cur_series, cur_floor = f0["norm"], f0["bic"], f0["series"], f0.get("floor")
    steps = [{"effects": [verdict], "norm": cur_norm, "added": verdict,
              "improvement": (baseline["norm"] - cur_norm) / baseline["norm"], "significant": True,
              "delta_bic": f0["bic"] - baseline["bic"]}]
    cands = [by_name[e["effect"]][0] for e in ranking if e["effect"] != verdict
             and e.get("improvement") is not None and e["improvement"] > 0][:GREEDY_CANDIDATES]
    rejected = None
    while cands:
        jobs = [prefix + tuple(chosen) + (c,) for c in cands]
        fits = runner.map(jobs)
        tried = []
        for c, f in zip(cands, fits):
            if "error" in f:
                continue
            imp = (cur_norm - f["norm"]) / cur_norm
            d_bic = f["bic"] - cur_bic
            why = failed_test(criterion, {"norm": cur_norm, "bic": cur_bic, "floor": cur_floor}, f, floor_unc,
                              " on top")
            tried.append((c, f, imp, d_bic, why))
        sig = [t for t in tried if t[4] is None]
        if not sig:
            if tried:
                c, f, imp, d_bic, why = min(tried, key=lambda t: t[1]["norm"])
                rejected = {"added": c.name, "effects": [h.name for h in chosen] + [c.name], "norm": f["norm"],
                            "improvement": imp, "delta_bic": d_bic, "significant": False, "why_not": why}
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
            fits = runner.map([prefix + tuple(chosen[:k]) + (alt,) + tuple(chosen[k + 1:]) for k, alt in trials])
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
                cur_norm, cur_bic, cur_series, cur_floor = f["norm"], f["bic"], f["series"], f.get("floor")
                say(f"[diagnose] greedy: {old.name} -> {alt.name} (they rank together) -> held-out norm "
                    f"{cur_norm:.2f} N m")
    return ({"selected": [h.name for h in chosen], "steps": steps, "norm": cur_norm,
             "improvement": (baseline["norm"] - cur_norm) / baseline["norm"], "rejected": rejected}, cur_series)


# ----------------------------------------------------------------------------- config and CLI
# The config is checked in nmsk_ocp.diagnosis.config (load_config, normalize_config, check_candidates,
# CONFIG_KEYS, CANDIDATE_KEYS, imported above), with no CasADi, so that checking it is fast.


def held_out_trials(val, held_out="inverse_dynamics", residual_sigma=TRACKING_RESIDUAL_SIGMA, role="validation"):
    """The validation trials as the diagnosis compares with them: unchanged for
    ``"inverse_dynamics"``; for ``"tracking"``, each marked to be tracked by the model with a
    residual torque of scale ``residual_sigma`` [N m] (it needs its raw angles). ``role`` names
    the trials in the errors (the calibration trials are tracked for their BIC).

    Example
    -------
    >>> [t.target for t in held_out_trials(val, "tracking")]      # doctest: +SKIP
    ['tracking', 'tracking']
    """
    if held_out not in HELD_OUT_TARGETS:
        raise DataError(f"held_out.target must be one of {', '.join(HELD_OUT_TARGETS)}, got {held_out!r}")
    if held_out == "inverse_dynamics":
        return list(val)
    if not residual_sigma or residual_sigma <= 0:
        raise DataError(f"held_out.residual_sigma must be a positive torque [N m], got {residual_sigma!r}")
    out = []
    for t in val:
        if t.raw_q is None:
            raise DataError(f"{role} trial {t.name}: a tracking comparison needs its measured angles, but the "
                            f"trial gives angle derivatives (nothing was filtered); drop them or use "
                            f"held_out.target inverse_dynamics")
        if t.target == "measured":
            raise DataError(f"{role} trial {t.name}: it has measured torques; a tracking comparison replaces "
                            f"inverse dynamics, so use held_out.target inverse_dynamics")
        out.append(dataclasses.replace(t, target="tracking", residual_sigma=float(residual_sigma)))
    return out


def run_diagnosis(cfg: dict, progress=print) -> DiagnosisResult:
    """Run a normalized diagnosis config; writes ``cfg['out']/diagnosis.json`` and the report, and
    returns the :class:`DiagnosisResult`."""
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
                    workers=cfg.get("workers"), measurement=cfg.get("measurement"), detect=cfg.get("detect"),
                    angle_drift_deg=(cfg.get("noise_floor") or {}).get("angle_drift_deg", 0.0),
                    held_out=(cfg.get("held_out") or {}).get("target", "inverse_dynamics"),
                    residual_sigma=(cfg.get("held_out") or {}).get("residual_sigma", TRACKING_RESIDUAL_SIGMA))

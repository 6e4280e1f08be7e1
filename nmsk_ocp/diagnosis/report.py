"""The diagnosis's outputs: the terminal ranking, diagnosis.json, report.md and its figures."""

from __future__ import annotations

import json
import os

import numpy as np

from nmsk_ocp.base.names import JOINTS
from nmsk_ocp.diagnosis.analysis import state_regressors


def held_out_line(h) -> str:
    """How the held-out trials were compared, in words ('' for inverse dynamics, the default).

    Example
    -------
    >>> held_out_line({"target": "tracking", "residual_sigma": 3.0})[:60]
    'held-out error: the residual torque of each model tracking t'
    """
    if not h or h.get("target") != "tracking":
        return ""
    return (f"held-out error: the residual torque of each model tracking the measured angles "
            f"(sigma_r {h['residual_sigma']:g} N m), not inverse dynamics")


def format_ranking(d) -> str:
    """The short ranked table printed on the terminal."""
    lines = [held_out_line(d.get("held_out")),
             "baseline held-out RMSE: " + ", ".join(f"{j} {d['baseline']['rmse'][j]:.2f}" for j in JOINTS)
             + f"  (norm {d['baseline']['norm']:.2f} N m)",
             floor_line(d.get("noise_floor")),
             *[f"measurement {e['effect']:22s} " + (f"norm {e['norm']:.2f} N m ({100 * e['improvement']:+.1f}%)"
                                                   if e.get("norm") is not None else "failed")
               + ("  significant" + (", corrected" if e.get("correction") else ", not kept: "
                                     + e.get("why_not_correction", "")) if e["significant"] else "")
               for e in d.get("measurement", [])],
             ("corrected baseline (" + ", ".join(d["corrected_baseline"]["corrections"]) + "): "
              + ", ".join(f"{j} {d['corrected_baseline']['rmse'][j]:.2f}" for j in JOINTS)
              + f"  (norm {d['corrected_baseline']['norm']:.2f} N m); improvements below are against it")
             if d.get("corrected_baseline") else "",
             f"{'rank':>4s}  {'hypothesis':34s} {'norm [N m]':>10s} {'improvement':>11s} {'dBIC':>8s}  significant"]
    for i, e in enumerate(d["ranking"], 1):
        if e.get("norm") is None:
            lines.append(f"{i:4d}  {e['effect']:34s} {'failed':>10s}")
            continue
        own = _own_floor_text(e)
        lines.append(f"{i:4d}  {e['effect']:34s} {e['norm']:10.2f} {100 * e['improvement']:10.1f}% "
                     f"{e['delta_bic']:8.1f}  {'yes' if e['significant'] else 'no'}" + (f"  {own}" if own else ""))
    lines.append(f"verdict: {d['verdict']}")
    top = next((e for e in d["ranking"] if e["effect"] == d["verdict"]), None)
    if top is not None:
        lines.append("evidence: " + top["evidence"])
        if top.get("ranks_with"):
            lines.append(f"ranks together with {', '.join(top['ranks_with'])}: they explain the same residual")
    if "greedy" in d:
        lines.append(f"greedy selection: {' + '.join(d['greedy']['selected'])} "
                     f"({100 * d['greedy']['improvement']:.0f}% below the baseline)")
    for name, v in (d.get("detectability") or {}).items():
        lines.append("detectability: " + (v.get("text") or v.get("error", "")))
    if "unexplained" in d:
        lines.append("unexplained: " + d["unexplained"]["hint"])
    return "\n".join(x for x in lines if x)


def improvement_text(entry) -> str:
    """A ranking entry's held-out improvement in words: the plain fall, and for a hypothesis that
    changes the inverse-dynamics target the fall left once its own noise floor's is taken out.

    Example
    -------
    >>> improvement_text({"improvement": 0.112, "noise_corrected_improvement": -0.013})
    '+11.2% (-1.3% once its own noise floor falls with it)'
    >>> improvement_text({"improvement": 0.05})
    '+5.0%'
    """
    own = _own_floor_text(entry)
    return f"{100 * entry['improvement']:+.1f}%" + (f" {own}" if own else "")


def _own_floor_text(entry) -> str:
    """``(-1.3% once its own noise floor falls with it)`` for an entry with a floor of its own, else ``""``."""
    nc = entry.get("noise_corrected_improvement")
    return "" if nc is None else f"({100 * nc:+.1f}% once its own noise floor falls with it)"


def held_out_fit_lines(d) -> list:
    """Markdown table lines: R^2 and NRMSE (over the target's range) per held-out trial and joint, of
    the baseline and of the verdict (``[]`` when the diagnosis has none).

    Example
    -------
    >>> fit = {"V": {j: {"rmse": 1.0, "r2": 0.9, "nrmse": 0.1} for j in JOINTS}}
    >>> held_out_fit_lines({"baseline": {"fit": fit}, "ranking": [], "verdict": "none"})[2]
    '| V | baseline | 0.90 / 10 % | 0.90 / 10 % | 0.90 / 10 % |'
    """
    base = (d.get("baseline") or {}).get("fit")
    if not base:
        return []
    rows = [("baseline", base)]
    verdict = next((e for e in d.get("ranking", []) if e.get("effect") == d.get("verdict") and e.get("fit")), None)
    if verdict is not None:
        rows.append((f"+ {verdict['effect']}", verdict["fit"]))
    lines = ["| held-out trial | model | " + " | ".join(f"{j} R^2 / NRMSE" for j in JOINTS) + " |",
             "|---|---|" + "---|" * len(JOINTS)]
    for t in base:
        for name, fit in rows:
            if t in fit:
                lines.append(f"| {t} | {name} | " + " | ".join(
                    f"{fit[t][j]['r2']:.2f} / {100 * fit[t][j]['nrmse']:.0f} %" for j in JOINTS) + " |")
    return lines


def floor_line(floor) -> str:
    """One line: the noise floor per joint and its norm with its uncertainty [N m] (or why it is unknown).

    Example
    -------
    >>> floor_line({"rmse": {"ankle": 3.0, "knee": 2.0, "hip": 1.0}, "norm": 3.74, "uncertainty": 0.05})
    'noise floor (measurement noise alone): ankle 3.00, knee 2.00, hip 1.00  (norm 3.74 +- 0.05 N m)'
    """
    if not floor:
        return ""
    if floor.get("norm") is None:
        return f"noise floor: {floor.get('note', 'unknown')}"
    line = ("noise floor (measurement noise alone): " + ", ".join(f"{j} {floor['rmse'][j]:.2f}" for j in JOINTS)
            + f"  (norm {floor['norm']:.2f} +- {floor['uncertainty']:.2f} N m)")
    emg = floor.get("emg") or {}
    drift = (floor.get("drift") or {}).get("angle_drift_deg")
    return (line + ("; EMG noise left out: no rest window" if emg.get("rmse") is None and "emg" in floor else "")
            + (f"; {drift:g} deg angle drift declared" if drift else "; angle drift not counted" if "drift" in floor
               else ""))


# ----------------------------------------------------------------------------- outputs


def write_outputs(d, out, base_model, base_res, verdict_fit, val, analysis, base_val, regressors=None,
                  final_residual=None):
    """diagnosis.json, report.md and the figures. ``verdict_fit``: per validation trial the verdict's
    ``(target, model)`` torques (or None); ``final_residual``: per trial the residual left after the
    verdict or the greedy set."""
    from nmsk_ocp import plots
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
                                           os.path.join(out, f"before_after_{tr.name}.png"),
                                           "measured" if getattr(tr, "target", None) == "measured"
                                           else "inverse dynamics"))
    with open(os.path.join(out, "report.md"), "w") as f:
        b = d["baseline"]
        f.write("# Diagnosis\n\n")
        if un is not None:
            f.write(f"**What stays unexplained:** {un['hint']}.\n\n")
        hl = held_out_line(d.get("held_out"))
        f.write(f"Calibrated on {', '.join(d['calibration_trials'])}; errors on the held-out "
                f"{', '.join(d['validation_trials'])}" + (f"; {hl}" if hl else "")
                + f".\n\n**Verdict: {d['verdict']}**\n\n")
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
        cb = d.get("corrected_baseline")
        if cb:
            f.write(f"| - | corrected baseline ({', '.join(cb['corrections'])}) | {cb['rmse']['ankle']:.2f} | "
                    f"{cb['rmse']['knee']:.2f} | {cb['rmse']['hip']:.2f} | {cb['norm']:.2f} | | |\n")
        nf = d.get("noise_floor") or {}
        if nf.get("norm") is not None:
            f.write(f"| - | noise floor | {nf['rmse']['ankle']:.2f} | {nf['rmse']['knee']:.2f} | "
                    f"{nf['rmse']['hip']:.2f} | {nf['norm']:.2f} +- {nf['uncertainty']:.2f} | | |\n")
        for i, e in enumerate(d["ranking"], 1):
            if e.get("norm") is None:
                f.write(f"| {i} | {e['effect']} | failed | | | | | |\n")
                continue
            f.write(f"| {i} | {e['effect']} | {e['rmse']['ankle']:.2f} | {e['rmse']['knee']:.2f} | "
                    f"{e['rmse']['hip']:.2f} | {e['norm']:.2f} | {improvement_text(e)} | "
                    f"{'yes' if e['significant'] else 'no'} |\n")
        fit_lines = held_out_fit_lines(d)
        if fit_lines:
            f.write("\n" + "\n".join(fit_lines) + "\n")
        own = [e for e in d["ranking"] if e.get("noise_floor")]
        if own:
            f.write("\n" + ", ".join(f"{e['effect']} (its floor {e['noise_floor']['norm']:.2f} N m)" for e in own)
                    + (" changes" if len(own) == 1 else " change") + " the inverse-dynamics target, and with it "
                    "how much angle noise the target carries: " + ("its" if len(own) == 1 else "their")
                    + " improvement is judged once " + ("its" if len(own) == 1 else "their")
                    + " own noise floor's fall is taken out.\n")
        if nf:
            notes = [(nf.get(k) or {}).get("note", "") for k in ("emg", "drift")] if nf.get("norm") is not None else []
            f.write(f"\n{floor_line(nf)}. " + " ".join(n[:1].upper() + n[1:] + "." for n in notes if n) + "\n")
        if d.get("measurement"):
            f.write("\n## Measurement hypotheses\n\nFitted apart from the physical ones; a significant one "
                    "corrects every later fit.\n\n| hypothesis | norm [N m] | improvement | significant |\n"
                    "|---|---|---|---|\n")
            for e in d["measurement"]:
                f.write(f"| {e['effect']} | " + (f"{e['norm']:.2f} | {100 * e['improvement']:.1f}% | "
                                                 if e.get("norm") is not None else "failed | | ")
                        + f"{'yes' if e['significant'] else 'no'}"
                        + (" (corrected)" if e.get("correction") else "") + " |\n")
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
        if d.get("detectability"):
            f.write("\n## Detectability\n\n")
            for name, v in d["detectability"].items():
                f.write(f"- {v.get('text') or v.get('error', '')}\n")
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

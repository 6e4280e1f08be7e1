"""The outputs of an inverse optimal control: ``strategy.json``, ``report.md``, the figures and the prediction.

``strategy.json`` (docs/inverse-optimal-control.md section 5)::

    {"weights": {goal: w}, "kkt_residual": r, "determined": {goal: bool},
     "prediction": {"angles_rmse_deg": {...}, "emg_rmse": e, "head_rmse": mm},
     "pure": {goal: {"angles_rmse_deg": ..., "emg_rmse": ..., "head_rmse": ..., "status": ...}},
     ... more: kkt_weights, scales, intervals, singular_values, indistinguishable, timing, ...}

Example
-------
>>> write_outputs(found, setup, "results/identify_demo")                  # doctest: +SKIP
['results/identify_demo/strategy.json', ...]
"""

from __future__ import annotations

import json
import os

from nmsk_ocp.base.jsonio import jsonable


def strategy_json(found) -> dict:
    """The content of ``strategy.json`` for an :class:`~nmsk_ocp.ocp.inverse.identify.Identification`."""
    fit, labels = found.kkt, found.labels
    out = {
        "weights": dict(found.weights),
        "kkt_residual": float(fit.residual),
        "determined": {lab: bool(d) for lab, d in zip(labels, fit.determined)},
        "prediction": found.prediction,
        "pure": found.pure,
        "kkt_weights": dict(found.kkt_weights),
        "first_answer": found.first_answer,
        "weight_intervals": {lab: [float(a), float(b)] for lab, (a, b) in zip(labels, fit.intervals)},
        "singular_values": [float(s) for s in fit.singular_values],
        "indistinguishable": [[labels[i], labels[j], float(c)] for i, j, c in fit.indistinguishable],
        "no_effect": [labels[i] for i in fit.no_effect],
        "kkt_residual_abs": float(fit.residual_abs),
        "kkt_counts": dict(fit.counts),
        "bound_sign_violations": int(fit.sign_violations),
        "scales": dict(found.scales),
        "scale_sources": dict(found.scale_sources),
        "timing_s": dict(found.timing),
        "statuses": {name: r.status for name, r in found.results.items()},
    }
    if found.refinement is not None:
        out["refinement"] = {"weights": dict(zip(labels, map(float, found.refinement["weights"]))),
                             "error": found.refinement["error"], "evaluations": found.refinement["evaluations"],
                             "history": found.refinement["history"]}
    cfg = found.config
    if cfg is not None:
        out["config"] = cfg.source
        out["trial"] = cfg.trial
        out["goals"] = {lab: g for lab, g in zip(cfg.labels, cfg.goals)}
    return jsonable(out, infinity=1e308)


def _row(name, e):
    a = e["angles_rmse_deg"]
    head = f"{e['head_rmse']:.2f}" if "head_rmse" in e else "-"
    return (f"| {name} | {e.get('status', '')} | {a['ankle']:.3f} | {a['knee']:.3f} | {a['hip']:.3f} | "
            f"{a['all']:.3f} | {e['emg_rmse']:.4f} | {head} |")


def report_markdown(found, setup=None) -> str:
    """``report.md``: the weights with their intervals, the residual, what the trial determines, and the
    forward check against each pure strategy."""
    fit, labels, cfg = found.kkt, found.labels, found.config
    lines = [f"# Inverse optimal control: {cfg.name if cfg else ''}", ""]
    if cfg is not None and setup is not None:
        how = "reconstructed by a tracking solve" if cfg.measurement["reconstruct"] else "as measured"
        lines += [f"Trial `{os.path.basename(cfg.trial)}`, horizon [{setup.start:g}, "
                  f"{setup.start + setup.duration:g}] s, {cfg.transcription['scheme']} with "
                  f"{cfg.transcription['n_intervals']} intervals; the measured trajectory {how} (kinematics "
                  f"low-passed at {setup.measurement.cutoff_hz:g} Hz).", ""]
    lines += ["## Weights", "",
              "Each goal is divided by its value at its own pure optimum, and the weights sum to 1.", "",
              "| goal | weight | inverse KKT | interval | determined | scale (pure optimum) |",
              "|---|---|---|---|---|---|"]
    for i, lab in enumerate(labels):
        lo, hi = fit.intervals[i]
        lines.append(f"| {lab} | {found.weights[lab]:.4f} | {found.kkt_weights[lab]:.4f} | [{lo:.3f}, {hi:.3f}] | "
                     f"{'yes' if fit.determined[i] else 'no'} | {found.scales[lab]:.4g} "
                     f"({found.scale_sources[lab]}) |")
    lines += ["", f"Relative KKT residual {fit.residual:.3g} (0: the measurement is exactly stationary for these "
              f"weights; 1: the goals' gradients do not cancel at all). Singular values of the projected "
              f"goal gradients (unit columns): {', '.join(f'{s:.3g}' for s in fit.singular_values)}. "
              f"{fit.counts.get('rows', 0)} stationarity rows of {fit.counts.get('variables', 0)} variables "
              f"({fit.counts.get('fixed', 0)} fixed, {fit.counts.get('on_bounds', 0)} on a bound; "
              f"{fit.sign_violations} of those pull the wrong way).", ""]
    if fit.indistinguishable:
        lines.append("Goals this trial cannot tell apart: "
                     + "; ".join(f"{labels[i]} and {labels[j]} (cos {c:.3f})" for i, j, c in fit.indistinguishable)
                     + ".")
    if fit.no_effect:
        lines.append("Goals with no effect on this trial (the constraints absorb their gradient): "
                     + ", ".join(labels[i] for i in fit.no_effect) + ".")
    undetermined = [lab for lab, d in zip(labels, fit.determined) if not d]
    if undetermined:
        lines.append(f"Not determined: {', '.join(undetermined)}; only their sum (or their absence) is "
                     f"supported by the data.")
    lines += ["", "## Forward check", "",
              "Predictions from the measured initial state under the measured deck, against the measurement "
              "(RMSE over the trial's samples).", "",
              "| prediction | status | ankle deg | knee deg | hip deg | angles deg | EMG | head mm |",
              "|---|---|---|---|---|---|---|---|",
              _row("identified weights", {**found.prediction,
                                          "status": found.results.get("refined", found.results.get("identified")).status
                                          if found.results else ""})]
    for lab, e in found.pure.items():
        lines.append(_row(f"pure {lab}", e))
    best = min(found.pure.items(), key=lambda kv: kv[1]["angles_rmse_deg"]["all"], default=None)
    if best is not None:
        better = found.prediction["angles_rmse_deg"]["all"] <= best[1]["angles_rmse_deg"]["all"]
        lines += ["", f"The identified mix {'beats' if better else 'does not beat'} the best pure strategy "
                  f"({best[0]}) on the joint angles."]
    if found.refinement is not None:
        r = found.refinement
        lines += ["", "## Refinement", "", f"Nelder-Mead on the simplex: {r['evaluations']} forward solves, "
                  f"prediction error {r['error']:.4g}; weights "
                  + ", ".join(f"{lab} {w:.4f}" for lab, w in zip(labels, r["weights"])) + "."]
    t = found.timing
    lines += ["", "## Time", "", ", ".join(f"{k[:-2].replace('_', ' ')} {v:.1f} s" for k, v in t.items()), ""]
    return "\n".join(lines)


def write_outputs(found, setup, folder, plots: bool = True) -> list:
    """Write ``strategy.json``, ``report.md``, the figures (``angles.png``, ``emg.png``, ``head.png``) and
    the identified prediction's trajectories (``prediction/``) into ``folder``; returns the paths."""
    os.makedirs(folder, exist_ok=True)
    paths = []
    p = os.path.join(folder, "strategy.json")
    with open(p, "w") as f:
        json.dump(strategy_json(found), f, indent=2)
    paths.append(p)
    p = os.path.join(folder, "report.md")
    with open(p, "w") as f:
        f.write(report_markdown(found, setup))
    paths.append(p)
    final = found.results.get("refined", found.results.get("identified"))
    if final is not None:
        paths.append(final.save(os.path.join(folder, "prediction"), plot=False))
    if plots:
        from nmsk_ocp.plots.identify import angles, emg, head
        preds = {"identified": final}
        preds.update({f"pure {k[len('pure:'):]}": r for k, r in found.results.items() if k.startswith("pure:")})
        m = setup.measurement
        paths.append(angles(m, preds, os.path.join(folder, "angles.png")))
        paths.append(emg(m, preds, os.path.join(folder, "emg.png")))
        paths.append(head(m, preds, os.path.join(folder, "head.png")))
    return paths


__all__ = ["strategy_json", "report_markdown", "write_outputs"]

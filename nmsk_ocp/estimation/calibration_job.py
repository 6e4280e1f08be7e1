"""Calibration runs from YAML or flags, and everything they write (``nmsk calibrate``).

The config (``CONFIG_KEYS``, checked by :func:`nmsk_ocp.estimation.config.normalize_config`)
is described in :mod:`nmsk_ocp.estimation.config`.

Outputs in ``out``: ``model_calibrated.yaml``; ``table_4_1_fiso.csv``;
``table_4_2_rmse.csv``; ``torques_<trial>.png``; ``muscles_<trial>.png``;
``energetics_<trial>.png``; ``<trial>_{activations,muscle_forces,torques,energetics}.sto``;
``report.md``; ``summary.json``.
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.estimation.config import CONFIG_KEYS, FREE_ENTRY, load_config, normalize_config  # noqa: F401


def prepare_config_trial(path, model, cfg, target=None):
    """Load and prepare one trial with the config's cut-off (``auto``: Winter's residual analysis per
    trial, :func:`nmsk_ocp.signals.residual_analysis.cutoff_rule`); the cut-off used is recorded in
    ``cfg["cutoff_hz"]``."""
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.signals.residual_analysis import cutoff_rule
    from nmsk_ocp.trials.trial import load_trial
    trial = load_trial(path)
    cut = cfg["kinematics"]["cutoff_hz"]
    cut = cutoff_rule(trial) if cut == "auto" else float(cut)
    cfg.setdefault("cutoff_hz", {})[trial.name] = cut
    return prepare_trial(trial, model, cut, target)


def measured_torque_warnings(model, trials) -> list:
    """Warnings about the trials' measured torques: one leg's moments where the model stands for
    ``legs`` legs come out at about half of the model's gravity moments at the recorded posture
    (:func:`nmsk_ocp.recording.input_checks.moment_legs_check`; trials whose moments are not
    quasi-static are not judged).

    Example
    -------
    >>> measured_torque_warnings(model, [load_calibration_trial("walk.csv.gz", model)])   # doctest: +SKIP
    []
    """
    import numpy as np

    from nmsk_ocp.recording.input_checks import moment_legs_check
    legs = int(round(float(model.p0[model.index["legs"]])))
    out = []
    for tr in trials:
        if getattr(tr, "measured_torque", None) is None or getattr(tr, "target", None) != "measured":
            continue
        chk = moment_legs_check(model, np.degrees(tr.q), tr.measured_torque, None, legs, f"trial {tr.name}")
        if chk["warning"]:
            out.append(chk["warning"])
    return out


def held_out_worse(summary) -> list:
    """The validation trials' joints whose torque RMSE [N m] the calibration made worse than the
    nominal model's, each as a readable line (what to look at, not a failure).

    Example
    -------
    >>> held_out_worse({"validation": ["walk"], "rmse": {"walk": {"ankle": 3.0, "knee": 9.0, "hip": 21.9}},
    ...                 "rmse_nominal": {"walk": {"ankle": 4.0, "knee": 12.0, "hip": 16.0}}})[0][:60]
    'walk: the held-out hip error rose from 16.0 to 21.9 N m (+37'
    """
    out = []
    for t in summary.get("validation") or []:
        for j in JOINTS:
            before, after = summary["rmse_nominal"][t][j], summary["rmse"][t][j]
            if after > before:
                out.append(f"{t}: the held-out {j} error rose from {before:.1f} to {after:.1f} N m "
                           f"(+{100 * (after / before - 1):.0f} %) with the calibrated values: the free "
                           f"parameters trade this joint for the others, or the model lacks what this joint "
                           f"needs (nmsk diagnose tests candidates)")
    return out


def build_from_config(cfg):
    """The model and the prepared trials of a normalized config."""
    mc = cfg["model_config"]
    subject = mc.load_subject()
    model = mc.build(subject=subject)
    target = None if cfg.get("target", "auto") == "auto" else cfg["target"]
    train = [prepare_config_trial(t, model, cfg, target) for t in cfg["trials"]]
    val = [prepare_config_trial(t, model, cfg, target) for t in cfg.get("validation", [])]
    names = [t.name for t in train + val]
    if len(set(names)) != len(names):
        raise DataError("two trials share a file stem; rename one (results are keyed by stem)")
    return model, subject, train, val


def run_calibration(cfg: dict, progress: bool = True, stream=None, show_summary: bool = True):
    """Calibrate as a normalized config says and write every output in ``cfg["out"]``; returns the
    :class:`~nmsk_ocp.estimation.calibration_report.CalibrationResult`, whose ``summary`` is the
    ``summary.json`` written (scales, Fiso [N], torque RMSE [N m] per trial and joint, ...).

    ``progress`` prints one line per Ipopt iteration, ``show_summary`` the final tables.

    Raises
    ------
    SolverError
        After writing every output, when Ipopt did not converge (its ``result``: the result).

    Example
    -------
    >>> result = run_calibration(load_config("configs/calibrate_demo.yaml"), progress=False)  # doctest: +SKIP
    >>> result.summary["rmse"]["S1_squat"]["knee"], result.table("parameters")[0]["name"]   # doctest: +SKIP
    (2.1, 'GLU.Fiso')
    """
    from nmsk_ocp.estimation.calibration import Calibration, free_parameters
    from nmsk_ocp.estimation.calibration_report import format_summary
    stream = stream or sys.stdout
    t0 = time.perf_counter()
    model, subject, train, val = build_from_config(cfg)
    from nmsk_ocp.physics.geometry import range_warnings
    warnings = measured_torque_warnings(model, train + val)
    warnings += [w for t in train + val if t.geometry_range for w in range_warnings(t.geometry_range, t.name)]
    for w in warnings:
        print("warning:", w, file=stream)
    free = free_parameters(model, cfg.get("calibrate"))
    sol = cfg.get("solver", {})
    cal = Calibration(model, train, free, hessian=sol.get("hessian", "gauss-newton"),
                      max_iter=sol.get("max_iter", 100), tol=sol.get("tol", 1e-8), progress=progress, stream=stream,
                      max_wall_time=sol.get("max_wall_time"))
    result = cal.solve(check=False)
    estimate = None
    if cfg.get("method", "inverse_dynamics") == "dynamic":
        from nmsk_ocp.estimation.dynamic_job import dynamic_refinement
        result, estimate = dynamic_refinement(model, cfg, free, result, train, stream, progress)
    from nmsk_ocp.estimation.dynamic_job import method_summary
    summary = write_outputs(result, train, val, cfg, subject, method_summary(cfg, estimate))
    summary["cutoff_hz"] = dict(cfg.get("cutoff_hz", {}))     # the kinematics cut-off each trial got [Hz]
    summary["input_warnings"] = warnings       # what is wrong with the input (measured torques, the range)
    summary["geometry_range"] = {t.name: t.geometry_range for t in train + val if t.geometry_range}
    from nmsk_ocp.signals.residual_analysis import cutoff_reason  # ... and why
    from nmsk_ocp.trials.trial import load_trial
    summary["cutoff_reason"] = {t.name: cutoff_reason(t, cfg["kinematics"]["cutoff_hz"]) for t in
                                (load_trial(p) for p in list(cfg["trials"]) + list(cfg.get("validation") or []))}
    # Gaussian priors (MAP): each prior, and its weight against the data (residual variance over the
    # independent samples of the fit without priors); standard_error is then the posterior's
    summary["priors"] = {f.name: {"mean": f.prior[0], "sd": f.prior[1], "posterior": result.x[f.name],
                                  "posterior_standard_error": result.standard_error.get(f.name)}
                         for f in result.free if f.prior is not None}
    summary["prior_weight"] = getattr(cal, "prior_weight", 0.0)
    summary["held_out_worse"] = held_out_worse(summary)
    for w in summary["held_out_worse"]:
        print("warning:", w, file=stream)
    summary["total_time_s"] = time.perf_counter() - t0
    with open(os.path.join(cfg["out"], "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    result.saved_document, result.folder = summary, cfg["out"]
    if show_summary:
        print(format_summary(summary), file=stream)
    if not result.success:
        from nmsk_ocp.base.errors import SolverError
        error = SolverError(f"calibration did not converge: Ipopt status '{result.status}' after "
                            f"{result.iterations} iterations; the partial results are in {cfg['out']} "
                            f"(summary.json status). Raise solver.max_iter or check the bounds")
        error.result = result
        raise error
    return result


def save_calibrated_model(result, train, path) -> str:
    """Write ``model_calibrated.yaml``: the calibrated parameters, effects and structure, with the
    training trials' EMG rate (``structure.emg_rate_hz``, the rate the twitch filter's coefficients
    belong to, docs/model.md section 1) when they share one. Returns the path."""
    rates = {round(1.0 / t.dt, 9) for t in train}
    if len(rates) == 1:
        result.emg_rate_hz = float(rates.pop())
    return result.save_model(path)


def write_outputs(result, train, val, cfg, subject=None, method=None) -> dict:
    """Tables, figures, .sto files, the calibrated model and the summary dict (with ``method``,
    the method's own figures, merged in before the report is written)."""
    from nmsk_ocp import plots
    from nmsk_ocp.estimation.calibration import rmse_table, trial_series
    from nmsk_ocp.trials.storage import write_storage
    out = cfg["out"]
    os.makedirs(out, exist_ok=True)
    model = result.model
    mass = model.values()["subject.mass"]
    model_path = save_calibrated_model(result, train, os.path.join(out, "model_calibrated.yaml"))
    nominal = {m: float(model.p0[model.index[f"{m}.Fiso"]]) for m in MUSCLES}
    # Table 4.1 (every free parameter: table "parameters" of the result, "free_parameters" in summary.json)
    with open(os.path.join(out, "table_4_1_fiso.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["muscle", "Fiso_nominal_N", "scale", "Fiso_calibrated_N", "standard_error_scale", "note"])
        for m in MUSCLES:
            name = f"{m}.Fiso"
            note = "; ".join(x for x in (result.at_bounds.get(name), result.not_identifiable.get(name)) if x)
            w.writerow([m, f"{nominal[m]:.1f}", f"{result.scale[m]:.4f}", f"{result.fiso[m]:.1f}",
                        f"{result.standard_error.get(name, float('nan')):.4f}", note])
    # Table 4.2
    before_val = rmse_table(model, val) if val else {}
    after_val = rmse_table(model, val, result.p) if val else {}
    rows = []
    for role, trials, b, a in (("training", train, result.rmse_before, result.rmse_after),
                               ("validation", val, before_val, after_val)):
        for tr in trials:
            for j in JOINTS:
                rows.append([tr.name, role, j, b[tr.name][j], a[tr.name][j], b[tr.name][j] / mass,
                             a[tr.name][j] / mass])
    with open(os.path.join(out, "table_4_2_rmse.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trial", "role", "joint", "rmse_nominal_Nm", "rmse_calibrated_Nm", "rmse_nominal_Nm_per_kg",
                    "rmse_calibrated_Nm_per_kg"])
        for r in rows:
            w.writerow(r[:3] + [f"{v:.4f}" for v in r[3:]])
    # figures and .sto per trial
    figures = {}
    for tr in train + val:
        s0 = trial_series(model, tr)
        s1 = trial_series(model, tr, result.p)
        role = "training" if tr in train else "validation"
        figures[tr.name] = [
            plots.torque_comparison(tr.time, s1["tau_target"], s0["tau_model"], s1["tau_model"],
                                    os.path.join(out, f"torques_{tr.name}.png"), f"{tr.name} ({role})",
                                    target_label=target_name(tr).replace("_", " ")),
            plots.muscle_states(tr.time, s1["activation"], s1["FT"], os.path.join(out, f"muscles_{tr.name}.png"),
                                f"{tr.name}: activations and musculotendon forces (calibrated)"),
            plots.energetics(tr.time, s1["energy_rate"], s1["joint_power"],
                             os.path.join(out, f"energetics_{tr.name}.png"), tr.metabolic_power,
                             f"{tr.name}: energy rates (calibrated model)")]
        write_storage(os.path.join(out, f"{tr.name}_activations.sto"), tr.time,
                      {m: s1["activation"][i] for i, m in enumerate(MUSCLES)}, in_degrees=False,
                      name=f"{tr.name} activations")
        write_storage(os.path.join(out, f"{tr.name}_muscle_forces.sto"), tr.time,
                      {m: s1["FT"][i] for i, m in enumerate(MUSCLES)}, in_degrees=False,
                      name=f"{tr.name} musculotendon forces (N, one leg)")
        write_storage(os.path.join(out, f"{tr.name}_torques.sto"), tr.time,
                      {**{f"{j}_{target_name(tr)}": s1["tau_target"][i] for i, j in enumerate(JOINTS)},
                       **{f"{j}_muscles": s1["tau_model"][i] for i, j in enumerate(JOINTS)}}, in_degrees=False,
                      name=f"{tr.name} joint torques (N m)")
        write_storage(os.path.join(out, f"{tr.name}_energetics.sto"), tr.time,
                      {"muscle_energy_rate": s1["energy_rate"], "joint_power": s1["joint_power"],
                       **{f"Edot_{m}": s1["Edot"][i] for i, m in enumerate(MUSCLES)}}, in_degrees=False,
                      name=f"{tr.name} energy rates (W)")
    rmse = {**result.rmse_after, **after_val}
    own = result.to_document()
    summary = {
        **{k: own[k] for k in ("status", "success", "iterations", "solve_time_s", "cost", "scale", "fiso",
                               "fiso_nominal", "parameters")},
        "rmse": rmse, "rmse_nominal": {**result.rmse_before, **before_val},
        "rmse_per_kg": {k: {j: v / mass for j, v in r.items()} for k, r in rmse.items()},
        "training": [t.name for t in train], "validation": [t.name for t in val],
        "at_bounds": result.at_bounds, "not_identifiable": result.not_identifiable,
        "standard_error": result.standard_error, "subject": getattr(subject, "name", None),
        "body_mass_kg": mass, "model": model_path, "effects": own["effects"],
        "history": result.history, "free_parameters": own["free_parameters"],
    }
    # R^2 and NRMSE beside the RMSE, per trial and joint (calibration_report.fit_metrics)
    from nmsk_ocp.estimation.calibration_report import fit_metrics_table
    for key, p in (("", result.p), ("_nominal", None)):
        fit = fit_metrics_table(model, train + val, p)
        for metric in ("r2", "nrmse"):
            summary[metric + key] = {t: {j: v[j][metric] for j in JOINTS} for t, v in fit.items()}
    summary["torque_target"] = {tr.name: target_name(tr) for tr in train + val}
    summary.update(method or {})
    _write_report(out, summary, figures)
    return summary


def target_name(trial) -> str:
    """What a trial's target torques are: ``'measured'`` (a recording's, e.g. OpenSim's inverse
    dynamics imported as measured moments) or ``'inverse_dynamics'`` (the model's own).

    Example
    -------
    >>> target_name(load_calibration_trial("S1_squat.csv.gz"))     # doctest: +SKIP
    'inverse_dynamics'
    """
    return "measured" if getattr(trial, "target", None) == "measured" else "inverse_dynamics"


def _write_report(out, s, figures):
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(f"# Calibration report\n\nstatus **{s['status']}**, {s['iterations']} iterations, "
                f"{s['solve_time_s']:.2f} s; effects: {', '.join(s['effects']) or 'none'}\n\n")
        from nmsk_ocp.estimation.dynamic_job import method_report
        f.write(method_report(s))
        f.write("## Table 4.1: maximum isometric forces\n\n| muscle | nominal [N] | scale | calibrated [N] |\n"
                "|---|---|---|---|\n")
        for m in MUSCLES:
            f.write(f"| {m} | {s['fiso_nominal'][m]:.0f} | {s['scale'][m]:.3f} | {s['fiso'][m]:.0f} |\n")
        f.write("\n## Table 4.2: torque RMSE [N m] (per kg in summary.json)\n\n| trial | role | ankle | knee | hip |\n"
                "|---|---|---|---|---|\n")
        for t in s["training"] + s["validation"]:
            role = "training" if t in s["training"] else "validation"
            a, b = s["rmse_nominal"][t], s["rmse"][t]
            f.write(f"| {t} | {role} | " + " | ".join(f"{a[j]:.1f} -> {b[j]:.1f}" for j in JOINTS) + " |\n")
        if s.get("r2"):
            f.write("\n## R^2 and NRMSE (nominal -> calibrated; NRMSE over the target's range)\n\n"
                    "| trial | target | " + " | ".join(f"{j} R^2 | {j} NRMSE" for j in JOINTS) + " |\n"
                    "|---|---|" + "---|---|" * len(JOINTS) + "\n")
            for t in s["training"] + s["validation"]:
                f.write(f"| {t} | {s['torque_target'][t].replace('_', ' ')} | " + " | ".join(
                    f"{s['r2_nominal'][t][j]:.2f} -> {s['r2'][t][j]:.2f} | "
                    f"{100 * s['nrmse_nominal'][t][j]:.0f} -> {100 * s['nrmse'][t][j]:.0f} %" for j in JOINTS) + " |\n")
        if s["at_bounds"] or s["not_identifiable"]:
            f.write("\n## What the data cannot determine\n\n")
            for k, v in {**s["at_bounds"], **s["not_identifiable"]}.items():
                f.write(f"- **{k}**: {v}\n")
        f.write("\n## Figures\n\n")
        for t, figs in figures.items():
            for p in figs:
                f.write(f"![{os.path.basename(p)}]({os.path.basename(p)})\n\n")

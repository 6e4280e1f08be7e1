"""``nmsk calibrate`` with ``method: dynamic``: the dynamic estimation beside the
inverse-dynamics calibration, and what the report says about the method and the noise.

The inverse-dynamics fit (torques of the filtered, twice-differentiated angles) runs first: it
is fast, it is reported beside the dynamic estimate (``inverse_dynamics_fit`` in ``estimation.json``), and with
``estimation: {start: inverse_dynamics}`` its parameters start the dynamic estimation
(:mod:`nmsk_ocp.estimation.dynamic`; by default the nominal values do). The dynamic estimation fits
the raw angles and envelopes through their sensors. The calibration's outputs
(tables 4.1 and 4.2, figures, ``model_calibrated.yaml``) are then those of the dynamic
estimate; the estimate itself is in ``estimation/`` (``estimation.json``, per trial
``estimate_<trial>.sto`` and ``.png``).

Example
-------
>>> method_summary({"method": "inverse_dynamics"}, None)["method"]
'inverse_dynamics'
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

#: Why each method, as the report says it.
METHOD_REASON = {
    "inverse_dynamics": "the config asks for it (method: inverse_dynamics, the default): torques of the filtered, "
                        "twice-differentiated angles against the muscles' torques of the EMG taken as exact",
    "dynamic": "the config asks for it (method: dynamic): angles and EMG fitted where they were measured, through "
               "their sensors' models, with the dynamics as constraints, beside the inverse-dynamics fit",
}


def dynamic_refinement(model, cfg, free, start, train, stream=None, progress=True):
    """Run the dynamic estimation of the config's training trials beside the calibration ``start``;
    returns ``(CalibrationResult at the estimate, DynamicEstimate)`` and writes the estimate to
    ``out/estimation``. ``progress`` prints its stages to ``stream``; its warnings are printed
    there always (``warning: ...``), as the calibration's are."""
    import sys
    stream = stream or sys.stdout
    from nmsk_ocp.estimation.calibration_report import rmse_table
    from nmsk_ocp.estimation.dynamic import DynamicEstimation, EstimationSettings
    from nmsk_ocp.trials.trial import load_trial
    settings = EstimationSettings(**cfg.get("estimation", {}))
    raw = [load_trial(p) for p in cfg["trials"]]

    def say(line):
        if progress:
            print(line, file=stream)
    est = DynamicEstimation(model, raw, free, settings, start=start.x if settings.start == "inverse_dynamics" else None)
    estimate = est.solve(progress=say)
    estimate.document["inverse_dynamics_fit"] = dict(start.x)
    for w in estimate["warnings"]:
        print("warning:", w, file=stream)
    folder = os.path.join(cfg["out"], "estimation")
    estimate.save(folder)
    estimate.plot(folder)
    values = estimate.values
    x = {f.name: float(values[f.name]) for f in free}
    p = np.asarray(estimate.parameter_vector, float)
    sd = {r["name"]: r["sd_correlated"] for r in estimate.table("parameters") if r["kind"] == "model"}
    bounds = {r["name"]: f"on its bound ({r['value']:.3g}) in the dynamic estimation"
              for r in estimate.table("parameters") if r["kind"] == "model" and r["on_bound"]}
    result = dataclasses.replace(start, x=x, p=p, status=estimate.status, success=estimate.success,
                                 iterations=sum(h["iterations"] for h in estimate["passes"]),
                                 wall_time=estimate["wall_time_s"], rmse_after=rmse_table(model, train, p),
                                 at_bounds=bounds, not_identifiable={},
                                 standard_error={k: v for k, v in sd.items() if v is not None})
    return result, estimate


def method_summary(cfg, estimate) -> dict:
    """The method's figures for ``summary.json``: ``method``, ``method_reason`` and, for the
    dynamic one, ``estimation`` (noise per channel, sensor estimates, log-likelihood, BIC,
    warnings; the whole document is ``estimation/estimation.json``)."""
    method = cfg.get("method", "inverse_dynamics")
    out = {"method": method, "method_reason": METHOD_REASON[method]}
    if estimate is not None:
        doc = estimate.document
        out["estimation"] = {
            "status": doc["status"], "loglik": doc["loglik"], "bic": doc["bic"],
            "variance_inflation": doc["variance_inflation"], "warnings": doc["warnings"],
            "noise": [{k: r[k] for k in ("trial", "sensor", "channel", "unit", "rms", "sigma", "rho1", "white")}
                      for r in doc["noise"]],
            "sensors": {r["name"] + (f"@{r['trial']}" if r["trial"] else ""): r["value"]
                        for r in doc["parameters"] if r["kind"] == "emg"},
            "document": "estimation/estimation.json"}
    return out


def method_report(s) -> str:
    """The report's section on the method that ran, why, and the noise it found per channel."""
    lines = [f"## Method: {s.get('method', 'inverse_dynamics').replace('_', ' ')}\n",
             f"{s.get('method_reason', '')}.\n"]
    est = s.get("estimation")
    if est:
        lines.append("\n| trial | channel | residual RMS | noise level used | lag-1 autocorrelation |\n"
                     "|---|---|---|---|---|")
        for r in est["noise"]:
            scale, unit = (180 / np.pi, "deg") if r["unit"] == "rad" else (1.0, r["unit"])
            lines.append(f"| {r['trial']} | {r['channel']} | {r['rms'] * scale:.3g} {unit} | "
                         f"{r['sigma'] * scale:.3g} {unit} | {r['rho1']:.2f} |")
        lines.append(f"\nlog-likelihood {est['loglik']:.6g}, BIC {est['bic']:.6g}; standard errors widened by "
                     f"{np.sqrt(est['variance_inflation']):.2f} for the residuals' correlation.\n")
        lines += [f"- warning: {w}" for w in est["warnings"]]
    return "\n".join(lines) + "\n\n"

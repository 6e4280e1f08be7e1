"""Muscle strengths from noisy squats: inverse dynamics against the dynamic estimation.

For each subject (S1, S2) and noise level (``moderate``, ``half_lab``, ``lab`` of
nmsk_ocp.synth.NOISE_LEVELS: angle noise and drift, EMG noise, baselines and crosstalk), a
truth with Fiso scales drawn in [0.85, 1.15] (seeded), one 6 s squat made by the synthetic
generator (independent of the estimator's discretisation: analytic angles, spline-derivative
inverse dynamics, the sampled EMG chain inverted; the estimator collocates the continuous chain
by the trapezoidal rule), then the 7 Fiso scales fitted by the inverse-dynamics calibration
(6 Hz kinematics) and by the dynamic estimation. Scored on the four strengths a squat
determines (VAS, TA, GAS, SOL): the error of each against the truth. Both methods see the same
data from the same model's equations, so this measures how each copes with sensor noise, not
whether the model is right. Time: the dynamic estimation's seconds as a ratio to the
inverse-dynamics calibration's, run in the same process on the same trial.

    python benchmarks/bench_estimation.py [--quick] [--figure docs/img/estimation_by_noise.png]

Last line: {"cases": [...], "median_error": {"inverse_dynamics": {...}, "dynamic": {...}},
            "worst_error": {...}, "time_ratio_median": ...}
"""

import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

import nmsk_ocp as nm  # noqa: E402
from nmsk_ocp.base.names import MUSCLES  # noqa: E402
from nmsk_ocp.estimation.calibration import Calibration, prepare_trial  # noqa: E402
from nmsk_ocp.estimation.dynamic import DynamicEstimation  # noqa: E402
from nmsk_ocp.model.subject import THESIS_SUBJECTS  # noqa: E402
from nmsk_ocp.synth import NOISE_LEVELS, TrialSpec, generate_trial, truth_model  # noqa: E402

DETERMINED = ("VAS", "TA", "GAS", "SOL")


def case(subject_name, level, seed):
    subject = THESIS_SUBJECTS[subject_name]
    rng = np.random.default_rng(seed)
    scales = {m: float(rng.uniform(0.85, 1.15)) for m in MUSCLES}
    truth = truth_model(subject, fiso_scale=scales)
    trial, _ = generate_trial(truth, TrialSpec("squat", "squat", duration=6.0), noise=NOISE_LEVELS[level], seed=seed)
    model = nm.build_model("consistent", height=subject.height, mass=subject.mass)
    t0 = time.perf_counter()
    inv = Calibration(model, [prepare_trial(trial, model, cutoff_hz=6.0)]).solve()
    inv_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    dyn = DynamicEstimation(model, [trial]).solve(progress=None)
    dyn_s = time.perf_counter() - t0
    err = {"inverse_dynamics": {m: abs(inv.scale[m] / scales[m] - 1) for m in DETERMINED},
           "dynamic": {m: abs(dyn.values[f"{m}.Fiso"] / scales[m] - 1) for m in DETERMINED}}
    noise = {r["channel"]: float(np.degrees(r["rms"])) for r in dyn.table("noise") if r["sensor"] == "angle_sensor"}
    out = {"subject": subject_name, "level": level, "seed": seed, "status": dyn.status,
           "inverse_s": inv_s, "dynamic_s": dyn_s, "error": err, "angle_noise_deg": noise,
           "iterations": [p["iterations"] for p in dyn["passes"]]}
    print(f"{subject_name} {level:9s} seed {seed}: dynamic {dyn.status} in {dyn_s:.0f} s "
          f"(inverse dynamics {inv_s:.1f} s); error % ID / dynamic: "
          + ", ".join(f"{m} {100 * err['inverse_dynamics'][m]:.1f}/{100 * err['dynamic'][m]:.1f}" for m in DETERMINED),
          flush=True)
    return out


def main():
    print_machine()
    quick = "--quick" in sys.argv
    levels = ("lab",) if quick else ("moderate", "half_lab", "lab")
    subjects = ("S1",) if quick else ("S1", "S2")
    cases = [case(s, lv, seed=11 + i) for i, s in enumerate(subjects) for lv in levels]
    figures = {"cases": cases, "median_error": {}, "worst_error": {}}
    for method in ("inverse_dynamics", "dynamic"):
        for lv in levels:
            e = [v for c in cases if c["level"] == lv for v in c["error"][method].values()]
            figures["median_error"].setdefault(method, {})[lv] = float(np.median(e))
            figures["worst_error"].setdefault(method, {})[lv] = float(np.max(e))
    figures["time_ratio_median"] = float(np.median([c["dynamic_s"] / c["inverse_s"] for c in cases]))
    figures["dynamic_s_median"] = float(np.median([c["dynamic_s"] for c in cases]))
    if "--figure" in sys.argv:
        draw(figures, levels, sys.argv[sys.argv.index("--figure") + 1])
    print(json.dumps(figures))


def draw(figures, levels, path):
    """Median and worst strength error per noise level, the two methods side by side."""
    from nmsk_ocp.plots.backend import pyplot, save_figure
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    x = np.arange(len(levels))
    for k, (method, colour) in enumerate((("inverse_dynamics", "tab:orange"), ("dynamic", "tab:blue"))):
        med = [100 * figures["median_error"][method][lv] for lv in levels]
        worst = [100 * figures["worst_error"][method][lv] for lv in levels]
        ax.bar(x + (k - 0.5) * 0.35, med, 0.35, color=colour, label=f"{method.replace('_', ' ')}: median")
        ax.plot(x + (k - 0.5) * 0.35, worst, "v", color=colour, label=f"{method.replace('_', ' ')}: worst")
    ax.set_xticks(x, [lv.replace("_", " ") for lv in levels])
    ax.set_ylabel("Fiso error [%] (VAS, TA, GAS, SOL)")
    ax.set_title("6 s squats, subjects S1 and S2, synthetic data (our generator)", fontsize=9)
    ax.legend(fontsize=8)
    save_figure(fig, path)


if __name__ == "__main__":
    main()

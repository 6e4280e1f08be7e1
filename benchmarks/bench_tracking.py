"""The held-out comparison by tracking against inverse dynamics, over noise levels: the noise floor
each leaves, the verdicts on a few hidden truths, and the time.

For each noise level (``synth.NOISE_LEVELS``, plus ``lab_angles``: the lab's angle noise, 0.05 deg
white and 0.3 deg drift, over the moderate EMG noise) and each case (no hidden effect; a moderate
joint damping; a moderate longer delay), a thesis subject (seed 41) measured on the noise tests'
trials (a 6 s squat and a 6 s surge-chirp sway to calibrate on, a 6 s squat and a 12 s multisine
held out) is diagnosed twice, with the same fits: comparing the held-out trials through inverse
dynamics (``held_out: inverse_dynamics``) and by tracking (``held_out: tracking``). Candidates:
``joint_damping``, ``electromechanical_delay``, ``passive_joint_moment``; no parameter or
measurement hypotheses.

    python benchmarks/bench_tracking.py [--levels moderate,half_lab,lab_angles,lab] [--cases none,joint_damping,...]
                                        [--figure tracking_by_noise.png] [--replot LAST_LINE.json]

``--figure`` draws the share of right verdicts and the noise floor against the noise level for
both comparisons; ``--replot`` draws it from a saved last line without running the cases.

Last line: {"levels", "cases", "accuracy": {mode: {level: share right}}, "noise_floor": {mode: {level: mean
floor norm [N m]}}, "floor_ratio": {level: inverse-dynamics floor / tracking floor}, "seconds_per_case":
{mode: mean}, "time_ratio" (tracking / inverse dynamics, the same cases)}
"""

import argparse
import dataclasses
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _cases import noise_test_trials  # noqa: E402
from _machine import print_machine  # noqa: E402

CANDIDATES = ("joint_damping", "electromechanical_delay", "passive_joint_moment")
MODES = ("inverse_dynamics", "tracking")


def levels():
    from nmsk_ocp.synth.generator import MODERATE_NOISE, NOISE_LEVELS
    return {**NOISE_LEVELS, "lab_angles": dataclasses.replace(MODERATE_NOISE, angle_deg=0.05, angle_drift_deg=0.3)}


def trials_of(effect, noise, seed=41):
    """The case's subject and ``(calibration, validation)`` trials: a truth hiding ``effect`` (a
    moderate one) or nothing."""
    import nmsk_ocp as nm
    from nmsk_ocp.diagnosis.detect import effect_values
    from nmsk_ocp.synth.generator import hidden_truth
    ranges, effects = None, []
    if effect != "none":
        vals = effect_values(nm.build_model("consistent", effects=[effect]), effect, 1.0)
        ranges, effects = {effect: {k.split(".", 1)[1]: (v, v) for k, v in vals.items()}}, [effect]
    subject, truth, _ = hidden_truth(effects, [], seed=seed, ranges=ranges)
    return subject, noise_test_trials(truth, noise)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="moderate,half_lab,lab_angles,lab")
    ap.add_argument("--cases", default="none,joint_damping,electromechanical_delay")
    ap.add_argument("--figure", default="", help="draw accuracy and noise floor against noise level to this file")
    ap.add_argument("--replot", default="", help="a saved last line (JSON file) to draw instead of running")
    args = ap.parse_args()
    if args.replot:
        with open(args.replot) as f:
            figure(json.load(f), args.figure or "tracking_by_noise.png")
        return
    from nmsk_ocp.diagnosis.ranking import diagnose
    print_machine()
    table = levels()
    names, cases = args.levels.split(","), args.cases.split(",")
    right = {m: {lv: [] for lv in names} for m in MODES}
    floors = {m: {lv: [] for lv in names} for m in MODES}
    seconds = {m: [] for m in MODES}
    for lv in names:
        for effect in cases:
            subject, (cal, val) = trials_of(effect, table[lv])
            for mode in MODES:
                t0 = time.perf_counter()
                d = diagnose("consistent", subject, cal, val, effects=list(CANDIDATES),
                             candidate_parameters="none", measurement="none", progress=None, workers=2,
                             held_out=mode)
                seconds[mode].append(time.perf_counter() - t0)
                right[mode][lv].append(d["verdict"] == effect)
                floors[mode][lv].append(d["noise_floor"]["norm"])
                best = d["ranking"][0]
                print(f"{lv:10s} {effect:24s} {mode:16s} verdict {d['verdict']:24s} "
                      f"{'right' if d['verdict'] == effect else 'WRONG'}  baseline {d['baseline']['norm']:6.2f} "
                      f"floor {d['noise_floor']['norm']:6.2f} +- {d['noise_floor']['uncertainty']:.2f} N m  "
                      f"best {best['effect']} {100 * best['improvement']:+.1f}%  [{seconds[mode][-1]:.0f} s]",
                      flush=True)
    mean = {m: {lv: float(np.mean(v)) for lv, v in floors[m].items()} for m in MODES}
    result = {"levels": names, "cases": cases,
                      "accuracy": {m: {lv: float(np.mean(v)) for lv, v in right[m].items()} for m in MODES},
                      "noise_floor": mean,
                      "floor_ratio": {lv: mean["inverse_dynamics"][lv] / mean["tracking"][lv] for lv in names},
                      "seconds_per_case": {m: float(np.mean(v)) for m, v in seconds.items()},
                      "time_ratio": float(np.sum(seconds["tracking"]) / np.sum(seconds["inverse_dynamics"]))}
    if args.figure:
        figure(result, args.figure)
    print(json.dumps(result))


def figure(result, path):
    """Share of right verdicts (left) and noise floor (right) against the noise level, both comparisons."""
    from nmsk_ocp.plots.backend import pyplot, save_figure
    plt = pyplot()
    names = result["levels"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8.5, 3.2))
    label = {"inverse_dynamics": "inverse dynamics (6 Hz)", "tracking": "tracking"}
    for m, style in zip(MODES, ("o-", "s-")):
        a1.plot(range(len(names)), [result["accuracy"][m][lv] for lv in names], style, label=label[m])
        a2.semilogy(range(len(names)), [result["noise_floor"][m][lv] for lv in names], style, label=label[m])
    for ax in (a1, a2):
        ax.set_xticks(range(len(names)), names, fontsize=8)
        ax.set_xlabel("noise level")
    a1.set_ylim(-0.05, 1.05)
    a1.set_ylabel("share of right verdicts")
    a1.set_title(f"{len(result['cases'])} hidden truths per level", fontsize=9)
    a2.set_ylabel("noise floor of the held-out norm [N m]")
    a2.set_title("what measurement noise alone leaves", fontsize=9)
    a1.legend(fontsize=8)
    save_figure(fig, path)


if __name__ == "__main__":
    main()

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
from _machine import print_machine  # noqa: E402

CANDIDATES = ("joint_damping", "electromechanical_delay", "passive_joint_moment")
MODES = ("inverse_dynamics", "tracking")


def levels():
    from nmsk_ocp.synth import MODERATE_NOISE, NOISE_LEVELS
    return {**NOISE_LEVELS, "lab_angles": dataclasses.replace(MODERATE_NOISE, angle_deg=0.05, angle_drift_deg=0.3)}


def trials_of(effect, noise, seed=41):
    """The case's subject and trials: a truth hiding ``effect`` (a moderate one) or nothing."""
    import nmsk_ocp as nm
    from nmsk_ocp.calibration import prepare_trial
    from nmsk_ocp.diagnosis_detect import effect_values
    from nmsk_ocp.synth import TrialSpec, generate_trial, hidden_truth
    ranges, effects = None, []
    if effect != "none":
        vals = effect_values(nm.build_model("consistent", effects=[effect]), effect, 1.0)
        ranges, effects = {effect: {k.split(".", 1)[1]: (v, v) for k, v in vals.items()}}, [effect]
    subject, truth, _ = hidden_truth(effects, [], seed=seed, ranges=ranges)
    specs = [TrialSpec("cal_squat", "squat", duration=6.0),
             TrialSpec("cal_sway", "sway", duration=6.0, deck={"profile": "surge_chirp"}, deck_start=60.0),
             TrialSpec("val_squat", "squat", duration=6.0, period=3.0),
             TrialSpec("val_sway", "sway", duration=12.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=noise, seed=410 + i)[0], truth) for i, s in enumerate(specs)]
    return subject, trials


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="moderate,half_lab,lab_angles,lab")
    ap.add_argument("--cases", default="none,joint_damping,electromechanical_delay")
    args = ap.parse_args()
    from nmsk_ocp.diagnosis import diagnose
    print_machine()
    table = levels()
    names, cases = args.levels.split(","), args.cases.split(",")
    right = {m: {lv: [] for lv in names} for m in MODES}
    floors = {m: {lv: [] for lv in names} for m in MODES}
    seconds = {m: [] for m in MODES}
    for lv in names:
        for effect in cases:
            subject, trials = trials_of(effect, table[lv])
            for mode in MODES:
                t0 = time.perf_counter()
                d = diagnose("consistent", subject, trials[:2], trials[2:], effects=list(CANDIDATES),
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
    print(json.dumps({"levels": names, "cases": cases,
                      "accuracy": {m: {lv: float(np.mean(v)) for lv, v in right[m].items()} for m in MODES},
                      "noise_floor": mean,
                      "floor_ratio": {lv: mean["inverse_dynamics"][lv] / mean["tracking"][lv] for lv in names},
                      "seconds_per_case": {m: float(np.mean(v)) for m, v in seconds.items()},
                      "time_ratio": float(np.sum(seconds["tracking"]) / np.sum(seconds["inverse_dynamics"]))}))


if __name__ == "__main__":
    main()

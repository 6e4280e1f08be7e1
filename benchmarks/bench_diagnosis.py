"""Diagnosis accuracy and speed on data with hidden effects.

For each effect of the library (and for no effect), over several seeds: data
from a truth model hiding that effect (random magnitude inside its realistic
range, a different thesis subject per seed), a 10 s squat to calibrate on and
two 60 s validation trials (a slower squat; a semi-squat on the combined 3DOF
deck). Prints the confusion matrix (truth x verdict), the share of correct
verdicts, the mean fraction of the base-to-truth gap that the verdict's fit
closes on the held-out trials, and the time per whole ranking (target: under
60 s on this machine).

    python benchmarks/bench_diagnosis.py [--seeds 2] [--effects a,b]

Last line: {"cases": ..., "accuracy": ..., "mean_gap_closed": ..., "seconds_per_case": ...}
"""

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

from nmsk_ocp.calibration import prepare_trial  # noqa: E402
from nmsk_ocp.diagnosis import diagnose, pooled, residuals  # noqa: E402
from nmsk_ocp.effects import LIBRARY  # noqa: E402
from nmsk_ocp.synth import NoiseSpec, TrialSpec, generate_trial, hidden_effect_truth  # noqa: E402

NOISE = NoiseSpec(emg=0.03, angle_deg=0.01, metabolic=0.0)


def case(effect, seed):
    subject, truth, _ = hidden_effect_truth(effect, 1000 + seed)
    specs = [TrialSpec("cal_squat", "squat", duration=10.0),
             TrialSpec("val_squat", "squat", duration=60.0, period=3.0),
             TrialSpec("val_combined", "sway", duration=60.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=NOISE, seed=seed * 10 + i)[0], truth)
              for i, s in enumerate(specs)]
    t0 = time.perf_counter()
    d = diagnose("consistent", subject, trials[:1], trials[1:], progress=None)
    secs = time.perf_counter() - t0
    gap = None
    if effect != "none":
        truth_norm = pooled(residuals(truth, trials[1:]))["norm"]
        e = next(x for x in d["ranking"] if x["effect"] == effect)
        if e.get("norm") is not None and d["baseline"]["norm"] > truth_norm:
            gap = (d["baseline"]["norm"] - e["norm"]) / (d["baseline"]["norm"] - truth_norm)
    return d["verdict"], gap, secs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--effects", default="")
    args = ap.parse_args()
    print_machine()
    names = [c.name for c in LIBRARY] + ["none"]
    if args.effects:
        names = [n for n in names if n in args.effects.split(",")]
    labels = [c.name for c in LIBRARY] + ["none"]
    confusion = {n: {m: 0 for m in labels} for n in names}
    gaps, times, correct, total = [], [], 0, 0
    for n in names:
        for s in range(args.seeds):
            verdict, gap, secs = case(n, s)
            confusion[n][verdict] = confusion[n].get(verdict, 0) + 1
            correct += verdict == n
            total += 1
            times.append(secs)
            if gap is not None:
                gaps.append(gap)
            print(f"truth {n:24s} seed {s}: verdict {verdict:24s} gap closed "
                  f"{'-' if gap is None else f'{gap:.2f}'}  ({secs:.1f} s)", flush=True)
    short = {m: "".join(w[0] for w in m.split("_")) for m in labels}
    print("\nconfusion matrix (rows: hidden effect, columns: verdict)")
    print(" " * 25 + " ".join(f"{short[m]:>4s}" for m in labels))
    for n in names:
        print(f"{n:25s}" + " ".join(f"{confusion[n][m]:4d}" for m in labels))
    print("columns: " + ", ".join(f"{short[m]} = {m}" for m in labels))
    print(json.dumps({"cases": total, "accuracy": correct / total,
                      "mean_gap_closed": float(np.mean(gaps)) if gaps else None,
                      "seconds_per_case": float(np.mean(times))}))


if __name__ == "__main__":
    main()

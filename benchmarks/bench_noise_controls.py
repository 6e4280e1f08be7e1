"""Controls at lab-typical noise: do hypotheses that change the inverse-dynamics target pass for an
explanation when nothing is hidden?

For each seed, a thesis subject with random Fiso scales and no hidden effect, measured at
``synth.NOISE_LEVELS[level]`` (default ``lab``: 0.05 deg white and 0.3 deg drift on the angles,
10% EMG noise, 1% MVC baselines, 3% crosstalk), on the trials of the noise tests (a 6 s squat
and a 6 s surge-chirp sway to calibrate on, a 6 s squat and a 12 s multisine held out). The
diagnosis ranks ``segment_inertia``, ``joint_damping``, ``parameter:anthropometry.hat.mass`` and
``parameter:curves.vmax`` (no measurement hypotheses). Per seed it prints each hypothesis's raw
held-out improvement, the improvement once its own noise floor's fall is taken out
(``noise_corrected_improvement``, for those that change the target) and whether it was
significant; the verdict should be ``none`` every time. ``--angle-drift-deg`` declares the
motion capture's drift to the diagnosis (``noise_floor.angle_drift_deg``), which the data
cannot show; by default none is declared, though the data carry the level's drift.

    python benchmarks/bench_noise_controls.py [--seeds 41,42,43,44] [--level lab] [--angle-drift-deg 0.3]

Last line: {"level", "seeds", "angle_drift_deg", "verdicts", "false_alarms", "noise_floor_uncertainty",
"hypotheses": {name: {"improvement": [...], "noise_corrected_improvement": [...], "significant": [...]}},
"seconds_per_case"}
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _cases import noise_test_trials  # noqa: E402
from _machine import print_machine  # noqa: E402

CANDIDATES = ("segment_inertia", "joint_damping")
PARAMETERS = ("anthropometry.hat.mass", "curves.vmax")


def control(seed, level, angle_drift_deg=0.0):
    """The diagnosis of one control (no hidden effect) at noise ``level``, with the drift
    ``angle_drift_deg`` [deg] declared."""
    from nmsk_ocp.diagnosis.ranking import diagnose
    from nmsk_ocp.synth.generator import NOISE_LEVELS, hidden_truth
    subject, truth, _ = hidden_truth([], [], seed=seed)
    cal, val = noise_test_trials(truth, NOISE_LEVELS[level])
    return diagnose("consistent", subject, cal, val, effects=list(CANDIDATES),
                    candidate_parameters=list(PARAMETERS), measurement="none", progress=None, workers=2,
                    angle_drift_deg=angle_drift_deg)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="41,42,43,44", help="comma-separated subject seeds")
    ap.add_argument("--level", default="lab", help="a noise level of synth.NOISE_LEVELS")
    ap.add_argument("--angle-drift-deg", type=float, default=0.0, help="the drift declared to the diagnosis [deg]")
    args = ap.parse_args()
    print_machine()
    seeds = [int(s) for s in args.seeds.split(",")]
    names = list(CANDIDATES) + ["parameter:" + p for p in PARAMETERS]
    table = {n: {"improvement": [], "noise_corrected_improvement": [], "significant": []} for n in names}
    verdicts, seconds, unc = [], [], []
    for seed in seeds:
        t0 = time.perf_counter()
        d = control(seed, args.level, args.angle_drift_deg)
        seconds.append(time.perf_counter() - t0)
        verdicts.append(d["verdict"])
        unc.append(round(d["noise_floor"]["uncertainty"], 3))
        print(f"seed {seed}: base {d['baseline']['norm']:.2f} N m, noise floor {d['noise_floor']['norm']:.2f} "
              f"+- {unc[-1]:.2f} N m, verdict {d['verdict']}")
        for e in d["ranking"]:
            row = table[e["effect"]]
            row["improvement"].append(round(e["improvement"], 4))
            nc = e.get("noise_corrected_improvement")
            row["noise_corrected_improvement"].append(None if nc is None else round(nc, 4))
            row["significant"].append(bool(e["significant"]))
            print(f"  {e['effect']:34s} raw {100 * e['improvement']:+6.1f}%"
                  + (f"  corrected {100 * nc:+6.1f}%" if nc is not None else " " * 20)
                  + ("  significant" if e["significant"] else ""))
    false = sum(v != "none" for v in verdicts)
    print(f"{false} false alarm(s) in {len(seeds)} controls at {args.level} noise")
    print(json.dumps({"level": args.level, "seeds": seeds, "angle_drift_deg": args.angle_drift_deg,
                      "verdicts": verdicts, "false_alarms": false, "noise_floor_uncertainty": unc,
                      "hypotheses": table, "seconds_per_case": sum(seconds) / len(seconds)}))


if __name__ == "__main__":
    main()

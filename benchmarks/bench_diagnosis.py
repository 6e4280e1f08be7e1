"""Diagnosis accuracy and speed on data with hidden truths: effects, pairs, parameters, none.

For each effect of the library, each parameter-level truth (curves.vmax,
curves.gammaL, curves.e0 off nominal), a few pairs of simultaneous causes, and
no truth at all (the control), over several seeds: data from a truth model
hiding that truth (fresh random magnitudes inside the realistic, moderate
ranges of ``nmsk_ocp.synth.MODERATE_RANGES`` and ``PARAMETER_RANGES``, a
different thesis subject per seed, the moderate noise of
``synth.MODERATE_NOISE``: 0.01 deg white and 0.1 deg drift on the angles, 3%
EMG), a 10 s squat to calibrate on and two 60 s validation trials (a slower
squat; a semi-squat on the combined 3DOF deck). Every case ranks the 10
effects and the default parameter hypotheses; pairs run the greedy selection.

Prints the machine, one line per case, the confusion matrix (truth x
verdict), the pairs' greedy sets, and as its last line

    {"cases", "accuracy", "lookalike_accuracy", "pair_accuracy", "parameter_accuracy", "control_false_alarms",
     "mean_gap_closed", "seconds_per_case", "accuracy_by_noise"}

``accuracy`` is over all cases (a pair is right when the greedy set is exactly
the pair); ``lookalike_accuracy`` also counts an answer that names a cause
by a hypothesis the diagnosis itself reports as ranking together with it (the
entry's ``ranks_with``: the two fits remove the same part of the residual, so
these data cannot tell them apart; printed as "look-alike"); ``mean_gap_closed`` the mean fraction of the
base-to-truth gap of the held-out norm that the verdict (pairs: the greedy set) closes; ``seconds_per_case``
the mean wall time of one whole ranking (target: under 60 s on this machine),
greedy selection timed apart. With ``--levels`` the cases run at each named noise
level of ``synth.NOISE_LEVELS`` (clean, moderate, half_lab, lab; default moderate
alone), and ``accuracy_by_noise`` gives the share of right answers per level; the
other numbers are those of the moderate level (of the first level when moderate is
not run). ``--figure PATH`` draws accuracy against noise level. ``--calibration
squat+sway`` adds a 10 s semi-squat on the surge chirp to the calibration data
(the tests' pair of calibration trials), so that the two can be compared.

    python benchmarks/bench_diagnosis.py [--seeds 3] [--kinds single,parameter,pair,control]
                                         [--effects a,b] [--workers 2] [--levels clean,moderate,half_lab,lab]
                                         [--figure accuracy_by_noise.png] [--calibration squat+sway]
"""

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

from nmsk_ocp.diagnosis.ranking import PARAMETER_PREFIX, diagnose, pooled, residuals  # noqa: E402
from nmsk_ocp.estimation.calibration import prepare_trial  # noqa: E402
from nmsk_ocp.model.effects import LIBRARY  # noqa: E402
from nmsk_ocp.synth.generator import NOISE_LEVELS, PARAMETER_RANGES, TrialSpec, generate_trial, hidden_truth  # noqa: E402

#: Pairs of simultaneous causes (effects or parameters).
PAIRS = (("electromechanical_delay", "joint_damping"), ("passive_joint_moment", "unmodelled_muscle"),
         ("joint_damping", "curves.gammaL"))


def _label(name):
    return PARAMETER_PREFIX + name if name in PARAMETER_RANGES else name


def case(truths, seed, greedy, workers, noise=NOISE_LEVELS["moderate"], sway=False):
    effects = [t for t in truths if t not in PARAMETER_RANGES]
    params = [t for t in truths if t in PARAMETER_RANGES]
    subject, truth, _ = hidden_truth(effects, params, 1000 + seed * 7 + len(truths))
    specs = [TrialSpec("cal_squat", "squat", duration=10.0),
             TrialSpec("val_squat", "squat", duration=60.0, period=3.0),
             TrialSpec("val_combined", "sway", duration=60.0, deck={"profile": "combined"})]
    if sway:
        # a second calibration trial: a semi-squat on the surge chirp (the tests' calibration pair)
        specs.append(TrialSpec("cal_sway", "sway", duration=10.0, deck={"profile": "surge_chirp"}, deck_start=60.0))
    trials = [prepare_trial(generate_trial(truth, s, noise=noise, seed=seed * 10 + i)[0], truth)
              for i, s in enumerate(specs)]
    cal, val = [trials[0]] + trials[3:], trials[1:3]
    d = diagnose("consistent", subject, cal, val, greedy=greedy, progress=None, workers=workers)
    found = d["greedy"]["selected"] if greedy and "greedy" in d else ([d["verdict"]] if d["verdict"] != "none" else [])
    gap = None
    if truths:
        truth_norm = pooled(residuals(truth, val))["norm"]
        after = d["greedy"]["norm"] if greedy and "greedy" in d else d["unexplained"]["norm"]
        if d["baseline"]["norm"] > truth_norm:
            gap = (d["baseline"]["norm"] - after) / (d["baseline"]["norm"] - truth_norm)
    return d, found, gap


def right_up_to_lookalikes(d, found, want) -> bool:
    """The answer names the truth, each cause possibly by a hypothesis the diagnosis itself says
    ranks together with it (``ranks_with``: their fits remove the same part of the residual), one
    name per cause."""
    if sorted(found) == sorted(want):
        return True
    if len(found) != len(want):
        return False
    near = {e["effect"]: set(e.get("ranks_with", ())) | {e["effect"]} for e in d["ranking"]}
    rest = list(want)
    for f in found:
        match = next((w for w in rest if w in near.get(f, {f})), None)
        if match is None:
            return False
        rest.remove(match)
    return True


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--kinds", default="single,parameter,pair,control")
    ap.add_argument("--effects", default="", help="only these single effects (comma-separated)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--levels", default="moderate", help="noise levels of synth.NOISE_LEVELS (comma-separated)")
    ap.add_argument("--figure", default="", help="draw accuracy against noise level to this file")
    ap.add_argument("--calibration", default="squat", choices=("squat", "squat+sway"),
                    help="calibrate on the 10 s squat alone (the default case) or on it and a 10 s sway")
    args = ap.parse_args()
    levels = args.levels.split(",")
    main_level = "moderate" if "moderate" in levels else levels[0]
    print_machine()
    kinds = args.kinds.split(",")
    cases = []
    if "single" in kinds:
        names = [c.name for c in LIBRARY]
        if args.effects:
            names = [n for n in names if n in args.effects.split(",")]
        cases += [("single", (n,)) for n in names]
    if "parameter" in kinds:
        cases += [("parameter", (p,)) for p in PARAMETER_RANGES]
    if "pair" in kinds:
        cases += [("pair", p) for p in PAIRS]
    if "control" in kinds:
        cases += [("control", ())]
    rows = {}
    pair_lines = []
    score = {"single": [], "parameter": [], "pair": [], "control": []}
    lookalike = []
    by_level = {lv: [] for lv in levels}
    gaps, times = [], []
    for level, s, (kind, truths) in [(lv, s, c) for lv in levels for s in range(args.seeds) for c in cases]:
        t0 = time.perf_counter()
        d, found, gap = case(truths, s, kind == "pair", args.workers, NOISE_LEVELS[level],
                             args.calibration == "squat+sway")
        want = sorted(_label(t) for t in truths)
        ok = sorted(found) == want
        by_level[level].append(ok)
        if level != main_level:
            print(f"{level:9s} {kind:9s} truth {' + '.join(want) or 'none':50s} seed {s}: found "
                  f"{' + '.join(found) or 'none':50s} {'right' if ok else 'WRONG'}", flush=True)
            continue
        score[kind].append(ok)
        near = right_up_to_lookalikes(d, found, want)
        lookalike.append(near)
        times.append(d["ranking_seconds"])
        if gap is not None:
            gaps.append(gap)
        label = " + ".join(want) or "none"
        shown = " + ".join(found) or "none"
        if kind == "pair":
            pair_lines.append(f"{label:50s} -> {shown}")
        else:
            rows.setdefault(label, {}).setdefault(d["verdict"], 0)
            rows[label][d["verdict"]] += 1
        extra = f" + greedy {d['greedy']['seconds']:.1f} s" if "greedy" in d else ""
        status = "right" if ok else ("look-alike" if near else "WRONG")
        print(f"{kind:9s} truth {label:50s} seed {s}: found {shown:50s} {status}  gap closed "
              f"{'-' if gap is None else f'{gap:.2f}'}  ranking {d['ranking_seconds']:.1f} s{extra} "
              f"(case {time.perf_counter() - t0:.0f} s with the data)", flush=True)
        top = [f"{e['effect']} {100 * e['improvement']:+.1f}% dBIC {e['delta_bic']:.0f}"
               + (" sig" if e["significant"] else "") for e in d["ranking"][:3] if e.get("norm") is not None]
        corr = d.get("corrected_baseline", {}).get("corrections")
        print(f"          top 3: {'; '.join(top)}" + (f"; corrections {', '.join(corr)}" if corr else ""), flush=True)
    if rows:
        cols = sorted({v for r in rows.values() for v in r} | {r for r in rows})
        short = {m: "".join(w[0] for w in m.replace(PARAMETER_PREFIX, "p_").replace(".", "_").split("_") if w)
                 for m in cols}
        print("\nconfusion matrix (rows: hidden truth, columns: verdict)")
        print(" " * 37 + " ".join(f"{short[m]:>5s}" for m in cols))
        for r in rows:
            print(f"{r:37s}" + " ".join(f"{rows[r].get(m, 0):5d}" for m in cols))
        print("columns: " + ", ".join(f"{short[m]} = {m}" for m in cols))
    if pair_lines:
        print("\npairs (truth -> greedy set)")
        print("\n".join(pair_lines))
    allc = [v for k in score for v in score[k]]
    if args.figure:
        _figure(by_level, args.figure)

    def frac(v):
        return float(np.mean(v)) if v else None
    print(json.dumps({"cases": len(allc), "accuracy": frac(allc), "lookalike_accuracy": frac(lookalike),
                      "single_accuracy": frac(score["single"]),
                      "pair_accuracy": frac(score["pair"]), "parameter_accuracy": frac(score["parameter"]),
                      "control_false_alarms": int(sum(not v for v in score["control"])),
                      "mean_gap_closed": frac(gaps), "seconds_per_case": frac(times),
                      "accuracy_by_noise": {lv: frac(v) for lv, v in by_level.items()}}))


def _figure(by_level, path):
    """Accuracy against the noise level (the README's figure)."""
    from nmsk_ocp.plots.backend import pyplot, save_figure
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    names = list(by_level)
    acc = [float(np.mean(v)) if v else np.nan for v in by_level.values()]
    ax.plot(range(len(names)), acc, "o-")
    ax.set_xticks(range(len(names)), [f"{n}\n{NOISE_LEVELS[n].angle_deg:g} deg, {100 * NOISE_LEVELS[n].emg:g}% EMG"
                                      for n in names], fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("share of right verdicts")
    ax.set_title(f"diagnosis accuracy against measurement noise ({len(by_level[names[0]])} cases per level)",
                 fontsize=9)
    save_figure(fig, path)


if __name__ == "__main__":
    main()

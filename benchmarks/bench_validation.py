"""Cold time of checking each shipped config: ``load_job_config(job, path)`` (for ``nmsk import`` and
``nmsk identify-strategy``, not jobs, their own checker: ``load_import_config``, ``load_identify_config``)
in a fresh Python process (median of ``--repeats``), against a bare ``python -c "import nmsk_ocp"`` in the
same run.

Checking a config imports no CasADi, SciPy or matplotlib, so it costs little more than starting
Python; the target is under 0.2 s per config. Each process also reports which of those modules
it imported (none expected).

    python benchmarks/bench_validation.py [--repeats 3]

Last line: {"baseline_s": ..., "configs": {"<config>": {"job": ..., "cold_s": ..., "ratio": ...,
"heavy_imports": [...]}, ...}, "max_cold_s": ...}
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
#: every shipped config of a job, with its job
CONFIGS = [("synth", "synth_demo.yaml"), ("synth", "synth_hidden.yaml"), ("calibrate", "calibrate_demo.yaml"),
           ("calibrate", "calibrate_lab_demo.yaml"), ("diagnose", "diagnose_demo.yaml"),
           ("diagnose", "diagnose_lab_demo.yaml"), ("ocp", "ocp_hold_posture.yaml"), ("ocp", "ocp_compliant.yaml"),
           ("ocp", "bracing_surge.yaml"), ("codegen", "codegen_S1.yaml"), ("study", "study_demo.yaml"),
           ("import", "import_demo.yaml"), ("identify-strategy", "identify_strategy_demo.yaml")]
HEAVY = ("casadi", "scipy", "matplotlib")


def wall(code):
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    took = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"python -c {code!r} failed:\n{proc.stderr[-2000:]}")
    return took, proc.stdout.strip()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="processes per config; the median is reported")
    args = ap.parse_args()
    print_machine()
    wall("import nmsk_ocp")                       # compiled bytecode in place before timing
    baseline = statistics.median(wall("import nmsk_ocp")[0] for _ in range(args.repeats))
    print(f"baseline: python -c 'import nmsk_ocp' {baseline:.3f} s")
    figures = {}
    for job, name in CONFIGS:
        path = os.path.join("configs", name)
        check = f"from nmsk_ocp.jobs import check_config; check_config({job!r}, {path!r}); "
        code = f"import sys; {check}print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
        try:
            wall(code)
        except SystemExit as e:                   # e.g. the lab demos before `nmsk import`
            print(f"{name:28s} skipped: {str(e).splitlines()[-1]}")
            continue
        runs = [wall(code) for _ in range(args.repeats)]
        cold = statistics.median(t for t, _ in runs)
        heavy = sorted({m for _, out in runs for m in out.split(",") if m})
        figures[name] = {"job": job, "cold_s": round(cold, 4), "ratio": round(cold / baseline, 2),
                         "heavy_imports": heavy}
        print(f"{name:28s} {job:17s} {cold:.3f} s  ({cold / baseline:.2f} x baseline)  heavy imports: "
              f"{', '.join(heavy) or 'none'}")
    print(json.dumps({"baseline_s": round(baseline, 4), "configs": figures,
                      "max_cold_s": max(f["cold_s"] for f in figures.values())}))


if __name__ == "__main__":
    main()

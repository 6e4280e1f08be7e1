"""Cold and warm wall times of the shipped configs, as a user meets them.

Cold: an empty compiled-code cache (``NMSK_CACHE_DIR`` pointing at a new folder), as on a
fresh machine or for a new model. Warm: the same command again once the background
compiles the cold run started have finished (the fast core then runs from the cache).
Each command is a whole ``nmsk`` process, outputs in a temporary folder.

    python benchmarks/bench_cold_start.py            # calibrate, ocp (3 configs), codegen, import
    python benchmarks/bench_cold_start.py --all      # also the diagnosis and the demo study

Last line: {"<config>": {"cold_s": ..., "warm_s": ...}, ...}
"""

import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..")
CASES = [("calibrate", "calibrate_demo.yaml"), ("ocp", "ocp_hold_posture.yaml"), ("ocp", "ocp_compliant.yaml"),
         ("ocp", "bracing_surge.yaml"), ("codegen", "codegen_S1.yaml"), ("import", "import_demo.yaml")]
MORE = [("diagnose", "diagnose_demo.yaml"), ("study", "study_demo.yaml")]


def run(command, config, cache, out):
    env = dict(os.environ, NMSK_CACHE_DIR=cache)
    argv = ["nmsk", command, os.path.join(ROOT, "configs", config)]
    if command in ("calibrate", "diagnose", "ocp"):
        argv += ["--out", out]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, cwd=out, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return wall


def wait_for_background(cache, limit=900.0):
    t0 = time.perf_counter()
    while glob.glob(os.path.join(cache, ".pending-*")) and time.perf_counter() - t0 < limit:
        time.sleep(1.0)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true", help="also the diagnosis and the study (several minutes)")
    args = ap.parse_args()
    print_machine()
    figures = {}
    for command, config in CASES + (MORE if args.all else []):
        with tempfile.TemporaryDirectory(prefix="nmsk-cold-") as tmp:
            cache, out = os.path.join(tmp, "cache"), os.path.join(tmp, "out")
            os.makedirs(out)
            cold = run(command, config, cache, out)
            background = wait_for_background(cache)
            warm = run(command, config, cache, out)
            figures[config] = {"cold_s": round(cold, 2), "warm_s": round(warm, 2),
                               "background_compile_s": round(background, 1)}
            print(f"nmsk {command} {config:24s} cold {cold:7.2f} s   warm {warm:7.2f} s   "
                  f"(background compiles finished {background:5.1f} s after the cold run)", flush=True)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()

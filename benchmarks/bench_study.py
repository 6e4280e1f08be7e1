"""The 21-case calibration study (configs/study_demo.yaml): one by one, and on local workers.

Each of the 7 demo subjects calibrated on each of its 3 trials (7 Fiso
scales, every output written: tables, figures, .sto files). Every run is a
fresh process, as a user's ``nmsk study`` is (imports included):

- on an empty compiled-code cache (cold: every residual on CasADi's virtual
  machine, the slow ones compiled in the background for the next run), the
  study in one process (``--sequential``) and on one forked worker process per
  core (the default of ``nmsk study``), each with its own empty cache;
- on the warm cache (the compiles of the cold run finished): the same two,
  and the local Dask cluster (``--local-cluster``, cluster start included).

The parallel runs must give the sequential numbers. Then the engine's own
cost per case (wall time less the time inside the calibrations).

The machine's own ceiling is measured in the same run, before and after the
studies: a fixed CPU-bound loop (pure Python, no memory traffic, nothing of this
package) in one fresh process alone, then in one fresh process per core at once.
``workers * t_alone / t_slowest_of_the_simultaneous`` is the most any parallel
run of independent processes can reach here; on a virtual machine whose cores
share a physical core's caches and pipelines it is well under ``workers``.

    python benchmarks/bench_study.py

Last line: {"cases": 21, "workers": 2, "sequential_s": ..., "parallel_s": ..., "ratio": ...,
"dask_s": ..., "ratio_dask": ..., "machine_ceiling": ..., "ratio_of_ceiling": ...,
"ceilings": [...], "cold": {...}, "warm": {...}} (the top-level figures are the warm ones;
``ratio_of_ceiling`` is the warm ratio over the median ceiling).
"""

import dataclasses
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

CONFIG = os.path.join(os.path.dirname(__file__), "..", "configs", "study_demo.yaml")
MODES = {"sequential": {"sequential": True}, "parallel": {}, "dask": {"local_cluster": True}}


def load_average():
    """The 1-minute load average: other processes on the machine take cores from the workers."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def one_run(mode, out, workers):
    """In this (fresh) process: run the study in ``mode``; print one JSON line of its figures."""
    from nmsk_ocp.study import load_study, run_study
    t0 = time.perf_counter()
    study = dataclasses.replace(load_study(CONFIG), out=out)
    opts = dict(MODES[mode])
    if mode != "sequential":
        opts["workers"] = workers
    run = run_study(study, echo=None, **opts)
    wall = time.perf_counter() - t0
    recs = []
    for c in study.cases:
        with open(os.path.join(study.cases_dir, c.id, "done.json")) as f:
            recs.append(json.load(f))
    print(json.dumps({"wall_s": wall, "done": run.counts["done"], "workers": run.workers,
                      "runner_s": sum(r["runner_s"] for r in recs),
                      "runner_cpu_s": sum(r["runner_cpu_s"] for r in recs),
                      "scales": {r["case"]: r["scale"] for r in run.rows}}))


def run_fresh(mode, out, cache, workers):
    env = dict(os.environ, NMSK_CACHE_DIR=cache)
    proc = subprocess.run([sys.executable, __file__, "--one", mode, out, str(workers)], env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{mode} run failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


BUSY_LOOP = ("import time\nt = time.process_time()\ns = 0\nfor i in range(20_000_000):\n    s += i * i\n"
             "print(time.process_time() - t)")


def machine_ceiling(workers, repeats=4):
    """The parallel ratio this machine gives ``workers`` independent CPU-bound processes: per
    repeat, the busy loop alone, then ``workers`` copies at once; ``workers * alone / slowest``,
    from each process's own CPU time (what the same instructions cost when every core runs,
    whatever else the host does to the wall clock)."""
    def run(n):
        procs = [subprocess.Popen([sys.executable, "-c", BUSY_LOOP], stdout=subprocess.PIPE, text=True)
                 for _ in range(n)]
        return [float(p.communicate()[0]) for p in procs]
    out = []
    for _ in range(repeats):
        alone = run(1)[0]
        together = run(workers)
        out.append(workers * alone / max(together))
    return out


def wait_for_compiles(cache, timeout=600.0):
    """Wait until no background compile is pending in ``cache``; returns the seconds waited."""
    t0 = time.perf_counter()
    while glob.glob(os.path.join(cache, ".pending-*")) and time.perf_counter() - t0 < timeout:
        time.sleep(2.0)
    return time.perf_counter() - t0


def main():
    print_machine()
    workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    print(f"load average (1 min) before: {load_average():.2f}")
    ceilings = machine_ceiling(workers)
    print("machine ceiling before (independent busy loops, " + f"{workers} at once against one alone): "
          + ", ".join(f"{c:.2f}" for c in ceilings))
    figures = {}
    with tempfile.TemporaryDirectory(prefix="bench_study_") as tmp:
        caches = {m: os.path.join(tmp, f"cache_{m}") for m in ("sequential", "parallel")}
        runs = {}
        for phase in ("cold", "warm"):
            modes = ("sequential", "parallel") if phase == "cold" else ("sequential", "parallel", "dask")
            for mode in modes:
                cache = caches.get(mode, caches["parallel"])
                r = run_fresh(mode, os.path.join(tmp, f"{phase}_{mode}"), cache, workers)
                assert r["done"] == 21, r
                runs[(phase, mode)] = r
                print(f"{phase} cache, {mode}: {r['done']} cases in {r['wall_s']:.2f} s "
                      f"({r['workers']} worker{'s' if r['workers'] > 1 else ''}); inside the calibrations "
                      f"{r['runner_s'] / 21:.2f} s wall, {r['runner_cpu_s'] / 21:.2f} s CPU per case")
            if phase == "cold":
                waited = max(wait_for_compiles(c) for c in caches.values())
                print(f"waited {waited:.0f} s for the cold runs' background compiles")
            seq, par = runs[(phase, "sequential")], runs[(phase, "parallel")]
            figures[phase] = {"sequential_s": round(seq["wall_s"], 3), "parallel_s": round(par["wall_s"], 3),
                              "ratio": round(seq["wall_s"] / par["wall_s"], 3)}
            if (phase, "dask") in runs:
                dsk = runs[(phase, "dask")]
                figures[phase].update(dask_s=round(dsk["wall_s"], 3),
                                      ratio_dask=round(seq["wall_s"] / dsk["wall_s"], 3))
        worst = 0.0
        ref = runs[("warm", "sequential")]["scales"]
        for r in runs.values():
            for case, sc in r["scales"].items():
                worst = max(worst, max(abs(sc[m] - ref[case][m]) / abs(ref[case][m]) for m in sc))
        print(f"largest relative difference of a Fiso scale between any two runs: {worst:.2e}")
        seq = runs[("warm", "sequential")]
        print(f"engine overhead per case, in-process (wall less inside the calibrations, imports included): "
              f"{1e3 * (seq['wall_s'] - seq['runner_s']) / 21:.1f} ms")
    for phase, f in figures.items():
        print(f"{phase}: sequential {f['sequential_s']:.1f} s, {workers} local workers {f['parallel_s']:.1f} s "
              f"(ratio {f['ratio']:.2f})" + (f", Dask LocalCluster {f['dask_s']:.1f} s (ratio {f['ratio_dask']:.2f})"
                                              if "dask_s" in f else ""))
    after = machine_ceiling(workers)
    print("machine ceiling after: " + ", ".join(f"{c:.2f}" for c in after))
    ceilings += after
    ceiling = float(np.median(ceilings))
    print(f"load average (1 min) after: {load_average():.2f}")
    warm = figures["warm"]
    print(f"warm ratio {warm['ratio']:.2f} against the machine's ceiling {ceiling:.2f} (median of "
          f"{len(ceilings)}): {100 * warm['ratio'] / ceiling:.0f} % of what independent processes reach here")
    print(json.dumps({"cases": 21, "workers": workers, **warm, "machine_ceiling": round(ceiling, 3),
                      "ratio_of_ceiling": round(warm["ratio"] / ceiling, 3),
                      "ceilings": [round(c, 3) for c in ceilings], "cold": figures["cold"], "warm": warm}))


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--one":
        one_run(sys.argv[2], sys.argv[3], int(sys.argv[4]))
    else:
        main()

"""The 21-case calibration study (configs/study_demo.yaml), sequentially and on a local Dask cluster.

Each of the 7 demo subjects calibrated on each of its 3 trials (7 Fiso
scales, every output written: tables, figures, .sto files). In one run: the
study in-process (``--sequential``), then on a LocalCluster with one
single-threaded worker process per core (cluster start included), as a
ratio; the two must give the same numbers. Then the engine's own cost per
case: in-process (wall time less the time inside the calibrations), and on
Dask (a study of 21 cases that do nothing, cluster start excluded).

    python benchmarks/bench_study.py

Last line: {"cases": 21, "sequential_s": ..., "dask_s": ..., "workers": ..., "ratio": ...}
"""

import dataclasses
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

from nmsk_ocp.study import load_study, register_runner, run_study, study_from_dict  # noqa: E402

CONFIG = os.path.join(os.path.dirname(__file__), "..", "configs", "study_demo.yaml")


def noop_case(case_config, out_dir, config_dir):
    """A case that does nothing: what is left of its wall time is the engine's."""
    return {"x": case_config["x"]}


def records(study):
    out = []
    for c in study.cases:
        with open(os.path.join(study.cases_dir, c.id, "done.json")) as f:
            out.append(json.load(f))
    return out


def load_average():
    """The 1-minute load average: other processes on the machine take cores from the workers."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def main():
    print_machine()
    print(f"load average (1 min) before: {load_average():.2f}")
    study = load_study(CONFIG)
    n = len(study.cases)
    workers = os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="bench_study_") as tmp:
        seq_study = dataclasses.replace(study, out=os.path.join(tmp, "sequential"))
        seq = run_study(seq_study, sequential=True, echo=None)
        assert seq.counts["done"] == n, seq.counts
        print(f"sequential: {n} cases in {seq.wall_time_s:.2f} s")

        dask_study = dataclasses.replace(study, out=os.path.join(tmp, "dask"))
        dsk = run_study(dask_study, workers=workers, echo=None)
        assert dsk.counts["done"] == n, dsk.counts
        print(f"dask: {n} cases in {dsk.wall_time_s:.2f} s on {dsk.workers} workers (cluster start included)")

        a = {r["case"]: r for r in seq.rows}
        worst = max(abs(r["scale"][m] - a[r["case"]]["scale"][m]) / abs(a[r["case"]]["scale"][m])
                    for r in dsk.rows for m in r["scale"])
        print(f"largest relative difference of a Fiso scale, dask vs sequential: {worst:.2e}")

        cpu = {}
        for name, st in (("sequential", seq_study), ("dask", dask_study)):
            rs = records(st)
            cpu[name] = (sum(r["runner_s"] for r in rs) / n, sum(r["runner_cpu_s"] for r in rs) / n)
        print("per case, inside the calibration: " + "; ".join(
            f"{k} {w:.2f} s wall, {c:.2f} s CPU" for k, (w, c) in cpu.items())
            + " (CPU below wall: the case waited for a core)")
        recs = records(seq_study)
        inside = sum(r["runner_s"] for r in recs)
        in_case = sum(r["wall_time_s"] - r["runner_s"] for r in recs) / n
        print(f"inside the calibrations: {inside:.2f} s (mean {inside / n:.2f} s per case); engine overhead "
              f"per case, in-process: {1e3 * (seq.wall_time_s - inside) / n:.1f} ms "
              f"({1e3 * in_case:.1f} ms of it in the case's folder: temporary folder, done.json, rename)")

        register_runner("noop", noop_case)
        noop = study_from_dict({"command": "noop", "base": {}, "sweep": {"x": list(range(n))},
                                "out": os.path.join(tmp, "noop")})
        from distributed import Client, LocalCluster
        t0 = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                Client(cl) as client:
            start = time.perf_counter() - t0
            run = run_study(noop, client=client, echo=None)
        print(f"dask: cluster start {start:.2f} s; engine overhead per case on {workers} workers "
              f"(21 empty cases): {1e3 * run.wall_time_s / n:.1f} ms")
    print(f"load average (1 min) after: {load_average():.2f}")
    print(json.dumps({"cases": n, "sequential_s": round(seq.wall_time_s, 3), "dask_s": round(dsk.wall_time_s, 3),
                      "workers": dsk.workers, "ratio": round(seq.wall_time_s / dsk.wall_time_s, 3)}))


if __name__ == "__main__":
    main()

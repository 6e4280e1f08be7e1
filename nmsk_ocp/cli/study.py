"""``nmsk study CONFIG.yaml``: a sweep of calibrate/diagnose/ocp cases, on local worker processes, Dask or
sequentially."""

from __future__ import annotations

import sys


def run(args) -> int:
    """``nmsk study CONFIG.yaml``: exit code 0 when every case is done, 1 when some failed, 130 on Ctrl-C."""
    from ..jobs.run import run_job
    from ..study import case_record, load_study
    study = load_study(args.config)
    try:
        run = run_job("study", study, workers=args.workers, scheduler=args.scheduler, sequential=args.sequential,
                      retry_failed=args.retry_failed, local_cluster=args.local_cluster)
    except KeyboardInterrupt:
        done = sum(1 for c in study.cases if (case_record(study, c) or {}).get("outcome") == "done")
        print(f"\ninterrupted: {done} of {len(study.cases)} cases are done (the table in {study.out} says which); "
              f"run the same command again to do the rest", file=sys.stderr)
        return 130
    return 0 if run.counts["failed"] == 0 and run.counts["pending"] == 0 else 1


def register(subparsers) -> None:
    """Register ``nmsk study CONFIG.yaml [--workers N] [--scheduler ADDR] [--local-cluster] [--sequential]
    [--retry-failed]``.

    Example
    -------
    >>> from nmsk_ocp.cli import build_parser
    >>> build_parser().parse_args(["study", "configs/study_demo.yaml", "--workers", "2"]).workers
    2
    """
    p = subparsers.add_parser("study",
                              help="a sweep of calibrate/diagnose/ocp cases, on local workers, Dask or sequentially",
                              description="Run each case of a study YAML in its own folder (skipping those "
                                          "done), then write study.csv, study.json and study.png.")
    p.add_argument("config", help="study YAML (see docs/benchmarks.md and configs/study_demo.yaml)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes on this machine (default: one per core)")
    p.add_argument("--local-cluster", action="store_true",
                   help="run the local workers as a Dask LocalCluster (its scheduler and logs) instead of "
                        "forked processes")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler (tcp://host:8786) or its scheduler file")
    p.add_argument("--sequential", action="store_true", help="run the cases one by one here, without Dask")
    p.add_argument("--retry-failed", action="store_true", help="run again the cases that failed before")
    p.set_defaults(func=run)

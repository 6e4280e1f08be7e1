"""Running a study: the cases not done yet, sequentially or on Dask, with one progress line per
finished case, then the study table (see :mod:`nmsk_ocp.study` for the options and SLURM).

Example
-------
>>> _hms(3725.4)
'1:02:05'
"""

from __future__ import annotations

import logging
import os
import time
import uuid
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.jsonio import jsonable
from nmsk_ocp.base.object_result import ObjectResult, read_document
from nmsk_ocp.base.worker_pool import WorkerPool, usable_cores

from .caseio import (
    case_record,
    clean_leftovers,
    error_record,
    execute_case,
    reason_line,
    record_failure,
    settle_record,
    study_lock,
)
from .config import Study
from .runners import RUNNERS
from .table import table_rows, write_table


def case_rows(document) -> list:
    """The ``cases`` table of a study run: the study table's rows (one per case: ``case``,
    ``outcome``, the variables, the result figures, ``error``, ``wall_time_s`` [s], ``worker``)."""
    return document.get("rows", [])


@dataclass
class StudyRun(ObjectResult):
    """What one :func:`run_study` call did.

    The result protocol (:mod:`nmsk_ocp.base.result`): ``success`` when every case is done,
    ``status`` the counts (``"21 of 21 cases done"``, ``"2 of 6 cases failed"``), ``summary`` the
    figures below by name, table ``cases`` (:attr:`rows`). :meth:`save` writes ``study_run.json``;
    :meth:`load` reads it, or else the study folder's ``study.json`` (the table: then ``ran``
    and ``skipped`` are empty and ``wall_time_s`` and ``workers`` unknown).

    Attributes
    ----------
    rows : list of dict
        The study table, one row per case (see :func:`table_rows`).
    ran, skipped, failed : list of str
        Case ids run in this call, skipped (already done, or failed without
        ``retry_failed``), and failed in this call.
    wall_time_s : float
        Wall time of the call [s], the cluster's start included.
    workers : int
        Workers (threads) used: 1 when sequential.
    files : list of str
        The table and figure written.
    out : str or None
        The study folder.

    Example
    -------
    >>> run = StudyRun([{"case": "a", "outcome": "done"}, {"case": "b", "outcome": "failed"}],
    ...                ["a", "b"], [], ["b"], 3.5, 1)
    >>> run.success, run.status, run.table("cases")[1]["outcome"]
    (False, '1 of 2 cases failed', 'failed')
    """

    rows: list
    ran: list
    skipped: list
    failed: list
    wall_time_s: float | None
    workers: int | None
    files: list = field(default_factory=list)
    out: str | None = None

    FILENAME = "study_run.json"
    TABLES = {"cases": case_rows}

    @property
    def counts(self) -> dict:
        out = {"done": 0, "failed": 0, "pending": 0}
        for r in self.rows:
            out[r["outcome"]] = out.get(r["outcome"], 0) + 1
        return out

    @property
    def success(self) -> bool:
        c = self.counts
        return c["failed"] == 0 and c["pending"] == 0

    @property
    def status(self) -> str:
        c, n = self.counts, len(self.rows)
        if self.success:
            return f"{c['done']} of {n} cases done"
        return ", ".join(f"{c[k]} of {n} cases {k}" for k in ("failed", "pending") if c[k])

    def to_document(self) -> dict:
        return {"status": self.status, "success": self.success, "counts": self.counts, "out": self.out,
                "ran": list(self.ran), "skipped": list(self.skipped), "failed": list(self.failed),
                "wall_time_s": self.wall_time_s, "workers": self.workers, "files": list(self.files),
                "rows": self.rows}

    def summary_text(self, figures) -> str:
        lines = [f"study {figures.get('out') or ''}: {figures['status']}; this run: {len(figures['ran'])} ran, "
                 f"{len(figures['skipped'])} skipped"]
        lines += [f"  failed: {r['case']}: {r.get('error')}" for r in figures["rows"] if r["outcome"] == "failed"]
        return "\n".join(lines)

    @classmethod
    def from_document(cls, document, folder):
        return cls(document["rows"], document.get("ran", []), document.get("skipped", []),
                   document.get("failed", [r["case"] for r in document["rows"] if r["outcome"] == "failed"]),
                   document.get("wall_time_s"), document.get("workers"), document.get("files", []),
                   document.get("out", folder))

    @classmethod
    def load(cls, folder):
        """Reopen a run saved by :meth:`save`, or a study folder's ``study.json`` (class docstring)."""
        if not os.path.exists(os.path.join(folder, cls.FILENAME)) and \
                os.path.exists(os.path.join(folder, "study.json")):
            return cls.from_document(read_document(folder, "study.json"), os.fspath(folder))
        return super().load(folder)


def run_study(study: Study, *, workers: int | None = None, scheduler: str | None = None, client=None,
              sequential: bool = False, retry_failed: bool = False, echo=print,
              on_case_done: Callable[[dict], None] | None = None, local_cluster: bool = False) -> StudyRun:
    """Run the cases not done yet, then write the study table and figure.

    Parameters
    ----------
    study : Study
    workers : int, optional
        Worker processes on this machine (default: one per usable core), one
        case at a time each. They are forked from this process (no cluster
        to start, no imports per worker), their BLAS on one thread.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``) or the path
        of its scheduler file.
    client : distributed.Client, optional
        A client to use as is (e.g. of a ``dask_jobqueue.SLURMCluster``); not closed.
    sequential : bool
        Run the cases one by one in this process, without Dask.
    retry_failed : bool
        Run again the cases whose last run failed (default: skip them).
    echo : callable or None
        Where progress lines go (``None``: silent).
    on_case_done : callable, optional
        Called with each finished case's record (an exception it raises stops
        the study; finished cases stay done).
    local_cluster : bool
        Run the local workers as a Dask ``LocalCluster`` instead (its
        scheduler, dashboard and logs; each case about a quarter slower on 2
        cores, see docs/benchmarks.md).

    Returns
    -------
    StudyRun

    Raises
    ------
    DataError
        Conflicting options, an unreachable scheduler, another run holding the study folder.

    Example
    -------
    >>> run = run_study(load_study("configs/study_demo.yaml"), sequential=True)    # doctest: +SKIP
    >>> run.counts, run.status                                                      # doctest: +SKIP
    ({'done': 21, 'failed': 0, 'pending': 0}, '21 of 21 cases done')
    """
    if sequential and (workers or scheduler or client is not None or local_cluster):
        raise DataError("--sequential runs in this process: it takes no --workers, --scheduler, "
                        "--local-cluster or client")
    if local_cluster and (scheduler or client is not None):
        raise DataError("--local-cluster starts a Dask cluster here: it takes no --scheduler or client")
    if sum(x is not None for x in (workers, scheduler, client)) > 1:
        raise DataError("give one of --workers (local worker processes), --scheduler (an existing Dask cluster) "
                        "or a client")
    if workers is not None and workers < 1:
        raise DataError(f"--workers must be at least 1, got {workers}")
    echo = echo or (lambda *a, **k: None)
    t0 = time.perf_counter()
    os.makedirs(study.cases_dir, exist_ok=True)
    with study_lock(study.out):
        clean_leftovers(study.cases_dir)
        todo, skipped = [], []
        for case in study.cases:
            rec = case_record(study, case)
            if rec is not None and (rec.get("outcome") == "done" or not retry_failed):
                skipped.append(case.id)
                if rec.get("config") != jsonable(case.config) or rec.get("command") != study.command:
                    echo(f"warning: case {case.id} was run with another config than the study's now; "
                         f"delete {os.path.join(study.cases_dir, case.id)} to run it again")
            else:
                todo.append(case)
        n_done = sum(1 for c in study.cases if (case_record(study, c) or {}).get("outcome") == "done")
        runner = RUNNERS[study.command]
        tasks = [{"runner": runner, "command": study.command, "case": c.id, "variables": c.variables,
                  "config": c.config, "config_dir": study.config_dir, "cases_dir": study.cases_dir}
                 for c in todo]
        header = (f"study {study.source or study.out}: {len(study.cases)} {study.command} cases, "
                  f"{n_done} done, {len(skipped) - n_done} failed before (skipped), {len(todo)} to run")
        ran, failed, reasons = [], [], {}
        n_workers = 1
        progress = _Progress(len(study.cases), len(todo), len(study.cases) - len(todo), echo)

        def finished(rec):
            ran.append(rec["case"])
            if rec["outcome"] != "done":
                failed.append(rec["case"])
                reasons[rec["case"]] = reason_line(rec.get("error") or {})
            progress.case_done(rec)
            if on_case_done is not None:
                on_case_done(rec)

        try:
            if not todo:
                echo(header + ": nothing to run")
            elif sequential:
                echo(header + " sequentially in this process")
                for task in tasks:
                    progress.running = 1
                    finished(settle_record(execute_case(task), task))
            elif scheduler is None and client is None and not local_cluster:
                n_workers = min(workers or usable_cores(), len(tasks))
                echo(header + f" on {n_workers} local worker process{'es' if n_workers > 1 else ''}")
                _run_on_processes(tasks, finished, progress, n_workers)
            else:
                with _dask_client(workers, scheduler, client) as (cl, desc):
                    echo(header + f" on {desc}")
                    n_workers = _run_on_dask(cl, tasks, finished, progress)
        finally:
            rows = table_rows(study)
            files = write_table(study, rows)
        wall = time.perf_counter() - t0
        run = StudyRun(rows, ran, skipped, failed, wall, n_workers, files, study.out)
        c = run.counts
        echo(f"study finished in {_hms(wall)}: {c['done']} done, {c['failed']} failed, {c['pending']} pending; "
             f"wrote {', '.join(os.path.basename(f) for f in files)} in {study.out}")
        for cid in failed:
            echo(f"  failed: {cid}: {reasons[cid]} (see {os.path.join(study.cases_dir, cid, 'failed.json')})")
        return run


@contextmanager
def _dask_client(workers, scheduler, client):
    """(client, description): the given client, one connected to ``scheduler``, or a new LocalCluster's."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as e:
        raise DataError(f"Dask is not installed ({e}): pip install 'dask[distributed]', or run --sequential") \
            from None
    if client is not None:
        yield client, f"the Dask cluster at {client.scheduler.address}"
        return
    cluster = None
    try:
        if scheduler:
            try:
                cl = Client(scheduler_file=scheduler) if os.path.isfile(scheduler) else Client(scheduler)
            except (OSError, TimeoutError) as e:
                raise DataError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
            desc = f"the Dask cluster at {cl.scheduler.address}"
        else:
            n = workers or usable_cores()
            # processes, one thread each: CasADi and Ipopt hold the GIL, and a crash stays in its worker
            # silence_logs: the workers' warnings on a cancelled study are noise to the user
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            cl = Client(cluster)
            desc = f"a local Dask cluster of {n} worker process{'es' if n > 1 else ''} (1 thread each)"
        try:
            yield cl, desc
        finally:
            cl.close()
    finally:
        if cluster is not None:
            cluster.close()


def _lost_case(task, error) -> dict:
    return record_failure(task, error_record(error, "the worker process running this case died (a crash in "
                                                    "compiled code, or out of memory); --retry-failed runs it again"))


def data_bytes(task) -> int:
    """The size [bytes] of the data files a case's config names (trials, recordings): the
    longer its data, the longer a case runs, so the cases start longest first."""
    total, stack = 0, [task["config"]]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, (list, tuple)):
            stack.extend(v)
        elif isinstance(v, str) and len(v) < 4096:
            path = v if os.path.isabs(v) else os.path.join(task["config_dir"], v)
            try:
                if os.path.isfile(path):
                    total += os.path.getsize(path)
            except (OSError, ValueError):
                pass
    return total


def _run_on_processes(tasks, finished, progress, workers) -> None:
    """The cases on forked worker processes, longest data first, one case per worker at a time,
    each recorded as it finishes; a worker that dies fails only the cases it and its peers were
    running."""
    progress.threads = workers
    left = [len(tasks)]
    sizes = [data_bytes(t) for t in tasks]
    order = sorted(range(len(tasks)), key=lambda i: -sizes[i])      # stable: ties keep the study's order

    def done(i, rec):
        left[0] -= 1
        progress.running = min(left[0], workers)
        finished(settle_record(rec, tasks[i]))

    from ..codegen.toolchain import compiles_held
    # the cases' background compiles (for the next run) wait until every worker is done: beside two
    # busy workers a compile would take the cores and caches they need
    with compiles_held(), WorkerPool(workers) as pool:
        pool.map(execute_case, execute_case, tasks, order=order, done=done, lost=_lost_case)


def _run_on_dask(client, tasks, finished, progress) -> int:
    from distributed import as_completed
    futures = {}
    for task in tasks:
        # pure=False: a retried case must run again, never reuse a cached result
        f = client.submit(execute_case, task, key=f"nmsk-case-{task['case']}-{uuid.uuid4().hex[:8]}", pure=False)
        futures[f] = task
    threads = 1
    try:
        pending = len(futures)
        for f in as_completed(futures):
            task = futures[f]
            try:
                rec = settle_record(f.result(), task)
            except Exception as e:      # the worker died (KilledWorker), was cancelled, or lost the task
                why = ("every worker that ran this case died (a crash in compiled code, or out of memory)"
                       if type(e).__name__ == "KilledWorker" else "the Dask task of this case failed")
                rec = record_failure(task, error_record(e, why))
            pending -= 1
            threads = max(threads, sum(client.nthreads().values()))
            progress.running, progress.threads = min(pending, threads), threads
            finished(rec)
    finally:
        client.cancel([f for f in futures if not f.done()])
    return threads


class _Progress:
    """One line per finished case: counts, and the time left from the mean case time and the workers.

    ``running`` and ``threads`` are set by the executor: cases in flight (at
    most one per worker thread) and worker threads.
    """

    def __init__(self, total, to_run, already, echo):
        self.total, self.to_run, self.echo = total, to_run, echo
        self.done_before = already
        self.ok = self.bad = 0
        self.running = 0
        self.threads = 1
        self.seconds = 0.0

    def case_done(self, rec):
        if rec["outcome"] == "done":
            self.ok += 1
        else:
            self.bad += 1
        n = self.ok + self.bad
        left = self.to_run - n
        self.seconds += rec.get("wall_time_s") or 0.0
        eta = self.seconds / n * left / max(1, min(self.threads, left or 1))
        running = min(self.running, left)
        what = f"done in {rec.get('wall_time_s') or 0.0:.1f} s" if rec["outcome"] == "done" else \
            f"FAILED ({reason_line(rec.get('error') or {}, 160)})"
        self.echo(f"[{self.done_before + n:{len(str(self.total))}d}/{self.total}] {rec['case']} {what} | "
                  f"this run: {self.ok} done, {running} running, {self.bad} failed, {left - running} queued "
                  f"| ~{_hms(eta)} left")


def _hms(s):
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"

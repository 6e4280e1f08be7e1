"""Case folders on disk: running one case atomically, its record (``done.json`` or
``failed.json``), and the study folder's lock and leftovers.

A case runs in ``cases/.tmp-<id>-*`` and is installed as ``cases/<id>`` by one
``os.replace``: a case is done if and only if its ``done.json`` exists.

Example
-------
>>> error_record(KeyError("x"))["type"]
'KeyError'
"""

from __future__ import annotations

import copy
import datetime
import json
import os
import shutil
import socket
import sys
import tempfile
import time
import traceback
import uuid
from contextlib import contextmanager
from typing import TYPE_CHECKING

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.jsonio import jsonable, write_json

if TYPE_CHECKING:
    from .config import Case, Study


def execute_case(task: dict) -> dict:
    """Run one case into its folder, atomically; never raises for a failing case.

    Runs wherever it is called (in this process, or on a Dask worker): makes
    ``cases_dir/.tmp-<id>-*``, runs the runner there, writes ``done.json`` or
    ``failed.json``, then installs the folder as ``cases_dir/<id>`` by
    ``os.replace`` (a previous attempt's folder is moved aside first).

    Parameters
    ----------
    task : dict
        ``runner`` (callable), ``command``, ``case`` (id), ``variables``,
        ``config``, ``config_dir``, ``cases_dir``.

    Returns
    -------
    dict
        The record written (``outcome`` ``done`` or ``failed``, ``figures`` or
        ``error``, ``runner_s``, ``runner_cpu_s`` and ``wall_time_s`` [s], ``worker``), with
        ``installed`` false if the folder could not be written (the caller
        then records the failure itself).

    Example
    -------
    >>> execute_case({"runner": run_calibrate_case, "command": "calibrate", "case": "S1_squat",
    ...               "variables": {}, "config": cfg, "config_dir": "configs",
    ...               "cases_dir": "/tmp/study/cases"})["outcome"]                  # doctest: +SKIP
    'done'
    """
    t0 = time.perf_counter()
    record = {"case": task["case"], "command": task["command"], "variables": task["variables"],
              "config": task["config"], "config_dir": task["config_dir"],
              "worker": f"{socket.gethostname()}:{os.getpid()}"}
    tmp = None
    try:
        os.makedirs(task["cases_dir"], exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=f".tmp-{task['case']}-", dir=task["cases_dir"])
        t1, c1 = time.perf_counter(), time.process_time()
        try:
            figures = task["runner"](copy.deepcopy(task["config"]), tmp, task["config_dir"])
            record.update(outcome="done", figures=jsonable(figures or {}))
        except Exception as e:      # the case fails, the study goes on; Ctrl-C still stops it
            record.update(outcome="failed", error=error_record(e))
        record["runner_s"] = time.perf_counter() - t1
        # CPU time of this process meanwhile: below runner_s when other processes share the cores
        record["runner_cpu_s"] = time.process_time() - c1
        record["wall_time_s"] = time.perf_counter() - t0
        record["finished"] = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
        write_json(os.path.join(tmp, f"{record['outcome']}.json"), record)
        _install(tmp, os.path.join(task["cases_dir"], task["case"]))
        record["installed"] = True
    except OSError as e:        # the case folder cannot be written here (e.g. not a shared filesystem)
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        record.update(outcome="failed", installed=False, figures=None,
                      error=error_record(e, f"cannot write the case folder in {task['cases_dir']} on "
                                      f"{socket.gethostname()} (workers need the study folder at the same "
                                      f"path, on a shared filesystem)"))
        record["wall_time_s"] = time.perf_counter() - t0
    return record


def error_record(e: BaseException, context: str | None = None) -> dict:
    """What ``failed.json`` says of an exception: ``type``, ``message`` (after ``context``), ``traceback``.

    Example
    -------
    >>> error_record(ValueError("bad"), "case S1")["message"]
    'case S1: bad'
    """
    msg = str(e) if context is None else f"{context}: {e}"
    return {"type": type(e).__name__, "message": msg,
            "traceback": "".join(traceback.format_exception(type(e), e, e.__traceback__))}


def reason_line(error: dict, width: int = 200) -> str:
    """A failure's reason on one line: ``Type: first line of the message`` (at most ``width`` characters).

    Examples
    --------
    >>> reason_line({"type": "DataError", "message": "trial file 'x.csv' does not exist\\nmore"})
    "DataError: trial file 'x.csv' does not exist"
    >>> reason_line({"type": "AssertionError", "message": ""})
    'AssertionError'
    """
    lines = [s.strip() for s in str(error.get("message") or "").splitlines() if s.strip()]
    text = f"{error.get('type', 'Error')}: {lines[0]}" if lines else str(error.get("type", "Error"))
    return text if len(text) <= width else text[:width - 3] + "..."


def _install(tmp, final):
    """Put the finished folder ``tmp`` at ``final`` (rename is atomic; the old one goes aside first)."""
    trash = None
    if os.path.lexists(final):
        trash = os.path.join(os.path.dirname(final), f".trash-{os.path.basename(final)}-{uuid.uuid4().hex[:8]}")
        os.replace(final, trash)
    os.replace(tmp, final)
    if trash:
        shutil.rmtree(trash, ignore_errors=True)


def case_record(study: Study, case: Case) -> dict | None:
    """The case's ``done.json`` (or ``failed.json``) as a dict, or None if it has not run."""
    folder = os.path.join(study.cases_dir, case.id)
    for name in ("done.json", "failed.json"):
        path = os.path.join(folder, name)
        if os.path.exists(path):
            try:
                with open(path) as f:
                    return json.load(f)
            except (OSError, ValueError):
                return None     # unreadable: run the case again
    return None


def settle_record(rec, task):
    """A record from a worker that could not write the case folder is written here (failed.json)."""
    if rec.get("installed", True):
        return rec
    return record_failure(task, rec["error"], rec)


def record_failure(task, error, base=None):
    """Write ``failed.json`` for ``task`` here (its case folder installed atomically); returns the record."""
    rec = {**(base or {}), "case": task["case"], "command": task["command"], "variables": task["variables"],
           "config": task["config"], "config_dir": task["config_dir"], "outcome": "failed", "error": error,
           "finished": datetime.datetime.now().astimezone().isoformat(timespec="seconds")}
    rec.pop("installed", None)
    rec.pop("figures", None)
    tmp = tempfile.mkdtemp(prefix=f".tmp-{task['case']}-", dir=task["cases_dir"])
    write_json(os.path.join(tmp, "failed.json"), rec)
    _install(tmp, os.path.join(task["cases_dir"], task["case"]))
    return rec


@contextmanager
def study_lock(out):
    """One run at a time per study folder: a second would clean up the first's temporary folders."""
    path = os.path.join(out, ".lock")
    me = {"host": socket.gethostname(), "pid": os.getpid()}
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                with open(path) as f:
                    other = json.load(f)
            except (OSError, ValueError):
                other = {}
            if other.get("host") == me["host"] and _alive(other.get("pid")):
                raise DataError(f"another nmsk study (pid {other['pid']}) is running on {out}; wait for it "
                                f"or stop it") from None
            if other.get("host") not in (None, me["host"]):
                print(f"warning: taking over {path}, left by {other.get('host')} (pid {other.get('pid')}); "
                      f"make sure no other study runs on this folder", file=sys.stderr)
            os.remove(path)     # left by a run that was killed
            continue
        with os.fdopen(fd, "w") as f:
            json.dump(me, f)
        break
    try:
        yield
    finally:
        try:
            os.remove(path)
        except OSError:
            pass


def _alive(pid):
    try:
        os.kill(int(pid), 0)
    except (TypeError, ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


def clean_leftovers(cases_dir):
    """Temporary and set-aside folders of a killed run: never a result, always safe to delete."""
    for name in os.listdir(cases_dir):
        if name.startswith((".tmp-", ".trash-")):
            shutil.rmtree(os.path.join(cases_dir, name), ignore_errors=True)

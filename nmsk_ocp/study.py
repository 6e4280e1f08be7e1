"""Batch studies: a sweep of calibrations, diagnoses or optimal-control solves, run on Dask (``nmsk study``).

A study YAML names a command, a base config of that command, and the cases
(the product of lists, or an explicit list)::

    command: calibrate              # calibrate | diagnose | ocp
    base: calibrate_demo.yaml       # that command's config: a path, or an inline mapping
    sweep:                          # the product of these lists, in this order
      subject: [S1, S2, S3]
      trial: [squat, surge_chirp]
      solver.max_iter: [20, 100]    # a variable no 'set' entry mentions sets the base key of its name
    set:                            # base keys set from the variables, {name} is a variable's label
      subject: ../nmsk_ocp/data/demo/{subject}/{subject}.yaml
      trials: ["../nmsk_ocp/data/demo/{subject}/{subject}_{trial}.csv.gz"]
    out: ../results/my_study        # the study folder (relative to this file's folder)
    plot: {metric: rmse_training_norm, group: subject}   # optional: what study.png shows

or, instead of ``sweep``, explicit cases (each a mapping of variables, with an
optional ``id`` and an optional ``set`` of its own)::

    cases:
      - {subject: S1, trial: squat}
      - {id: S2_long, subject: S2, trial: combined, set: {solver.max_iter: 500}}

How a case's config is made: the base, then each variable that no ``set``
entry mentions written to the base key of its own name, then the study's
``set``, then the case's ``set`` (later wins). Keys are dotted paths into
nested mappings (``solver.max_iter``, ``deck.amplitude``; an integer indexes
a list: ``goals.0.weight``). In ``set`` strings, ``{name}`` is replaced by
that variable's label; a string that is exactly ``{name}`` is replaced by
the variable's value itself (a list or a mapping keeps its type). A variable's
values are a list (labels: the values as text, lists joined with ``+``,
``none`` for an empty list or null) or a mapping label -> value (for values
that have no short text, such as deck profiles or goal lists). Quote a
template inside a YAML ``[...]`` list: there ``{`` opens a mapping.
Relative paths in case configs are resolved against one folder: the base
file's folder when ``base`` is a path, else the study file's folder.

A case's id is its labels joined with ``_`` (``S1_squat``; an explicit case
may give ``id``), made filesystem-safe; ids that would collide get a short
hash of the case's values. Each case runs in ``out/cases/<id>/``:

* the command's own outputs (for ``calibrate``: ``summary.json``, the tables,
  the figures, ``model_calibrated.yaml``), and ``done.json`` (the case's
  variables, config and result figures) or ``failed.json`` (the error's type,
  message and traceback; the partial outputs stay beside it);
* the folder is filled in a temporary folder beside it and installed by one
  ``os.replace``: a killed run leaves no half-written case, and a case is done
  if and only if its ``done.json`` exists. Rerunning skips done cases and
  failed ones; ``--retry-failed`` reruns the failed ones.

The study table gathers the results: ``out/study.csv`` and ``out/study.json``
(one row per case: its id, outcome, variables and result figures) and
``out/study.png`` (a metric per case, grouped by a variable).

Execution
---------
On Dask (``dask.distributed``): by default a ``LocalCluster`` with one
single-threaded worker process per core (``--workers N`` to choose), or an
existing cluster (``--scheduler tcp://host:8786``, or the path of a scheduler
file). ``--sequential`` runs the cases one by one in this process, without
Dask (the reference). Cases travel as plain configs and every worker rebuilds
its models from them (CasADi Functions are never shipped); the generated-code
cache of :mod:`nmsk_ocp.codegen` (``$NMSK_CACHE_DIR``) installs its entries
atomically, so workers on one machine share it safely. On a cluster the
workers need this package installed and the study folder and the data at the
same paths (a shared filesystem). Progress: one line per finished case with
the cases done, running, failed and left, and an estimate of the time left.

SLURM, through ``dask-jobqueue`` (``pip install dask-jobqueue``; not a
dependency of this package). A driver run on the login node (or in a small
job) asks SLURM for worker jobs and hands the client to :func:`run_study`::

    from dask_jobqueue import SLURMCluster
    from distributed import Client
    from nmsk_ocp.study import load_study, run_study

    # one single-threaded worker process per core, 32 per job (a node)
    cluster = SLURMCluster(cores=32, processes=32, memory="64GB", walltime="04:00:00",
                           account="my_project", queue="compute",
                           job_script_prologue=["source ~/venvs/nmsk/bin/activate",
                                                "export NMSK_CACHE_DIR=$TMPDIR/nmsk_codegen"])
    cluster.scale(jobs=8)                       # or cluster.adapt(minimum_jobs=0, maximum_jobs=8)
    run_study(load_study("configs/study_demo.yaml"), client=Client(cluster))

When the jobs hit their wall time, run the driver again: done cases are
skipped. Without dask-jobqueue, start ``dask scheduler --scheduler-file
sched.json`` and ``srun dask worker --scheduler-file sched.json --nthreads 1``
in one batch job and run ``nmsk study CONFIG.yaml --scheduler sched.json``.

Example
-------
>>> from nmsk_ocp.study import load_study, run_study
>>> study = load_study("configs/study_demo.yaml")
>>> len(study.cases), study.cases[0].id
(21, 'S1_squat')
>>> run = run_study(study, workers=2)                    # doctest: +SKIP
>>> run.counts                                           # doctest: +SKIP
{'done': 21, 'failed': 0, 'pending': 0}
"""

from __future__ import annotations

import copy
import csv
import datetime
import hashlib
import importlib
import inspect
import itertools
import json
import logging
import math
import os
import re
import shutil
import socket
import sys
import tempfile
import time
import traceback
import uuid
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field

import yaml

from .config.keys import check_keys, nearest_hint
from .errors import DataError

STUDY_KEYS = ("command", "base", "sweep", "cases", "set", "out", "plot")
PLOT_KEYS = ("metric", "group")
#: Keys of an explicit case that are not variables.
CASE_RESERVED = ("id", "set")
#: Columns of every table row after the variables and the result figures.
ROW_TRAILING = ("error", "wall_time_s", "worker")
_PLACEHOLDER = re.compile(r"\{\{|\}\}|\{([A-Za-z_][A-Za-z0-9_.]*)\}")
_SAFE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")
_MAX_ID = 100


# ============================================================================ case runners
def run_calibrate_case(case_config: dict, out_dir: str, config_dir: str = ".") -> dict:
    """Run one calibration (:func:`nmsk_ocp.calibration_io.run_calibration`) into ``out_dir``.

    Parameters
    ----------
    case_config : dict
        A calibration config (see :mod:`nmsk_ocp.calibration_io`); its ``out``
        is replaced by ``out_dir``.
    out_dir : str
        Folder for every output of the calibration.
    config_dir : str
        Folder that relative paths in ``case_config`` are resolved against.

    Returns
    -------
    dict
        The table row's figures: ``subject``, ``trials`` and ``validation``
        (file stems), ``status`` (Ipopt's), ``iterations``, ``solve_time_s``
        and ``total_time_s`` [s], ``rmse_training_norm`` [N m] (the norm of the
        per-joint RMSEs pooled over the training trials), ``scale`` (muscle
        -> Fiso scale), ``rmse`` and ``rmse_nominal`` (per trial and joint, RMSE
        [N m], calibrated and nominal: ``rmse.training1.knee``, with the trial's
        stem in ``rmse.training1.trial``; then ``validation1``, ...),
        ``at_bounds`` and ``not_identifiable`` (parameter names).

    Raises
    ------
    DataError, SolverError
        Bad config or data; a solve that did not converge (after writing).

    Example
    -------
    >>> run_calibrate_case({"subject": "S1/S1.yaml", "trials": ["S1/S1_squat.csv.gz"]},
    ...                    "/tmp/case", "nmsk_ocp/data/demo")["iterations"]        # doctest: +SKIP
    10
    """
    from .calibration_io import normalize_config, run_calibration
    cfg = dict(case_config)
    cfg["out"] = os.path.abspath(out_dir)
    cfg = normalize_config(cfg, config_dir, "study case (calibrate)")
    _, s = run_calibration(cfg, progress=False, show_summary=False)
    # summary.json names the calibrated model by its path in the temporary folder, which is
    # renamed when the case is installed: name it relative to the case folder instead
    s["model"] = os.path.basename(s["model"])
    _write_json(os.path.join(out_dir, "summary.json"), s)
    # per trial by role and position (training1, validation1, ...), the stem inside: columns line up
    # across cases whose trials differ (the stem-keyed tables are in the case's summary.json)
    by_role = {f"{role}{k + 1}": t for role, stems in (("training", s["training"]), ("validation", s["validation"]))
               for k, t in enumerate(stems)}
    return {"subject": s["subject"], "trials": s["training"], "validation": s["validation"],
            "status": s["status"], "iterations": s["iterations"], "solve_time_s": s["solve_time_s"],
            "total_time_s": s["total_time_s"],
            # cost = 0.5 (JA^2 + JK^2 + JH^2), the J the per-joint RMSEs pooled over the training trials
            "rmse_training_norm": math.sqrt(2.0 * max(s["cost"], 0.0)),
            "scale": s["scale"],
            "rmse": {r: {"trial": t, **s["rmse"][t]} for r, t in by_role.items()},
            "rmse_nominal": {r: {"trial": t, **s["rmse_nominal"][t]} for r, t in by_role.items()},
            "at_bounds": sorted(s["at_bounds"]), "not_identifiable": sorted(s["not_identifiable"])}


def run_diagnose_case(case_config: dict, out_dir: str, config_dir: str = ".") -> dict:
    """Run one diagnosis (``nmsk_ocp.diagnosis.run_diagnosis``) into ``out_dir``.

    ``case_config`` is a diagnosis config (see :mod:`nmsk_ocp.diagnosis`);
    its ``out`` is replaced by ``out_dir``.

    Returns
    -------
    dict
        ``verdict``; ``baseline`` (``rmse`` per joint [N m] and ``norm``, on the
        validation trials); ``improvement`` (effect -> fractional fall of that
        norm); ``significant`` (effect names); ``seconds`` [s].

    Example
    -------
    >>> run_diagnose_case(cfg, "/tmp/case", "configs")["verdict"]        # doctest: +SKIP
    'tendon_compliance'
    """
    mod = _command_module("diagnose", "nmsk_ocp.diagnosis")
    cfg = dict(case_config)
    cfg["out"] = os.path.abspath(out_dir)
    cfg = mod.normalize_config(cfg, config_dir, "study case (diagnose)")
    quiet = {"progress": None} if "progress" in inspect.signature(mod.run_diagnosis).parameters else {}
    d = mod.run_diagnosis(cfg, **quiet)
    ranking = d.get("ranking") or []
    return {"verdict": d.get("verdict"), "baseline": d.get("baseline"),
            "improvement": {r.get("effect"): r.get("improvement") for r in ranking},
            "significant": [r.get("effect") for r in ranking if r.get("significant")],
            "seconds": d.get("seconds")}


def run_ocp_case(case_config: dict, out_dir: str, config_dir: str = ".") -> dict:
    """Solve one optimal-control config (``nmsk_ocp.ocp.run_config``) into ``out_dir``.

    ``case_config`` is the YAML form of :mod:`nmsk_ocp.ocp.config`; its
    ``output.directory`` is replaced by ``out_dir``, figures included.

    Returns
    -------
    dict
        Without strategies: ``status``, ``iterations``, ``objective``,
        ``solve_s`` [s] and the result's metrics (``energy_J``, ``effort``,
        ``peak_muscle_force_N``, ``joint_excursion_deg``, ...); with
        strategies, the same per strategy name.

    Example
    -------
    >>> run_ocp_case(yaml.safe_load(open("configs/ocp_hold_posture.yaml")), "/tmp/case",
    ...              "configs")["status"]                                  # doctest: +SKIP
    'Solve_Succeeded'
    """
    _command_module("ocp", "nmsk_ocp.ocp")
    from .ocp.config import config_from_dict
    from .ocp.strategies import comparison, run_config
    d = dict(case_config)
    d["output"] = {**(d.get("output") or {}), "directory": os.path.abspath(out_dir)}
    cfg = config_from_dict(d, base_dir=config_dir, source=None)
    table = comparison(run_config(cfg, out_dir=os.path.abspath(out_dir), echo=None))
    return table if cfg.strategies else table[cfg.name]


#: Command name -> case runner ``(case_config, out_dir, config_dir) -> dict of result figures``.
RUNNERS: dict[str, Callable[..., dict]] = {"calibrate": run_calibrate_case, "diagnose": run_diagnose_case,
                                           "ocp": run_ocp_case}
#: Command name -> the result figure study.png shows by default (a dotted path into the figures).
DEFAULT_METRIC = {"calibrate": "rmse_training_norm", "diagnose": "baseline.norm", "ocp": "objective"}
#: Units of result figures, for the axis of study.png (the last part of the dotted path).
METRIC_UNITS = {"rmse_training_norm": "N m", "norm": "N m", "solve_time_s": "s", "total_time_s": "s",
                "solve_s": "s", "energy_J": "J", "mean_metabolic_power_W": "W", "wall_time_s": "s"}


def register_runner(command: str, runner: Callable[..., dict], metric: str | None = None) -> None:
    """Make ``command`` a study command run by ``runner``.

    Parameters
    ----------
    command : str
        The name a study's ``command:`` gives.
    runner : callable
        ``runner(case_config: dict, out_dir: str, config_dir: str) -> dict``:
        writes its outputs into ``out_dir`` and returns the case's result
        figures (JSON-able; nested mappings become ``a.b`` columns of
        study.csv). It travels to the workers by pickle: a module-level
        function of an importable module, or one cloudpickle can ship.
    metric : str, optional
        The figure study.png shows by default.

    Example
    -------
    >>> register_runner("echo", lambda cfg, out, folder: {"x": cfg["x"]}, metric="x")
    """
    RUNNERS[command] = runner
    if metric:
        DEFAULT_METRIC[command] = metric


def _command_module(command, module):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name is None or not module.startswith(e.name):
            raise       # a real missing dependency inside the module
        raise DataError(f"the '{command}' command is not available here: module {module} is not in this "
                        f"installation of nmsk_ocp on {socket.gethostname()}; install a version that has it "
                        f"(on every worker)") from None


# ============================================================================ the study config
@dataclass(frozen=True)
class Case:
    """One case: its id, its variables (name -> value), the command config it runs, and the
    variables' labels (name -> text, as in the id)."""

    id: str
    variables: dict
    config: dict
    labels: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Study:
    """A checked study: the command, the cases and where their results go.

    Attributes
    ----------
    command : str
        ``calibrate``, ``diagnose``, ``ocp`` (or a registered runner's name).
    cases : tuple of Case
        In the order of the sweep (the product, last variable fastest) or of ``cases``.
    variables : tuple of str
        The variables' names, in order (the table's columns).
    out : str
        The study folder (absolute).
    config_dir : str
        Folder that relative paths in the case configs are resolved against.
    plot : dict
        ``metric`` (a dotted path into the result figures) and ``group`` (a variable).
    source : str or None
        The study file.
    """

    command: str
    cases: tuple
    variables: tuple
    out: str
    config_dir: str
    plot: dict = field(default_factory=dict)
    source: str | None = None

    @property
    def cases_dir(self) -> str:
        return os.path.join(self.out, "cases")

    def case(self, case_id: str) -> Case:
        """The case of that id (DataError naming the nearest id)."""
        for c in self.cases:
            if c.id == case_id:
                return c
        raise DataError(f"no case '{case_id}' in this study{nearest_hint(case_id, [c.id for c in self.cases])}")


def _read_yaml(path, what):
    if not os.path.exists(path):
        raise DataError(f"{what} {path} does not exist")
    with open(path) as f:
        try:
            return yaml.safe_load(f) or {}
        except yaml.YAMLError as e:
            raise DataError(f"{path}: not valid YAML: {e}") from None


def load_study(path) -> Study:
    """Read and check a study YAML (see the module docstring).

    Parameters
    ----------
    path : str
        The study file; ``base`` and ``out`` are relative to its folder.

    Returns
    -------
    Study

    Raises
    ------
    DataError
        An unknown key (naming the nearest), a bad sweep, an unknown placeholder.

    Example
    -------
    >>> [c.id for c in load_study("configs/study_demo.yaml").cases][:3]
    ['S1_squat', 'S1_surge_chirp', 'S1_combined']
    """
    path = os.fspath(path)
    d = _read_yaml(path, "study config")
    return study_from_dict(d, os.path.dirname(os.path.abspath(path)), os.path.abspath(path))


def study_from_dict(d: dict, folder: str = ".", source: str | None = None) -> Study:
    """Check a study mapping (the YAML form) and expand its cases.

    Parameters
    ----------
    d : dict
        The study: ``command``, ``base``, ``sweep`` or ``cases``, ``set``, ``out``, ``plot``.
    folder : str
        Folder that ``base`` (when a path) and ``out`` are relative to.
    source : str, optional
        Name used in error messages (the file).

    Example
    -------
    >>> s = study_from_dict({"command": "calibrate", "base": {"trials": ["a.csv"]}, "out": "/tmp/s",
    ...                      "sweep": {"solver.max_iter": [10, 50]}})
    >>> [(c.id, c.config["solver"]) for c in s.cases]
    [('10', {'max_iter': 10}), ('50', {'max_iter': 50})]
    """
    where = source or "study config"
    check_keys(d, STUDY_KEYS, where)
    command = d.get("command")
    if command not in RUNNERS:
        raise DataError(f"{where}: command must be one of {', '.join(RUNNERS)}, got {command!r}"
                        + (nearest_hint(command, RUNNERS) if isinstance(command, str) else ""))
    base = d.get("base")
    if base is None:
        raise DataError(f"{where}: 'base' is missing: a {command} config (a path or an inline mapping)")
    if isinstance(base, str):
        base_path = os.path.normpath(os.path.join(folder, os.path.expanduser(base)))
        config_dir = os.path.dirname(base_path)
        base = _read_yaml(base_path, f"{where}: base config")
    else:
        config_dir = os.path.abspath(folder)
    if not isinstance(base, Mapping):
        raise DataError(f"{where}: base must be a mapping (a {command} config), got {type(base).__name__}")
    if not d.get("out"):
        raise DataError(f"{where}: 'out' is missing: the study folder (relative to {folder})")
    out = os.path.normpath(os.path.join(folder, os.path.expanduser(str(d["out"]))))
    study_set = d.get("set") or {}
    check_keys(study_set, list(study_set), f"{where}: set")      # a mapping
    if "sweep" in d and "cases" in d:
        raise DataError(f"{where}: give 'sweep' (a product of lists) or 'cases' (an explicit list), not both")
    if "sweep" in d:
        names, raw = _sweep_cases(d["sweep"], f"{where}: sweep")
    elif "cases" in d:
        names, raw = _explicit_cases(d["cases"], f"{where}: cases")
    else:
        raise DataError(f"{where}: give 'sweep' (variable -> list of values) or 'cases' (a list of mappings)")
    cases = _make_cases(base, study_set, names, raw, where)
    plot = dict(d.get("plot") or {})
    check_keys(plot, PLOT_KEYS, f"{where}: plot")
    if plot.get("group") is not None and plot["group"] not in names:
        raise DataError(f"{where}: plot.group '{plot['group']}' is not a variable{nearest_hint(plot['group'], names)}")
    return Study(command, tuple(cases), tuple(names), out, config_dir, plot, source)


def _sweep_cases(sweep, where):
    """(variable names, [(id or None, {name: (label, value)}, case set)]) of the product."""
    check_keys(sweep, list(sweep) if isinstance(sweep, Mapping) else (), where)
    if not sweep:
        raise DataError(f"{where}: empty: give at least one variable with a list of values")
    axes = []
    for name, spec in sweep.items():
        _check_name(name, where)
        if isinstance(spec, Mapping):
            options = [(_sanitize(str(k)), v) for k, v in spec.items()]
        elif isinstance(spec, list):
            options = [(_label(v), v) for v in spec]
        else:
            raise DataError(f"{where}.{name}: expected a list of values (or a mapping label -> value), "
                            f"got {type(spec).__name__}")
        if not options:
            raise DataError(f"{where}.{name}: no values")
        labels = [lab for lab, _ in options]
        if len(set(labels)) != len(labels):
            dup = next(lab for lab in labels if labels.count(lab) > 1)
            raise DataError(f"{where}.{name}: two values share the label '{dup}'; "
                            f"give the values as a mapping label -> value")
        axes.append(options)
    names = list(sweep)
    raw = [(None, dict(zip(names, combo)), {}) for combo in itertools.product(*axes)]
    return names, raw


def _explicit_cases(cases, where):
    if not isinstance(cases, list) or not cases:
        raise DataError(f"{where}: expected a non-empty list of mappings (variable: value, optional id and set)")
    names, raw = [], []
    for i, c in enumerate(cases):
        if not isinstance(c, Mapping):
            raise DataError(f"{where}[{i}]: expected a mapping, got {type(c).__name__}")
        cid = c.get("id")
        if cid is not None and not _SAFE_ID.match(str(cid)):
            raise DataError(f"{where}[{i}]: id {cid!r} is not a safe folder name (letters, digits, . _ + -, "
                            f"starting with a letter or digit)")
        case_set = c.get("set") or {}
        if not isinstance(case_set, Mapping):
            raise DataError(f"{where}[{i}].set: expected a mapping key -> value")
        variables = {}
        for k, v in c.items():
            if k in CASE_RESERVED:
                continue
            _check_name(k, f"{where}[{i}]")
            variables[k] = (_label(v), v)
            if k not in names:
                names.append(k)
        raw.append((None if cid is None else str(cid), variables, dict(case_set)))
    return names, raw


def _check_name(name, where):
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]*", name):
        raise DataError(f"{where}: variable name {name!r} must be letters, digits, _ and . (a dotted key)")


def _make_cases(base, study_set, names, raw, where):
    mentioned_study = _placeholders(study_set)
    built = []
    for i, (cid, variables, case_set) in enumerate(raw):
        labels = {k: lab for k, (lab, _) in variables.items()}
        values = {k: v for k, (_, v) in variables.items()}
        mentioned = mentioned_study | _placeholders(case_set)
        cfg = copy.deepcopy(dict(base))
        for k, v in values.items():
            if k not in mentioned:
                _set_path(cfg, k, copy.deepcopy(v), f"{where}: variable {k}")
        for setting, w in ((study_set, f"{where}: set"), (case_set, f"{where}: cases[{i}].set")):
            for key, template in setting.items():
                _set_path(cfg, str(key), _render(template, labels, values, f"{w}.{key}"), f"{w}.{key}")
        order = [k for k in names if k in values]
        auto = cid is None
        if auto:
            cid = _sanitize("_".join(labels[k] for k in order)) if order else f"case-{_digest(case_set)}"
        built.append({"id": cid, "auto": auto, "labels": {k: labels[k] for k in order},
                      "variables": {k: values[k] for k in order}, "config": cfg})
    explicit = [b["id"] for b in built if not b["auto"]]
    if len(set(explicit)) != len(explicit):
        dup = next(x for x in explicit if explicit.count(x) > 1)
        raise DataError(f"{where}: two cases share the id '{dup}'")
    # automatic ids that collide (labels that join ambiguously, or sanitize alike) get a hash of the case
    ids = [b["id"] for b in built]
    for b in built:
        if b["auto"] and ids.count(b["id"]) > 1:
            b["id"] = f"{b['id'][:_MAX_ID - 9]}-{_digest([b['variables'], b['config']])}"
    ids = [b["id"] for b in built]
    if len(set(ids)) != len(ids):
        dup = next(x for x in ids if ids.count(x) > 1)
        raise DataError(f"{where}: two cases are the same (id '{dup}'): remove one")
    return [Case(b["id"], b["variables"], b["config"], b["labels"]) for b in built]


def _label(v) -> str:
    """A short, filesystem-safe text for a value (hash for values that have none)."""
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return _sanitize(repr(v))
    if isinstance(v, str):
        return _sanitize(v) if v else "empty"
    if isinstance(v, list) and all(isinstance(x, (str, int, float, bool)) or x is None for x in v):
        return _sanitize("+".join(_label(x) for x in v)) if v else "none"
    return f"h{_digest(v)}"


def _sanitize(s: str) -> str:
    s = re.sub(r"[^A-Za-z0-9._+-]+", "-", s).strip("-.")
    s = s or "x"
    return s if len(s) <= _MAX_ID else f"{s[:_MAX_ID - 9]}-{_digest(s)}"


def _digest(obj) -> str:
    return hashlib.sha1(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:8]


def _placeholders(obj) -> set:
    if isinstance(obj, str):
        return {m.group(1) for m in _PLACEHOLDER.finditer(obj) if m.group(1)}
    if isinstance(obj, Mapping):
        return set().union(*(_placeholders(v) for v in obj.values())) if obj else set()
    if isinstance(obj, list):
        return set().union(*(_placeholders(v) for v in obj)) if obj else set()
    return set()


def _render(obj, labels, values, where):
    if isinstance(obj, str):
        whole = re.fullmatch(r"\{([A-Za-z_][A-Za-z0-9_.]*)\}", obj)
        if whole:
            _known(whole.group(1), labels, where)
            return copy.deepcopy(values[whole.group(1)])

        def sub(m):
            if m.group(0) in ("{{", "}}"):
                return m.group(0)[0]
            _known(m.group(1), labels, where)
            return labels[m.group(1)]
        return _PLACEHOLDER.sub(sub, obj)
    if isinstance(obj, Mapping):
        return {k: _render(v, labels, values, where) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_render(v, labels, values, where) for v in obj]
    return copy.deepcopy(obj)


def _known(name, labels, where):
    if name not in labels:
        raise DataError(f"{where}: placeholder {{{name}}} is not a variable of this case"
                        f"{nearest_hint(name, labels) if labels else ''}")


def _set_path(cfg, dotted, value, where):
    parts = dotted.split(".")
    node = cfg
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise DataError(f"{where}: '{'.'.join(parts[:i])}' is a list of {len(node)}: "
                                f"'{part}' is not an index in it")
            idx = int(part)
            if last:
                node[idx] = value
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        else:
            raise DataError(f"{where}: cannot set '{dotted}': '{'.'.join(parts[:i])}' is a "
                            f"{type(node).__name__}, not a mapping or a list")


# ============================================================================ running one case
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
            record.update(outcome="done", figures=_jsonable(figures or {}))
        except Exception as e:      # the case fails, the study goes on; Ctrl-C still stops it
            record.update(outcome="failed", error=_error(e))
        record["runner_s"] = time.perf_counter() - t1
        # CPU time of this process meanwhile: below runner_s when other processes share the cores
        record["runner_cpu_s"] = time.process_time() - c1
        record["wall_time_s"] = time.perf_counter() - t0
        record["finished"] = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
        _write_json(os.path.join(tmp, f"{record['outcome']}.json"), record)
        _install(tmp, os.path.join(task["cases_dir"], task["case"]))
        record["installed"] = True
    except OSError as e:        # the case folder cannot be written here (e.g. not a shared filesystem)
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        record.update(outcome="failed", installed=False, figures=None,
                      error=_error(e, f"cannot write the case folder in {task['cases_dir']} on "
                                      f"{socket.gethostname()} (workers need the study folder at the same "
                                      f"path, on a shared filesystem)"))
        record["wall_time_s"] = time.perf_counter() - t0
    return record


def _error(e: BaseException, context: str | None = None) -> dict:
    msg = str(e) if context is None else f"{context}: {e}"
    return {"type": type(e).__name__, "message": msg,
            "traceback": "".join(traceback.format_exception(type(e), e, e.__traceback__))}


def _install(tmp, final):
    """Put the finished folder ``tmp`` at ``final`` (rename is atomic; the old one goes aside first)."""
    trash = None
    if os.path.lexists(final):
        trash = os.path.join(os.path.dirname(final), f".trash-{os.path.basename(final)}-{uuid.uuid4().hex[:8]}")
        os.replace(final, trash)
    os.replace(tmp, final)
    if trash:
        shutil.rmtree(trash, ignore_errors=True)


def _write_json(path, obj):
    tmp = f"{path}.{uuid.uuid4().hex[:8]}.tmp"
    with open(tmp, "w") as f:
        json.dump(_jsonable(obj), f, indent=1)
    os.replace(tmp, path)


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):          # numpy scalars and arrays
        return _jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if obj is None or isinstance(obj, (str, int, float, bool)):
        return obj
    return str(obj)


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


# ============================================================================ running a study
@dataclass
class StudyRun:
    """What one :func:`run_study` call did.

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
    """

    rows: list
    ran: list
    skipped: list
    failed: list
    wall_time_s: float
    workers: int
    files: list = field(default_factory=list)

    @property
    def counts(self) -> dict:
        out = {"done": 0, "failed": 0, "pending": 0}
        for r in self.rows:
            out[r["outcome"]] = out.get(r["outcome"], 0) + 1
        return out


def run_study(study: Study, *, workers: int | None = None, scheduler: str | None = None, client=None,
              sequential: bool = False, retry_failed: bool = False, echo=print,
              on_case_done: Callable[[dict], None] | None = None) -> StudyRun:
    """Run the cases not done yet, then write the study table and figure.

    Parameters
    ----------
    study : Study
    workers : int, optional
        Worker processes of the local Dask cluster (default: the machine's
        cores), one thread each.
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
    >>> run.counts                                                                  # doctest: +SKIP
    {'done': 21, 'failed': 0, 'pending': 0}
    """
    if sequential and (workers or scheduler or client is not None):
        raise DataError("--sequential runs in this process: it takes no --workers, --scheduler or client")
    if sum(x is not None for x in (workers, scheduler, client)) > 1:
        raise DataError("give one of --workers (a local cluster), --scheduler (an existing one) or a client")
    if workers is not None and workers < 1:
        raise DataError(f"--workers must be at least 1, got {workers}")
    echo = echo or (lambda *a, **k: None)
    t0 = time.perf_counter()
    os.makedirs(study.cases_dir, exist_ok=True)
    with _study_lock(study.out):
        _clean_leftovers(study.cases_dir)
        todo, skipped = [], []
        for case in study.cases:
            rec = case_record(study, case)
            if rec is not None and (rec.get("outcome") == "done" or not retry_failed):
                skipped.append(case.id)
                if rec.get("config") != _jsonable(case.config) or rec.get("command") != study.command:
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
        ran, failed = [], []
        n_workers = 1
        progress = _Progress(len(study.cases), len(todo), len(study.cases) - len(todo), echo)

        def finished(rec):
            ran.append(rec["case"])
            if rec["outcome"] != "done":
                failed.append(rec["case"])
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
                    finished(_settle(execute_case(task), task))
            else:
                with _dask_client(workers, scheduler, client) as (cl, desc):
                    echo(header + f" on {desc}")
                    n_workers = _run_on_dask(cl, tasks, finished, progress)
        finally:
            rows = table_rows(study)
            files = write_table(study, rows)
        wall = time.perf_counter() - t0
        run = StudyRun(rows, ran, skipped, failed, wall, n_workers, files)
        c = run.counts
        echo(f"study finished in {_hms(wall)}: {c['done']} done, {c['failed']} failed, {c['pending']} pending; "
             f"wrote {', '.join(os.path.basename(f) for f in files)} in {study.out}")
        for cid in failed:
            echo(f"  failed: {cid} (see {os.path.join(study.cases_dir, cid, 'failed.json')})")
        return run


def _settle(rec, task):
    """A record from a worker that could not write the case folder is written here (failed.json)."""
    if rec.get("installed", True):
        return rec
    return _record_failure(task, rec["error"], rec)


def _record_failure(task, error, base=None):
    rec = {**(base or {}), "case": task["case"], "command": task["command"], "variables": task["variables"],
           "config": task["config"], "config_dir": task["config_dir"], "outcome": "failed", "error": error,
           "finished": datetime.datetime.now().astimezone().isoformat(timespec="seconds")}
    rec.pop("installed", None)
    rec.pop("figures", None)
    tmp = tempfile.mkdtemp(prefix=f".tmp-{task['case']}-", dir=task["cases_dir"])
    _write_json(os.path.join(tmp, "failed.json"), rec)
    _install(tmp, os.path.join(task["cases_dir"], task["case"]))
    return rec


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
            n = workers or os.cpu_count() or 1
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
                rec = _settle(f.result(), task)
            except Exception as e:      # the worker died (KilledWorker), was cancelled, or lost the task
                why = ("every worker that ran this case died (a crash in compiled code, or out of memory)"
                       if type(e).__name__ == "KilledWorker" else "the Dask task of this case failed")
                rec = _record_failure(task, _error(e, why))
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
        what = f"done in {rec.get('wall_time_s', 0.0):.1f} s" if rec["outcome"] == "done" else \
            f"FAILED ({rec['error']['type']}: {rec['error']['message'].splitlines()[0][:120]})"
        self.echo(f"[{self.done_before + n:{len(str(self.total))}d}/{self.total}] {rec['case']} {what} | "
                  f"this run: {self.ok} done, {running} running, {self.bad} failed, {left - running} queued "
                  f"| ~{_hms(eta)} left")


def _hms(s):
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


@contextmanager
def _study_lock(out):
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


def _clean_leftovers(cases_dir):
    """Temporary and set-aside folders of a killed run: never a result, always safe to delete."""
    for name in os.listdir(cases_dir):
        if name.startswith((".tmp-", ".trash-")):
            shutil.rmtree(os.path.join(cases_dir, name), ignore_errors=True)


# ============================================================================ the study table
def table_rows(study: Study) -> list:
    """One row per case, from the case folders: ``case``, ``outcome`` (done, failed, pending),
    the variables, the result figures, ``error``, ``wall_time_s`` [s] and ``worker``.

    A result figure named like a variable or a fixed column is kept as
    ``result.<name>`` unless it equals it.

    Example
    -------
    >>> [r["outcome"] for r in table_rows(load_study("configs/study_demo.yaml"))][:2]   # doctest: +SKIP
    ['done', 'done']
    """
    rows = []
    for case in study.cases:
        rec = case_record(study, case) or {"outcome": "pending"}
        row = {"case": case.id, "outcome": rec.get("outcome", "pending")}
        for k, v in case.variables.items():
            row[k] = v if _plain(v) else case.labels.get(k, _label(v))
        for k, v in (rec.get("figures") or {}).items():
            if k in row or k in ROW_TRAILING:
                if row.get(k) == v:
                    continue
                k = f"result.{k}"
            row[k] = v
        err = rec.get("error")
        row["error"] = f"{err['type']}: {err['message']}" if err else None
        row["wall_time_s"] = rec.get("wall_time_s")
        row["worker"] = rec.get("worker")
        rows.append(row)
    return rows


def _plain(v) -> bool:
    """A value that reads well in a table cell: a scalar, or a list of scalars."""
    scalar = (str, int, float, bool, type(None))
    return isinstance(v, scalar) or (isinstance(v, list) and all(isinstance(x, scalar) for x in v))


def write_table(study: Study, rows: list | None = None) -> list:
    """Write ``study.json``, ``study.csv`` and ``study.png`` in the study folder; returns their paths.

    ``study.csv`` flattens nested figures into ``a.b`` columns and lists of
    plain values into ``x+y``. The figure is left out (with a note in
    ``study.json``) when no done case has the plotted metric.

    Example
    -------
    >>> write_table(load_study("configs/study_demo.yaml"))          # doctest: +SKIP
    ['.../study.json', '.../study.csv', '.../study.png']
    """
    rows = table_rows(study) if rows is None else rows
    os.makedirs(study.out, exist_ok=True)
    metric = study.plot.get("metric") or DEFAULT_METRIC.get(study.command)
    group = study.plot.get("group") or (study.variables[0] if study.variables else None)
    png = os.path.join(study.out, "study.png")
    drawn = plot_study(rows, list(study.variables), metric, group, png,
                       f"{study.command} study: {os.path.basename(study.out)}",
                       labels=[c.labels for c in study.cases]) if metric else None
    counts = {"done": 0, "failed": 0, "pending": 0}
    for r in rows:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    doc = {"command": study.command, "source": study.source, "out": study.out, "variables": list(study.variables),
           "counts": counts, "plot": {"metric": metric, "group": group, "file": "study.png" if drawn else None},
           "rows": rows}
    paths = [os.path.join(study.out, "study.json"), os.path.join(study.out, "study.csv")]
    _write_json(paths[0], doc)
    flat = [_flatten(r) for r in rows]
    keys = list(dict.fromkeys(k for r in flat for k in r if k not in ROW_TRAILING))
    keys += [k for k in ROW_TRAILING if any(k in r for r in flat)]
    tmp = f"{paths[1]}.{uuid.uuid4().hex[:8]}.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in flat:
            w.writerow({k: r.get(k, "") for k in keys})
    os.replace(tmp, paths[1])
    if drawn:
        paths.append(drawn)
    elif os.path.exists(png):
        os.remove(png)      # a stale figure would contradict the table
    return paths


def _flatten(row, prefix=""):
    out = {}
    for k, v in row.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{key}."))
        elif isinstance(v, list):
            plain = all(isinstance(x, (str, int, float, bool)) for x in v)
            out[key] = "+".join(map(str, v)) if plain else json.dumps(v)
        elif v is None:
            out[key] = ""
        else:
            out[key] = v
    return out


def _lookup(row, dotted):
    node = row
    for part in dotted.split("."):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, Mapping) and f"result.{part}" in node and node is row:
            node = node[f"result.{part}"]
        else:
            return None
    return float(node) if isinstance(node, (int, float)) and not isinstance(node, bool) else None


def plot_study(rows: list, variables: list, metric: str, group: str | None, path: str, title: str = "",
               labels: list | None = None):
    """A bar per case of ``metric``, cases grouped by the variable ``group``, coloured by the next variable.

    ``labels`` (one mapping variable -> label per row, default: the row's
    values as text) names the groups, colours and ticks. Failed cases are
    marked with a red cross, cases not run yet are left empty. Returns
    ``path``, or None when no done case has the metric.

    Example
    -------
    >>> plot_study(rows, ["subject", "trial"], "rmse_training_norm", "subject",
    ...            "study.png")                                           # doctest: +SKIP
    'study.png'
    """
    values = [_lookup(r, metric) if r["outcome"] == "done" else None for r in rows]
    if not any(v is not None for v in values):
        return None
    from .plots import pyplot as _plt
    plt = _plt()
    others = [v for v in variables if v != group]
    colour_by = others[0] if others else None

    labels = labels or [{} for _ in rows]

    def lab(i, name):
        return labels[i][name] if name in labels[i] else (_label(rows[i][name]) if name in rows[i] else "-")

    idx = range(len(rows))
    groups = list(dict.fromkeys(lab(i, group) for i in idx)) if group else [""]
    colours = list(dict.fromkeys(lab(i, colour_by) for i in idx)) if colour_by else []
    cmap = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(max(6.0, 0.32 * len(rows) + 2.0), 4.2))
    x, ticks, ticklabels = 0.0, [], []
    for g in groups:
        members = [i for i in idx if not group or lab(i, group) == g]
        start = x
        for i in members:
            r, v = rows[i], values[i]
            c = cmap(colours.index(lab(i, colour_by)) % 10) if colour_by else cmap(0)
            if v is not None:
                ax.bar(x, v, color=c, width=0.8)
            elif r["outcome"] == "failed":
                ax.plot([x], [0.0], marker="x", color="red", markersize=9, mew=2)
            ticks.append(x)
            ticklabels.append("_".join(lab(i, o) for o in others) if others else r["case"])
            x += 1.0
        if group:
            ax.text((start + x - 1.0) / 2, 1.01, g, transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                    fontsize=9)
            ax.axvline(x, color="0.8", lw=0.8, ls=":")
        x += 1.0
    ax.set_xticks(ticks)
    ax.set_xticklabels(ticklabels, rotation=60 if len(rows) > 8 else 0, ha="right" if len(rows) > 8 else "center",
                       fontsize=8)
    unit = METRIC_UNITS.get(metric.split(".")[-1])
    ax.set_ylabel(f"{metric} [{unit}]" if unit else metric)
    if colour_by and len(colours) <= 12:
        from matplotlib.patches import Patch
        handles = [Patch(color=cmap(i % 10), label=c) for i, c in enumerate(colours)]
        if any(r["outcome"] == "failed" for r in rows):
            handles.append(plt.Line2D([], [], marker="x", color="red", ls="", label="failed"))
        ax.legend(handles=handles, title=colour_by, fontsize=8, title_fontsize=8, loc="upper left",
                  bbox_to_anchor=(1.0, 1.0))
    ax.set_title(title + (f" (grouped by {group})" if group else ""), pad=18 if group else 6, fontsize=10)
    ax.set_xlim(-1.0, x - 1.0)
    fig.tight_layout()
    tmp = f"{path}.{uuid.uuid4().hex[:8]}.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path

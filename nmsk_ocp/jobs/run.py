"""One entry point per command, all of one shape: ``load_job_config(job, path)`` reads and checks a
command's YAML, ``run_job(job, config)`` runs it and returns its result object. Both go through
the one command table, :data:`nmsk_ocp.jobs.commands.COMMANDS`, which also says what each returns.

=====================  ===============================================  ===================================
job                    config (YAML)                                    result
=====================  ===============================================  ===================================
``synth``              subjects, truth effects, trials, noise, out      the ``SynthResult``
``import``             c3d, kinematics, mvc, map, deck, sync, out       the ``ImportResult``
``calibrate``          subject, model, trials, validation, calibrate    the ``CalibrationResult``
``diagnose``           subject, model, calibration, validation          the ``DiagnosisResult``
``ocp``                model, deck, horizon, goals, bounds, strategies  the ``StrategyRun``
``identify-strategy``  trial, model, horizon, candidate goals, kkt      the ``Identification``
``codegen``            model, functions, jacobians, directory, prefix   the ``CExport`` of :func:`export_c`
``study``              base config, sweep or cases, workers             the ``StudyRun``
=====================  ===============================================  ===================================

Before a job runs, :func:`run_job` writes its resolved config (every default filled, every path
absolute) beside its results (``config.yaml``; ``<trial>.import.yaml`` for ``import``, whose
result is one file); that file is a config of the same job.

Every result but the ``CExport`` follows the one result protocol of :mod:`nmsk_ocp.base.result`:
``success``, ``status``, ``summary`` (its figures by name; called, their text), ``table(name)``
(one of ``tables``) and ``save(folder)`` / ``type(result).load(folder)``.

These are what the ``nmsk`` commands call; use them to script a job from Python.

Example
-------
>>> from nmsk_ocp.jobs import load_job_config, run_job
>>> cfg = load_job_config("calibrate", "configs/calibrate_demo.yaml")      # doctest: +SKIP
>>> result = run_job("calibrate", cfg, progress=False)                     # doctest: +SKIP
>>> result.success, result.summary["rmse"], result.table("parameters")     # doctest: +SKIP
"""

from __future__ import annotations

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config import nearest_hint

from .commands import COMMANDS, function, load_config, write_resolved_config

#: The commands :func:`run_job` runs (those of the table with a runner), in ``nmsk --help`` order.
JOBS = tuple(c.name for c in COMMANDS.values() if c.runner)

#: command -> ``(module, function)`` of its config checker (the table's ``config_loader``).
COMMAND_CHECKERS = {c.name: tuple(c.config_loader.split(":")) for c in COMMANDS.values() if c.config_loader}


def _check(job):
    if job not in JOBS:
        raise DataError(f"unknown job '{job}'{nearest_hint(job, JOBS)}")


def load_job_config(job: str, path):
    """Read and check the YAML config of ``job`` (see the module table); paths inside it are
    relative to the file's folder. Errors are :class:`DataError` naming the file and key.

    Example
    -------
    >>> load_job_config("calibrate", "configs/calibrate_demo.yaml")["target"]      # doctest: +SKIP
    'auto'
    """
    _check(job)
    return load_config(job, path)


def check_config(command: str, path):
    """Read and check the YAML config of an ``nmsk`` command through its loader in the command
    table. Imports no CasADi, SciPy or matplotlib. Returns the checked config.

    Example
    -------
    >>> check_config("import", "configs/import_demo.yaml")                  # doctest: +SKIP
    """
    return load_config(command, path)


def run_job(job: str, config, progress: bool = True, **options):
    """Run ``job`` on a config from :func:`load_job_config`; returns the job's result (module table).

    The resolved config is written beside the results first. ``progress`` prints progress lines
    (iterations, cases) on the terminal; ``options`` are the job's runner's own (``nmsk ocp``:
    ``out_dir``, ``plots``, ``only``, ``workers``; ``nmsk identify-strategy``: ``out_dir``,
    ``plots``; ``nmsk study``: those of :func:`nmsk_ocp.study.run_study`).
    """
    _check(job)
    write_resolved_config(job, config, **options)
    return function(COMMANDS[job].runner)(config, progress=progress, **options)

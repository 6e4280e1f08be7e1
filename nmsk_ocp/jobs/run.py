"""One entry point per job, all of one shape: ``load_job_config(job, path)`` reads and checks a
job's YAML, ``run_job(job, config)`` runs it and returns its result object.

=============  ===============================================  =========================================
job            config (YAML)                                    result
=============  ===============================================  =========================================
``synth``      subjects, truth effects, trials, noise, out      the ``synth_summary.json`` dict
``calibrate``  subject, model, trials, validation, calibrate    ``(CalibrationResult, summary dict)``
``diagnose``   subject, model, calibration, validation          the ``diagnosis.json`` dict
``ocp``        model, deck, horizon, goals, bounds, strategies  ``{strategy: Result}``
``codegen``    model, functions, jacobians, directory, prefix   the ``CExport`` of :func:`export_c`
``study``      base config, sweep or cases, workers             the ``StudyRun``
=============  ===============================================  =========================================

These are what the ``nmsk`` commands call; use them to script a job from Python.

Example
-------
>>> from nmsk_ocp.jobs import load_job_config, run_job
>>> cfg = load_job_config("calibrate", "configs/calibrate_demo.yaml")      # doctest: +SKIP
>>> result, summary = run_job("calibrate", cfg, progress=False)            # doctest: +SKIP
>>> summary["rmse"]                                                        # doctest: +SKIP
"""

from __future__ import annotations

import os

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config import nearest_hint

JOBS = ("synth", "calibrate", "diagnose", "ocp", "codegen", "study")


def _check(job):
    if job not in JOBS:
        raise DataError(f"unknown job '{job}'{nearest_hint(job, JOBS)}")


def load_job_config(job: str, path):
    """Read and check the YAML config of ``job`` (see the module table); paths inside it are
    relative to the file's folder. Errors are :class:`DataError` naming the file and key."""
    _check(job)
    path = os.fspath(path)
    if job == "synth":
        from nmsk_ocp.config import read_yaml
        from nmsk_ocp.synth.config import check_synth_config
        cfg = read_yaml(path, "synth config")
        check_synth_config(cfg, path)
        return {"config": cfg, "folder": os.path.dirname(os.path.abspath(path))}
    # the checking modules only: none of them imports CasADi, SciPy or matplotlib
    if job == "calibrate":
        from nmsk_ocp.estimation.calibration_job import load_config
    elif job == "diagnose":
        from nmsk_ocp.diagnosis.config import load_config
    elif job == "ocp":
        from nmsk_ocp.ocp.config import load_config
    elif job == "codegen":
        from nmsk_ocp.codegen.config import load_codegen_config as load_config
    else:
        from nmsk_ocp.study.config import load_study as load_config
    return load_config(path)


#: The commands whose configs are not jobs of :func:`load_job_config`: their own checkers.
COMMAND_CHECKERS = {"import": ("nmsk_ocp.recording.config", "load_import_config"),
                    "identify-strategy": ("nmsk_ocp.ocp.inverse.config", "load_identify_config")}


def check_config(command: str, path):
    """Read and check the YAML config of an ``nmsk`` command: a job's (:func:`load_job_config`), or
    ``import``'s and ``identify-strategy``'s with their own checkers. Imports no CasADi, SciPy or
    matplotlib. Returns the checked config.

    Example
    -------
    >>> check_config("import", "configs/import_demo.yaml")                  # doctest: +SKIP
    """
    if command in COMMAND_CHECKERS:
        import importlib
        module, function = COMMAND_CHECKERS[command]
        return getattr(importlib.import_module(module), function)(os.fspath(path))
    return load_job_config(command, path)


def run_job(job: str, config, progress: bool = True):
    """Run ``job`` on a config from :func:`load_job_config`; returns the job's result (module table).

    ``progress`` prints progress lines (iterations, cases) on the terminal.
    """
    _check(job)
    if job == "synth":
        from nmsk_ocp.synth.generator import synthesize
        return synthesize(config["config"], config["folder"])
    if job == "calibrate":
        from nmsk_ocp.estimation.calibration_job import run_calibration
        return run_calibration(config, progress=progress)
    if job == "diagnose":
        from nmsk_ocp.diagnosis.ranking import run_diagnosis
        return run_diagnosis(config, progress=print if progress else None)
    if job == "ocp":
        from nmsk_ocp.ocp import run_config
        return run_config(config)
    if job == "codegen":
        from nmsk_ocp.codegen import export_c
        return export_c(config.build_model(), config.functions, config.directory, config.prefix,
                        jacobians=config.jacobians)
    from nmsk_ocp.study import run_study
    return run_study(config)

"""Case runners: how one case of each study command runs (``calibrate``, ``diagnose``, ``ocp``).

A runner is ``runner(case_config, out_dir, config_dir) -> dict``: it writes the
command's outputs into ``out_dir`` and returns the case's result figures (the
study table's columns). :func:`register_runner` adds a command.

Example
-------
>>> RUNNERS["calibrate"] is run_calibrate_case, DEFAULT_METRIC["calibrate"]
(True, 'rmse_training_norm')
"""

from __future__ import annotations

import importlib
import inspect
import math
import os
import socket
from collections.abc import Callable

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.jsonio import write_json


def run_calibrate_case(case_config: dict, out_dir: str, config_dir: str = ".") -> dict:
    """Run one calibration (:func:`nmsk_ocp.estimation.calibration_job.run_calibration`) into ``out_dir``.

    Parameters
    ----------
    case_config : dict
        A calibration config (see :mod:`nmsk_ocp.estimation.calibration_job`); its ``out``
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
    from nmsk_ocp.estimation.calibration_job import normalize_config, run_calibration
    cfg = dict(case_config)
    cfg["out"] = os.path.abspath(out_dir)
    cfg = normalize_config(cfg, config_dir, "study case (calibrate)")
    s = dict(run_calibration(cfg, progress=False, show_summary=False).summary)
    # summary.json names the calibrated model by its path in the temporary folder, which is
    # renamed when the case is installed: name it relative to the case folder instead
    s["model"] = os.path.basename(s["model"])
    write_json(os.path.join(out_dir, "summary.json"), s)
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
    mod = command_module("diagnose", "nmsk_ocp.diagnosis")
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

    ``case_config`` is the YAML form of :mod:`nmsk_ocp.ocp.build`; its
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
    command_module("ocp", "nmsk_ocp.ocp")
    from nmsk_ocp.ocp.build import config_from_dict

    from ..ocp.strategies import comparison, run_config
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


def command_module(command: str, module: str):
    """Import the module a command runs in; a DataError naming the host when this installation lacks it.

    A real missing dependency inside the module is raised as is.

    Example
    -------
    >>> command_module("ocp", "nmsk_ocp.ocp").__name__
    'nmsk_ocp.ocp'
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name is None or not module.startswith(e.name):
            raise       # a real missing dependency inside the module
        raise DataError(f"the '{command}' command is not available here: module {module} is not in this "
                        f"installation of nmsk_ocp on {socket.gethostname()}; install a version that has it "
                        f"(on every worker)") from None

"""The one table of ``nmsk`` commands: each command's CLI module, config loader, runner, result and
resolved config.

The ``nmsk`` parser registers its subcommands from :data:`COMMANDS` (in this order, the order of
``nmsk --help``); :func:`nmsk_ocp.jobs.run.run_job` runs a command's checked config through its
``runner`` and :func:`nmsk_ocp.jobs.run.check_config` checks a file through its ``config_loader``.
Functions are named ``"module:function"`` and imported only when called, so reading the table
imports nothing heavy.

A command with a ``resolver`` writes its resolved config (every default filled, every path
absolute) beside its results, as ``resolved_name`` (:func:`write_resolved_config`); that file is
a config of the same command and loads to the same resolved config.

Example
-------
>>> COMMANDS["calibrate"].config_loader
'nmsk_ocp.estimation.config:load_config'
>>> [c.name for c in COMMANDS.values()][:3]
['check', 'simulate', 'synth']
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass

from nmsk_ocp.base.errors import DataError


@dataclass(frozen=True)
class Command:
    """One ``nmsk`` command.

    Attributes
    ----------
    name : str
        The subcommand, as typed (``identify-strategy``).
    cli_module : str
        The module of :mod:`nmsk_ocp.cli` whose ``register(subparsers)`` adds it.
    config_loader : str or None
        ``"module:function"``: path of a YAML config -> the checked config (errors name the file
        and the key); None for a command without a config file.
    runner : str or None
        ``"module:function"``: ``(config, progress=True, **options)`` -> the result.
    result : str
        What the runner returns (or what the command writes, without a runner).
    has_config_file : bool
        The command reads a CONFIG.yaml.
    resolver : str or None
        ``"module:function"``: ``(config, **options)`` -> ``(folder, mapping)``, the results'
        folder and the resolved config in its YAML form; None: no resolved config is written.
    resolved_name : str
        File name of the resolved config in that folder (``{stem}`` the base name of the
        results' file, for a command whose result is one file).
    """

    name: str
    cli_module: str
    config_loader: str | None
    runner: str | None
    result: str
    has_config_file: bool
    resolver: str | None = None
    resolved_name: str = "config.yaml"


_CMDS = (
    Command("check", "check", None, None, "the operating-range table of each parameter set (printed)", False),
    Command("simulate", "simulate", None, None, "simulation.csv and simulation.png", False),
    Command("synth", "synth", "nmsk_ocp.synth.config:load_synth_config", "nmsk_ocp.jobs.runners:run_synth",
            "the SynthResult (synth_summary.json)", True, "nmsk_ocp.synth.config:resolved_config"),
    Command("import", "import_recording", "nmsk_ocp.recording.config:load_import_config",
            "nmsk_ocp.jobs.runners:run_import", "the ImportResult (trial, report, subject template)", True,
            "nmsk_ocp.recording.config:resolved_config", "{stem}.import.yaml"),
    Command("calibrate", "calibrate", "nmsk_ocp.estimation.config:load_config",
            "nmsk_ocp.estimation.calibration_job:run_calibration", "the CalibrationResult (summary.json)", True,
            "nmsk_ocp.estimation.config:resolved_config"),
    Command("diagnose", "diagnose", "nmsk_ocp.diagnosis.config:load_config", "nmsk_ocp.jobs.runners:run_diagnose",
            "the DiagnosisResult (diagnosis.json)", True, "nmsk_ocp.diagnosis.config:resolved_config"),
    Command("ocp", "ocp", "nmsk_ocp.ocp.config:load_config", "nmsk_ocp.jobs.runners:run_ocp",
            "the StrategyRun ({strategy: Result})", True, "nmsk_ocp.jobs.resolved:ocp_config"),
    Command("identify-strategy", "identify_strategy", "nmsk_ocp.ocp.inverse.config:load_identify_config",
            "nmsk_ocp.jobs.runners:run_identify", "the Identification (strategy.json)", True,
            "nmsk_ocp.jobs.resolved:identify_config"),
    Command("codegen", "codegen", "nmsk_ocp.codegen.config:load_codegen_config", "nmsk_ocp.jobs.runners:run_codegen",
            "the CExport of export_c", True, "nmsk_ocp.jobs.resolved:codegen_config"),
    Command("study", "study", "nmsk_ocp.study.config:load_study", "nmsk_ocp.jobs.runners:run_study",
            "the StudyRun (study.csv, study.json; each case's folder holds its config)", True),
    Command("animate", "animate", None, None, "a GIF, MP4 or PNG", False),
    Command("export-opensim", "export_opensim", None, None, "subject.osim, export.json (and motion.mot)", False),
)

#: name -> :class:`Command`, in the order ``nmsk --help`` lists them.
COMMANDS = {c.name: c for c in _CMDS}


def command(name: str) -> Command:
    """The :class:`Command` called ``name``; an unknown name is a :class:`DataError` naming the nearest.

    Example
    -------
    >>> command("identify-strategy").cli_module
    'identify_strategy'
    """
    if name not in COMMANDS:
        from nmsk_ocp.config.keys import nearest_hint
        raise DataError(f"unknown command '{name}'{nearest_hint(name, COMMANDS)}")
    return COMMANDS[name]


def function(ref: str):
    """The function a ``"module:function"`` reference names (its module imported now).

    Example
    -------
    >>> function("nmsk_ocp.config.keys:nearest_hint")("hieght", ["height"])
    "; did you mean 'height'?"
    """
    module, name = ref.split(":")
    return getattr(importlib.import_module(module), name)


def load_config(name: str, path):
    """Read and check the YAML config of command ``name`` through its ``config_loader``.

    Example
    -------
    >>> load_config("calibrate", "configs/calibrate_demo.yaml")["target"]      # doctest: +SKIP
    'auto'
    """
    cmd = command(name)
    if cmd.config_loader is None:
        raise DataError(f"nmsk {name} reads no config file (commands with one: "
                        f"{', '.join(c.name for c in COMMANDS.values() if c.has_config_file)})")
    return function(cmd.config_loader)(os.fspath(path))


def write_resolved_config(name: str, config, **options) -> str | None:
    """Write the resolved config of command ``name`` beside its results; returns the file's path
    (None for a command without a resolver). ``options`` are the runner's (``out_dir`` ...).

    Example
    -------
    >>> cfg = load_config("calibrate", "configs/calibrate_demo.yaml")          # doctest: +SKIP
    >>> write_resolved_config("calibrate", cfg)                                # doctest: +SKIP
    '.../results/calibrate_S1/config.yaml'
    """
    import yaml
    cmd = command(name)
    if cmd.resolver is None:
        return None
    target, mapping = function(cmd.resolver)(config, **options)
    stem = os.path.basename(target).split(".")[0]
    folder = os.path.dirname(target) if cmd.resolved_name.startswith("{stem}") else target
    path = os.path.join(folder, cmd.resolved_name.format(stem=stem))
    try:
        text = yaml.safe_dump(mapping, sort_keys=False, default_flow_style=None, width=110)
    except yaml.YAMLError as e:      # a value given from Python (an Effect class ...) has no YAML form
        import warnings
        warnings.warn(f"nmsk {name}: the resolved config is not written ({e})", stacklevel=2)
        return None
    os.makedirs(folder or ".", exist_ok=True)
    with open(path, "w") as f:
        f.write(f"# nmsk {name}: the resolved config of these results (every default filled, every path "
                f"absolute);\n# nmsk {name} {os.path.basename(path)} runs it again\n" + text)
    return path

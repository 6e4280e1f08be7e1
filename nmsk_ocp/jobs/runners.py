"""The runners of :data:`nmsk_ocp.jobs.commands.COMMANDS` whose package function has another shape:
each takes ``(config, progress=True, **options)`` and returns what that function returns.

``progress`` prints progress lines on the terminal; ``options`` are the command's own (``out_dir``,
``plots``, ``only``, ``workers`` ...), passed through.

Example
-------
>>> from nmsk_ocp.jobs.commands import load_config
>>> run_codegen(load_config("codegen", "configs/codegen_S1.yaml")).directory    # doctest: +SKIP
'build/c/nmsk_S1'
"""

from __future__ import annotations


def _echo(progress):
    return print if progress else (lambda *a, **k: None)


def run_synth(config, progress: bool = True):
    """Generate the data set of a :class:`~nmsk_ocp.synth.config.SynthConfig`; returns the SynthResult."""
    from nmsk_ocp.synth.generator import synthesize
    return synthesize(config.to_yaml(), config.folder, progress=_echo(progress))


def run_import(config, progress: bool = True):
    """Import a lab recording, or OpenSim's outputs (``opensim_ik``), as an
    :class:`~nmsk_ocp.recording.config.ImportConfig` says; returns the ImportResult."""
    from nmsk_ocp.recording import import_opensim, import_recording
    run = import_opensim if config.get("opensim_ik") else import_recording
    return run(config, progress=print if progress else None)


def run_diagnose(config, progress: bool = True):
    """Run a checked diagnosis config; returns the DiagnosisResult."""
    from nmsk_ocp.diagnosis.ranking import run_diagnosis
    return run_diagnosis(config, progress=print if progress else None)


def run_ocp(config, progress: bool = True, out_dir=None, plots=None, only=None, workers=None):
    """Solve an :class:`~nmsk_ocp.ocp.config.OCPConfig` (each strategy); returns the StrategyRun
    (``{strategy: Result}`` with their comparison)."""
    from nmsk_ocp.ocp import run_config
    return run_config(config, out_dir=out_dir, plots=plots, echo=print if progress else None, only=only,
                      workers=workers)


def run_identify(config, progress: bool = True, out_dir=None, plots=None):
    """Identify the goal weights of an identification config; returns the Identification."""
    from nmsk_ocp.ocp.inverse.identify import identify_strategy
    return identify_strategy(config, out_dir=out_dir, plots=plots, progress=print if progress else None)


def run_codegen(config, progress: bool = True):
    """Export a :class:`~nmsk_ocp.codegen.config.CodegenConfig`'s functions as C; returns the CExport."""
    from nmsk_ocp.codegen import export_c
    return export_c(config.build_model(), config.functions, config.directory, config.prefix,
                    jacobians=config.jacobians)


def run_study(config, progress: bool = True, **options):
    """Run a study's cases not done yet; returns the StudyRun (``options``: those of
    :func:`nmsk_ocp.study.run_study`)."""
    from nmsk_ocp.study import run_study as run
    return run(config, echo=_echo(progress), **options)

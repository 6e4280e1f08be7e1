"""nmsk_ocp: neuromusculoskeletal modelling and optimal control of balance on moving platforms.

The physics (activation, contraction, geometry, energetics, skeleton) is
written once as CasADi expressions; everything else is derived from it.

The public names below are imported on first use, so ``import nmsk_ocp`` (and
``nmsk --help``, and checking a config) does not pay for CasADi and SciPy
until a model is built.

>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> "inverse_dynamics" in model.function_names
True

Each job has one entry point taking a loaded config (see :mod:`nmsk_ocp.jobs`):

>>> cfg = nm.load_job_config("calibrate", "configs/calibrate_demo.yaml")     # doctest: +SKIP
>>> result = nm.run_job("calibrate", cfg)                                    # doctest: +SKIP
"""

from __future__ import annotations

import importlib

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES, SEGMENTS
from nmsk_ocp.base.version import __version__

#: public name -> the module that defines it
_PUBLIC = {
    # data
    "Subject": "model.subject", "load_subject": "model.subject", "save_subject": "model.subject",
    "Trial": "trials.trial", "load_trial": "trials.trial", "save_trial": "trials.trial",
    "DeckMotion": "deck.motion",
    # model
    "ModelParameters": "model.parameters", "load_parameters": "model.parameters",
    "Effect": "model.effects", "available_effects": "model.effects", "register_effect": "model.effects",
    "Model": "model.assembly", "build_model": "model.assembly", "simulate": "model.forward_simulation",
    "ModelConfig": "model.config", "model_config": "model.config", "read_yaml": "config",
    # calibration and diagnosis
    "Calibration": "estimation.calibration", "CalibrationResult": "estimation.calibration",
    "calibrate": "estimation.calibration", "diagnose": "diagnosis.ranking",
    # optimal control
    "OptimalControlProblem": "ocp", "goals": "ocp", "DirectCollocation": "ocp", "solve": "ocp", "Result": "ocp",
    # generated C code
    "export_c": "codegen",
    # batch studies
    "Study": "study", "load_study": "study", "run_study": "study",
    # one entry point per job
    "load_job_config": "jobs.run", "run_job": "jobs.run", "JOBS": "jobs.run",
}

__all__ = ["DataError", "SolverError", "DECK", "JOINTS", "MUSCLES", "SEGMENTS", *_PUBLIC, "__version__"]


def __getattr__(name):
    if name in _PUBLIC:
        value = getattr(importlib.import_module(f".{_PUBLIC[name]}", __name__), name)
        globals()[name] = value          # later look-ups skip this function
        return value
    raise AttributeError(f"module 'nmsk_ocp' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_PUBLIC))

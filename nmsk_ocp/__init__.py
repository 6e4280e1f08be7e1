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

from .errors import DataError, SolverError
from .names import DECK, JOINTS, MUSCLES, SEGMENTS

__version__ = "0.1.0"

#: public name -> the module that defines it
_PUBLIC = {
    # data
    "Subject": "subject", "load_subject": "subject", "save_subject": "subject",
    "Trial": "trial", "load_trial": "trial", "save_trial": "trial",
    "DeckMotion": "deck",
    # model
    "ModelParameters": "parameters", "load_parameters": "parameters",
    "Effect": "effects", "available_effects": "effects", "register_effect": "effects",
    "Model": "model", "build_model": "model", "simulate": "simulate",
    "ModelConfig": "config", "model_config": "config", "read_yaml": "config",
    # calibration and diagnosis
    "Calibration": "calibration", "CalibrationResult": "calibration", "calibrate": "calibration",
    "diagnose": "diagnosis",
    # optimal control
    "OptimalControlProblem": "ocp", "goals": "ocp", "DirectCollocation": "ocp", "solve": "ocp", "Result": "ocp",
    # generated C code
    "export_c": "codegen",
    # batch studies
    "Study": "study", "load_study": "study", "run_study": "study",
    # one entry point per job
    "load_job_config": "jobs", "run_job": "jobs", "JOBS": "jobs",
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

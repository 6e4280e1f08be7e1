"""nmsk_ocp: neuromusculoskeletal modelling and optimal control of balance on moving platforms.

The physics (activation, contraction, geometry, energetics, skeleton) is
written once as CasADi expressions; everything else is derived from it.

>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> "inverse_dynamics" in model.function_names
True
"""

from .errors import DataError, SolverError
from .names import DECK, JOINTS, MUSCLES, SEGMENTS
from .parameters import ModelParameters, load_parameters
from .effects import Effect, available_effects, register_effect
from .model import Model, build_model
from .subject import Subject, load_subject, save_subject
from .trial import Trial, load_trial, save_trial
from .deck import DeckMotion
from .simulate import simulate
from .calibration import Calibration, CalibrationResult, calibrate

__version__ = "0.1.0"

__all__ = ["DataError", "SolverError", "DECK", "JOINTS", "MUSCLES", "SEGMENTS", "ModelParameters",
           "load_parameters", "Effect", "available_effects", "register_effect", "Model", "build_model",
           "Subject", "load_subject", "save_subject", "Trial", "load_trial", "save_trial", "DeckMotion",
           "simulate", "Calibration", "CalibrationResult", "calibrate", "__version__"]

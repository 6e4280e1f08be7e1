"""nmsk_ocp: neuromusculoskeletal modelling and optimal control of balance on moving platforms.

The physics (activation, contraction, geometry, energetics, skeleton) is
written once as CasADi expressions; everything else is derived from it.
"""

from .errors import DataError, SolverError
from .names import DECK, JOINTS, MUSCLES, SEGMENTS
from .parameters import ModelParameters, load_parameters
from .effects import Effect, available_effects, register_effect
from .model import Model, build_model

__version__ = "0.1.0"

__all__ = ["DataError", "SolverError", "DECK", "JOINTS", "MUSCLES", "SEGMENTS", "ModelParameters",
           "load_parameters", "Effect", "available_effects", "register_effect", "Model", "build_model",
           "__version__"]

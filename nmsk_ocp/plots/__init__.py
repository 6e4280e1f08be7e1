"""Figures: the only package that draws. matplotlib is imported lazily, with a file
backend, by :func:`nmsk_ocp.plots.backend.pyplot`.

Each module draws one kind of result: ``simulation``, ``calibration``, ``diagnosis``
(and the optimal-control, study and animation modules beside them).
"""

from .backend import pyplot
from .calibration import energetics, muscle_states, torque_comparison
from .diagnosis import before_after, ranking, residual_spectrum, residual_state, residual_time
from .simulation import deck_axes, simulation

__all__ = ["pyplot", "simulation", "deck_axes", "torque_comparison", "muscle_states", "energetics",
           "residual_time", "residual_spectrum", "residual_state", "ranking", "before_after"]

"""Optimal control: direct collocation of the neuromusculoskeletal model on a moving deck.

Describe a problem (:class:`OptimalControlProblem`: model, deck motion,
horizon, goals, bounds by name), choose a transcription
(:class:`DirectCollocation`: trapezoidal, Hermite-Simpson or Radau), solve it
(:func:`solve`: Ipopt, exact Hessian, MUMPS) and get a :class:`Result`
(trajectories by name, solver report, re-simulation error, CSV/.sto/JSON,
figures). The same from YAML: ``nmsk ocp CONFIG.yaml`` (:mod:`.config`).

Example: hold the semi-squat for a second with the least squared excitation
---------------------------------------------------------------------------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> from nmsk_ocp import ocp
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> problem = ocp.OptimalControlProblem(model, duration=1.0, goals=[ocp.goals.Effort(exponent=2)],
...                                     transcription=ocp.DirectCollocation("hermite-simpson", 20))
>>> problem.initial_posture(np.radians([20.0, -40.0, 30.0]))
>>> problem.final_posture(np.radians([20.0, -40.0, 30.0]))
>>> result = ocp.solve(problem)                                  # doctest: +SKIP
>>> result.status, result.summary["dynamics_error"]["interval"]  # doctest: +SKIP
"""

from __future__ import annotations

from . import chain, goals
from .config import OCPConfig, build_problem, load_config, make_goal
from .goals import Goal, Sample
from .identify import identify_strategy
from .problem import OptimalControlProblem, variable_names
from .result import Result
from .solve import IpoptOptions, deck_expression, dynamics_error, initial_guess, solve
from .strategies import run_config
from .transcription import DirectCollocation, Transcript

__all__ = ["chain", "goals", "Goal", "Sample", "OptimalControlProblem", "DirectCollocation", "Transcript",
           "IpoptOptions", "solve", "initial_guess", "dynamics_error", "deck_expression", "Result", "OCPConfig",
           "load_config", "build_problem", "make_goal", "run_config", "variable_names", "identify_strategy"]

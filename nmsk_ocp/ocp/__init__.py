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

from nmsk_ocp.base.lazy import lazy_exports

# Each public name is imported on first use, so that checking an ``nmsk ocp`` config
# (:mod:`.config`) imports no CasADi.
_MODULE_NAMES = {
    "build": ("OCPConfig", "build_problem", "load_config", "make_goal"),
    "goals": ("Goal", "Sample"),
    "problem": ("OptimalControlProblem", "variable_names"),
    "result": ("Result",),
    "solver": ("IpoptOptions", "deck_expression", "dynamics_error", "initial_guess", "solve"),
    "strategies": ("run_config",),
    "transcription": ("DirectCollocation", "Transcript"),
    "inverse": ("identify_strategy",),
}
_SUBMODULES = ("build", "chain", "config", "effort_goals", "goal_base", "goals", "problem", "result", "sample",
               "solver", "strategies", "tracking_goals", "transcription", "variables", "inverse")
#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {**{m: m for m in _SUBMODULES}, **{n: m for m, names in _MODULE_NAMES.items() for n in names}}

__all__ = ["chain", "goals", "Goal", "Sample", "OptimalControlProblem", "DirectCollocation", "Transcript",
           "IpoptOptions", "solve", "initial_guess", "dynamics_error", "deck_expression", "Result", "OCPConfig",
           "load_config", "build_problem", "make_goal", "run_config", "variable_names", "identify_strategy"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

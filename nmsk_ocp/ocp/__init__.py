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

from . import goals
from .config import OCPConfig, build_problem, load_config, make_goal
from .goals import Goal, Sample
from .problem import OptimalControlProblem, variable_names
from .result import Result
from .solve import IpoptOptions, deck_expression, dynamics_error, initial_guess, solve
from .strategies import run_config
from .transcription import DirectCollocation, Transcript

__all__ = ["goals", "Goal", "Sample", "OptimalControlProblem", "DirectCollocation", "Transcript", "IpoptOptions",
           "solve", "initial_guess", "dynamics_error", "deck_expression", "Result", "OCPConfig", "load_config",
           "build_problem", "make_goal", "run_config", "variable_names", "add_cli"]


def _cmd_ocp(args) -> int:
    """``nmsk ocp CONFIG.yaml``: solve the config's problem or strategies; exit code 0 when all converged."""
    import dataclasses
    cfg = load_config(args.config)
    if args.print_level is not None or args.max_iter is not None:
        changes = {}
        if args.print_level is not None:
            changes["print_level"] = args.print_level
        if args.max_iter is not None:
            changes["max_iter"] = args.max_iter
        cfg = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, **changes))
    only = [s.strip() for s in args.strategy.split(",")] if args.strategy else None
    run_config(cfg, out_dir=args.out, plots=not args.no_plots, only=only)
    return 0


def add_cli(subparsers):
    """Register ``nmsk ocp CONFIG.yaml`` on the ``nmsk`` command's subparsers.

    Bad input raises :class:`~nmsk_ocp.errors.DataError`; a solve that does
    not converge raises :class:`~nmsk_ocp.errors.SolverError` after the
    results are written (``nmsk`` turns both into exit code 2).

    Example
    -------
    >>> import argparse
    >>> ap = argparse.ArgumentParser(prog="nmsk")
    >>> parser = add_cli(ap.add_subparsers(dest="command"))
    >>> ap.parse_args(["ocp", "configs/ocp_hold_posture.yaml"]).config
    'configs/ocp_hold_posture.yaml'
    """
    p = subparsers.add_parser("ocp", help="optimal control by direct collocation (a YAML study config)",
                              description="Solve the optimal-control problem (or each strategy) of a YAML "
                                          "config; write trajectories (CSV, .sto), summary.json and figures.")
    p.add_argument("config", help="study YAML (see nmsk_ocp.ocp.config)")
    p.add_argument("--out", default=None, help="output folder (default: the config's output.directory)")
    p.add_argument("--strategy", default=None, help="comma-separated strategies to run (default: all)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--print-level", type=int, default=None, help="Ipopt print level (0-12)")
    p.add_argument("--max-iter", type=int, default=None, help="Ipopt iteration limit")
    p.set_defaults(func=_cmd_ocp)
    return p

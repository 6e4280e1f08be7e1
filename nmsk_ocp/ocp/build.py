"""The YAML form of an optimal-control study (what ``nmsk ocp CONFIG.yaml`` reads).

Every key is checked; an unknown key is a DataError naming the nearest known
one. Input paths (model YAML, subject, trials) are relative to the config
file's folder; the output folder is relative to the working directory.
Angles are given in degrees where a key ends in ``_deg``, otherwise SI
(rad). The sections::

    name: hold_posture
    model:                     # nmsk_ocp.build_model arguments
      parameters: consistent   # a parameter set or a model YAML
      subject: S1.yaml         # or height / mass
      effects: []
      muscle_model: thesis     # or degroote2016
      moment_arms: polynomial  # optional override
      activation_smoothing: 0.1
    actuation: muscle          # or torque
    tendon_dynamics: implicit  # with tendon_compliance: implicit (default) or explicit
    deck: {profile: chirp, axis: surge, amplitude: 0.042, f0: 0.3, kf: 0.2, duration: 5.0}
                               # any DeckMotion.from_config mapping, a trial CSV path, or still
    horizon: 5.0               # s, or {start: 0.0, duration: 5.0}
    transcription: {scheme: hermite-simpson, n_intervals: 100}
    goals:
      - {type: effort, weight: 1.0, exponent: 3}
      - {type: posture_tracking, weight: 10.0, reference_deg: {ankle: 20, knee: -40, hip: 30}}
    bounds:
      knee: {path_deg: [-90, -10]}
      excitation: {path: [0.0, 1.0]}
    initial: {posture_deg: {ankle: 20, knee: -40, hip: 30}, velocity: 0.0, activation: steady}
                               # or: static (the semi-squat at rest); activation: free (default) or steady
    final: null                # same form as initial
    periodic: null             # true (all states) or a list of names/groups
    guess: static              # or {activation: 0.05}, or a result folder
    solver: {max_iter: 1000, tol: 1.0e-6}
    output: {directory: results/hold_posture, plots: true}
    strategies:                # optional: solves that differ in their goals
      min_effort: {goals: [...]}
      min_energy: {goals: [...]}

Example
-------
>>> cfg = load_config("configs/ocp_hold_posture.yaml")         # doctest: +SKIP
>>> ocp = build_problem(cfg)                                    # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS
from nmsk_ocp.config import check_keys
from nmsk_ocp.ocp import goals as G
from nmsk_ocp.ocp.config import (
    BOUND_KEYS,
    MAX_VARIABLES,
    OUTPUT_KEYS,
    POSTURE_KEYS,
    SOLVER,
    STRATEGY_KEYS,
    TOP_KEYS,
    TRANSCRIPTION,
    OCPConfig,
    check_goal_type,
    check_size,
    config_from_dict,
    config_path,
    estimate_size,
    load_config,
)
from nmsk_ocp.ocp.problem import OptimalControlProblem
from nmsk_ocp.ocp.transcription import DirectCollocation

#: the checking half lives in :mod:`nmsk_ocp.ocp.config` (no CasADi); these are its names and the builders
__all__ = ["TOP_KEYS", "BOUND_KEYS", "POSTURE_KEYS", "OUTPUT_KEYS", "STRATEGY_KEYS", "TRANSCRIPTION", "SOLVER",
           "MAX_VARIABLES", "OCPConfig", "load_config", "config_from_dict", "config_path", "estimate_size",
           "check_size", "check_goal_type", "make_goal", "build_model_from_config", "build_deck", "build_problem",
           "resolve_guess"]


# ---------------------------------------------------------------------- goals


def _degrees_posture(v, where):
    if isinstance(v, dict):
        check_keys(v, JOINTS, where)
        return {k: np.radians(float(x)) for k, x in v.items()}
    arr = np.asarray(v, float).ravel()
    if arr.shape != (3,):
        raise DataError(f"{where}: a posture is {{ankle, knee, hip}} or a list of 3 angles")
    return np.radians(arr)


def make_goal(g, base_dir=".", where="goal"):
    """A Goal from its YAML mapping (``type`` plus the class's keyword arguments).

    Example
    -------
    >>> make_goal({"type": "effort", "weight": 2.0, "exponent": 2}).exponent
    2.0
    """
    cls = G.GOAL_TYPES[check_goal_type(g, where)]
    kw = {k: v for k, v in g.items() if k != "type"}
    try:
        if cls is G.PostureTracking and "reference_deg" in kw:
            if "reference" in kw:
                raise DataError(f"{where}: give reference (rad) or reference_deg, not both")
            kw["reference"] = _degrees_posture(kw.pop("reference_deg"), f"{where}.reference_deg")
        if cls in (G.KinematicsTracking, G.EMGTracking):
            from nmsk_ocp.trials.trial import load_trial
            if "trial" not in kw:
                raise DataError(f"{where}: {cls.name} needs 'trial' (a trial CSV)")
            trial = load_trial(config_path(base_dir, kw.pop("trial")))
            return cls.from_trial(trial, **kw)
        return cls(**kw)
    except TypeError as e:
        raise DataError(f"{where}: {e}") from None


# ---------------------------------------------------------------------- the problem


def build_model_from_config(cfg: OCPConfig):
    """The Model of a config's ``model`` section (through the one config layer's ModelConfig)."""
    from nmsk_ocp.model.config import model_config
    return model_config(cfg.model, cfg.base_dir, cfg.source or "config").build()


def build_deck(cfg: OCPConfig):
    """The DeckMotion of a config: its ``deck`` section, or ``DeckMotion.still`` over the horizon.

    Example
    -------
    >>> build_deck(load_config("configs/ocp_hold_posture.yaml")).name     # doctest: +SKIP
    'still'
    """
    from nmsk_ocp.deck.motion import DeckMotion, still_if_none
    if cfg.deck is None:
        return still_if_none(None, cfg.duration, cfg.start or 0.0)
    return DeckMotion.from_config(cfg.deck, base_dir=cfg.base_dir)


def build_problem(cfg: OCPConfig, goals=None, model=None, deck=None, name=None) -> OptimalControlProblem:
    """The OptimalControlProblem a config describes (``goals`` overrides the config's goal list).

    Example
    -------
    >>> ocp = build_problem(load_config("configs/ocp_hold_posture.yaml"))   # doctest: +SKIP
    """
    where = cfg.source or "config"
    model = model if model is not None else build_model_from_config(cfg)
    deck = deck if deck is not None else build_deck(cfg)
    goal_dicts = cfg.goals if goals is None else goals
    gl = [make_goal(g, cfg.base_dir, f"{where}: goals[{i}]") for i, g in enumerate(goal_dicts)]
    tr = DirectCollocation(**cfg.transcription)
    ocp = OptimalControlProblem(model, deck, duration=cfg.duration, start=cfg.start, goals=gl, transcription=tr,
                                actuation=cfg.actuation, name=name or cfg.name,
                                tendon_dynamics=cfg.tendon_dynamics)
    for var, b in cfg.bounds.items():
        kw = {}
        for key in ("path", "initial", "final"):
            if key in b and f"{key}_deg" in b:
                raise DataError(f"{where}: bounds.{var}: give {key} or {key}_deg, not both")
            if key in b:
                kw[key] = b[key]
            elif f"{key}_deg" in b:
                members = ocp.members(var)
                if not all(m in JOINTS or m.endswith("_vel") for m in members):
                    raise DataError(f"{where}: bounds.{var}: {key}_deg is for joint angles and speeds only")
                kw[key] = np.radians(np.asarray(b[f"{key}_deg"], float))
        ocp.bound(var, **kw)
    for key, setter in (("initial", ocp.initial_posture), ("final", ocp.final_posture)):
        v = getattr(cfg, key)
        if v is None:
            continue
        if v == "static":
            setter(None)
            continue
        if "posture" in v and "posture_deg" in v:
            raise DataError(f"{where}: {key}: give posture (rad) or posture_deg, not both")
        posture = (_degrees_posture(v["posture_deg"], f"{where}: {key}.posture_deg") if "posture_deg" in v
                   else v.get("posture"))
        setter(posture, velocity=v.get("velocity", 0.0))
        act = v.get("activation", "free")
        if act not in ("free", "steady"):
            raise DataError(f"{where}: {key}.activation must be 'free' or 'steady', got {act!r}")
        if act == "steady":
            if key != "initial":
                raise DataError(f"{where}: activation: steady is for the initial state only")
            ocp.start_steady()
    if cfg.periodic:
        ocp.set_periodic(None if cfg.periodic is True else cfg.periodic)
    return ocp


def resolve_guess(cfg: OCPConfig):
    """The initial guess of a config: ``static``, a dict of values, or a Result folder."""
    g = cfg.guess
    if g is None or g == "static" or isinstance(g, dict):
        return g
    from nmsk_ocp.ocp.result import Result
    return Result.load(config_path(cfg.base_dir, g))

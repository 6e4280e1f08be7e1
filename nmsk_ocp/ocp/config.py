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

import inspect
import os
from dataclasses import dataclass, field

import numpy as np

from ..config import check_keys, model_config, nearest_hint
from ..config.schema import Field, Section
from ..errors import DataError
from ..names import JOINTS
from . import goals as G
from .problem import TENDON_DYNAMICS, OptimalControlProblem
from .solve import IpoptOptions
from .transcription import DirectCollocation

TOP_KEYS = ("name", "model", "actuation", "deck", "horizon", "transcription", "goals", "bounds", "initial",
            "final", "periodic", "guess", "solver", "output", "strategies", "tendon_dynamics")
BOUND_KEYS = ("path", "initial", "final", "path_deg", "initial_deg", "final_deg")
POSTURE_KEYS = ("posture_deg", "posture", "velocity", "activation")
OUTPUT_KEYS = ("directory", "plots")
STRATEGY_KEYS = ("goals", "description")
TRANSCRIPTION = Section({"scheme": Field(str, "hermite-simpson", choices=("trapezoidal", "hermite-simpson", "radau")),
                         "n_intervals": Field(int, 50, lo=1, hi=10**9),
                         "degree": Field(int, 3, lo=1, hi=9)})
#: Ipopt settings checked here for type and range (the names are IpoptOptions' attributes)
SOLVER = Section({"max_iter": Field(int, 1000, lo=0, hi=10**7), "tol": Field(float, 1e-6, lo=0, lo_open=True),
                  "constr_viol_tol": Field(float, 1e-6, lo=0, lo_open=True), "print_level": Field(int, 0, lo=0, hi=12),
                  "expand": Field(bool, False)},
                 open_keys=("linear_solver", "hessian", "derivatives", "extra"))
#: Problems larger than this many NLP variables are refused unless allowed (``--allow-large``)
MAX_VARIABLES = 400_000


@dataclass(frozen=True)
class OCPConfig:
    """A checked study config (one frozen record per file; see the module docstring).

    Attributes mirror the YAML sections; ``base_dir`` is the config file's folder.
    """

    name: str
    model: dict
    actuation: str
    deck: dict | None
    start: float | None
    duration: float
    transcription: dict
    goals: list
    bounds: dict
    initial: object
    final: object
    periodic: object
    guess: object
    solver: IpoptOptions
    output: dict
    strategies: dict = field(default_factory=dict)
    base_dir: str = "."
    source: str | None = None
    tendon_dynamics: str = "implicit"


def _path(base_dir, p):
    p = os.path.expanduser(str(p))
    return p if os.path.isabs(p) else os.path.normpath(os.path.join(base_dir, p))


def load_config(path) -> OCPConfig:
    """Read and check an OCP study YAML; raise DataError naming the bad key.

    Example
    -------
    >>> cfg = load_config("configs/bracing_surge.yaml")            # doctest: +SKIP
    >>> list(cfg.strategies)                                       # doctest: +SKIP
    ['min_effort', 'min_metabolic_energy', 'co_contraction', 'head_stability']
    """
    from ..config import read_yaml
    path = os.fspath(path)
    d = read_yaml(path)
    return config_from_dict(d, base_dir=os.path.dirname(os.path.abspath(path)), source=os.path.abspath(path))


def config_from_dict(d, base_dir=".", source=None) -> OCPConfig:
    """Check a config mapping (the YAML form) and return an :class:`OCPConfig`."""
    where = source or "config"
    check_keys(d, TOP_KEYS, where)
    model = Field(dict, {}).check(d.get("model") or {}, "model", where)
    model_config(model, base_dir, where)     # checked now, before anything is built
    actuation = Field(str, "muscle", choices=("muscle", "torque")).check(d.get("actuation", "muscle"),
                                                                          "actuation", where)
    Field(str, "ocp").check(d.get("name", "ocp"), "name", where)
    deck = d.get("deck")
    if deck is not None and not isinstance(deck, dict):
        if deck == "still":
            deck = None
        elif isinstance(deck, str) and deck.endswith((".csv", ".csv.gz")):
            deck = {"profile": "trial", "path": deck}          # a trial's recorded deck motion
        else:
            raise DataError(f"{where}: deck must be a mapping (DeckMotion.from_config), a trial CSV or 'still'")
    hz = d.get("horizon")
    if hz is None:
        raise DataError(f"{where}: 'horizon' is required (duration in s, or {{start, duration}})")
    if isinstance(hz, dict):
        check_keys(hz, ("start", "duration"), f"{where}: horizon")
        start, duration = hz.get("start"), hz.get("duration")
    else:
        start, duration = None, hz
    try:
        duration = float(duration)
        start = None if start is None else float(start)
    except (TypeError, ValueError):
        raise DataError(f"{where}: horizon duration/start must be numbers (s), got {hz!r}") from None
    if not duration > 0 or not np.isfinite(duration):
        raise DataError(f"{where}: horizon duration must be a positive number of seconds, got {duration!r}")
    tr = {k: v for k, v in TRANSCRIPTION.check(d.get("transcription"), where, "transcription.").items()
          if k in (d.get("transcription") or {})}
    goal_list = Field(list).check(d.get("goals") or [], "goals", where)
    strategies = d.get("strategies") or {}
    if not isinstance(strategies, dict):
        raise DataError(f"{where}: strategies must be a mapping name -> {{goals: [...]}}")
    for name, s in strategies.items():
        check_keys(s, STRATEGY_KEYS, f"{where}: strategies.{name}")
        if not s.get("goals"):
            raise DataError(f"{where}: strategies.{name} needs a list of goals")
        Field(list).check(s["goals"], f"strategies.{name}.goals", where)
        for i, g in enumerate(s["goals"]):
            _check_goal(g, f"{where}: strategies.{name}.goals[{i}]")
    if not goal_list and not strategies:
        raise DataError(f"{where}: give 'goals' (a list) or 'strategies'")
    for i, g in enumerate(goal_list):
        _check_goal(g, f"{where}: goals[{i}]")
    bounds = d.get("bounds") or {}
    if not isinstance(bounds, dict):
        raise DataError(f"{where}: bounds must be a mapping variable -> {{path, initial, final}}")
    for k, b in bounds.items():
        check_keys(b, BOUND_KEYS, f"{where}: bounds.{k}")
        for key, v in b.items():
            if v is not None and not isinstance(v, (list, tuple)):
                raise DataError(f"{where}: bounds.{k}.{key} must be [lower, upper], got {v!r}")
    for key in ("initial", "final"):
        v = d.get(key)
        if v is not None and v != "static":
            check_keys(v, POSTURE_KEYS, f"{where}: {key}")
            if "velocity" in v:
                Field(float).check(v["velocity"], f"{key}.velocity", where)
            for pk in ("posture_deg", "posture"):
                if pk in v and not isinstance(v[pk], (dict, list, tuple)):
                    raise DataError(f"{where}: {key}.{pk} is {{ankle, knee, hip}} or a list of 3 angles, "
                                    f"got {v[pk]!r}")
    periodic = d.get("periodic")
    if periodic is not None and not isinstance(periodic, (bool, list)):
        raise DataError(f"{where}: periodic must be true or a list of state names/groups, got {periodic!r}")
    guess = d.get("guess", "static")
    if guess is not None and not isinstance(guess, (str, dict)):
        raise DataError(f"{where}: guess must be 'static', a mapping of values or a result folder, got {guess!r}")
    output = Field(dict, {}).check(d.get("output") or {}, "output", where)
    check_keys(output, OUTPUT_KEYS, f"{where}: output")
    SOLVER.check(d.get("solver"), where, "solver.")
    try:
        solver = IpoptOptions.from_config(d.get("solver"))
    except (TypeError, ValueError) as e:
        raise DataError(f"{where}: solver: {e}") from None
    tendon_dynamics = d.get("tendon_dynamics", "implicit")
    if tendon_dynamics not in TENDON_DYNAMICS:
        raise DataError(f"{where}: tendon_dynamics must be one of {', '.join(TENDON_DYNAMICS)}, got "
                        f"{tendon_dynamics!r}{nearest_hint(str(tendon_dynamics), TENDON_DYNAMICS)}")
    return OCPConfig(name=str(d.get("name", os.path.splitext(os.path.basename(source or "ocp"))[0])),
                     model=model, actuation=actuation, deck=deck, start=start, duration=duration,
                     transcription=tr, goals=list(goal_list), bounds=bounds, initial=d.get("initial", "static"),
                     final=d.get("final"), periodic=d.get("periodic"), guess=d.get("guess", "static"),
                     solver=solver, output=output, strategies=dict(strategies), base_dir=base_dir, source=source,
                     tendon_dynamics=tendon_dynamics)


# ---------------------------------------------------------------------- goals


def _goal_class(g, where):
    if not isinstance(g, dict) or "type" not in g:
        raise DataError(f"{where}: a goal is a mapping with a 'type' ({', '.join(G.GOAL_TYPES)})")
    t = g["type"]
    if not isinstance(t, str) or t not in G.GOAL_TYPES:
        raise DataError(f"{where}: unknown goal type {t!r}{nearest_hint(str(t), G.GOAL_TYPES)}")
    return G.GOAL_TYPES[t]


def _goal_keys(cls):
    params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    extra = {"posture_tracking": ["reference_deg"], "kinematics_tracking": ["trial", "cutoff_hz"],
             "emg_tracking": ["trial"]}.get(cls.name, [])
    if cls.name in ("kinematics_tracking", "emg_tracking"):
        params = [p for p in params if p not in ("time", "q", "emg")]
    return ["type"] + params + extra


def _check_goal(g, where):
    cls = _goal_class(g, where)
    check_keys(g, _goal_keys(cls), where)
    if "weight" in g:
        # a negative weight rewards the goal's opposite: Ipopt then runs to its iteration limit
        Field(float, lo=0.0, unit="(goal weight)").check(g["weight"], "weight", where)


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
    cls = _goal_class(g, where)
    check_keys(g, _goal_keys(cls), where)
    kw = {k: v for k, v in g.items() if k != "type"}
    try:
        if cls is G.PostureTracking and "reference_deg" in kw:
            if "reference" in kw:
                raise DataError(f"{where}: give reference (rad) or reference_deg, not both")
            kw["reference"] = _degrees_posture(kw.pop("reference_deg"), f"{where}.reference_deg")
        if cls in (G.KinematicsTracking, G.EMGTracking):
            from ..trial import load_trial
            if "trial" not in kw:
                raise DataError(f"{where}: {cls.name} needs 'trial' (a trial CSV)")
            trial = load_trial(_path(base_dir, kw.pop("trial")))
            return cls.from_trial(trial, **kw)
        return cls(**kw)
    except TypeError as e:
        raise DataError(f"{where}: {e}") from None


# ---------------------------------------------------------------------- the problem


def build_model_from_config(cfg: OCPConfig):
    """The Model of a config's ``model`` section (through the one config layer's ModelConfig)."""
    from ..config import model_config
    return model_config(cfg.model, cfg.base_dir, cfg.source or "config").build()


def build_deck(cfg: OCPConfig):
    """The DeckMotion of a config (None for a still deck)."""
    if cfg.deck is None:
        return None
    from ..deck import DeckMotion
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


def estimate_size(cfg: OCPConfig, model=None) -> dict:
    """The NLP's size before it is built: variables, constraint Jacobian non-zeros, memory [MB]
    and generated-code size [MB], from the transcription and the model's state count.

    The counts are upper estimates: states, controls and algebraics at every point of the
    grid (the transcription keeps controls at the nodes only, so it builds somewhat fewer);
    each point's dynamics couple its states with two points' states and its controls.

    Example
    -------
    >>> estimate_size(load_config("configs/ocp_hold_posture.yaml"))["variables"]   # doctest: +SKIP
    """
    tr = {"scheme": "hermite-simpson", "n_intervals": 50, "degree": 3, **cfg.transcription}
    effects = tuple((cfg.model or {}).get("effects") or ())
    compliant = "tendon_compliance" in effects
    # the activation chain: De Groote's activation, or the twitch filter's two lags (and the activation
    # dynamics' and fatigue's states with those effects), per muscle (docs/model.md section 1.5)
    chain = 1 if (cfg.model or {}).get("muscle_model") == "degroote2016" else \
        2 + sum(e in effects for e in ("activation_dynamics", "fatigue"))
    n_x = (6 + 7 * chain + (7 if compliant else 0)) if cfg.actuation == "muscle" else 6
    n_u = 7 if cfg.actuation == "muscle" else 3
    points = {"trapezoidal": 1, "hermite-simpson": 2, "radau": int(tr["degree"])}[tr["scheme"]]
    n_z = 7 if compliant and cfg.actuation == "muscle" else 0       # fibre velocities (implicit tendon)
    n = int(tr["n_intervals"])
    grid = n * points + 1
    variables = grid * (n_x + n_u + n_z)
    nonzeros = grid * (n_x + n_z) * (2 * n_x + n_u + n_z)
    return {"variables": variables, "nonzeros": nonzeros, "memory_mb": (nonzeros * 3 * 8 + variables * 200) / 1e6,
            "code_mb": 0.0005 * n * points + 1.0}


def check_size(cfg: OCPConfig, allow_large: bool = False) -> dict:
    """Refuse a problem above :data:`MAX_VARIABLES` before anything is built (unless ``allow_large``);
    returns the estimate."""
    est = estimate_size(cfg)
    if est["variables"] > MAX_VARIABLES and not allow_large:
        raise DataError(f"{cfg.source or 'config'}: transcription.n_intervals = {cfg.transcription.get('n_intervals')} "
                        f"makes about {est['variables']:,} NLP variables, {est['nonzeros']:,} Jacobian non-zeros and "
                        f"{est['memory_mb']:,.0f} MB (the cap is {MAX_VARIABLES:,} variables); lower n_intervals, or "
                        f"pass --allow-large to build it anyway")
    return est


def resolve_guess(cfg: OCPConfig):
    """The initial guess of a config: ``static``, a dict of values, or a Result folder."""
    g = cfg.guess
    if g is None or g == "static" or isinstance(g, dict):
        return g
    from .result import Result
    return Result.load(_path(cfg.base_dir, g))

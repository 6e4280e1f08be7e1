"""The checking half of the ``nmsk ocp`` YAML (:mod:`nmsk_ocp.ocp.build` describes its sections):
every key, type and range, the goals' types and keys, the problem's size, with no CasADi imported.

:mod:`nmsk_ocp.ocp.build` builds the problem from the :class:`OCPConfig` made here.

Example
-------
>>> cfg = load_config("configs/ocp_hold_posture.yaml")         # doctest: +SKIP
>>> estimate_size(cfg)["variables"]                            # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.registry import GOAL_KEYS, GOAL_NAMES, TENDON_DYNAMICS
from nmsk_ocp.config.files import read_yaml
from nmsk_ocp.config.keys import check_keys, nearest_hint
from nmsk_ocp.config.schema import Field, Section
from nmsk_ocp.model.config import model_config

TOP_KEYS = ("name", "model", "actuation", "deck", "horizon", "transcription", "goals", "bounds", "initial",
            "final", "periodic", "guess", "solver", "output", "strategies", "tendon_dynamics")
BOUND_KEYS = ("path", "initial", "final", "path_deg", "initial_deg", "final_deg")
POSTURE_KEYS = ("posture_deg", "posture", "velocity", "activation")
OUTPUT_KEYS = ("directory", "plots")
STRATEGY_KEYS = ("goals", "description", "solver")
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

    def solver_for(self, strategy=None) -> "IpoptOptions":
        """The Ipopt settings of ``strategy``: the config's ``solver``, updated by the strategy's own
        ``solver`` mapping (its ``extra`` merged key by key), e.g. another barrier strategy for one
        goal.

        Example
        -------
        >>> cfg = config_from_dict({"horizon": 1.0, "solver": {"extra": {"mu_strategy": "adaptive"}},
        ...     "strategies": {"a": {"goals": [{"type": "effort"}], "solver": {"extra": {"mu_strategy": "monotone"}}}}})
        >>> cfg.solver_for("a").extra["mu_strategy"], cfg.solver_for().extra["mu_strategy"]
        ('monotone', 'adaptive')
        """
        own = dict((self.strategies.get(strategy) or {}).get("solver") or {})
        if not own:
            return self.solver
        extra = {**self.solver.extra, **own.pop("extra", {})}
        return dataclasses.replace(self.solver, **own, extra=extra)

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


@dataclass
class IpoptOptions:
    """Ipopt settings (CasADi ``nlpsol``), exact Hessian and MUMPS by default.

    Attributes
    ----------
    tol : float
        Ipopt's ``tol`` (scaled NLP optimality error).
    constr_viol_tol : float
        Absolute constraint violation accepted at convergence.
    max_iter : int
    linear_solver : str
        ``mumps`` (shipped with CasADi) or an HSL solver when installed.
    hessian : {"exact", "limited-memory"}
        Exact Hessian of the Lagrangian from CasADi, or L-BFGS.
    print_level : int
        Ipopt's output (0 silent, 5 the usual table).
    expand : bool
        Expand the NLP's objective and constraints to SX before solving.
    derivatives : {"structured", "casadi"}
        ``structured``: the exact Jacobian and Hessian assembled from the
        per-grid-point derivative Functions of the transcription (fast to
        build); ``casadi``: CasADi differentiates the whole NLP graph (the
        same numbers, slower to build). Both are exact, no finite differences.
    extra : dict
        Further Ipopt options by their Ipopt names (e.g. ``mu_strategy``).
        :func:`solve` adds ``mu_strategy: adaptive`` for problems with the
        implicit compliant tendon unless ``extra`` sets ``mu_strategy``
        (Ipopt's monotone barrier stalls on them).

    Example
    -------
    >>> IpoptOptions(max_iter=200).max_iter
    200
    """

    tol: float = 1e-6
    constr_viol_tol: float = 1e-6
    max_iter: int = 1000
    linear_solver: str = "mumps"
    hessian: str = "exact"
    print_level: int = 0
    expand: bool = False
    derivatives: str = "structured"
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_config(cls, d) -> "IpoptOptions":
        """From a YAML ``solver`` mapping (keys as the attributes; unknown keys are errors)."""
        d = dict(d or {})
        known = [f.name for f in dataclasses.fields(cls)]
        check_keys(d, known, "solver")
        if d.get("hessian", "exact") not in ("exact", "limited-memory"):
            raise DataError(f"solver.hessian must be exact or limited-memory, got {d['hessian']!r}")
        if d.get("derivatives", "structured") not in ("structured", "casadi"):
            raise DataError(f"solver.derivatives must be structured or casadi, got {d['derivatives']!r}")
        if not isinstance(d.get("extra", {}), dict):
            raise DataError("solver.extra must be a mapping of Ipopt option names to values")
        return cls(**d)

    def nlpsol_options(self, transcript=None) -> dict:
        """The options dict of :func:`casadi.nlpsol` (with the transcript's derivative Functions)."""
        ip = {"tol": self.tol, "constr_viol_tol": self.constr_viol_tol, "max_iter": int(self.max_iter),
              "linear_solver": self.linear_solver, "print_level": int(self.print_level),
              "hessian_approximation": self.hessian, "sb": "yes"}
        ip.update(self.extra)
        opts = {"ipopt": ip, "expand": bool(self.expand), "print_time": False, "error_on_fail": False}
        if transcript is not None and self.derivatives == "structured":
            d = transcript.derivatives
            opts["grad_f"], opts["jac_g"] = d["grad_f"], d["jac_g"]
            if self.hessian == "exact":
                opts["hess_lag"] = d["hess_lag"]
        return opts



def config_path(base_dir, p):
    """``p`` relative to ``base_dir`` (the config file's folder), user folder expanded."""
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
    if not duration > 0 or not math.isfinite(duration):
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
            check_goal(g, f"{where}: strategies.{name}.goals[{i}]")
        if s.get("solver") is not None:
            SOLVER.check(s["solver"], where, f"strategies.{name}.solver.")
            try:
                IpoptOptions.from_config(s["solver"])
            except (TypeError, ValueError) as e:
                raise DataError(f"{where}: strategies.{name}.solver: {e}") from None
    if not goal_list and not strategies:
        raise DataError(f"{where}: give 'goals' (a list) or 'strategies'")
    for i, g in enumerate(goal_list):
        check_goal(g, f"{where}: goals[{i}]")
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


def check_goal_type(g, where) -> str:
    """The ``type`` of a goal's YAML mapping, its keys checked (:data:`nmsk_ocp.base.registry.GOAL_KEYS`)."""
    if not isinstance(g, dict) or "type" not in g:
        raise DataError(f"{where}: a goal is a mapping with a 'type' ({', '.join(GOAL_NAMES)})")
    t = g["type"]
    if not isinstance(t, str) or t not in GOAL_KEYS:
        raise DataError(f"{where}: unknown goal type {t!r}{nearest_hint(str(t), GOAL_NAMES)}")
    check_keys(g, GOAL_KEYS[t], where)
    return t


def check_goal(g, where):
    """Check a goal's YAML mapping: its type, its keys and its weight."""
    check_goal_type(g, where)
    if "weight" in g:
        # a negative weight rewards the goal's opposite: Ipopt then runs to its iteration limit
        Field(float, lo=0.0, unit="(goal weight)").check(g["weight"], "weight", where)


# ---------------------------------------------------------------------- the problem's size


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



"""The ``nmsk diagnose`` config, checked with no CasADi imported: keys, paths, the criterion, the
solver and the candidate hypotheses (effect names against :mod:`nmsk_ocp.base.registry`, parameter
names against the model's specs). :mod:`nmsk_ocp.diagnosis` runs it and re-exports these names.

Example
-------
>>> cfg = load_config("configs/diagnose_demo.yaml")       # doctest: +SKIP
>>> cfg["candidates"]["effects"]                          # doctest: +SKIP
'all'
"""

from __future__ import annotations

import dataclasses
import os

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.registry import DEFAULT_PARAMETERS, MEASUREMENT_NAMES, PARAMETER_PREFIX, check_effect_name
from nmsk_ocp.config.files import looks_like_path, read_yaml, resolve_path, resolve_paths
from nmsk_ocp.config.keys import check_keys, nearest_hint
from nmsk_ocp.config.schema import KINEMATICS, LEAST_SQUARES_SOLVER, ConfigRecord, Field, Section
from nmsk_ocp.estimation.config import TRACKING_RESIDUAL_SIGMA as RESIDUAL_SIGMA
from nmsk_ocp.model.config import FLAT_MODEL_KEYS, ModelConfig, flat_model_config

#: The flat model keys (the one model section's; ``effects`` here are candidates, not switched on) and the
#: diagnosis's own.
CONFIG_KEYS = (*FLAT_MODEL_KEYS, "calibration", "validation", "calibrate", "criterion", "greedy",
               "kinematics", "solver", "out", "candidates", "workers", "measurement", "detect",
               "noise_floor", "held_out")
CANDIDATE_KEYS = ("effects", "parameters")


#: Seconds after which one candidate's fit is stopped (``solver.max_wall_time``). A fit that
#: converges takes 0.3-40 s on a 10 s squat (11-67 Ipopt iterations); the ones that run into
#: ``max_iter`` without converging took 80-420 s, and a single one of them made a case of 500 s.
FIT_WALL_SECONDS = 120.0


def schemas():
    """The diagnosis's ``criterion`` and ``solver`` sections."""
    criterion = Section({"min_improvement": Field(float, 0.03, lo=0.0, hi=1.0, hi_open=True, unit="(fraction)"),
                         "bic_margin": Field(float, 10.0, lo=0.0, unit="(BIC units)")})
    solver = Section({**LEAST_SQUARES_SOLVER.fields, "max_iter": Field(int, 200, lo=1, hi=100000),
                      "max_wall_time": Field(float, FIT_WALL_SECONDS, lo=0.0, lo_open=True, unit="s",
                                             nullable=True)})
    return criterion, solver


@dataclasses.dataclass
class DiagnosisConfig(ConfigRecord):
    """A checked diagnosis config: the YAML keys (:data:`CONFIG_KEYS`) with defaults filled and
    every path absolute, read as a mapping too (``cfg["calibration"]``).

    Attributes
    ----------
    calibration, validation : list of str
        Trial files (absolute): fitted, and never fitted.
    out : str
        The output folder (absolute).
    criterion : dict
        ``min_improvement`` (fraction) and ``bic_margin`` (BIC units).
    kinematics, solver, noise_floor, held_out : dict
        As the module's sections say (``solver.max_wall_time`` [s], ``noise_floor.angle_drift_deg``
        [deg], ``held_out.residual_sigma`` [N m]).
    candidates : dict
        ``effects`` (all, none or names) and ``parameters`` (names).
    greedy : bool
    workers : int or None
    measurement, detect : None, str or list
    subject, model, effects, muscle_model, calibrate : optional
        The flat model keys (files absolute), the effects' candidates and the free parameters.
    model_config : ModelConfig
        The base model (derived, not a YAML key).

    Example
    -------
    >>> cfg = load_config("configs/diagnose_demo.yaml")        # doctest: +SKIP
    >>> cfg.criterion["min_improvement"]                       # doctest: +SKIP
    0.03
    """

    calibration: list
    validation: list
    out: str
    subject: str | None = None
    model: str | None = None
    effects: object = None
    muscle_model: str | None = None
    height: float | None = None
    mass: float | None = None
    moment_arms: str | None = None
    activation_smoothing: float | None = None
    fibre_velocity: str | None = None
    calibrate: list | None = None
    criterion: dict = dataclasses.field(default_factory=dict)
    greedy: bool = False
    kinematics: dict = dataclasses.field(default_factory=dict)
    solver: dict = dataclasses.field(default_factory=dict)
    candidates: dict = dataclasses.field(default_factory=dict)
    workers: int | None = None
    measurement: object = None
    detect: object = None
    noise_floor: dict = dataclasses.field(default_factory=dict)
    held_out: dict = dataclasses.field(default_factory=dict)
    model_config: ModelConfig = dataclasses.field(default_factory=ModelConfig, metadata={"yaml": False})


def load_config(path) -> DiagnosisConfig:
    """Read and validate a diagnosis config (paths relative to its folder).

    Example
    -------
    >>> load_config("configs/diagnose_demo.yaml").greedy       # doctest: +SKIP
    False
    """
    cfg = read_yaml(path, "diagnosis config")
    return normalize_config(cfg, os.path.dirname(os.path.abspath(path)), path)


def normalize_config(cfg, folder=".", where="diagnosis config") -> DiagnosisConfig:
    """Validate keys, resolve paths, fill defaults; returns a new :class:`DiagnosisConfig`."""
    check_keys(cfg, CONFIG_KEYS, where)
    out = dict(cfg)
    for key in ("calibration", "validation"):
        if not out.get(key):
            raise DataError(f"{where}: '{key}' is missing or empty")
        out[key] = resolve_paths(out[key], folder, key, where)
    # the candidates are not switched on in the base model: they are tried one by one
    out["model_config"] = flat_model_config({k: v for k, v in out.items() if k != "effects"}, folder, where)
    if out.get("subject"):
        out["subject"] = out["model_config"].subject
    if isinstance(out.get("model"), str) and looks_like_path(out["model"]):
        out["model"] = resolve_path(out["model"], folder, "model", where)
    effects = out.get("effects")
    if isinstance(effects, str):
        raise DataError(f"{where}: effects must be a list of effect names (e.g. [{effects}]), got a string")
    CRITERION, SOLVER = schemas()
    out["criterion"] = CRITERION.check(out.get("criterion"), where, "criterion.")
    out["kinematics"] = KINEMATICS.check(out.get("kinematics"), where, "kinematics.")
    out["solver"] = SOLVER.check(out.get("solver"), where, "solver.")
    out["greedy"] = Field(bool, False).check(out.get("greedy", False), "greedy", where)
    out["candidates"] = check_candidates(out.get("candidates"), effects, where)
    out["workers"] = Field(int, None, lo=1, hi=64, nullable=True).check(out.get("workers"), "workers", where)
    out["measurement"] = check_measurement(out.get("measurement"), where)
    out["detect"] = check_detect(out.get("detect"), where)
    out["noise_floor"] = NOISE_FLOOR.check(out.get("noise_floor"), where, "noise_floor.")
    out["held_out"] = HELD_OUT.check(out.get("held_out"), where, "held_out.")
    out["out"] = resolve_path(out.get("out", "results/diagnose"), folder, "out", where)
    return DiagnosisConfig(**out)


def resolved_config(cfg: DiagnosisConfig, **options):
    """``(output folder, YAML mapping)`` of a checked diagnosis config: its YAML keys, defaults
    filled and paths absolute (``model_config`` and the run's records left out).

    Example
    -------
    >>> resolved_config(load_config("configs/diagnose_demo.yaml"))[1]["greedy"]      # doctest: +SKIP
    False
    """
    return cfg.out, cfg.to_yaml()


#: The residual torque [N m] a tracking comparison expects the model to leave, by default
#: (defined, and its choice measured, in :mod:`nmsk_ocp.estimation.tracking`).
TRACKING_RESIDUAL_SIGMA = RESIDUAL_SIGMA

#: How the validation trials can be compared with each fit (``diagnose(held_out=...)``).
HELD_OUT_TARGETS = ("inverse_dynamics", "tracking")

#: ``held_out:``: how the validation trials are compared with each fit.
HELD_OUT = Section({"target": Field(str, "inverse_dynamics", choices=HELD_OUT_TARGETS),
                    "residual_sigma": Field(float, TRACKING_RESIDUAL_SIGMA, lo=0.0, lo_open=True, unit="N m")})

#: ``noise_floor:``: what the data cannot show about their own noise, declared.
NOISE_FLOOR = Section({"angle_drift_deg": Field(float, 0.0, lo=0.0, hi=10.0, unit="deg")})


def check_measurement(m, where):
    """``measurement: none | [emg_offset, emg_crosstalk]`` (default both): the measurement
    hypotheses fitted; returns None (the default), ``"none"`` or a list of names."""
    if m is None:
        return None
    if m == "none" or m == []:
        return "none"
    if isinstance(m, str):
        m = [m]
    m = [str(n) for n in Field(list).check(m, "measurement", where)]
    for n in m:
        if n not in MEASUREMENT_NAMES:
            raise DataError(f"{where}: measurement: unknown measurement hypothesis '{n}'"
                            f"{nearest_hint(n, list(MEASUREMENT_NAMES))}; known: {', '.join(MEASUREMENT_NAMES)}, "
                            f"or none")
    return m


def check_detect(d, where):
    """``detect: all | none | [names]`` (default none): the hypotheses whose detectability is
    estimated (effect names, ``parameter:<name>``, measurement names); returns None, ``"all"`` or
    a list. Whether each is a candidate of the run is checked when it runs."""
    if d is None or d == "none" or d == []:
        return None
    if d == "all":
        return "all"
    if isinstance(d, str):
        raise DataError(f"{where}: detect must be all, none or a list of hypothesis names (e.g. [{d}])")
    return [str(n) for n in Field(list).check(d, "detect", where)]


def check_candidates(c, effects, where):
    """``candidates: {effects: all | none | [names], parameters: none | [names]}``, checked; the
    top-level ``effects`` list stands for ``candidates.effects`` when that is not given."""
    c = {} if c is None else c
    if not isinstance(c, dict):
        raise DataError(f"{where}: candidates must be a mapping {{effects: ..., parameters: ...}}, got {c!r}")
    check_keys(c, CANDIDATE_KEYS, f"{where}: candidates")
    eff = c.get("effects", effects if effects else "all")
    if isinstance(eff, str):
        if eff not in ("all", "none"):
            raise DataError(f"{where}: candidates.effects must be all, none or a list of effect names, got {eff!r}")
    else:
        eff = Field(list).check(eff, "candidates.effects", where)
        for n in eff:
            try:
                if isinstance(n, str):
                    check_effect_name(n)
                else:                       # an Effect class or instance, given from Python
                    from nmsk_ocp.model.effects import get_effect
                    get_effect(n)
            except DataError as e:
                raise DataError(f"{where}: candidates.effects: {e}") from None
    par = c.get("parameters", list(DEFAULT_PARAMETERS))
    if par is None or par == "none":
        par = []
    elif isinstance(par, str):
        raise DataError(f"{where}: candidates.parameters must be a list of parameter names (e.g. [{par}]) or none")
    else:
        par = [str(p) for p in Field(list).check(par, "candidates.parameters", where)]
        from nmsk_ocp.model.parameters import MUSCLE_KEYS, base_specs
        names = list(base_specs())
        for p in par:
            key = p[len(PARAMETER_PREFIX):] if p.startswith(PARAMETER_PREFIX) else p
            if key not in MUSCLE_KEYS and key not in names and not any(n.startswith(key + ".") for n in names):
                raise DataError(f"{where}: candidates.parameters: unknown parameter '{p}'"
                                f"{nearest_hint(key, sorted(MUSCLE_KEYS) + names)}")
    return {"effects": eff, "parameters": par}

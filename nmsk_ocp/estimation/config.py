"""The estimation package's config: the ``nmsk calibrate`` YAML, checked before any data is read.

A calibration config (paths relative to the config file's folder)::

    subject: ../nmsk_ocp/data/demo/S1/S1.yaml   # subject YAML (height, mass, optional model)
    model: consistent                    # parameter set or model YAML (default: subject's, else consistent)
    effects: []                          # effects to add (names, or a mapping name -> initial values)
    trials: [S1_squat.csv.gz]            # training trials, fitted jointly
    validation: [S1_surge_chirp.csv.gz]  # trials the fit never sees (reported)
    calibrate:                           # free parameters (default: 7 Fiso scales in [0.5, 1.5])
      - {parameter: Fiso, bounds: [0.5, 1.5]}
    kinematics: {cutoff_hz: 6.0}         # zero-lag low-pass before the spline derivatives
    target: auto                         # auto | inverse_dynamics | measured
    solver: {hessian: gauss-newton, max_iter: 100, tol: 1.0e-8}
    out: results/calibrate_S1

Every key is checked (an unknown key names the nearest known one); ``trials``, ``validation``
and ``subject`` must exist. The checked config is a :class:`CalibrationConfig`.

Example
-------
>>> cfg = load_config("configs/calibrate_demo.yaml")         # doctest: +SKIP
>>> cfg["kinematics"]["cutoff_hz"]                            # doctest: +SKIP
'auto'
"""

from __future__ import annotations

import dataclasses
import os

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.config import check_keys, read_yaml, resolve_path
from nmsk_ocp.config.files import looks_like_path, resolve_paths
from nmsk_ocp.config.schema import (
    KINEMATICS,
    LEAST_SQUARES_SOLVER,
    ConfigRecord,
    Field,
    Section,
    check_range_pair,
)
from nmsk_ocp.model.config import FLAT_MODEL_KEYS, ModelConfig, flat_model_config

#: The residual torque [N m] the tracking of measured angles expects the model to leave, by default
#: (``sigma_r``; :mod:`nmsk_ocp.estimation.tracking` says how the choice was measured).
TRACKING_RESIDUAL_SIGMA = 3.0

#: The flat model keys (the one model section's, ``model`` naming the parameters) and the calibration's own.
CONFIG_KEYS = (*FLAT_MODEL_KEYS, "trials", "validation", "calibrate", "kinematics", "target", "solver", "out")


#: One entry of the ``calibrate`` list (names are checked against the model by free_parameters).
FREE_ENTRY = Section({"parameter": Field(str, None), "muscles": Field(object, None), "per_muscle": Field(bool, None),
                      "scale": Field(bool, None), "bounds": Field(list, None), "initial": Field(float, None),
                      "prior": Field(dict, None)})


@dataclasses.dataclass
class CalibrationConfig(ConfigRecord):
    """A checked calibration config: the YAML keys (module docstring) with defaults filled and
    every path absolute, read as a mapping too (``cfg["trials"]``).

    Attributes
    ----------
    trials, validation : list of str
        Trial files (absolute).
    subject : str or None
        Subject YAML (absolute) or a thesis subject name (``S1`` ... ``S7``). ``model`` (a
        parameter set or a model YAML, absolute), ``effects``, ``muscle_model``, ``height`` [m],
        ``mass`` [kg], ``moment_arms``, ``activation_smoothing``, ``fibre_velocity``: the flat
        model keys, read by :func:`nmsk_ocp.model.config.flat_model_config` as in every command.
    calibrate : list of dict or None
        The free parameters (None: the 7 Fiso scales).
    kinematics, solver : dict
        ``cutoff_hz`` [Hz or auto]; ``hessian``, ``max_iter``, ``tol``, ``max_wall_time`` [s].
    target : str
        ``auto``, ``inverse_dynamics`` or ``measured``.
    out : str
        The output folder (absolute).
    model_config : ModelConfig
        The model the flat keys name (derived, not a YAML key).
    cutoff_hz : dict
        The cut-off [Hz] each trial got, recorded by the run (not a YAML key).

    Example
    -------
    >>> cfg = load_config("configs/calibrate_demo.yaml")         # doctest: +SKIP
    >>> cfg.target, cfg["solver"]["max_iter"]                    # doctest: +SKIP
    ('auto', 100)
    """

    trials: list
    out: str
    validation: list = dataclasses.field(default_factory=list)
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
    kinematics: dict = dataclasses.field(default_factory=lambda: KINEMATICS.check(None, "config"))
    target: str = "auto"
    solver: dict = dataclasses.field(default_factory=lambda: LEAST_SQUARES_SOLVER.check(None, "config"))
    model_config: ModelConfig = dataclasses.field(default_factory=ModelConfig, metadata={"yaml": False})
    cutoff_hz: dict | None = dataclasses.field(default=None, metadata={"yaml": False})


def resolved_config(cfg: CalibrationConfig, **options):
    """``(output folder, YAML mapping)`` of a checked calibration config (what is written as
    ``config.yaml`` beside the results).

    Example
    -------
    >>> resolved_config(load_config("configs/calibrate_demo.yaml"))[1]["target"]      # doctest: +SKIP
    'auto'
    """
    return cfg.out, cfg.to_yaml()


def load_config(path) -> CalibrationConfig:
    """Read and validate a calibration config; paths are resolved against its folder.

    Example
    -------
    >>> load_config("configs/calibrate_demo.yaml").kinematics      # doctest: +SKIP
    {'cutoff_hz': 'auto'}
    """
    cfg = read_yaml(path, "calibration config")
    return normalize_config(cfg, os.path.dirname(os.path.abspath(path)), path)


def normalize_config(cfg, folder: str = ".", where: str = "calibration config") -> CalibrationConfig:
    """Validate keys, resolve paths, fill defaults; returns a new :class:`CalibrationConfig`."""
    check_keys(cfg, CONFIG_KEYS, where)
    out = dict(cfg)
    if not out.get("trials"):
        raise DataError(f"{where}: 'trials' is missing or empty: list at least one training trial CSV")
    for key in ("trials", "validation"):
        out[key] = resolve_paths(out.get(key), folder, key, where)
    # the model keys are read by the one model config (a subject is a YAML path or a thesis name)
    out["model_config"] = flat_model_config(out, folder, where)
    if out.get("subject"):
        out["subject"] = out["model_config"].subject
        if looks_like_path(out["subject"]) and not os.path.exists(out["subject"]):
            raise DataError(f"{where}: subject file {out['subject']} does not exist")
    if isinstance(out.get("model"), str) and looks_like_path(out["model"]):
        out["model"] = resolve_path(out["model"], folder, "model", where)
    free = out.get("calibrate")
    if free is not None:
        out["calibrate"] = [FREE_ENTRY.check(e, where, f"calibrate[{i}].")
                            for i, e in enumerate(Field(list, min_items=1).check(free, "calibrate", where))]
        for i, e in enumerate(out["calibrate"]):
            if e.get("bounds") is not None:
                check_range_pair(e["bounds"], f"calibrate[{i}].bounds", where)
            m = e.get("muscles")
            if m is not None and m != "all":
                Field(list, items=Field(str, choices=MUSCLES), min_items=1).check(m, f"calibrate[{i}].muscles", where)
            out["calibrate"][i] = {k: v for k, v in e.items() if v is not None}
    out["kinematics"] = KINEMATICS.check(out.get("kinematics"), where, "kinematics.")
    out["solver"] = LEAST_SQUARES_SOLVER.check(out.get("solver"), where, "solver.")
    out["target"] = Field(str, "auto", choices=("auto", "inverse_dynamics", "measured")).check(
        out.get("target", "auto"), "target", where)
    out["out"] = resolve_path(out.get("out", "results/calibrate"), folder, "out", where)
    return CalibrationConfig(**{k: v for k, v in out.items() if k in CalibrationConfig.__dataclass_fields__})

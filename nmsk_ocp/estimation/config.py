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
    method: inverse_dynamics             # inverse_dynamics | dynamic (docs/estimation.md)
    estimation: {bias_knot_s: 5.0}       # the dynamic method's sensor settings (EstimationSettings)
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

@dataclasses.dataclass
class EstimationSettings:
    """How the dynamic estimation models the sensors and runs the solver.

    Attributes
    ----------
    angle_sigma_deg : float or None
        Starting white-noise level of the angles [deg]; None: Winter's residual analysis per joint.
    emg_relative_noise, emg_noise_floor : float
        The envelopes' declared noise: ``sigma_m = emg_relative_noise * RMS(emg_m) +
        emg_noise_floor`` [fraction of MVC]. Declared, not re-estimated: with a free excitation
        at every sample, the EMG residual is not a noise estimate (the excitations can take up
        every sample's noise in the directions the joint torques do not see, 4 of 7), so a
        level fitted to it falls towards zero and the fit then trusts the EMG without bound.
    torque_sigma : float
        Starting noise level of measured torques [N m].
    gain_prior_sd, baseline_prior_sd : float
        Priors of the EMG gain (mean 1) [1] and baseline (mean 0) [fraction of MVC].
    crosstalk : bool
        Estimate the neighbour crosstalk of the EMG (prior mean 0, sd ``crosstalk_prior_sd``).
    bias_knot_s : float or None
        Knot spacing of each angle's slow bias [s]; None: no bias.
    bias_prior_sd_deg : float
        Prior sd of the bias coefficients [deg].
    emg_sensors : {"shared", "per_trial"}
        Whether the EMG sensors' parameters are one set for all trials (the same electrodes and
        normalisation) or one per trial.
    start : {"nominal", "inverse_dynamics"}
        Where the free parameters start (``nmsk calibrate``): their nominal values (the priors'
        means), or the inverse-dynamics fit's. Measured on 3 s of the demo squat: 31 Ipopt
        iterations from the nominal values, 149 from the inverse-dynamics fit (whose hip muscles
        sat on their bounds), to the same objective within 1e-5 of it; so ``nominal`` is the default.
    noise_iterations : int
        Solves with the angles' and torques' noise levels re-estimated in between (1: the
        starting levels only); the passes stop early when no level moves by more than 10 %.
    max_iter, tol : Ipopt's.
    ipopt : dict
        Further Ipopt options by their Ipopt names (e.g. ``{mu_strategy: monotone}``).
    """

    angle_sigma_deg: float | None = None
    emg_relative_noise: float = 0.1
    emg_noise_floor: float = 0.005
    torque_sigma: float = 5.0
    gain_prior_sd: float = 0.1
    baseline_prior_sd: float = 0.02
    crosstalk: bool = True
    crosstalk_prior_sd: float = 0.03
    bias_knot_s: float | None = 5.0
    bias_prior_sd_deg: float = 0.5
    emg_sensors: str = "shared"
    start: str = "nominal"
    noise_iterations: int = 2
    max_iter: int = 300
    tol: float = 1e-6
    ipopt: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.emg_sensors not in ("shared", "per_trial"):
            raise DataError(f"estimation emg_sensors must be 'shared' or 'per_trial', got {self.emg_sensors!r}")
        if self.start not in ("nominal", "inverse_dynamics"):
            raise DataError(f"estimation start must be 'nominal' or 'inverse_dynamics', got {self.start!r}")
        if int(self.noise_iterations) < 1:
            raise DataError(f"noise_iterations must be at least 1, got {self.noise_iterations!r}")


#: The keys of a config's ``estimation`` section (the settings' fields).
SETTING_KEYS = tuple(EstimationSettings.__dataclass_fields__)

#: The flat model keys (the one model section's, ``model`` naming the parameters) and the calibration's own.
CONFIG_KEYS = (*FLAT_MODEL_KEYS, "trials", "validation", "calibrate", "kinematics", "target", "method", "estimation",
               "solver", "out")
#: How a calibration fits: torques of the differentiated angles, or the dynamic estimation.
METHODS = ("inverse_dynamics", "dynamic")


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
    method : str
        ``inverse_dynamics`` (torques of the filtered, twice-differentiated angles) or ``dynamic``
        (:mod:`nmsk_ocp.estimation.dynamic`, started from the former).
    estimation : dict
        The dynamic method's settings (:class:`~nmsk_ocp.estimation.dynamic.EstimationSettings` fields).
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
    method: str = "inverse_dynamics"
    estimation: dict = dataclasses.field(default_factory=dict)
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
    out["method"] = Field(str, "inverse_dynamics", choices=METHODS).check(out.get("method", "inverse_dynamics"),
                                                                         "method", where)
    est = Field(dict, {}).check(out.get("estimation") or {}, "estimation", where)
    check_keys(est, SETTING_KEYS, f"{where}: estimation")
    EstimationSettings(**est)                  # the values checked as the run will read them
    out["estimation"] = dict(est)
    out["out"] = resolve_path(out.get("out", "results/calibrate"), folder, "out", where)
    return CalibrationConfig(**{k: v for k, v in out.items() if k in CalibrationConfig.__dataclass_fields__})

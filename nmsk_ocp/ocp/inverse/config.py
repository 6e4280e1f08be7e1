"""The checking half of the ``nmsk identify-strategy`` YAML: every key, type and range, the candidate
goals' types and keys, with no CasADi (or NumPy) imported; :mod:`nmsk_ocp.ocp.inverse.candidates` builds
the candidate goals from the :class:`IdentifyConfig` made here.

Every key is checked before anything is loaded; an unknown key is a
DataError naming the file and the nearest known key. Paths (the trial, a
model YAML, a subject) are relative to the config file's folder, the output
folder to the working directory. The sections (docs/inverse-optimal-control.md
section 4 gives units and defaults)::

    name: identify_demo
    trial: trial.csv.gz             # the measured trial (trial CSV: kinematics, EMG, deck)
    model: model_calibrated.yaml    # a model YAML (e.g. from nmsk calibrate), or a model section
    horizon: {start: 0.0, duration: 2.0}      # s; default the whole trial
    transcription: {scheme: hermite-simpson, n_intervals: 20}
    goals:                          # the candidate goals, without weights
      - {type: effort, exponent: 2}
      - {type: head_stability, quantity: acceleration, axes: xy}
      - {type: posture_tracking, reference_deg: {ankle: 20, knee: -40, hip: 30}, label: posture}
    bounds: {knee: {path_deg: [-90, -5]}}
    initial: {activation: steady}   # the measured angles and speeds; the activations steady or free
    final: measured                 # the measured angles and speeds at the end, or free
    measurement: {cutoff_hz: null, reconstruct: true, angle_sd_deg: 0.2, emg_sd: 0.05}
    kkt: {bound_tolerance: 0.01, rows: controls, interval_margin: 0.5, interval_floor: 0.05,
          determined_width: 0.1, determined_relative_width: 0.5, pure_regularization: 0.01}
    refine: false                   # the bilevel refinement (derivative-free, on the simplex)
    refinement: {max_evaluations: 40, initial_step: 0.5, angle_scale_deg: 1.0, emg_scale: 0.05}
    solver: {max_iter: 1000}
    output: {directory: results/identify_demo, plots: true}

Example
-------
>>> cfg = load_identify_config("configs/identify_strategy_demo.yaml")      # doctest: +SKIP
>>> cfg.labels                                                              # doctest: +SKIP
['effort', 'head_stability', 'posture']
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config.files import read_yaml, resolve_path
from nmsk_ocp.config.keys import check_keys
from nmsk_ocp.config.schema import Field, Section
from nmsk_ocp.model.config import model_config
from nmsk_ocp.ocp.config import SOLVER, TRANSCRIPTION, IpoptOptions, check_goal_type

TOP_KEYS = ("name", "trial", "model", "horizon", "transcription", "goals", "bounds", "initial", "final",
            "measurement", "kkt", "refine", "refinement", "solver", "output")
MEASUREMENT = Section({"cutoff_hz": Field(float, None, lo=0.1, hi=45.0, unit="Hz", nullable=True),
                       "reconstruct": Field(bool, True),
                       "angle_sd_deg": Field(float, 0.2, lo=0.0, lo_open=True, unit="deg"),
                       "emg_sd": Field(float, 0.05, lo=0.0, lo_open=True, unit="(normalized EMG)")})
KKT = Section({"bound_tolerance": Field(float, 0.01, lo=0.0, hi=0.5, unit="(fraction of the bound range)"),
               "rows": Field(str, "controls", choices=("controls", "all")),
               "interval_margin": Field(float, 0.5, lo=0.0, unit="(relative to the best residual)"),
               "interval_floor": Field(float, 0.05, lo=0.0, hi=1.0, unit="(relative residual)"),
               "determined_width": Field(float, 0.1, lo=0.0, hi=1.0, unit="(weight on the simplex)"),
               "determined_relative_width": Field(float, 0.5, lo=0.0, lo_open=True,
                                                  unit="(half-width over the weight)"),
               "pure_regularization": Field(float, 0.01, lo=0.0, unit="(relative to the measurement's)")})
REFINEMENT = Section({"max_evaluations": Field(int, 40, lo=1, hi=100000),
                      "initial_step": Field(float, 0.5, lo=0.0, lo_open=True, unit="(log weight)"),
                      "angle_scale_deg": Field(float, 1.0, lo=0.0, lo_open=True, unit="deg"),
                      "emg_scale": Field(float, 0.05, lo=0.0, lo_open=True, unit="(normalized EMG)")})
INITIAL = Section({"activation": Field(str, "steady", choices=("steady", "free"))})
OUTPUT = Section({"directory": Field(str, None, nullable=True), "plots": Field(bool, True)})
TRANSCRIPTION_DEFAULT = {"scheme": "hermite-simpson", "n_intervals": 50}


@dataclass(frozen=True)
class IdentifyConfig:
    """A checked identification config (see the module docstring); paths absolute."""

    name: str
    trial: str
    model: dict
    start: float | None
    duration: float | None
    transcription: dict
    goals: list
    labels: list
    bounds: dict
    initial_activation: str
    final: str
    measurement: dict
    kkt: dict
    refine: bool
    refinement: dict
    solver: dict
    output: dict
    base_dir: str = "."
    source: str | None = None
    extra: dict = field(default_factory=dict)


def load_identify_config(path) -> IdentifyConfig:
    """Read and check an identification YAML; raise DataError naming the file and the bad key.

    Example
    -------
    >>> load_identify_config("configs/identify_strategy_demo.yaml").refine     # doctest: +SKIP
    False
    """
    path = os.fspath(path)
    d = read_yaml(path, "identification config")
    return identify_config_from_dict(d, base_dir=os.path.dirname(os.path.abspath(path)),
                                     source=os.path.abspath(path))


def _model_section(value, base_dir, where):
    if isinstance(value, str):
        value = {"parameters": value}          # a model YAML (nmsk calibrate's) or a parameter set name
    value = Field(dict, {}).check(value or {}, "model", where)
    model_config(value, base_dir, where)       # checked now, before anything is built
    return value


def _horizon(hz, where):
    if hz is None:
        return None, None
    if isinstance(hz, dict):
        check_keys(hz, ("start", "duration"), f"{where}: horizon")
        start, duration = hz.get("start"), hz.get("duration")
    else:
        start, duration = None, hz
    start = None if start is None else Field(float).check(start, "horizon.start", where)
    duration = None if duration is None else Field(float, lo=0.0, lo_open=True, unit="s").check(
        duration, "horizon.duration", where)
    return start, duration


def _candidates(goals, where):
    if not isinstance(goals, list) or not goals:
        raise DataError(f"{where}: 'goals' must be a list of candidate goals ({{type: ..., <its keys>}}), "
                        f"e.g. [{{type: effort}}, {{type: head_stability}}]")
    out, labels = [], []
    for i, g in enumerate(goals):
        gw = f"{where}: goals[{i}]"
        if not isinstance(g, dict):
            raise DataError(f"{gw}: a goal is a mapping with a 'type'")
        if "weight" in g:
            raise DataError(f"{gw}: a candidate goal takes no weight (the weights are what is identified); "
                            f"remove 'weight'")
        g = dict(g)
        label = g.pop("label", None)
        if label is not None and (not isinstance(label, str) or not label.strip()):
            raise DataError(f"{gw}: label must be a text, got {label!r}")
        check_goal_type(g, gw)                  # its type and keys now; its values when it is built
        label = label or str(g.get("type"))
        base, n = label, 2
        while label in labels:
            label, n = f"{base}_{n}", n + 1
        out.append(g)
        labels.append(label)
    return out, labels


def identify_config_from_dict(d, base_dir=".", source=None) -> IdentifyConfig:
    """Check an identification mapping (the YAML form) and return an :class:`IdentifyConfig`."""
    where = source or "identification config"
    check_keys(d, TOP_KEYS, where)
    if "trial" not in d:
        raise DataError(f"{where}: 'trial' is required (the measured trial CSV)")
    trial = resolve_path(d["trial"], base_dir, "trial", where)
    if not os.path.exists(trial):
        raise DataError(f"{where}: trial: no such file {trial}")
    model = _model_section(d.get("model"), base_dir, where)
    start, duration = _horizon(d.get("horizon"), where)
    transcription = TRANSCRIPTION.check({**TRANSCRIPTION_DEFAULT, **(d.get("transcription") or {})}, where,
                                        "transcription.")
    goals, labels = _candidates(d.get("goals"), where)
    bounds = d.get("bounds") or {}
    if not isinstance(bounds, dict):
        raise DataError(f"{where}: bounds must be a mapping variable -> {{path, initial, final}}")
    initial = INITIAL.check(d.get("initial"), where, "initial.")
    final = d.get("final", "measured")
    if final not in ("measured", "free"):
        raise DataError(f"{where}: final = {final!r}; allowed: measured (the measured angles and speeds at "
                        f"the end), free")
    solver = SOLVER.check(d.get("solver"), where, "solver.")
    try:
        IpoptOptions.from_config(d.get("solver"))
    except (TypeError, ValueError) as e:
        raise DataError(f"{where}: solver: {e}") from None
    name = Field(str).check(d.get("name", os.path.splitext(os.path.basename(source or "identify"))[0]),
                            "name", where)
    return IdentifyConfig(
        name=name, trial=trial, model=model, start=start, duration=duration, transcription=transcription,
        goals=goals, labels=labels, bounds=bounds, initial_activation=initial["activation"], final=final,
        measurement=MEASUREMENT.check(d.get("measurement"), where, "measurement."),
        kkt=KKT.check(d.get("kkt"), where, "kkt."),
        refine=Field(bool, False).check(d.get("refine", False), "refine", where),
        refinement=REFINEMENT.check(d.get("refinement"), where, "refinement."),
        solver={k: v for k, v in (d.get("solver") or {}).items()} if solver is not None else {},
        output=OUTPUT.check(d.get("output"), where, "output."), base_dir=base_dir, source=source)

"""Model parameters: the named parameter sets, the model YAML file, validation.

A model's numbers live in one flat, named vector ``p`` that every CasADi
Function of the model takes as its last input (docs/model.md section 11: parameters
are inputs, so calibration changes ``p`` without rebuilding anything). The
names are dotted paths:

* per muscle: ``GLU.L0`` [m], ``GLU.Ls`` [m], ``GLU.Fiso`` [N],
  ``GLU.alpha0`` [rad], ``GLU.fFT`` [1], and the activation parameters
  ``GLU.delay`` [s], ``GLU.g1``, ``GLU.g2``, ``GLU.G`` [1] (per muscle so that
  a calibration may free them per muscle or shared);
* global: ``curves.kPE``, ``curves.e0``, ``curves.gammaL``, ``curves.Sf``,
  ``curves.Flen``, ``curves.vmax`` [L0/s], ``curves.e0T``,
  ``activation.tau_act`` [s], ``activation.tau_deact`` [s],
  ``energetics.zeta``, ``anthropometry.<segment>.<mass|length|com|gyration>``
  (Table 2.3 fractions, per leg), ``legs``, ``gravity`` [m/s^2],
  ``subject.height`` [m], ``subject.mass`` [kg];
* effect parameters, added by the effects a model switches on.

The YAML form is the one of docs/data-formats.md section 4 (sections ``base``,
``legs``, ``muscles``, ``curves``, ``activation``, ``energetics``,
``anthropometry``), plus ``geometry: {moment_arms: polynomial|length_gradient}``
and ``effects`` (a list of names, or a mapping name -> parameter values).

Example
-------
>>> from nmsk_ocp.model.parameters import load_parameters
>>> P = load_parameters("consistent")
>>> P["VAS.Fiso"]
4530.0
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib import resources

import yaml

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES, SEGMENTS
from nmsk_ocp.config.keys import check_keys
from nmsk_ocp.config.keys import nearest_hint as _nearest


@dataclass(frozen=True)
class ParameterSpec:
    """One named model parameter: default, allowed closed range, unit, meaning."""

    name: str
    default: float
    lower: float
    upper: float
    unit: str
    doc: str

    def check(self, value, where: str):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise DataError(f"{where}: '{self.name}' must be a number ({self.unit}), got {value!r}") from None
        if not (self.lower <= v <= self.upper):
            raise DataError(
                f"{where}: {self.name} = {v:g} is outside its allowed range "
                f"[{self.lower:g}, {self.upper:g}] {self.unit} ({self.doc}); fix the value")
        return v


# Per-muscle keys (model file section `muscles`), allowed ranges and units.
MUSCLE_KEYS = {
    "L0": (0.001, 1.0, "m", "optimal fibre length"),
    # Negative Ls is allowed (docs/benchmarks.md section 1: with a rigid tendon only
    # LMT - Ls matters, so a negative value is a shift of the length polynomial);
    # the compliant tendon refuses it (model.py).
    "Ls": (-0.5, 1.0, "m", "tendon slack length"),
    "Fiso": (0.0, 1.0e5, "N", "maximum isometric force, one leg"),
    "alpha0": (0.0, 1.4, "rad", "pennation angle at optimal fibre length"),
    "fFT": (0.0, 1.0, "1", "fast-twitch fibre fraction"),
    "delay": (0.0, 0.2, "s", "electromechanical delay"),
    "g1": (-0.999, 0.999, "1", "twitch-filter pole coefficient (2.2)"),
    "g2": (-0.999, 0.999, "1", "twitch-filter pole coefficient (2.2)"),
    "G": (-3.0, 0.0, "1", "Lloyd's activation nonlinearity shape (2.5)"),
}
ACTIVATION_MUSCLE_KEYS = ("delay", "g1", "g2", "G")

GLOBAL_SECTIONS = {
    "curves": {
        "kPE": (4.0, 0.1, 20.0, "1", "passive force-length shape factor"),
        "e0": (0.6, 0.05, 2.0, "1", "passive strain at Fiso"),
        "gammaL": (0.6, 0.05, 2.0, "1", "active force-length width"),
        "Sf": (0.3, 0.05, 2.0, "1", "force-velocity shape factor"),
        "Flen": (1.8, 1.05, 3.0, "1", "maximum eccentric force multiplier"),
        "vmax": (10.0, 1.0, 50.0, "L0/s", "maximum contraction velocity"),
        "e0T": (0.033, 0.005, 0.2, "1", "tendon strain at Fiso"),
    },
    "activation": {
        "tau_act": (0.010, 1e-4, 0.2, "s", "activation time constant"),
        "tau_deact": (0.040, 1e-4, 0.5, "s", "deactivation time constant"),
    },
    "energetics": {
        "zeta": (1.5, 1.0, 1.5, "1", "aerobic (1.5) or anaerobic (1.0) factor"),
    },
}
ANTHROPOMETRY_KEYS = {
    "mass": "segment mass / body mass, per leg",
    "length": "segment length / body height",
    "com": "centre of mass from the lower joint / segment length",
    "gyration": "radius of gyration about the CoM / segment length",
}
TOP_KEYS = ("name", "base", "legs", "gravity", "muscles", "curves", "activation",
            "energetics", "anthropometry", "geometry", "effects", "subject", "structure")
GEOMETRY_OPTIONS = {"moment_arms": ("polynomial", "length_gradient")}
#: Structural choices a model file may fix, so that a model written by one command is the same
#: model in every other: the muscle curves, the compliant fibre velocity, the activation switch, and
#: the EMG sampling rate [Hz] the twitch filter's coefficients belong to (the calibration's trials').
STRUCTURE_OPTIONS = {"muscle_model": ("thesis", "degroote2016"), "fibre_velocity": ("inverse", "thelen"),
                     "activation_smoothing": None, "emg_rate_hz": None}


def base_specs() -> dict[str, ParameterSpec]:
    """The specs of every base-model parameter, by flat name (no effects)."""
    specs = {}
    thesis = _read_packaged("thesis")
    for m in MUSCLES:
        for k, (lo, hi, unit, doc) in MUSCLE_KEYS.items():
            if k in ACTIVATION_MUSCLE_KEYS:
                default = thesis["activation"][k]
            else:
                default = thesis["muscles"][m][k]
            specs[f"{m}.{k}"] = ParameterSpec(f"{m}.{k}", float(default), lo, hi, unit, f"{m} {doc}")
    for sec, keys in GLOBAL_SECTIONS.items():
        for k, (default, lo, hi, unit, doc) in keys.items():
            specs[f"{sec}.{k}"] = ParameterSpec(f"{sec}.{k}", default, lo, hi, unit, doc)
    for s in SEGMENTS:
        for k, doc in ANTHROPOMETRY_KEYS.items():
            specs[f"anthropometry.{s}.{k}"] = ParameterSpec(
                f"anthropometry.{s}.{k}", float(thesis["anthropometry"][s][k]), 1e-4, 1.0, "1", f"{s} {doc}")
    specs["legs"] = ParameterSpec("legs", 2.0, 1.0, 2.0, "1", "legs the 7 right-leg muscles stand for")
    specs["gravity"] = ParameterSpec("gravity", 9.81, 0.0, 20.0, "m/s^2", "gravitational acceleration")
    specs["subject.height"] = ParameterSpec("subject.height", 1.75, 0.5, 2.5, "m", "body height")
    specs["subject.mass"] = ParameterSpec("subject.mass", 75.0, 10.0, 300.0, "kg", "body mass")
    return specs


def _read_packaged(name):
    path = resources.files("nmsk_ocp") / "data" / f"{name}.yaml"
    with path.open() as f:
        return yaml.safe_load(f)


#: Parameter sets shipped with the package (nmsk_ocp/data/<name>.yaml).
PARAMETER_SETS = ("thesis", "consistent")
DEFAULT_SET = "consistent"


@dataclass
class ModelParameters:
    """A model's parameter values by flat name, its options and effects.

    ``values`` holds every base parameter (see the module docstring);
    ``options`` the structural choices (``moment_arms``); ``effects`` the
    switched-on effects with the values given for their parameters.
    """

    values: dict
    options: dict = field(default_factory=lambda: {"moment_arms": "polynomial"})
    effects: dict = field(default_factory=dict)
    name: str = "custom"
    source: str | None = None
    #: ``muscle_model``, ``fibre_velocity``, ``activation_smoothing`` when the file fixes them
    structure: dict = field(default_factory=dict)

    def __getitem__(self, key):
        return self.values[key]

    def copy(self, **changes) -> "ModelParameters":
        """A copy with some flat values changed, e.g. ``P.copy(**{"VAS.Fiso": 4000.0})``."""
        specs = base_specs()
        vals = dict(self.values)
        for k, v in changes.items():
            if k not in vals:
                raise DataError(f"unknown parameter '{k}'{_nearest(k, vals)}")
            vals[k] = specs[k].check(v, "ModelParameters.copy") if k in specs else float(v)
        return ModelParameters(vals, dict(self.options), {k: dict(v) for k, v in self.effects.items()},
                               self.name, self.source, dict(self.structure))

    def with_subject(self, height: float, mass: float) -> "ModelParameters":
        """A copy for a subject of ``height`` [m] and ``mass`` [kg]."""
        return self.copy(**{"subject.height": height, "subject.mass": mass})

    def to_dict(self) -> dict:
        """The nested YAML form (every value explicit, per-muscle activation values under muscles)."""
        v = self.values
        out = {"name": self.name, "legs": int(v["legs"]) if float(v["legs"]).is_integer() else v["legs"],
               "gravity": v["gravity"]}
        out["muscles"] = {m: {k: v[f"{m}.{k}"] for k in MUSCLE_KEYS} for m in MUSCLES}
        for sec, keys in GLOBAL_SECTIONS.items():
            out[sec] = {k: v[f"{sec}.{k}"] for k in keys}
        out["anthropometry"] = {s: {k: v[f"anthropometry.{s}.{k}"] for k in ANTHROPOMETRY_KEYS} for s in SEGMENTS}
        out["geometry"] = dict(self.options)
        out["subject"] = {"height": v["subject.height"], "mass": v["subject.mass"]}
        if self.effects:
            out["effects"] = {k: dict(p) for k, p in self.effects.items()}
        if self.structure:
            out["structure"] = dict(self.structure)
        return out

    def save(self, path):
        """Write the model YAML (loadable by :func:`load_parameters`)."""
        with open(path, "w") as f:
            f.write(f"# nmsk_ocp model file ({self.name}); units: m, N, rad, s; see docs/data-formats.md section 4\n")
            yaml.safe_dump(_plain(self.to_dict()), f, sort_keys=False, default_flow_style=None)


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if hasattr(obj, "item"):
        return obj.item()
    return obj


def load_parameters(spec="consistent", _seen=()) -> ModelParameters:
    """Load a parameter set by name (``thesis``, ``consistent``) or a model YAML path.

    Unknown keys and out-of-range values raise :class:`~nmsk_ocp.base.errors.DataError`
    naming the file, the key and the allowed range.

    Example
    -------
    >>> P = load_parameters("thesis")
    >>> P["SOL.Ls"]
    0.4125
    """
    if isinstance(spec, ModelParameters):
        return spec
    if isinstance(spec, dict):
        return parameters_from_dict(spec, "<dict>", _seen)
    spec = str(spec)
    if spec in PARAMETER_SETS:
        P = parameters_from_dict(_read_packaged(spec), f"parameter set '{spec}'", _seen)
        P.name = spec
        return P
    if not os.path.exists(spec):
        raise DataError(f"model '{spec}' is neither a parameter set ({', '.join(PARAMETER_SETS)}) "
                        f"nor an existing YAML file")
    from nmsk_ocp.config.files import parse_yaml, read_text
    d = parse_yaml(read_text(spec, "model"), spec) or {}
    P = parameters_from_dict(d, spec, _seen, folder=os.path.dirname(os.path.abspath(spec)))
    P.source = os.path.abspath(spec)
    return P


def parameters_from_dict(d: dict, where: str = "<dict>", _seen=(), folder=".") -> ModelParameters:
    """Build :class:`ModelParameters` from the nested YAML form, validating every key."""
    check_keys(d, TOP_KEYS, where)
    base = d.get("base")
    if base is not None:
        if base in _seen:
            raise DataError(f"{where}: 'base: {base}' refers back to itself")
        if not isinstance(base, str) or not base.strip():
            raise DataError(f"{where}: base must name a parameter set ({', '.join(PARAMETER_SETS)}) or a model "
                            f"YAML, got {base!r}")
        base_path = base if base in PARAMETER_SETS or os.path.isabs(str(base)) else os.path.join(folder, str(base))
        try:
            P = load_parameters(base_path, _seen + (base,))
        except DataError as e:
            raise DataError(f"{where}: base: {e}") from None
        values, options, effects = dict(P.values), dict(P.options), dict(P.effects)
        structure = dict(P.structure)
    else:
        values = {k: s.default for k, s in base_specs().items()}
        options, effects, structure = {"moment_arms": "polynomial"}, {}, {}
    specs = base_specs()
    for key in ("legs", "gravity"):
        if key in d:
            values[key] = specs[key].check(d[key], f"{where}: {key}")
    act = d.get("activation", {}) or {}
    check_keys(act, list(GLOBAL_SECTIONS["activation"]) + list(ACTIVATION_MUSCLE_KEYS), f"{where}: activation")
    for k, val in act.items():
        if k in ACTIVATION_MUSCLE_KEYS:
            for m in MUSCLES:
                values[f"{m}.{k}"] = specs[f"{m}.{k}"].check(val, f"{where}: activation.{k}")
    for sec in GLOBAL_SECTIONS:
        sd = d.get(sec, {}) or {}
        if sec != "activation":
            check_keys(sd, GLOBAL_SECTIONS[sec], f"{where}: {sec}")
        for k, val in sd.items():
            if k in GLOBAL_SECTIONS[sec]:
                values[f"{sec}.{k}"] = specs[f"{sec}.{k}"].check(val, f"{where}: {sec}.{k}")
    # sections of groups (a muscle, a segment) of values; the value's name is prefix + group.key
    for sec, groups, keys, prefix in (("muscles", MUSCLES, MUSCLE_KEYS, ""),
                                      ("anthropometry", SEGMENTS, ANTHROPOMETRY_KEYS, "anthropometry.")):
        section = d.get(sec, {}) or {}
        check_keys(section, groups, f"{where}: {sec}")
        for g, gd in section.items():
            check_keys(gd, keys, f"{where}: {sec}.{g}")
            for k, val in gd.items():
                values[f"{prefix}{g}.{k}"] = specs[f"{prefix}{g}.{k}"].check(val, f"{where}: {sec}.{g}.{k}")
    geo = d.get("geometry", {}) or {}
    check_keys(geo, GEOMETRY_OPTIONS, f"{where}: geometry")
    for k, val in geo.items():
        if val not in GEOMETRY_OPTIONS[k]:
            raise DataError(f"{where}: geometry.{k} = {val!r}; allowed: {', '.join(GEOMETRY_OPTIONS[k])}")
        options[k] = val
    sub = d.get("subject", {}) or {}
    check_keys(sub, ("height", "mass"), f"{where}: subject")
    for k, val in sub.items():
        values[f"subject.{k}"] = specs[f"subject.{k}"].check(val, f"{where}: subject.{k}")
    eff = d.get("effects")
    if eff:
        if isinstance(eff, (list, tuple)):
            eff = {str(e): {} for e in eff}
        if not isinstance(eff, dict):
            raise DataError(f"{where}: effects must be a list of names or a mapping name -> parameters")
        for name, pv in eff.items():
            effects[str(name)] = dict(pv or {})
    st = d.get("structure", {}) or {}
    check_keys(st, STRUCTURE_OPTIONS, f"{where}: structure")
    for k, val in st.items():
        allowed = STRUCTURE_OPTIONS[k]
        if allowed is None:
            if val is not None and (isinstance(val, bool) or not isinstance(val, (int, float)) or val <= 0):
                raise DataError(f"{where}: structure.{k} must be a positive number or null, got {val!r}")
        elif val not in allowed:
            raise DataError(f"{where}: structure.{k} = {val!r}; allowed: {', '.join(allowed)}")
        structure[k] = val
    return ModelParameters(values, options, effects, str(d.get("name", base or "custom")), None, structure)

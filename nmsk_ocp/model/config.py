"""The model section of every command's config, and the one way to build a Model from it.

Two YAML forms exist and both are kept:

- nested, as in ``nmsk ocp`` and ``nmsk codegen`` configs::

    model: {parameters: consistent, subject: S1.yaml, effects: [tendon_compliance], muscle_model: thesis}

- flat, at the top of ``nmsk calibrate``, ``nmsk diagnose`` and study cases::

    subject: S1.yaml
    model: consistent           # the parameter set or model YAML
    effects: [activation_dynamics]   # or a mapping name -> initial values
    muscle_model: thesis

Both become one frozen :class:`ModelConfig`, and :meth:`ModelConfig.build` is
the only place a config turns into a :class:`~nmsk_ocp.model.Model`, so a model
section means the same model in every command.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.registry import check_effect_name
from nmsk_ocp.config.files import looks_like_path, resolve_path
from nmsk_ocp.config.keys import check_keys, nearest_hint
from nmsk_ocp.config.schema import check_number

#: Keys of the nested ``model:`` section.
MODEL_KEYS = ("parameters", "subject", "height", "mass", "effects", "muscle_model", "moment_arms",
              "activation_smoothing", "fibre_velocity")
#: Model keys that the flat form allows at the top of a config (``model`` names the parameters).
FLAT_MODEL_KEYS = ("model", "subject", "height", "mass", "effects", "muscle_model", "moment_arms",
                   "activation_smoothing", "fibre_velocity")
MUSCLE_MODELS = ("thesis", "degroote2016")
MOMENT_ARMS = ("polynomial", "length_gradient")
FIBRE_VELOCITY = ("inverse", "thelen")


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """A checked model section (every path absolute).

    Attributes
    ----------
    parameters : str or None
        A parameter set name (``consistent``, ``thesis``) or a model YAML path; None: the
        subject's ``model`` if it names one, else ``consistent``.
    subject : str or None
        A subject YAML path or a thesis subject name (``S1`` ... ``S7``).
    height, mass : float or None
        Body height [m] and mass [kg], overriding the subject's.
    effects : tuple of str
        Effects switched on in addition to the model file's.
    effect_values : mapping
        Initial values of effect parameters, ``{effect: {parameter: value}}``.
    muscle_model, moment_arms, fibre_velocity, activation_smoothing : optional
        Structural choices; None keeps the model file's (see :func:`nmsk_ocp.model.build_model`).

    Example
    -------
    >>> cfg = model_config({"parameters": "thesis", "height": 1.55, "mass": 46.0})
    >>> cfg.build().function_names[:1]          # doctest: +SKIP
    ['musculotendon']
    """

    parameters: str | None = None
    subject: str | None = None
    height: float | None = None
    mass: float | None = None
    effects: tuple = ()
    effect_values: Mapping = dataclasses.field(default_factory=lambda: MappingProxyType({}))
    muscle_model: str | None = None
    moment_arms: str | None = None
    fibre_velocity: str | None = None
    activation_smoothing: float | None = None

    def load_subject(self):
        """The :class:`~nmsk_ocp.model.subject.Subject` named by ``subject`` (None without one)."""
        if self.subject is None:
            return None
        from nmsk_ocp.model.subject import THESIS_SUBJECTS, load_subject
        if self.subject in THESIS_SUBJECTS:
            return THESIS_SUBJECTS[self.subject]
        return load_subject(self.subject)

    def load_parameters(self, subject=None):
        """The :class:`~nmsk_ocp.model.parameters.ModelParameters` this section starts from."""
        from nmsk_ocp.model.parameters import load_parameters
        spec = self.parameters or (subject.model if subject is not None and subject.model else "consistent")
        P = load_parameters(spec)
        if self.effect_values:
            P = P.copy()
            for name, values in self.effect_values.items():
                P.effects[name] = {**P.effects.get(name, {}), **dict(values)}
        return P

    def with_effects(self, *effects) -> "ModelConfig":
        """The same section with more effects switched on."""
        return dataclasses.replace(self, effects=tuple(dict.fromkeys(self.effects + tuple(effects))))

    def build(self, parameters=None, subject=None):
        """The :class:`~nmsk_ocp.model.Model` of this section.

        ``parameters`` (ModelParameters) replaces the loaded ones, e.g. a calibrated
        copy; ``subject`` (a Subject) replaces the one the section names.
        """
        from nmsk_ocp.model.assembly import build_model
        subject = subject if subject is not None else self.load_subject()
        P = parameters if parameters is not None else self.load_parameters(subject)
        return build_model(P, subject, self.effects, height=self.height, mass=self.mass,
                           moment_arms=self.moment_arms, fibre_velocity=self.fibre_velocity,
                           activation_smoothing=self.activation_smoothing, muscle_model=self.muscle_model)


def _choice(value, where, key, allowed):
    if value not in allowed:
        raise DataError(f"{where}: {key} = {value!r}; allowed: {', '.join(allowed)}"
                        + (nearest_hint(value, allowed) if isinstance(value, str) else ""))
    return value


def model_config(section, folder: str = ".", where: str = "config", prefix: str = "model.") -> ModelConfig:
    """Check a nested ``model:`` section and return its :class:`ModelConfig`.

    Paths are resolved against ``folder`` (the config file's); errors name
    ``where`` and the dotted key (``prefix`` + key).

    Example
    -------
    >>> model_config({"parameters": "consistent", "effects": ["tendon_compliance"]}).effects
    ('tendon_compliance',)
    """
    section = {} if section is None else section
    check_keys(section, MODEL_KEYS, f"{where}: {prefix.rstrip('.') or 'model'}")
    kw = {}
    params = section.get("parameters")
    if params is not None:
        if not isinstance(params, str):
            raise DataError(f"{where}: {prefix}parameters must be a parameter set name or a model YAML path, "
                            f"got {params!r}")
        kw["parameters"] = resolve_path(params, folder, f"{prefix}parameters", where) if looks_like_path(params) \
            else params
    subj = section.get("subject")
    if subj is not None:
        if not isinstance(subj, str):
            raise DataError(f"{where}: {prefix}subject must be a subject YAML path or a thesis subject name, "
                            f"got {subj!r}")
        from nmsk_ocp.model.subject import THESIS_SUBJECTS
        kw["subject"] = subj if subj in THESIS_SUBJECTS and not looks_like_path(subj) \
            else resolve_path(subj, folder, f"{prefix}subject", where)
    if section.get("height") is not None:
        kw["height"] = check_number(section["height"], f"{prefix}height", where, "m", 0.5, 2.5)
    if section.get("mass") is not None:
        kw["mass"] = check_number(section["mass"], f"{prefix}mass", where, "kg", 10.0, 250.0)
    effects = section.get("effects")
    if effects is not None:
        if isinstance(effects, str):
            raise DataError(f"{where}: {prefix}effects must be a list of effect names (e.g. [{effects}]), "
                            f"got the string {effects!r}")
        if isinstance(effects, Mapping):
            values = {}
            for name, v in effects.items():
                if v is not None and not isinstance(v, Mapping):
                    raise DataError(f"{where}: {prefix}effects.{name} must map parameter names to values, got {v!r}")
                values[str(name)] = MappingProxyType(dict(v or {}))
            kw["effect_values"] = MappingProxyType(values)
            effects = list(effects)
        if not isinstance(effects, (list, tuple)) or not all(isinstance(e, str) for e in effects):
            raise DataError(f"{where}: {prefix}effects must be a list of effect names, got {effects!r}")
        for e in effects:
            check_effect_name(e)
        kw["effects"] = tuple(effects)
    if section.get("muscle_model") is not None:
        kw["muscle_model"] = _choice(section["muscle_model"], where, f"{prefix}muscle_model", MUSCLE_MODELS)
    if section.get("moment_arms") is not None:
        kw["moment_arms"] = _choice(section["moment_arms"], where, f"{prefix}moment_arms", MOMENT_ARMS)
    if section.get("fibre_velocity") is not None:
        kw["fibre_velocity"] = _choice(section["fibre_velocity"], where, f"{prefix}fibre_velocity", FIBRE_VELOCITY)
    if section.get("activation_smoothing") is not None:
        kw["activation_smoothing"] = check_number(section["activation_smoothing"], f"{prefix}activation_smoothing",
                                                  where, "(tanh width)", 1e-6, 10.0)
    return ModelConfig(**kw)


def flat_model_config(cfg: Mapping, folder: str = ".", where: str = "config") -> ModelConfig:
    """The :class:`ModelConfig` of a flat config (``model`` names the parameters at the top level)."""
    section = {("parameters" if k == "model" else k): cfg[k] for k in FLAT_MODEL_KEYS if cfg.get(k) is not None}
    return model_config(section, folder, where, prefix="")

"""Effects: named, switchable model extensions (the diagnosis loop's vocabulary).

An effect is a small class with a ``name``, its ``parameters`` (each with a
default and bounds) and the symbolic change it makes to the model, through
one or more of these hooks (all optional):

* ``tendon = "compliant"``: the fibre lengths become states (model.md section 3);
* ``activation_dynamics = True``: the first-order activation dynamics sit
  between the twitch filter and Lloyd's nonlinearity;
* ``joint_torque(model, q, qdot) -> SX (3,)``: a joint moment [N m] added to
  the muscles' (whole-body value, not multiplied by ``legs``);
* ``segments(model, seg) -> seg``: changes the skeleton's segment properties;
* ``fiso_factor(model) -> SX (7,)``: multiplies each muscle's Fiso;
* ``activation_series(model, A, E, p, dt) -> A``: changes the activations over a trial.

Parameters are declared as ``(short_name, default, lower, upper, unit, doc)``
and live in the model's vector ``p`` as ``"<effect>.<short_name>"``, read in a
hook with ``model.P("<effect>.<short_name>")``.

Example: a user effect, registered and switched on by name
----------------------------------------------------------
>>> import casadi as ca
>>> from nmsk_ocp.effects import Effect, register_effect
>>> class AnkleSpring(Effect):
...     name = "ankle_spring"
...     description = "a linear spring at the ankle"
...     parameters = (("k", 0.0, 0.0, 500.0, "N m/rad", "ankle stiffness"),)
...     def joint_torque(self, model, q, qdot):
...         return ca.vertcat(-model.P("ankle_spring.k") * q[0], 0, 0)
>>> register_effect(AnkleSpring)
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", effects=["ankle_spring"])
>>> "ankle_spring.k" in model.names
True
"""

from __future__ import annotations

import difflib

from .errors import DataError
from .parameters import ParameterSpec


class Effect:
    """Base class of model effects; see the module docstring for the hooks."""

    name: str = ""
    description: str = ""
    parameters: tuple = ()

    def parameter_specs(self) -> list[ParameterSpec]:
        """The effect's parameters as :class:`ParameterSpec` with full names ``<effect>.<name>``."""
        return [ParameterSpec(f"{self.name}.{n}", float(d), float(lo), float(hi), unit, doc)
                for (n, d, lo, hi, unit, doc) in self.parameters]

    def __repr__(self):
        return f"<effect {self.name}>"


class TendonCompliance(Effect):
    """The compliant tendon of model.md section 3 instead of the rigid one (fibre length a state)."""

    name = "tendon_compliance"
    description = "compliant tendon (fibre lengths become states), model.md section 3"
    tendon = "compliant"


class ActivationDynamics(Effect):
    """First-order activation dynamics (2.3-2.4) between excitation and activation."""

    name = "activation_dynamics"
    description = "first-order activation dynamics (2.3-2.4) between excitation and activation"
    activation_dynamics = True


_REGISTRY: dict[str, type] = {}


def register_effect(cls, replace: bool = False):
    """Make an :class:`Effect` subclass available by its ``name`` (in YAML ``effects: [...]``)."""
    if not getattr(cls, "name", ""):
        raise ValueError("an effect needs a non-empty class attribute 'name'")
    if cls.name in _REGISTRY and not replace and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"an effect named '{cls.name}' is already registered (pass replace=True)")
    _REGISTRY[cls.name] = cls
    return cls


def available_effects() -> list[str]:
    """Names of the registered effects."""
    return list(_REGISTRY)


def get_effect(name) -> Effect:
    """An instance of the effect ``name``; unknown names are an error naming the nearest one."""
    if isinstance(name, Effect):
        return name
    if isinstance(name, type) and issubclass(name, Effect):
        return name()
    if name not in _REGISTRY:
        m = difflib.get_close_matches(str(name), list(_REGISTRY), n=1, cutoff=0.4)
        hint = f"; did you mean '{m[0]}'?" if m else ""
        raise DataError(f"unknown effect '{name}'{hint} Known effects: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]()


def resolve_effects(effects, from_file=None) -> list[Effect]:
    """Effect instances for the names given and those a model file switches on (no duplicates)."""
    names = list(from_file or {}) + [e for e in (effects or ())]
    out, seen = [], set()
    for e in names:
        inst = get_effect(e)
        if inst.name not in seen:
            seen.add(inst.name)
            out.append(inst)
    return out


for _cls in (TendonCompliance, ActivationDynamics):
    register_effect(_cls)

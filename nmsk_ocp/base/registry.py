"""The names a config is checked against, as plain data: effects, goal types and their YAML keys,
the diagnosis's default parameter hypotheses, tendon dynamics.

Checking a config must not build anything, so it must not import CasADi, SciPy or matplotlib
(docs/benchmarks.md: validating a config in a fresh process). The classes that carry these
names live in heavy modules (:mod:`nmsk_ocp.model.effects`, :mod:`nmsk_ocp.ocp.goals`); they check
themselves against this module when they are imported, and the tests assert both sides hold
the same names, so the two cannot drift apart.

Example
-------
>>> from nmsk_ocp.base.registry import check_effect_name, effect_names
>>> effect_names()[:2]
['electromechanical_delay', 'activation_nonlinearity']
>>> check_effect_name("fatigue")
'fatigue'
"""

from __future__ import annotations

import difflib

from nmsk_ocp.base.errors import DataError

#: The effects library, in the order of its table (docs/effects.md section 2): the ``name`` of each
#: class of :data:`nmsk_ocp.model.effects.LIBRARY`.
LIBRARY_EFFECTS = ("electromechanical_delay", "activation_nonlinearity", "activation_dynamics", "tendon_compliance",
                   "fatigue", "passive_joint_moment", "joint_damping", "segment_inertia", "muscle_geometry",
                   "unmodelled_muscle")

#: The diagnosis's measurement hypotheses: the ``name`` of each class of
#: :data:`nmsk_ocp.model.measurement_effects.MEASUREMENT_EFFECTS`, in the order they are fitted.
#: They are effects a model file may switch on, though not in the library (not physical candidates).
MEASUREMENT_NAMES = ("emg_offset", "emg_crosstalk")

#: Every effect name known in this process: the library's, the measurement effects', then those
#: of :func:`nmsk_ocp.model.effects.register_effect` (which adds them here through :func:`add_effect_name`).
_effect_names: dict[str, None] = dict.fromkeys(LIBRARY_EFFECTS + MEASUREMENT_NAMES)

#: YAML ``type`` of each goal of :data:`nmsk_ocp.ocp.goals.GOAL_TYPES` -> the keys its mapping may
#: hold (``type``, the class's keyword arguments, and the config's own forms: ``reference_deg``,
#: a ``trial`` path and its ``cutoff_hz``).
GOAL_KEYS = {
    "effort": ("type", "weight", "exponent", "target", "muscles", "pcsa_weighting", "scale"),
    "metabolic_energy": ("type", "weight", "per_mass"),
    "posture_tracking": ("type", "weight", "reference", "joints", "reference_deg"),
    "kinematics_tracking": ("type", "weight", "joints", "trial", "cutoff_hz"),
    "emg_tracking": ("type", "weight", "target", "muscles", "clock", "trial"),
    "head_stability": ("type", "weight", "quantity", "axes"),
    "co_contraction": ("type", "weight", "joints"),
    "joint_stiffness": ("type", "weight", "minimum", "gamma"),
}
GOAL_NAMES = tuple(GOAL_KEYS)

#: The prefix of a diagnosis's parameter hypothesis (``parameter:curves.vmax``), and the parameter
#: hypotheses it tries by default (:mod:`nmsk_ocp.diagnosis.hypotheses` explains the choice).
PARAMETER_PREFIX = "parameter:"
DEFAULT_PARAMETERS = ("curves.vmax", "curves.gammaL", "curves.e0", "curves.kPE", "curves.Sf", "curves.Flen",
                      "L0", "Ls")

#: How an optimal-control problem states the compliant tendon's dynamics.
TENDON_DYNAMICS = ("implicit", "explicit")


def effect_names() -> list[str]:
    """Names of the effects known in this process (the library's first)."""
    return list(_effect_names)


def add_effect_name(name: str) -> None:
    """Make ``name`` a known effect name (called by :func:`nmsk_ocp.model.effects.register_effect`)."""
    _effect_names[name] = None


def unknown_effect_error(name) -> DataError:
    """The error for an effect name that is not known, naming the nearest known one."""
    known = effect_names()
    m = difflib.get_close_matches(str(name), known, n=1, cutoff=0.4)
    hint = f"; did you mean '{m[0]}'?" if m else ""
    return DataError(f"unknown effect '{name}'{hint} Known effects: {', '.join(known)}")


def check_effect_name(name) -> str:
    """``name`` if it is a known effect name; else :func:`unknown_effect_error`."""
    if not isinstance(name, str) or name not in _effect_names:
        raise unknown_effect_error(name)
    return name


def check_library(kind: str, names, expected) -> None:
    """Raise ImportError when the classes' ``names`` differ from this module's ``expected`` ones."""
    if tuple(names) != tuple(expected):
        raise ImportError(f"the {kind} classes ({', '.join(names)}) differ from nmsk_ocp.base.registry's names "
                          f"({', '.join(expected)}): update both together")

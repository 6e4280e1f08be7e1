"""The diagnosis's candidate explanations: effects of the library and hypotheses on the model's own
named parameters (``parameter:<name>``), with their bounds from the parameter specs."""

from __future__ import annotations

from dataclasses import dataclass

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.estimation.calibration import FreeParameter
from nmsk_ocp.model.effects import get_effect
from nmsk_ocp.model.measurement_effects import MEASUREMENT_EFFECTS

#: Muscles crossing each joint (for the activation-level regressor).
CROSSING = {"ankle": ("TA", "GAS", "SOL"), "knee": ("RF", "VAS", "BF", "GAS"), "hip": ("GLU", "RF", "BF")}

#: The prefix of a parameter hypothesis's name.
PARAMETER_PREFIX = "parameter:"

#: The default parameter hypotheses: the muscle curves' shape parameters and the per-muscle
#: optimal fibre and tendon slack lengths. (Anthropometry is left out by default: it moves the
#: inverse-dynamics target itself, so its held-out error is measured against another target;
#: a lighter HAT shrinks every torque and with it every residual.)
DEFAULT_PARAMETERS = ("curves.vmax", "curves.gammaL", "curves.e0", "curves.kPE", "curves.Sf", "curves.Flen",
                      "L0", "Ls")

#: Per-muscle groups freed as a scale of the nominal value (bounds) or a shift from it (bounds [m]);
#: other per-muscle keys are freed as values within their specs' bounds.
GROUP_SCALE = {"L0": (0.7, 1.3)}
GROUP_SHIFT = {"Ls": (-0.03, 0.03)}
#: Anthropometric fractions are freed within this relative band around nominal (and their specs):
#: tables of segment parameters differ by 10-20% between sources (Winter; de Leva), and the
#: specs' own range (0 to 1 of body mass or height) would let a segment all but vanish.
ANTHROPOMETRY_BAND = 0.25

#: Greedy selection tries at most this many of the best single hypotheses at each step.
GREEDY_CANDIDATES = 6

#: Two hypotheses rank together when the parts of the held-out residual their fits explain
#: have at least this cosine similarity.
RANK_TOGETHER_SIMILARITY = 0.9


@dataclass(frozen=True)
class Hypothesis:
    """One candidate explanation: effects switched on and base parameters freed.

    ``name`` is the effect's name or ``parameter:<name>``; ``effects`` the effect names it
    switches on; ``free`` the extra :class:`~nmsk_ocp.estimation.calibration.FreeParameter` s (base
    parameters) it frees; ``kind`` ``"effect"``, ``"parameter"`` or ``"measurement"``;
    ``signature`` the residual pattern it explains (as an effect's); ``bounds``
    ``((name, lower, upper), ...)`` narrows the bounds of its effects' parameters (as the
    data require: :func:`measurement_hypothesis`).
    """

    name: str
    effects: tuple = ()
    free: tuple = ()
    kind: str = "effect"
    signature: str = ""
    bounds: tuple = ()


#: The residual pattern a parameter hypothesis explains, by parameter (evidence text).
_PARAMETER_SIGNATURE = {"curves.vmax": "velocity", "curves.Sf": "velocity", "curves.Flen": "velocity",
                        "curves.gammaL": "angle", "curves.e0": "angle", "curves.kPE": "angle", "L0": "angle",
                        "Ls": "angle", "curves.e0T": "velocity", "delay": "lag", "G": "activation",
                        "activation.tau_act": "lag", "activation.tau_deact": "lag"}


def effect_hypothesis(name) -> Hypothesis:
    """The hypothesis "the model lacks effect ``name``"."""
    eff = get_effect(name)
    return Hypothesis(eff.name, (eff.name,), (), "effect", getattr(eff, "signature", ""))


#: The measurement hypotheses (:mod:`nmsk_ocp.model.measurement_effects`), fitted and reported apart
#: from the physical ones, and applied as corrections when significant.
MEASUREMENT_HYPOTHESES = tuple(c.name for c in MEASUREMENT_EFFECTS)


#: The percentile of a channel's envelope [%] that bounds its baseline from above.
ENVELOPE_FLOOR_PERCENTILE = 1.0


def envelope_floors(trials) -> dict:
    """Per EMG channel, the quietest level of its envelope over ``trials`` (the
    :data:`ENVELOPE_FLOOR_PERCENTILE` th percentile, fraction of MVC).

    Example
    -------
    >>> envelope_floors(calibration_trials)["SOL"]          # doctest: +SKIP
    0.012
    """
    import numpy as np
    E = np.hstack([np.asarray(t.emg, float) for t in trials])
    return dict(zip(MUSCLES, map(float, np.percentile(E, ENVELOPE_FLOOR_PERCENTILE, axis=1))))


def measurement_hypothesis(name, trials=None) -> Hypothesis:
    """The hypothesis "the recording adds ``name``" (``emg_offset``, ``emg_crosstalk``), of kind
    ``"measurement"``.

    With ``trials`` (the trials it is fitted on), a channel's baseline is bounded above by the
    quietest level of its envelope there (:func:`envelope_floors`): a larger baseline would
    leave a negative excitation once subtracted. Without that bound seven baselines mimic
    physical effects: on data with no baseline at all, one 10 s squat fitted RF's, TA's and
    GAS's at 0.05 MVC, where their envelopes never fall below 0.012, and took a hidden passive
    joint moment's residual.

    Example
    -------
    >>> h = measurement_hypothesis("emg_offset")
    >>> h.kind, h.effects
    ('measurement', ('emg_offset',))
    """
    if name not in MEASUREMENT_HYPOTHESES:
        raise DataError(f"unknown measurement hypothesis '{name}'; known: {', '.join(MEASUREMENT_HYPOTHESES)}")
    eff = get_effect(name)
    bounds = ()
    if name == "emg_offset" and trials:
        specs = {s.name: s for s in eff.parameter_specs()}
        floors = envelope_floors(trials)
        bounds = tuple((s.name, s.lower, min(s.upper, max(floors[m], s.lower + 1e-6)))
                       for m, s in ((m, specs[f"{name}.{m}"]) for m in floors))
    return Hypothesis(eff.name, (eff.name,), (), "measurement", eff.signature, bounds)


def parameter_hypothesis(model, name) -> Hypothesis:
    """The hypothesis "parameter (group) ``name`` is wrong", freed in ``model`` (the base model).

    ``name`` (with or without the ``parameter:`` prefix) is a flat parameter name
    (``curves.vmax``, ``VAS.L0``), a per-muscle key (``L0``: 7 scales in [0.7, 1.3]; ``Ls``:
    7 shifts of +-3 cm; any other, e.g. ``delay``: 7 values within its spec) or a group
    prefix (``anthropometry.hat``: every parameter under it). Values are bounded by the
    parameter specs (:func:`nmsk_ocp.model.parameters.base_specs`).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> h = parameter_hypothesis(nm.build_model(), "L0")
    >>> h.name, len(h.free), h.free[0].scale
    ('parameter:L0', 7, True)
    """
    from nmsk_ocp.model.parameters import MUSCLE_KEYS
    key = name[len(PARAMETER_PREFIX):] if str(name).startswith(PARAMETER_PREFIX) else str(name)
    free = []
    if key in MUSCLE_KEYS:
        for m in MUSCLES:
            t = f"{m}.{key}"
            s = model.specs[t]
            nominal = float(model.p0[model.index[t]])
            if key in GROUP_SCALE:
                free.append(FreeParameter(t, (t,), True, *GROUP_SCALE[key]))
            elif key in GROUP_SHIFT:
                lo, hi = GROUP_SHIFT[key]
                free.append(FreeParameter(t, (t,), False, max(s.lower, nominal + lo), min(s.upper, nominal + hi)))
            else:
                free.append(FreeParameter(t, (t,), False, s.lower, s.upper))
    else:
        members = [key] if key in model.index else [n for n in model.names if n.startswith(key + ".")]
        if not members:
            from nmsk_ocp.config.keys import nearest_hint
            raise DataError(f"unknown parameter hypothesis '{name}'"
                            f"{nearest_hint(key, sorted(MUSCLE_KEYS) + model.names)}")
        for t in members:
            s = model.specs[t]
            lo, hi = s.lower, s.upper
            if t.startswith("anthropometry."):
                nominal = float(model.p0[model.index[t]])
                lo, hi = max(lo, nominal * (1 - ANTHROPOMETRY_BAND)), min(hi, nominal * (1 + ANTHROPOMETRY_BAND))
            free.append(FreeParameter(t, (t,), False, lo, hi))
    sig = _PARAMETER_SIGNATURE.get(key, _PARAMETER_SIGNATURE.get(key.split(".", 1)[-1], ""))
    if key.startswith("anthropometry."):
        sig = "acceleration"
    return Hypothesis(PARAMETER_PREFIX + key, (), tuple(free), "parameter", sig)


def dependence(model, names) -> dict:
    """Which of ``names`` (flat parameter names) the model's parts depend on: ``"torques"``
    (joint torques), ``"target"`` (inverse dynamics), ``"activation"`` (the EMG-to-activation
    chain, effects' activation hooks included); each a set."""
    import casadi as ca
    out = {"activation": set(names) & set(model.activation_parameter_names)}
    for part, fname in (("torques", "joint_torques"), ("target", "inverse_dynamics")):
        f = model.function(fname)
        ins = f.sx_in()
        expr = f.call(ins)[0]
        out[part] = {n for n in names if ca.depends_on(expr, ins[-1][model.index[n]])}
    return out


def enters(model, names) -> list[str]:
    """Those of ``names`` that the model's torques, inverse dynamics or activation chain depend on."""
    dep = dependence(model, names)
    used = dep["activation"] | dep["torques"] | dep["target"]
    return [n for n in names if n in used]


@dataclass
class Criterion:
    """When a hypothesis counts as significant (see the module docstring)."""

    min_improvement: float = 0.03
    bic_margin: float = 10.0
    cutoff_hz: float = 6.0

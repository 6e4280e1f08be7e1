"""Truth models for the synthetic data: a thesis subject's model with hidden Fiso scales, hidden
effects and parameter-level truths drawn from realistic ranges (what the diagnosis tests hide).

Example
-------
>>> from nmsk_ocp.synth.truths import truth_model
>>> from nmsk_ocp.model.subject import THESIS_SUBJECTS
>>> truth_model(THESIS_SUBJECTS["S1"], fiso_scale={"VAS": 0.9}).function_names[:1]    # doctest: +SKIP
"""

from __future__ import annotations

import os

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.synth.specs import NoiseSpec


def subject_from(entry, folder):
    from nmsk_ocp.model.subject import THESIS_SUBJECTS, Subject, load_subject
    if isinstance(entry, dict):
        return Subject(**entry)
    if entry in THESIS_SUBJECTS:
        return THESIS_SUBJECTS[entry]
    path = entry if os.path.isabs(entry) else os.path.join(folder, entry)
    return load_subject(path)


def truth_model(subject, model="consistent", effects=None, fiso_scale=None, parameters=None):
    """The truth model of a synthetic subject: a parameter set, per-muscle ``Fiso`` scales,
    flat parameter overrides and truth-side effects (a mapping name -> parameter values)."""
    from nmsk_ocp.model.assembly import build_model
    from nmsk_ocp.model.parameters import load_parameters
    P = load_parameters(model).with_subject(subject.height, subject.mass)
    changes = dict(parameters or {})
    for m, sc in (fiso_scale or {}).items():
        if m not in MUSCLES:
            raise DataError(f"fiso_scale: unknown muscle '{m}'; muscles: {', '.join(MUSCLES)}")
        changes[f"{m}.Fiso"] = P[f"{m}.Fiso"] * float(sc)
    base_changes = {k: v for k, v in changes.items() if k in P.values}
    P = P.copy(**base_changes)
    P.effects = {k: dict(v or {}) for k, v in (effects or {}).items()}
    return build_model(P)


def hidden_effect_truth(effect: str, seed: int, parameters="consistent", fiso_range=(0.8, 1.2)):
    """A truth model hiding ``effect`` (or ``"none"``) for tests and benchmarks of the diagnosis.

    A thesis subject (``S1``..``S7`` by seed), random Fiso scales in ``fiso_range`` and the
    effect's parameters drawn from its ``truth_range``, all seeded. Returns ``(subject, truth,
    effect_values)``.

    Example
    -------
    >>> subject, truth, values = hidden_effect_truth("joint_damping", seed=3)
    >>> sorted(values["joint_damping"])
    ['ankle', 'hip', 'knee']
    """
    from nmsk_ocp.model.effects import get_effect
    from nmsk_ocp.model.subject import THESIS_SUBJECTS
    rng = np.random.default_rng(seed)
    subject = THESIS_SUBJECTS[f"S{1 + seed % 7}"]
    effects = {}
    if effect != "none":
        eff = get_effect(effect)
        effects = {effect: {k: float(rng.uniform(*r)) for k, r in eff.truth_range.items()}}
    truth = truth_model(subject, parameters, effects=effects,
                        fiso_scale={m: float(rng.uniform(*fiso_range)) for m in MUSCLES})
    return subject, truth, effects


#: Moderate magnitudes of hidden effects, inside realistic ranges (the diagnosis tests' and
#: benchmark's truths; smaller than the effects' own ``truth_range``). The delay is against the
#: base model's 40 ms.
MODERATE_RANGES = {
    "electromechanical_delay": {"delay": (0.06, 0.10)},
    "activation_nonlinearity": {"G": (-2.6, -1.8)},
    "activation_dynamics": {"tau_act": (0.025, 0.04), "tau_deact": (0.10, 0.15)},
    "tendon_compliance": {"e0T": (0.05, 0.07)},
    "fatigue": {"F": (0.02, 0.04), "R": (0.001, 0.003)},
    "passive_joint_moment": {**{f"{j}_{s}_moment": (6.0, 12.0) for j in JOINTS for s in ("lower", "upper")},
                             **{f"{j}_{s}_rate": (3.0, 6.0) for j in JOINTS for s in ("lower", "upper")}},
    "joint_damping": {j: (3.0, 6.0) for j in JOINTS},
    "segment_inertia": {"com": (0.6, 0.65), "com_forward": (0.02, 0.04), "gyration": (0.47, 0.53)},
    "muscle_geometry": {**{f"{m}_L0_scale": (0.85, 0.92) for m in MUSCLES},
                        **{f"{m}_Ls_shift": (0.008, 0.015) for m in MUSCLES}},
    "unmodelled_muscle": {"strength": (200.0, 300.0), "slope": (-0.5, -0.2)},
}

#: Realistic ranges of parameter-level truths (a base parameter off its nominal value).
PARAMETER_RANGES = {"curves.vmax": (5.0, 8.0), "curves.gammaL": (0.3, 0.45), "curves.e0": (0.4, 0.55)}

#: The moderate noise level of the diagnosis's tests and benchmark: 0.01 deg white and at most
#: 0.1 deg drift on the angles, 3% EMG noise.
MODERATE_NOISE = NoiseSpec(emg=0.03, angle_deg=0.01, metabolic=0.0, angle_drift_deg=0.1)

#: A named sweep of measurement noise from clean to lab-typical: ``lab`` is motion capture's
#: 0.05 deg of white jitter plus 0.3 deg of slow drift on the angles, 10% EMG noise, baselines
#: of 0.01 MVC and 3% neighbour crosstalk; ``half_lab`` halves each; ``moderate`` is
#: :data:`MODERATE_NOISE`; ``clean`` has none (metabolic noise is off throughout).
NOISE_LEVELS = {
    "clean": NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0),
    "moderate": MODERATE_NOISE,
    "half_lab": NoiseSpec(emg=0.05, angle_deg=0.025, metabolic=0.0, angle_drift_deg=0.15, emg_offset=0.005,
                          emg_crosstalk=0.015),
    "lab": NoiseSpec(emg=0.10, angle_deg=0.05, metabolic=0.0, angle_drift_deg=0.3, emg_offset=0.01,
                     emg_crosstalk=0.03),
}


def hidden_truth(effects=(), parameters=(), seed: int = 0, model="consistent", fiso_range=(0.8, 1.2),
                 ranges=None):
    """A truth model hiding any effects and parameter-level truths at once (none: a control).

    ``effects``: names, each drawn from :data:`MODERATE_RANGES` (or ``ranges``:
    ``"truth"`` for the effects' own ``truth_range``, or a mapping name -> {parameter:
    (low, high)}); ``parameters``: flat base-parameter names drawn from
    :data:`PARAMETER_RANGES`, or a mapping name -> value or (low, high). A thesis subject
    (``S1``..``S7`` by seed) and random Fiso scales in ``fiso_range``, all seeded. Returns
    ``(subject, truth, record)`` with ``record = {"effects": {name: {parameter: value}},
    "parameters": {name: value}}``.

    Example
    -------
    >>> subject, truth, rec = hidden_truth(["joint_damping"], ["curves.vmax"], seed=2)
    >>> sorted(rec["effects"]["joint_damping"]), 5.0 <= rec["parameters"]["curves.vmax"] <= 8.0
    (['ankle', 'hip', 'knee'], True)
    """
    from nmsk_ocp.model.effects import get_effect
    from nmsk_ocp.model.subject import THESIS_SUBJECTS
    rng = np.random.default_rng(seed)
    subject = THESIS_SUBJECTS[f"S{1 + seed % 7}"]
    rec = {"effects": {}, "parameters": {}}
    for name in effects:
        eff = get_effect(name)
        if ranges == "truth":
            r = eff.truth_range
        elif isinstance(ranges, dict) and name in ranges:
            r = ranges[name]
        else:
            r = MODERATE_RANGES.get(eff.name, eff.truth_range)
        rec["effects"][eff.name] = {k: float(rng.uniform(*v)) for k, v in r.items()}
    items = parameters.items() if isinstance(parameters, dict) else ((p, PARAMETER_RANGES[p]) for p in parameters)
    for name, v in items:
        rec["parameters"][name] = float(rng.uniform(*v)) if isinstance(v, (tuple, list)) else float(v)
    truth = truth_model(subject, model, effects=rec["effects"], parameters=rec["parameters"],
                        fiso_scale={m: float(rng.uniform(*fiso_range)) for m in MUSCLES})
    return subject, truth, rec

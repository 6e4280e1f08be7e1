"""Detectability: the smallest magnitude of each candidate effect that the user's own recording
could reveal, so that a verdict of ``none`` can be read as "nothing is missing" or "nothing
could be seen".

For an effect and a magnitude ``s``, the calibrated base model with the effect switched on at
``s`` makes the torques of every trial (a truth with that effect); the measured noise is added
(each trial's white angle noise, from Winter's intercept, through the trial's own filter and the
model's inverse dynamics and joint torques, :func:`nmsk_ocp.diagnosis.noise.angle_noise_torques`;
the same draw for every magnitude); then the base model and base + effect are calibrated on the
calibration trials of these data, and the diagnosis's criterion is taken on their validation
trials. ``s`` scales the effect's parameters from their values in the base model (no effect) to
the middle of their moderate range (:data:`nmsk_ocp.synth.truths.MODERATE_RANGES`): ``s = 1``
is a moderate effect. The detectability is the smallest ``s`` on a doubling grid where the
criterion fires, refined by one bisection.

A **parameter hypothesis** is injected the same way: its parameters move from their calibrated
values (``s = 0``) towards the middle of their realistic range
(:data:`nmsk_ocp.synth.truths.PARAMETER_RANGES`: ``s = 1``); one without such a range is
reported as such. With **measurement corrections** (``corrections``), the truth is the corrected
base model (the fitted offsets and crosstalk part of it) and every fit carries the corrections,
as the ranking's fits do.

A **measurement hypothesis** (``emg_offset``, ``emg_crosstalk``) is injected as an effect: ``s = 1``
is the lab-typical level of :data:`nmsk_ocp.synth.truths.NOISE_LEVELS` (the middle of the effect's
``truth_range``: baselines of 0.01 MVC on every channel, 3% neighbour crosstalk). The truth then
reads the envelopes as carrying that baseline or crosstalk, and the fit with the hypothesis is
bounded as the ranking's is (baselines under each envelope's quietest level). Its other
corrections, if any, stay in the truth and in both fits.

Hypotheses that change the inverse dynamics rather than the joint torques (``segment_inertia``,
the anthropometry) cannot be injected into the torques and are reported as such.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: The magnitudes tried, in units of a moderate effect (doubling).
MAGNITUDES = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)


def effect_values(model, effect, s: float) -> dict:
    """The effect's parameters at magnitude ``s`` (0: its values in ``model``, the base model's
    own; 1: the middle of its moderate range), by full name.

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> m = nm.build_model("consistent", effects=["joint_damping"])
    >>> effect_values(m, "joint_damping", 1.0)["joint_damping.knee"]
    4.5
    """
    from nmsk_ocp.model.effects import get_effect
    from nmsk_ocp.synth.truths import MODERATE_RANGES
    eff = get_effect(effect)
    ranges = MODERATE_RANGES.get(eff.name, eff.truth_range)
    out = {}
    for spec in eff.parameter_specs():
        short = spec.name.split(".", 1)[1]
        v0 = float(model.p0[model.index[spec.name]])
        if short in ranges:
            out[spec.name] = float(np.clip(v0 + s * (0.5 * sum(ranges[short]) - v0), spec.lower, spec.upper))
    return out


def parameter_values(model, p, hypothesis, s: float) -> dict:
    """A parameter hypothesis's parameters at magnitude ``s`` (0: their values in ``p``; 1: the
    middle of their realistic range, :data:`nmsk_ocp.synth.truths.PARAMETER_RANGES`), by flat
    name, within the hypothesis's bounds; those without a range are left out.

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> from nmsk_ocp.diagnosis.hypotheses import parameter_hypothesis
    >>> m = nm.build_model("consistent")
    >>> parameter_values(m, m.p0, parameter_hypothesis(m, "curves.vmax"), 1.0)
    {'curves.vmax': 6.5}
    """
    from nmsk_ocp.synth.truths import PARAMETER_RANGES
    out = {}
    for f in hypothesis.free:
        for t in f.targets:
            if t in PARAMETER_RANGES and not f.scale:
                v0 = float(np.asarray(p, float)[model.index[t]])
                out[t] = float(np.clip(v0 + s * (0.5 * sum(PARAMETER_RANGES[t]) - v0), f.lower, f.upper))
    return out


def _synthetic(model_h, p_h, trials, noise):
    """The trials with measured torques: model_h's at p_h plus the noise torques."""
    from nmsk_ocp.diagnosis.analysis import held_out_torques
    out = []
    for t in trials:
        _, tau = held_out_torques(model_h, t, p_h, target=np.zeros((3, t.n)))
        out.append(dataclasses.replace(t, target="measured", measured_torque=tau + noise.get(t.name, 0.0)))
    return out


def detectability(ctx, hypothesis, base_model, base_p, noise, floor_uncertainty=0.0, magnitudes=MAGNITUDES,
                  corrections=()) -> dict:
    """The smallest visible magnitude of one effect or parameter hypothesis (see the module
    docstring).

    Parameters
    ----------
    ctx : FitContext
        The diagnosis's (base model, trials, free parameters, solver, criterion).
    hypothesis : Hypothesis
        An effect or parameter hypothesis.
    base_model, base_p : the base model and its calibrated parameter vector (with
        ``corrections``: the corrected base model's)
    noise : dict
        Per trial name, the noise torques (3, N) [N m] to add.
    floor_uncertainty : float
        [N m], the criterion's third test.
    corrections : tuple of Hypothesis
        The measurement corrections the ranking applied (part of the truth and of every fit).

    Returns
    -------
    dict
        ``magnitude`` (the smallest ``s`` where the criterion fires, or None when none of
        ``magnitudes`` does), ``parameters`` (the values there: an effect's by short name, a
        parameter hypothesis's by flat name), ``tried`` (each: ``s``, ``improvement`` [1],
        ``significant``), ``text``; or ``error``.

    Example
    -------
    >>> detectability(ctx, effect_hypothesis("joint_damping"), model, res.p, noise)["magnitude"]   # doctest: +SKIP
    0.5
    """
    from nmsk_ocp.diagnosis.fits import fit_hypotheses
    from nmsk_ocp.diagnosis.hypotheses import dependence
    from nmsk_ocp.diagnosis.measurement import failed_test
    name = hypothesis.name
    prefix = tuple(h for h in corrections if h.name != name)
    model_h = ctx.base.with_effects(*[e for h in prefix + (hypothesis,) for e in h.effects]).build(ctx.P, ctx.subject)
    if hypothesis.kind == "parameter":
        freed = [t for f in hypothesis.free for t in f.targets]
        if dependence(model_h, freed)["target"]:
            return {"magnitude": None, "error": f"{name} changes the inverse dynamics, not the joint torques: "
                                                f"it cannot be injected into the torques"}
        if not parameter_values(model_h, base_p, hypothesis, 1.0):
            return {"magnitude": None, "error": f"{name} has no realistic range to scale a change by "
                                                f"(nmsk_ocp.synth.truths.PARAMETER_RANGES)"}

        def values(s):
            return parameter_values(model_h, base_p, hypothesis, s)
    else:
        if _changes_target(model_h, hypothesis):
            return {"magnitude": None, "error": f"{name} changes the inverse dynamics, not the joint torques: "
                                                f"it cannot be injected into the torques"}

        def values(s):
            return effect_values(model_h, hypothesis.effects[0], s)
    base_vals = {k: v for k, v in base_model.values(base_p).items() if k in model_h.index}
    tried = []

    def fires(s):
        p_h = model_h.pvector(**{**base_vals, **values(s)})
        c = dataclasses.replace(ctx, cal=_synthetic(model_h, p_h, ctx.cal, noise),
                                val=_synthetic(model_h, p_h, ctx.val, noise), val_activation={}, val_target={})
        fb, fh = fit_hypotheses(c, prefix), fit_hypotheses(c, prefix + (hypothesis,))
        if "error" in fb or "error" in fh:
            tried.append({"s": s, "error": fb.get("error") or fh.get("error")})
            return False
        ok = failed_test(ctx.criterion, fb, fh, floor_uncertainty) is None
        tried.append({"s": s, "improvement": (fb["norm"] - fh["norm"]) / fb["norm"], "significant": ok})
        return ok

    lo, hi = 0.0, None
    for s in magnitudes:
        if fires(s):
            hi = s
            break
        lo = s
    if hi is None:
        what = _unit(hypothesis)
        text = f"with this recording, {name} would not be visible even at {magnitudes[-1]:g} x {what}"
        return {"magnitude": None, "parameters": {}, "tried": tried, "text": text}
    if lo > 0:
        mid = float(np.sqrt(lo * hi))
        if fires(mid):
            hi = mid
    vals = values(hi)
    if hypothesis.kind != "parameter":
        vals = {k.split(".", 1)[1]: v for k, v in vals.items()}
    shown = ", ".join(f"{k} {v:.3g}" for k, v in list(vals.items())[:3])
    what = _unit(hypothesis)
    return {"magnitude": hi, "parameters": vals, "tried": tried,
            "text": f"with this recording, {name} below about {hi:.2g} x {what} ({shown}) "
                    f"would not be visible"}


def _unit(hypothesis) -> str:
    """What ``s = 1`` is, in words."""
    return {"parameter": "a moderate change", "measurement": "the lab-typical level"}.get(hypothesis.kind,
                                                                                         "a moderate effect")


def _changes_target(model, hypothesis) -> bool:
    """Whether the hypothesis's effect parameters enter the inverse dynamics."""
    from nmsk_ocp.diagnosis.hypotheses import dependence
    names = [s for e in hypothesis.effects for s in model.names if s.startswith(f"{e}.")]
    return bool(dependence(model, names)["target"]) if names else False


def detect_all(ctx, hypotheses, base_model, base_p, checks, floor_uncertainty=0.0, say=None, seed=1,
               corrections=(), angle_drift_deg=0.0) -> dict:
    """:func:`detectability` of each hypothesis (effects, parameters, measurement), with one draw
    of the measured angle noise (``checks``: :func:`nmsk_ocp.diagnosis.noise.cutoff_checks`; plus
    the declared drift ``angle_drift_deg`` [deg], as in the noise floor) shared by all. With
    measurement ``corrections``, ``base_model``/``base_p`` are the corrected base model's.
    Returns name -> its result.

    Example
    -------
    >>> detect_all(ctx, [effect_hypothesis("joint_damping")], model, res.p, checks)   # doctest: +SKIP
    {'joint_damping': {'magnitude': 0.5, ...}}
    """
    from nmsk_ocp.base.names import JOINTS
    from nmsk_ocp.diagnosis.noise import angle_noise_torques
    say = say or (lambda *a: None)
    rng = np.random.default_rng(seed)
    noise = {}
    for t in list(ctx.cal) + list(ctx.val):
        if t.name in checks and getattr(t, "cutoff_hz", None):
            sigma = np.radians([checks[t.name]["per_joint"][j]["noise_deg"] for j in JOINTS])
            noise[t.name] = angle_noise_torques(base_model, t, base_p, sigma, rng,
                                                drift_rad=np.radians(float(angle_drift_deg or 0.0)))
    out = {}
    for h in hypotheses:
        out[h.name] = detectability(ctx, h, base_model, base_p, noise, floor_uncertainty, corrections=corrections)
        say(f"[diagnose] detectability: {out[h.name].get('text') or out[h.name].get('error')}")
    return out

"""The diagnosis's measurement corrections: which significant measurement hypotheses
(:mod:`nmsk_ocp.model.measurement_effects`) are kept as nuisance corrections of every later fit.

A measurement hypothesis fitted alone can absorb part of a physical effect's residual (seven
envelope baselines can mimic some of any torque error), and a physical one part of a
measurement error's. So, as in greedy selection, the better single explanation goes first: a
measurement hypothesis significant against the base model is kept as a correction when it
explains more than the best significant physical hypothesis, or else when it is also
significant on top of that physical hypothesis.
"""

from __future__ import annotations


def failed_test(criterion, ref, fit, floor_uncertainty=0.0, where=""):
    """The first of the diagnosis's three tests that ``fit`` fails against ``ref`` (each a dict
    with ``norm`` [N m], ``bic`` and optionally ``floor``, the noise floor's norm that applies to
    it [N m]), in words, or None when it passes them all: the held-out norm falls by at least
    ``criterion.min_improvement`` (a fraction) and by at least ``floor_uncertainty`` [N m], and
    the training BIC by at least ``criterion.bic_margin``. The fall counted is
    :func:`nmsk_ocp.diagnosis.noise.noise_corrected_drop`: a fit that changes the inverse-dynamics
    target (so its own floor) does not pass by scaling the angle noise in the target.
    ``where`` is added to the words (" on top").

    Example
    -------
    >>> from nmsk_ocp.diagnosis.hypotheses import Criterion
    >>> failed_test(Criterion(), {"norm": 10.0, "bic": 0.0}, {"norm": 9.0, "bic": -20.0}, 0.5) is None
    True
    >>> failed_test(Criterion(), {"norm": 10.0, "bic": 0.0}, {"norm": 9.0, "bic": -5.0})
    'training BIC falls by 5.0 (needs >= 10)'
    >>> failed_test(Criterion(), {"norm": 10.0, "bic": 0.0, "floor": 8.0}, {"norm": 9.0, "bic": -20.0, "floor": 6.6})
    "held-out improvement -0.8% once the noise floor's own fall (8.00 -> 6.60 N m) is taken out (needs >= 3%)"
    """
    from nmsk_ocp.diagnosis.noise import noise_corrected_drop
    if "error" in fit or fit.get("norm") is None:
        return f"the fit failed ({fit.get('error', 'no result')})"
    drop = noise_corrected_drop(ref, fit)
    corrected = drop != ref["norm"] - fit["norm"]
    own = (f" once the noise floor's own fall ({ref['floor']:.2f} -> {fit['floor']:.2f} N m) is taken out"
           if corrected else "")
    if drop / ref["norm"] < criterion.min_improvement:
        return (f"held-out improvement {100 * drop / ref['norm']:.1f}%{where}{own} "
                f"(needs >= {100 * criterion.min_improvement:.0f}%)")
    if fit["bic"] - ref["bic"] > -criterion.bic_margin:
        return f"training BIC falls by {ref['bic'] - fit['bic']:.1f} (needs >= {criterion.bic_margin:g})"
    if drop < (floor_uncertainty or 0.0):
        return (f"held-out norm falls by {drop:.2f} N m{where}{own}, less than the noise floor's uncertainty "
                f"({floor_uncertainty or 0.0:.2f} N m)")
    return None


def choose_corrections(runner, hyps, fits, entries, top, criterion, floor_uncertainty=0.0, say=None):
    """The measurement corrections to apply, and the base model's fit with them.

    ``hyps``, ``fits``, ``entries``: the measurement hypotheses, each fitted alone, and their
    ranking entries (against the base model). ``top``: ``(hypothesis, fit)`` of the best
    significant physical hypothesis, or None. A significant measurement hypothesis whose held-out
    norm is at most ``top``'s is kept; any other is fitted on top of ``top`` and kept only if it
    passes every test against ``top``'s fit (:func:`failed_test`); its entry gains
    ``correction`` (kept or not) and, when dropped, ``why_not_correction``. When several are kept
    and their joint fit fails or is worse than the best one alone, only that one is kept.
    Returns ``(corrections, fit)``: a tuple in the order of ``hyps`` (offsets removed before
    crosstalk is undone) and the fit of base + corrections (None when there are none).

    Example
    -------
    >>> corr, fit = choose_corrections(runner, hyps, fits, entries, None, Criterion())   # doctest: +SKIP
    >>> [h.name for h in corr]                                                          # doctest: +SKIP
    ['emg_offset']
    """
    say = say or (lambda *a: None)
    for e in entries:
        e["correction"] = False
    sig = [i for i, e in enumerate(entries) if e["significant"]]
    if sig and top is not None:
        top_h, top_fit = top
        kept = [i for i in sig if fits[i]["norm"] <= top_fit["norm"]]
        below = [i for i in sig if i not in kept]
        on_top = runner.map([(hyps[i], top_h) for i in below]) if below else []
        for i, f in zip(below, on_top):
            why = failed_test(criterion, top_fit, f, floor_uncertainty)
            if why is None:
                kept.append(i)
            else:
                entries[i]["why_not_correction"] = f"not significant on top of {top_h.name}: {why}"
        sig = kept
    if not sig:
        return (), None
    best = min(sig, key=lambda i: fits[i]["norm"])
    chosen, fit = [best], fits[best]
    if len(sig) > 1:
        joint = runner.map([tuple(hyps[i] for i in sig)])[0]
        if "error" not in joint and joint["norm"] < fit["norm"]:
            chosen, fit = sig, joint
    for i in chosen:
        entries[i]["correction"] = True
    corrections = tuple(hyps[i] for i in sorted(chosen))
    say(f"[diagnose] measurement corrections applied before the physical candidates are ranked: "
        f"{', '.join(h.name for h in corrections)} (held-out norm {fit['norm']:.2f} N m)")
    return corrections, fit


def corrected_baseline(fit, corrections) -> dict:
    """The base model with the measurement corrections, in the ``baseline`` form (``rmse`` per
    joint and ``norm`` [N m] held out, ``parameters``, ``bic``, ``fit``: R^2 and NRMSE per held-out
    trial and joint) plus ``corrections`` (names).

    Example
    -------
    >>> corrected_baseline(fit, corrections)["corrections"]         # doctest: +SKIP
    ['emg_offset']
    """
    from nmsk_ocp.estimation.calibration_report import fit_metrics
    return {"rmse": dict(fit["rmse"]), "norm": fit["norm"], "parameters": dict(fit["x"]), "bic": fit["bic"],
            "fit": {t: fit_metrics(tg, md) for t, (tg, md) in (fit.get("series") or {}).items()},
            "corrections": [h.name for h in corrections]}

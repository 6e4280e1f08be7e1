"""Winter's residual analysis: how much a low-pass filter removes at each cut-off, and where the
removed part stops being signal and becomes noise (Winter, Biomechanics and Motor Control of
Human Movement, section 2.2.4.4).

For a signal ``x`` sampled at ``fs``, filtered by the package's zero-lag Butterworth low-pass
(:func:`nmsk_ocp.signals.processing.butter_lowpass`) at cut-off ``fc``, the residual is

    R(fc) = sqrt(mean((x - x_fc)^2)).

Above the signal's band the filter removes only noise, and for white noise R(fc) falls almost
linearly with fc. The **noise line** is fitted to R(fc) over the high-frequency end
(:data:`NOISE_BAND`: ``0.15 fs`` to ``0.30 fs``, 15-30 Hz at 100 Hz, far above body motion);
its intercept at ``fc = 0``, ``a``, estimates the RMS of the white noise (with this filter the
intercept of pure white noise of RMS sigma is 0.99 sigma). The **suggested cut-off** is the
lowest fc where R(fc) has fallen to ``a``: below it the filter starts to remove signal, above it
lets more noise through. Slow drift (below the signal's band) is invisible to the method.

Example
-------
>>> import numpy as np
>>> fs = 100.0
>>> t = np.arange(6000) / fs
>>> rng = np.random.default_rng(0)
>>> x = 5.0 * np.sin(2 * np.pi * 0.5 * t) + 0.05 * rng.standard_normal(t.size)    # deg
>>> r = winter_residual(x, fs)
>>> round(r["noise_rms"], 2), 0.5 < r["suggested_cutoff_hz"] < 15.0
(0.05, True)
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.signals.processing import butter_lowpass, check_signal

#: The high-frequency end where the noise line is fitted, as fractions of the sampling rate.
NOISE_BAND = (0.15, 0.30)
#: A cut-off differing from Winter's suggestion by more than this factor is reported with a warning.
CUTOFF_RATIO_WARNING = 1.5


def winter_residual(x, fs: float, cutoffs=None, noise_band=NOISE_BAND) -> dict:
    """Winter's residual analysis of one signal.

    Parameters
    ----------
    x : array (N,)
        The raw (unfiltered) signal, any units (deg for angles).
    fs : float
        Sampling rate [Hz].
    cutoffs : array, optional
        Cut-offs to scan [Hz]; default 0.25 Hz steps from 0.25 Hz to ``noise_band[1] fs``.
    noise_band : (float, float)
        Where the noise line is fitted, as fractions of ``fs``.

    Returns
    -------
    dict
        ``cutoff_hz`` (the scanned cut-offs [Hz]), ``residual_rms`` (R at each, units of x),
        ``noise_intercept`` and ``noise_slope`` (the noise line ``a + b fc``: units of x, and
        units of x per Hz), ``noise_rms`` (the intercept, the white noise's RMS, units of x)
        and ``suggested_cutoff_hz`` (where R meets the intercept [Hz]; the highest scanned
        cut-off when it never does).

    Example
    -------
    >>> rng = np.random.default_rng(1)
    >>> round(winter_residual(0.1 * rng.standard_normal(20000), 100.0)["noise_rms"], 2)
    0.1
    """
    x = check_signal(x, "signal").ravel()
    hi = noise_band[1] * fs
    fc = np.arange(0.25, hi + 1e-9, 0.25) if cutoffs is None else np.asarray(cutoffs, float)
    R = np.array([np.sqrt(np.mean((x - butter_lowpass(x, fs, c)) ** 2)) for c in fc])
    band = (fc >= noise_band[0] * fs) & (fc <= hi)
    if band.sum() < 2:
        raise ValueError(f"no scanned cut-offs inside the noise band {noise_band[0] * fs:g}-{hi:g} Hz")
    b, a = np.polyfit(fc[band], R[band], 1)
    a = float(max(a, 0.0))
    below = np.nonzero(R <= a)[0]
    if len(below) == 0:
        suggested = float(fc[-1])
    elif below[0] == 0:
        suggested = float(fc[0])
    else:
        k = below[0]
        # linear interpolation between the last scanned cut-off above the intercept and the first below
        suggested = float(fc[k - 1] + (R[k - 1] - a) / (R[k - 1] - R[k]) * (fc[k] - fc[k - 1]))
    return {"cutoff_hz": fc.tolist(), "residual_rms": R.tolist(), "noise_intercept": a, "noise_slope": float(b),
            "noise_rms": a, "suggested_cutoff_hz": suggested}


def cutoff_check(angles_deg, fs: float, used_hz: float, joints=None) -> dict:
    """Winter's suggestion for a trial's angles, checked against the cut-off in use.

    Parameters
    ----------
    angles_deg : array (m, N)
        The raw joint angles [deg], one row per joint.
    fs : float
        Sampling rate [Hz].
    used_hz : float
        The kinematics cut-off in use [Hz] (:func:`cutoff_rule` or the config's).
    joints : list of str, optional
        Row names (default :data:`nmsk_ocp.base.names.JOINTS`).

    Returns
    -------
    dict
        ``used_hz``; ``winter_hz`` (the trial's suggestion: the highest of its joints', so that
        no joint's signal is cut); ``per_joint`` (each: ``suggested_hz`` [Hz] and ``noise_deg``,
        the white noise's RMS [deg]); ``ratio`` (``used_hz / winter_hz``); ``warning`` (a
        sentence when the two differ by more than :data:`CUTOFF_RATIO_WARNING`, else None).

    Example
    -------
    >>> rng = np.random.default_rng(2)
    >>> t = np.arange(3000) / 100.0
    >>> q = np.vstack([10 * np.sin(2 * np.pi * 0.4 * t)] * 3) + 0.05 * rng.standard_normal((3, t.size))
    >>> c = cutoff_check(q, 100.0, used_hz=6.0)
    >>> sorted(c["per_joint"]), round(c["per_joint"]["knee"]["noise_deg"], 2)
    (['ankle', 'hip', 'knee'], 0.05)
    """
    from nmsk_ocp.base.names import JOINTS
    joints = list(JOINTS if joints is None else joints)
    per = {}
    for j, row in zip(joints, np.atleast_2d(np.asarray(angles_deg, float))):
        r = winter_residual(row, fs)
        per[j] = {"suggested_hz": r["suggested_cutoff_hz"], "noise_deg": r["noise_rms"]}
    winter = max(v["suggested_hz"] for v in per.values())
    ratio = float(used_hz) / winter if winter > 0 else float("inf")
    warning = None
    if not 1.0 / CUTOFF_RATIO_WARNING <= ratio <= CUTOFF_RATIO_WARNING:
        warning = (f"the kinematics cut-off {used_hz:g} Hz differs from Winter's residual analysis "
                   f"({winter:.1f} Hz) by a factor {max(ratio, 1 / ratio):.1f}: "
                   + ("noise passes the filter into the torques" if ratio > 1 else "the filter removes signal"))
    return {"used_hz": float(used_hz), "winter_hz": float(winter), "per_joint": per, "ratio": float(ratio),
            "warning": warning}


def auto_cutoff(trial) -> dict:
    """The kinematics cut-off ``auto`` gives a trial, and why (docs/model.md section 7).

    Winter's residual analysis (:func:`cutoff_check`) of the trial's raw joint angles: the
    highest of its joints' suggestions, so that no joint's signal is cut. Joints whose
    derivative columns the trial gives are not filtered, and are left out. Two cases fall back
    on the deck rule (:func:`nmsk_ocp.signals.processing.deck_cutoff_rule`: 6 Hz when the deck
    moves, 3 Hz when it is still): every joint gives its derivatives (the cut-off is then not
    used on the angles), or the trial is too short for the analysis.

    Parameters
    ----------
    trial : Trial
        Its angles [deg] and rate [Hz].

    Returns
    -------
    dict
        ``cutoff_hz`` [Hz]; ``method``: ``'residual analysis'``, ``'derivatives given'`` or
        ``'deck rule'``; ``reason``: one sentence for reports; ``per_joint``: each analysed
        joint's ``suggested_hz`` [Hz] and ``noise_deg`` (the white noise's RMS [deg]).

    Example
    -------
    >>> from nmsk_ocp.trials.trial import Trial
    >>> rng = np.random.default_rng(3)
    >>> t = np.arange(3000) / 100.0
    >>> q = np.array([10 + 5 * np.sin(2 * np.pi * 0.4 * t), -40 + 8 * np.sin(2 * np.pi * 0.4 * t),
    ...               30 + 6 * np.sin(2 * np.pi * 0.4 * t)]) + 0.05 * rng.standard_normal((3, t.size))
    >>> a = auto_cutoff(Trial.from_arrays(t, np.zeros((3, t.size)), q, np.zeros((7, t.size))))
    >>> a["method"], 1.0 < a["cutoff_hz"] < 10.0
    ('residual analysis', True)
    """
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.base.names import JOINTS
    from nmsk_ocp.signals.processing import deck_cutoff_rule
    fallback = deck_cutoff_rule(trial)
    given = trial.derivatives or {}
    free = [k for k, j in enumerate(JOINTS) if f"{j}_vel" not in given and f"{j}_acc" not in given]
    if not free:
        return {"cutoff_hz": fallback, "method": "derivatives given", "per_joint": {},
                "reason": f"{fallback:g} Hz by the deck rule, not used on the angles: the trial gives every "
                          "joint's derivatives, which are taken as clean (not filtered)"}
    try:
        chk = cutoff_check(np.asarray(trial.angles_deg, float)[free], trial.rate, fallback,
                           [JOINTS[k] for k in free])
    except (ValueError, DataError) as e:
        return {"cutoff_hz": fallback, "method": "deck rule", "per_joint": {},
                "reason": f"{fallback:g} Hz by the deck rule: the residual analysis could not be made ({e})"}
    cut = round(float(chk["winter_hz"]), 2)
    worst = max(chk["per_joint"], key=lambda j: chk["per_joint"][j]["suggested_hz"])
    return {"cutoff_hz": cut, "method": "residual analysis", "per_joint": chk["per_joint"],
            "reason": f"{cut:g} Hz by Winter's residual analysis: the highest joint suggestion ({worst}; "
                      + ", ".join(f"{j} {v['suggested_hz']:.1f} Hz" for j, v in chk["per_joint"].items())
                      + "), above which the filter removes only noise (RMS "
                      + ", ".join(f"{j} {v['noise_deg']:.2g} deg" for j, v in chk["per_joint"].items()) + ")"}


def cutoff_rule(trial) -> float:
    """The cut-off [Hz] ``auto`` gives a trial's kinematics (docs/model.md section 7):
    :func:`auto_cutoff`'s, which also says why.

    Example
    -------
    >>> from nmsk_ocp.trials.trial import load_trial
    >>> cutoff_rule(load_trial("nmsk_ocp/data/demo/S1/S1_squat.csv.gz"))      # doctest: +SKIP
    6.09
    """
    return auto_cutoff(trial)["cutoff_hz"]


def cutoff_reason(trial, setting) -> str:
    """Why a trial's kinematics got its cut-off: :func:`auto_cutoff`'s reason when ``setting`` is
    ``'auto'`` (or None), else the number given [Hz] and Winter's suggestion beside it.

    Example
    -------
    >>> cutoff_reason(trial, 6.0)[:30]                         # doctest: +SKIP
    '6 Hz as given (kinematics.cuto'
    """
    if setting in (None, "auto"):
        return auto_cutoff(trial)["reason"]
    a = auto_cutoff(trial)
    tail = (f"; Winter's residual analysis suggests {a['cutoff_hz']:g} Hz" if a["method"] == "residual analysis"
            else f"; {a['reason']}")
    return f"{float(setting):g} Hz as given (kinematics.cutoff_hz or --cutoff){tail}"

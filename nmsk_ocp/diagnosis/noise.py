"""What measurement noise alone does to the diagnosis's errors: each trial's kinematics cut-off
checked by Winter's residual analysis, and the noise floor of the held-out RMSE."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.signals.residual_analysis import cutoff_check


def cutoff_checks(trials) -> dict:
    """Per prepared trial (:class:`~nmsk_ocp.estimation.calibration.CalibrationTrial` with its raw angles),
    :func:`nmsk_ocp.signals.residual_analysis.cutoff_check` of its angles [deg] against the cut-off it was
    filtered with. Trials without raw angles (derivatives given) are left out.

    Example
    -------
    >>> from nmsk_ocp.estimation.calibration import load_calibration_trial                       # doctest: +SKIP
    >>> c = cutoff_checks([load_calibration_trial("S1_squat.csv.gz", cutoff_hz=3.0)])  # doctest: +SKIP
    >>> c["S1_squat"]["used_hz"], c["S1_squat"]["winter_hz"]                            # doctest: +SKIP
    (3.0, 4.2)
    """
    out = {}
    for t in trials:
        if getattr(t, "raw_q", None) is None or getattr(t, "cutoff_hz", None) is None:
            continue
        out[t.name] = cutoff_check(np.degrees(t.raw_q), 1.0 / t.dt, t.cutoff_hz)
    return out


#: Monte-Carlo draws of the noise floor.
FLOOR_DRAWS = 8
#: A rest window: at least this long [s], every joint slower than REST_SPEED [rad/s] and the deck still.
REST_WINDOW_S = 1.0
REST_SPEED = np.radians(2.0)


def _angle_noise(trial, sigma_rad, rng, drift_rad=0.0):
    """The kinematics of ``trial`` with white angle noise of RMS ``sigma_rad`` (3,) [rad] (and a
    slow drift of largest size ``drift_rad`` [rad], :func:`nmsk_ocp.synth.specs.angle_drift`)
    passed through its own pipeline: the low-pass at its cut-off and the quintic spline are
    linear, so the noisy kinematics are the trial's plus the pipeline's image of the noise."""
    import dataclasses

    from nmsk_ocp.signals.processing import butter_lowpass, spline_derivatives
    n = np.asarray(sigma_rad, float)[:, None] * rng.standard_normal(trial.q.shape)
    if drift_rad:
        from nmsk_ocp.synth.specs import angle_drift
        n = n + angle_drift(rng, trial.q.shape, 1.0 / trial.dt, drift_rad)
    dq, dqd, dqdd = spline_derivatives(trial.time, butter_lowpass(n, 1.0 / trial.dt, trial.cutoff_hz))
    # the raw angles carry the noise itself: a tracking target reads them
    raw = None if trial.raw_q is None else trial.raw_q + n
    return dataclasses.replace(trial, q=trial.q + dq, qdot=trial.qdot + dqd, qddot=trial.qddot + dqdd, raw_q=raw)


def angle_noise_torques(model, trial, p, sigma_rad, rng, activation=None, reference=None,
                        drift_rad=0.0) -> np.ndarray:
    """How white angle noise of RMS ``sigma_rad`` (3,) [rad], plus a declared slow drift of
    largest size ``drift_rad`` [rad], changes a trial's torque residual (target minus model,
    (3, N) [N m]): one draw, through the trial's own filter and spline and
    :func:`nmsk_ocp.diagnosis.analysis.held_out_torques` at ``p``. ``reference``: the trial's
    ``(target, model)`` torques without the added noise (computed when not given).

    Example
    -------
    >>> dR = angle_noise_torques(model, trial, p, np.radians([0.05] * 3), np.random.default_rng(0))  # doctest: +SKIP
    >>> dR.shape                                                                                   # doctest: +SKIP
    (3, 1201)
    """
    from nmsk_ocp.diagnosis.analysis import held_out_torques
    ref = held_out_torques(model, trial, p, activation) if reference is None else reference
    tg, md = held_out_torques(model, _angle_noise(trial, sigma_rad, rng, drift_rad), p, activation)
    return (tg - md) - (ref[0] - ref[1])


def rest_window(trial, window_s: float = REST_WINDOW_S, speed: float = REST_SPEED):
    """The first window of at least ``window_s`` [s] where every joint moves slower than ``speed``
    [rad/s] and the deck does not move: ``(start, stop)`` sample indices, or None.

    Example
    -------
    >>> rest_window(trial)                # doctest: +SKIP
    (0, 150)
    """
    still = np.all(np.abs(trial.qdot) < speed, axis=0) & np.all(np.abs(trial.deck[3:9]) < 1e-6, axis=0)
    need = int(round(window_s / trial.dt))
    run = 0
    for k, s in enumerate(still):
        run = run + 1 if s else 0
        if run >= need:
            start = k - run + 1
            stop = start + run
            while stop < still.size and still[stop]:
                stop += 1
            return start, stop
    return None


def noise_floor(model, trials, p, checks, activation=None, draws: int = FLOOR_DRAWS, seed: int = 0,
                angle_drift_deg: float = 0.0) -> dict:
    """The held-out RMSE [N m] that measurement noise alone produces, beside the model's error.

    **Angles.** Each trial's white angle noise ``sigma`` per joint is Winter's intercept
    (``checks``: :func:`cutoff_checks`). Each Monte-Carlo draw adds white noise of that ``sigma``
    to the trial's angles, runs it through the trial's own pipeline (low-pass at its cut-off,
    quintic spline) and through the same functions the diagnosis compares with
    (:func:`nmsk_ocp.diagnosis.analysis.held_out_torques`: the model's inverse dynamics and
    joint torques at the calibrated ``p``), and takes the RMS change of the residual per joint,
    pooled over the trials. The floor is the mean over ``draws``; its uncertainty the standard
    deviation over draws (how much the noise's share of a held-out RMSE changes from one noise
    realization to the next).

    **Drift.** Slow drift of the angles (a marker set slipping, a sensor's bias) lies in the
    movement's own band, so no analysis of the data can measure it. A drift the user declares
    (``angle_drift_deg``, the largest excursion of each angle [deg], e.g. 0.3 for lab motion
    capture) is drawn into every draw with the generator's own model
    (:func:`nmsk_ocp.synth.specs.angle_drift`); without one, ``drift`` says that it is left out.

    **EMG.** From a rest window (:func:`rest_window`) of a trial, when there is one: each
    channel's envelope RMS about its mean there [fraction of MVC], propagated the same way (the
    noise low-passed at 6 Hz, as the envelopes are). Without a rest window the EMG's share is
    left out, and ``emg`` says so.

    Parameters
    ----------
    model : the calibrated base model; p : its parameter vector
    trials : list of CalibrationTrial (the validation trials)
    checks : dict
        :func:`cutoff_checks` of (at least) these trials.
    activation : dict, optional
        Per trial, the activations at ``p`` (reused: angle noise does not change them).

    Returns
    -------
    dict
        ``rmse`` per joint [N m], ``norm`` [N m], ``uncertainty`` (of the norm) [N m],
        ``angle_noise_deg`` (per trial and joint, the sigma used), ``draws``, ``trials``
        (those with raw angles), ``emg`` (``rest_window`` and ``rmse`` per joint, or ``note``),
        ``angles`` (``rmse``, ``norm``: the angles' share alone, drift included) and ``drift``
        (``angle_drift_deg`` and ``note``). All None with a ``note``
        when no trial has raw angles.

    Example
    -------
    >>> f = noise_floor(model, val, res.p, cutoff_checks(val))            # doctest: +SKIP
    >>> round(f["norm"], 1), round(f["uncertainty"], 2)                    # doctest: +SKIP
    (14.2, 0.21)
    """
    from nmsk_ocp.base.names import JOINTS
    from nmsk_ocp.diagnosis.analysis import held_out_torques
    activation = activation or {}
    usable = [t for t in trials if t.name in checks and getattr(t, "cutoff_hz", None)]
    if not usable:
        return {"rmse": None, "norm": None, "uncertainty": None, "trials": [],
                "note": "no validation trial has raw angles: the noise floor is unknown"}
    ref = {t.name: held_out_torques(model, t, p, activation.get(t.name)) for t in usable}
    sigma = {t.name: np.radians([checks[t.name]["per_joint"][j]["noise_deg"] for j in JOINTS]) for t in usable}
    drift = np.radians(float(angle_drift_deg or 0.0))
    per_draw, rng = _angle_draws(model, usable, p, sigma, activation, ref, draws, seed, drift)
    angles = per_draw.mean(axis=0)
    emg = _emg_floor(model, usable, p, ref, rng, draws)
    total = angles if emg.get("rmse") is None else np.sqrt(angles**2 + np.array([emg["rmse"][j] for j in JOINTS])**2)
    norms = np.linalg.norm(per_draw, axis=1)
    unc = float(np.std(norms, ddof=1))
    if emg.get("rmse") is not None:
        unc = float(np.hypot(unc, emg["uncertainty"]))
    return {"rmse": dict(zip(JOINTS, map(float, total))), "norm": float(np.linalg.norm(total)), "uncertainty": unc,
            "angles": {"rmse": dict(zip(JOINTS, map(float, angles))), "norm": float(np.linalg.norm(angles))},
            "emg": emg, "angle_noise_deg": {k: dict(zip(JOINTS, map(float, np.degrees(v)))) for k, v in sigma.items()},
            "draws": int(per_draw.shape[0]), "trials": [t.name for t in usable], "drift": drift_note(angle_drift_deg)}


def drift_note(angle_drift_deg) -> dict:
    """The floor's ``drift`` entry: the declared drift [deg] and what it means."""
    d = float(angle_drift_deg or 0.0)
    if d > 0:
        return {"angle_drift_deg": d, "note": f"a declared slow drift of {d:g} deg on every angle is in the floor"}
    return {"angle_drift_deg": 0.0,
            "note": "slow drift of the angles is not in the floor: it lies in the movement's band, so the data "
                    "cannot show it; declare it (noise_floor.angle_drift_deg, e.g. 0.3 deg for lab motion "
                    "capture) to count it"}


def _angle_draws(model, trials, p, sigma, activation, ref, draws, seed, drift_rad=0.0):
    """Per Monte-Carlo draw, the RMS change [N m] (3,) of the residual that the angle noise
    ``sigma`` (per trial, (3,) [rad]) and the drift ``drift_rad`` make, pooled over ``trials``;
    and the generator, which the EMG's share draws on next. The same ``seed`` gives the same
    noise for any model."""
    from nmsk_ocp.diagnosis.analysis import held_out_torques
    rng = np.random.default_rng(seed)
    ref = ref or {t.name: held_out_torques(model, t, p, activation.get(t.name)) for t in trials}
    n = sum(t.n for t in trials)
    per_draw = []
    for _ in range(max(2, int(draws))):
        ss = np.zeros(3)
        for t in trials:
            dR = angle_noise_torques(model, t, p, sigma[t.name], rng, activation.get(t.name), ref[t.name],
                                     drift_rad)
            ss += np.sum(dR ** 2, axis=1)
        per_draw.append(np.sqrt(ss / n))
    return np.array(per_draw), rng


def hypothesis_floor(model, trials, p, floor, activation=None, seed: int = 0) -> dict:
    """The noise floor of a fit whose free parameters change the inverse-dynamics target
    (segment inertia, anthropometry): the base floor's angle noise (``floor``: a
    :func:`noise_floor` result, its ``angle_noise_deg`` per trial and draws), drawn again with the
    same ``seed`` through ``model`` at ``p``, plus the base floor's EMG share, which the target
    does not carry. Such a fit scales the noise that twice-differentiated angles put into the
    target, so its held-out error falls with its own floor even when it explains nothing.

    Returns ``rmse`` per joint [N m] and ``norm`` [N m] (None without an angle floor).

    Example
    -------
    >>> hypothesis_floor(model_h, val, fit_p, noise_floor(base, val, p, checks))["norm"]   # doctest: +SKIP
    12.6
    """
    from nmsk_ocp.base.names import JOINTS
    deg = floor.get("angle_noise_deg") or {}
    usable = [t for t in trials if t.name in deg]
    if floor.get("norm") is None or not usable:
        return {"rmse": None, "norm": None}
    sigma = {t.name: np.radians([deg[t.name][j] for j in JOINTS]) for t in usable}
    drift = np.radians((floor.get("drift") or {}).get("angle_drift_deg", 0.0))
    per_draw, _ = _angle_draws(model, usable, p, sigma, activation or {}, None, floor.get("draws", FLOOR_DRAWS),
                               seed, drift)
    total = per_draw.mean(axis=0)
    emg = (floor.get("emg") or {}).get("rmse")
    if emg is not None:
        total = np.sqrt(total ** 2 + np.array([emg[j] for j in JOINTS]) ** 2)
    return {"rmse": dict(zip(JOINTS, map(float, total))), "norm": float(np.linalg.norm(total))}


def noise_corrected_drop(ref: dict, fit: dict) -> float:
    """The fall of the held-out norm [N m] from ``ref`` to ``fit`` that is not the noise floor's
    own fall: each a dict with ``norm`` and ``floor`` (the noise floor's norm that applies to it,
    [N m], or None). With equal floors (a fit that leaves the target alone) it is the plain
    ``ref["norm"] - fit["norm"]``. Otherwise the measurement noise is taken as independent of the
    model's error (``norm**2 = error**2 + floor**2``): the norm ``ref`` would have with ``fit``'s
    floor, ``sqrt(ref_norm**2 - ref_floor**2 + fit_floor**2)``, less ``fit``'s norm.

    Example
    -------
    >>> noise_corrected_drop({"norm": 10.0, "floor": 8.0}, {"norm": 9.0, "floor": 8.0})
    1.0
    >>> round(noise_corrected_drop({"norm": 10.0, "floor": 8.0}, {"norm": 9.0, "floor": 6.6}), 2)
    -0.08
    """
    fr, ff = ref.get("floor"), fit.get("floor")
    if fr is None or ff is None or fr == ff:
        return ref["norm"] - fit["norm"]
    return float(np.sqrt(max(ref["norm"] ** 2 - fr ** 2 + ff ** 2, 0.0)) - fit["norm"])


def _emg_floor(model, trials, p, ref, rng, draws):
    """The EMG noise's share of the floor, from the first rest window found (or a note)."""
    import dataclasses

    from nmsk_ocp.base.names import JOINTS, MUSCLES
    from nmsk_ocp.diagnosis.analysis import held_out_torques
    from nmsk_ocp.signals.processing import butter_lowpass
    found = next(((t, w) for t in trials for w in [rest_window(t)] if w is not None), None)
    if found is None:
        return {"rmse": None, "note": f"no rest window (at least {REST_WINDOW_S:g} s with every joint slower "
                                      f"than {np.degrees(REST_SPEED):g} deg/s and the deck still) in the "
                                      f"validation trials: the EMG noise's share is left out"}
    t, (a, b) = found
    e_rms = np.std(np.asarray(t.emg, float)[:, a:b], axis=1)
    per_draw = []
    for _ in range(max(2, int(draws))):
        ss, n = np.zeros(3), 0
        for tr in trials:
            w = butter_lowpass(rng.standard_normal(tr.emg.shape), 1.0 / tr.dt, 6.0)
            w /= np.maximum(w.std(axis=1, keepdims=True), 1e-12)
            noisy = dataclasses.replace(tr, emg=np.maximum(np.asarray(tr.emg, float) + e_rms[:, None] * w, 0.0))
            tg, md = held_out_torques(model, noisy, p, None, ref[tr.name][0])
            ss += np.sum((md - ref[tr.name][1]) ** 2, axis=1)
            n += tr.n
        per_draw.append(np.sqrt(ss / n))
    per_draw = np.array(per_draw)
    rm = per_draw.mean(axis=0)
    return {"rmse": dict(zip(JOINTS, map(float, rm))), "norm": float(np.linalg.norm(rm)),
            "uncertainty": float(np.std(np.linalg.norm(per_draw, axis=1), ddof=1)),
            "rest_window": {"trial": t.name, "start_s": float(t.time[a]), "end_s": float(t.time[b - 1])},
            "envelope_rms": dict(zip(MUSCLES, map(float, e_rms)))}

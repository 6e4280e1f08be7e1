"""What can be wrong with an imported recording although every number in it is valid.

Each check returns warnings (sentences naming the file, the channel or joint, what was seen and
what to do); the import puts them in its report and in the summary it prints.

* :func:`peak_normalised_channels` -- EMG envelopes divided by their own maximum: every
  channel's peak is 1, whatever the muscle's effort, so a calibration's strength scales absorb
  the missing MVC normalisation (and go to their bounds).
* :func:`raised_floor_channels` -- envelopes that never fall near zero: a baseline (noise floor,
  DC offset, crosstalk) the model reads as a constant excitation.
* :func:`moment_legs_check` -- measured joint moments against the model's gravity moments at the
  recorded posture: one leg's moments in a two-leg model are about half of them.

Example
-------
>>> import numpy as np
>>> env = {"TA": np.array([0.0, 0.5, 1.0]), "SOL": np.array([0.0, 1.0, 0.2]), "VAS": np.array([0.1, 1.0, 0.0])}
>>> peak_normalised_channels(env, "emg.sto")[0][:61]
'emg.sto: the EMG channels TA, SOL, VAS each peak at 1.000 (wi'
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS

#: A channel whose maximum lies within this of 1 looks divided by its own peak.
PEAK_ONE_TOL = 0.01
#: How many channels peaking at 1 make the recording look peak-normalised.
PEAK_ONE_MIN_CHANNELS = 3
#: An envelope whose 2nd percentile is above this fraction of its peak never falls near zero.
FLOOR_FRACTION = 0.10
FLOOR_PERCENTILE = 2.0
#: Ratios of the measured to the model's gravity moments that mean one leg's (or two legs') moments.
ONE_LEG_RATIO = (0.35, 0.70)
TWO_LEGS_RATIO = (1.45, 2.90)
#: Below this R^2 the moments do not follow the quasi-static gravity moments: no conclusion.
GRAVITY_R2_MIN = 0.6


def peak_normalised_channels(envelopes: dict, where: str) -> list[str]:
    """A warning when :data:`PEAK_ONE_MIN_CHANNELS` or more channels each peak at 1 (within
    :data:`PEAK_ONE_TOL`): the envelopes look divided by their own maximum.

    Parameters
    ----------
    envelopes : dict[str, array (N,)]
        Channel -> envelope, in the file's units.
    where : str
        The file.

    Returns
    -------
    list of str
        Zero or one warning.

    Example
    -------
    >>> peak_normalised_channels({"TA": np.array([0.0, 0.4])}, "emg.sto")
    []
    """
    ones = [lab for lab, x in envelopes.items()
            if np.size(x) and abs(float(np.nanmax(x)) - 1.0) <= PEAK_ONE_TOL]
    if len(ones) < min(PEAK_ONE_MIN_CHANNELS, len(envelopes)) or not ones:
        return []
    return [f"{where}: the EMG channels {', '.join(ones)} each peak at 1.000 (within {PEAK_ONE_TOL:g}): the "
            "envelopes look divided by their own maximum in this trial (peak-normalised), so every muscle "
            "reaches its MVC here whatever its effort, and a calibration's strength scales absorb the "
            "difference (they go to their bounds). Normalise by MVC trials instead: give their envelopes "
            "(--opensim-emg-mvc, opensim_emg_mvc; the trial's envelopes unnormalised), or emg_scale per muscle "
            "(this trial's peak / the MVC peak)"]


def raised_floor_channels(envelopes: dict, where: str, time=None) -> list[str]:
    """A warning per channel whose :data:`FLOOR_PERCENTILE` th percentile is above
    :data:`FLOOR_FRACTION` of its peak: it never falls near zero.

    Parameters
    ----------
    envelopes : dict[str, array (N,)]
        Channel -> envelope (file units).
    where : str
        The file.
    time : array (N,), optional
        s; the span is named.

    Returns
    -------
    list of str

    Example
    -------
    >>> raised_floor_channels({"RF": np.linspace(0.2, 1.0, 50)}, "emg.sto")[0][:78]
    "emg.sto: EMG channel 'RF' never falls near zero: 98 % of its samples are above"
    """
    out = []
    for lab, x in envelopes.items():
        x = np.asarray(x, float)
        peak = float(np.nanmax(x)) if x.size else 0.0
        if peak <= 0:
            continue
        floor = float(np.nanpercentile(x, FLOOR_PERCENTILE))
        if floor > FLOOR_FRACTION * peak:
            span = f" over {time[0]:.3f}-{time[-1]:.3f} s" if time is not None and len(time) else ""
            out.append(f"{where}: EMG channel '{lab}' never falls near zero: {100 - FLOOR_PERCENTILE:g} % of its "
                       f"samples{span} are above {floor:.3g}, {100 * floor / peak:.0f} % of its peak {peak:.3g}. "
                       "The model reads "
                       "that floor as a constant excitation of the muscle. Unless the muscle is tonically active "
                       "throughout this task (the soleus in quiet standing), subtract the resting baseline (the "
                       "envelope of a rest recording), check the electrode for noise or crosstalk, or let the "
                       "diagnosis test an EMG offset (effect emg_offset)")
    return out


def moment_legs_check(model, angles_deg, torque, legs_map, legs_model, where: str) -> dict:
    """The measured moments against the model's gravity moments at the recorded posture.

    With the deck still and the motion slow (standing, squats, sway), the joint moments that
    hold the body up are about the model's gravity moments ``G(q)`` (its inverse dynamics at
    zero velocity and acceleration). The measured moments are regressed on ``G`` over all
    joints and samples: ``T = k G``. One leg's moments where the model stands for two legs give
    ``k`` about 0.5.

    Parameters
    ----------
    model : Model
        With the subject's height and mass.
    angles_deg : array (3, N)
        ankle, knee, hip [deg], model convention.
    torque : array (3, N)
        The trial's torques [N m] (after the map's ``legs`` scaling).
    legs_map : int or None
        The legs the map says the moment columns stand for (None: a trial's torques, checked
        by the calibration).
    legs_model : int
        The model's ``legs``.
    where : str
        The moment file.

    Returns
    -------
    dict
        ``ratio`` (k), ``r2`` (of the fit), ``per_joint`` (k per joint), ``warning`` (a
        sentence, or None) and ``verdict``: ``'consistent'``, ``'one leg'``, ``'two legs'`` or
        ``'not conclusive'``.

    Example
    -------
    >>> chk = moment_legs_check(model, q_deg, tau, 2, 2, "id.sto")     # doctest: +SKIP
    >>> chk["verdict"]                                                  # doctest: +SKIP
    'one leg'
    """
    q = np.radians(np.asarray(angles_deg, float))
    z = np.zeros_like(q)
    G = np.asarray(model.evaluate("inverse_dynamics", q=q, qdot=z, qddot=z,
                                  deck=np.zeros((9, q.shape[1])))["tau"], float)
    T = np.asarray(torque, float)
    gg = float((G * G).sum())
    k = float((T * G).sum() / gg) if gg > 0 else float("nan")
    res = T - k * G
    tot = float(((T - T.mean()) ** 2).sum())
    r2 = 1.0 - float((res ** 2).sum()) / tot if tot > 0 else float("nan")
    per = {j: float((T[i] * G[i]).sum() / (G[i] ** 2).sum()) if (G[i] ** 2).sum() > 0 else float("nan")
           for i, j in enumerate(JOINTS)}
    out = {"ratio": k, "r2": r2, "per_joint": per, "warning": None, "verdict": "consistent"}
    if not r2 >= GRAVITY_R2_MIN:
        out["verdict"] = "not conclusive"
        out["note"] = (f"{where}: the measured moments do not follow the model's gravity moments at the recorded "
                       f"posture (R^2 {r2:.2f} of T = k G, k = {k:.2f}): a dynamic task (gait) or a moving deck; "
                       "the number of legs they stand for was not checked against the body weight")
        return out
    said = f"although the map says legs: {legs_map}" if legs_map is not None else "in the trial's torque columns"
    if ONE_LEG_RATIO[0] <= k <= ONE_LEG_RATIO[1]:
        out["verdict"] = "one leg"
        fix = (f"Set legs: 1 in the map (the moments are then multiplied by {legs_model}), or map both legs' "
               "columns (moments.knee: [knee_angle_r_moment, knee_angle_l_moment])" if legs_map is not None else
               f"Multiply them by {legs_model} (nmsk import --opensim-id with legs: 1 in the map does it), or "
               "give the model legs: 1; a calibration on them puts the strength scales on their lower bounds")
        out["warning"] = (f"{where}: the measured moments are {k:.2f} x the model's gravity moments at the recorded "
                          f"posture (R^2 {r2:.2f}; the model stands for {legs_model} legs): they look like one "
                          f"leg's moments {said}. {fix}")
    elif TWO_LEGS_RATIO[0] <= k <= TWO_LEGS_RATIO[1]:
        out["verdict"] = "two legs"
        fix = ("If the columns are already both legs' sum, set legs: 2" if legs_map is not None else
               "If they are both legs' sum for a one-leg model, halve them")
        out["warning"] = (f"{where}: the measured moments are {k:.2f} x the model's gravity moments at the recorded "
                          f"posture (R^2 {r2:.2f}): about twice what the model's {legs_model} leg(s) carry, {said}. "
                          f"{fix}; check the subject's mass")
    return out

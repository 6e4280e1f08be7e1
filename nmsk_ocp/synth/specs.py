"""What a synthetic trial is and how noisy it is measured: the generator's two records.

Example
-------
>>> TrialSpec("S1_squat", kind="squat", duration=10.0).period
2.5
"""

from __future__ import annotations

from dataclasses import dataclass

from nmsk_ocp.base.names import JOINTS, MUSCLES, REFERENCE_POSTURE_DEG, crosstalk_matrix


@dataclass
class TrialSpec:
    """One synthetic trial.

    ``kind`` is ``squat`` (body-weight squats: knee from -5 deg to
    ``depth_deg`` and back every ``period`` s, the ankle following and the hip
    keeping the centre of mass over the mid-foot) or
    ``sway`` (holding ``posture_deg`` while swaying with the deck: the
    angles respond to the deck's accelerations with ``sway_gain`` deg per
    m/s^2 and follow its pitch, plus slow postural wander). ``deck`` is a
    :meth:`DeckMotion.from_config` mapping (None: still), ``deck_start`` the
    time [s] within the deck profile where the trial starts.
    """

    name: str
    kind: str = "squat"
    duration: float = 10.0
    period: float = 2.5
    depth_deg: float = -65.0
    posture_deg: tuple = tuple(REFERENCE_POSTURE_DEG[j] for j in JOINTS)
    sway_gain: float = 1.5
    deck: dict | None = None
    deck_start: float = 0.0
    kinematics_cutoff_hz: float = 6.0


@dataclass
class NoiseSpec:
    """Measurement noise: ``emg`` relative (low-passed at 6 Hz, std as a fraction
    of the envelope), ``angle_deg`` white angle noise [deg], ``torque`` white
    torque noise [N m] (only if torques are written), ``metabolic`` relative,
    ``angle_drift_deg`` the largest slow drift of each angle [deg] (a random
    wander below 0.2 Hz, e.g. of the markers on the skin; 0: none),
    ``emg_offset`` a baseline added to each envelope [fraction of MVC] (one
    value for every channel, or 7 in :data:`~nmsk_ocp.base.names.MUSCLES` order;
    an electrode's DC or a normalisation error), ``emg_crosstalk`` the fraction
    of each anatomical neighbour's envelope mixed into a channel
    (:data:`EMG_NEIGHBOURS`; 0: none). The envelope as recorded is
    ``clip(E_noisy_k + c sum_{j in N(k)} E_noisy_j + offset_k, 0, 1.5)``
    (:func:`measured_envelopes`)."""

    emg: float = 0.05
    angle_deg: float = 0.02
    torque: float = 0.0
    metabolic: float = 0.05
    angle_drift_deg: float = 0.0
    emg_offset: float | tuple = 0.0
    emg_crosstalk: float = 0.0


def measured_envelopes(E, noise: NoiseSpec):
    """Envelopes (7, N) [fraction of MVC] as recorded: neighbour crosstalk and baseline offsets of
    ``noise`` applied to ``E`` (the envelopes with their multiplicative noise), clipped to [0, 1.5].

    Example
    -------
    >>> import numpy as np
    >>> E = np.full((7, 3), 0.1)
    >>> round(float(measured_envelopes(E, NoiseSpec(emg_offset=0.01, emg_crosstalk=0.0))[0, 0]), 3)
    0.11
    """
    import numpy as np
    out = crosstalk_matrix(noise.emg_crosstalk) @ np.asarray(E, float) if noise.emg_crosstalk else np.asarray(E, float)
    off = np.broadcast_to(np.asarray(noise.emg_offset, float), (len(MUSCLES),))
    return np.clip(out + off[:, None], 0.0, 1.5)


#: The corner [Hz] of the slow angle drift (:func:`angle_drift`): a marker set slipping on the skin
#: or an inertial sensor's bias drifts over tens of seconds, well below the movement's band.
DRIFT_CORNER_HZ = 0.2


def angle_drift(rng, shape, rate: float, amplitude):
    """A slow random drift of each angle row, of largest size ``amplitude`` (same unit as the
    result; a scalar or one per row): a random walk of ``shape`` (rows, N) low-passed at
    :data:`DRIFT_CORNER_HZ` (``rate`` [Hz]), made zero-mean and scaled so that each row's largest
    excursion is ``amplitude``. The generator and the diagnosis's noise floor draw the same one.

    Example
    -------
    >>> import numpy as np
    >>> d = angle_drift(np.random.default_rng(0), (3, 2000), 100.0, 0.3)
    >>> float(np.abs(d).max(axis=1).round(6)[0]), abs(float(d.mean())) < 1e-12
    (0.3, True)
    """
    import numpy as np

    from nmsk_ocp.signals.processing import butter_lowpass
    drift = np.cumsum(rng.standard_normal(shape), axis=1)
    drift = butter_lowpass(drift - drift.mean(axis=1, keepdims=True), rate, DRIFT_CORNER_HZ)
    drift -= drift.mean(axis=1, keepdims=True)
    amp = np.asarray(amplitude, float).reshape(-1, 1) if np.ndim(amplitude) else amplitude
    return amp * drift / np.maximum(np.abs(drift).max(axis=1, keepdims=True), 1e-12)

"""What a synthetic trial is and how noisy it is measured: the generator's two records.

Example
-------
>>> TrialSpec("S1_squat", kind="squat", duration=10.0).period
2.5
"""

from __future__ import annotations

from dataclasses import dataclass

from .names import JOINTS, REFERENCE_POSTURE_DEG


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
    wander below 0.2 Hz, e.g. of the markers on the skin; 0: none)."""

    emg: float = 0.05
    angle_deg: float = 0.02
    torque: float = 0.0
    metabolic: float = 0.05
    angle_drift_deg: float = 0.0

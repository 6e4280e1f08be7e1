"""Tracking goals: hold a posture, follow measured angles or EMG, keep the head still
(docs/optimal-control.md section 3).
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES, REFERENCE_POSTURE_DEG

from .goal_base import Goal, check_joints, check_muscles


def _posture(reference, where):
    if reference is None:
        return np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
    if isinstance(reference, dict):
        check_joints(list(reference), where)
        default = np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
        return np.array([float(reference.get(j, default[i])) for i, j in enumerate(JOINTS)])
    q = np.asarray(reference, float).ravel()
    if q.shape != (3,):
        raise DataError(f"{where}: the reference posture needs 3 angles (ankle, knee, hip) in rad")
    return q


class PostureTracking(Goal):
    """Hold a posture: ``sum_j (q_j - q_ref_j)^2`` [rad^2].

    Parameters
    ----------
    weight : float
    reference : 3-vector or dict by joint, rad
        Default: the reference semi-squat (20, -40, 30) deg.
    joints : sequence of str, optional
        Subset of the joints (default all).

    Example
    -------
    >>> import numpy as np
    >>> g = PostureTracking(weight=10.0, reference=np.radians([20.0, -40.0, 30.0]))
    >>> np.degrees(g.reference_posture).round(1).tolist()
    [20.0, -40.0, 30.0]
    """

    name = "posture_tracking"

    def __init__(self, weight=1.0, reference=None, joints=None):
        super().__init__(weight)
        self.reference_posture = _posture(reference, "PostureTracking")
        self.joints = check_joints(joints, "PostureTracking")

    def validate(self, problem):
        for i, j in enumerate(JOINTS):
            lo, hi = JOINT_RANGES_DEG[j]
            d = np.degrees(self.reference_posture[i])
            if not lo <= d <= hi:
                raise DataError(f"PostureTracking: the reference {j} angle {d:.4g} deg is outside the "
                                f"geometry's range [{lo:g}, {hi:g}] deg")

    def integrand(self, s):
        return sum((s.q[JOINTS.index(j)] - self.reference_posture[JOINTS.index(j)]) ** 2 for j in self.joints)


class _SampledReference(Goal):
    """A goal tracking time series given on their own time grid (linear interpolation)."""

    rows: tuple = ()

    def __init__(self, weight, time, values, what):
        super().__init__(weight)
        self.time = np.asarray(time, float).ravel()
        self.values = np.atleast_2d(np.asarray(values, float))
        if self.values.shape != (len(self.rows), self.time.size):
            raise DataError(f"{type(self).__name__}: {what} must have shape ({len(self.rows)}, "
                            f"{self.time.size}) to match time, got {self.values.shape}")
        if self.time.size < 2 or np.any(np.diff(self.time) <= 0):
            raise DataError(f"{type(self).__name__}: time must be strictly increasing (at least 2 samples)")

    def validate(self, problem):
        tol = 1e-9 * max(1.0, problem.duration)
        if problem.start < self.time[0] - tol or problem.end > self.time[-1] + tol:
            raise DataError(f"{type(self).__name__}: the data cover [{self.time[0]:g}, {self.time[-1]:g}] s, "
                            f"not the horizon [{problem.start:g}, {problem.end:g}] s")

    def reference(self, time):
        return np.array([np.interp(time, self.time, v) for v in self.values])


class KinematicsTracking(_SampledReference):
    """Track measured joint angles: ``sum_j (q_j - q_meas_j(t))^2`` [rad^2].

    Parameters
    ----------
    time : array (N,)
        s.
    q : array (3, N)
        Joint angles [rad] (ankle, knee, hip).
    weight : float
    joints : sequence of str, optional

    Example
    -------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 11)
    >>> g = KinematicsTracking(t, np.radians(np.tile([[20.0], [-40.0], [30.0]], (1, 11))))
    >>> g.reference(np.array([0.5])).shape
    (3, 1)
    """

    name = "kinematics_tracking"
    rows = JOINTS

    def __init__(self, time, q, weight=1.0, joints=None):
        super().__init__(weight, time, q, "q")
        self.joints = check_joints(joints, "KinematicsTracking")

    @classmethod
    def from_trial(cls, trial, weight=1.0, joints=None, cutoff_hz=6.0):
        """From a :class:`~nmsk_ocp.trials.trial.Trial`: its angles filtered as docs/model.md section 7 says."""
        from nmsk_ocp.signals.processing import kinematics
        k = kinematics(trial, cutoff_hz=cutoff_hz)
        return cls(k.time, k.q, weight, joints)

    def integrand(self, s):
        return sum((s.q[i] - s.reference[i]) ** 2 for i, j in enumerate(JOINTS) if j in self.joints)


class EMGTracking(_SampledReference):
    """Track normalized EMG envelopes: ``sum_i (x_i - e_i(t))^2``, x the excitations or activations.

    The excitation control at time ``t`` is the envelope of ``t - d`` (``d`` the model's
    ``excitation_delay``, docs/model.md section 1.5): with ``target="excitation"`` and
    ``clock="emg"`` (the default; envelopes as recorded) it is compared with the data at ``t - d``,
    the data held before their first sample as the calibration holds them. ``clock="muscle"``
    compares at ``t`` (data on the control's own clock, e.g. a result's ``excitation_<M>``).
    Activations are compared at ``t``.

    Parameters
    ----------
    time : array (N,)
        s.
    emg : array (7, N)
        MVC-normalized envelopes (names.MUSCLES order).
    weight : float
    target : {"excitation", "activation"}
    muscles : sequence of str, optional
    clock : {"emg", "muscle"}
        The clock of the data (see above).

    Example
    -------
    >>> import numpy as np
    >>> g = EMGTracking(np.linspace(0, 1, 5), np.full((7, 5), 0.1), target="activation")
    >>> g.target
    'activation'
    """

    name = "emg_tracking"
    rows = MUSCLES

    def __init__(self, time, emg, weight=1.0, target="excitation", muscles=None, clock="emg"):
        super().__init__(weight, time, emg, "emg")
        if target not in ("excitation", "activation"):
            raise DataError(f"EMGTracking: target must be excitation or activation, got {target!r}")
        if clock not in ("emg", "muscle"):
            raise DataError(f"EMGTracking: clock must be emg or muscle, got {clock!r}")
        self.target = target
        self.muscles = check_muscles(muscles, "EMGTracking")
        self.clock = clock

    @classmethod
    def from_trial(cls, trial, weight=1.0, target="excitation", muscles=None, clock="emg"):
        """From a :class:`~nmsk_ocp.trials.trial.Trial`'s EMG envelopes."""
        return cls(trial.time, trial.emg, weight, target, muscles, clock)

    def reference_for(self, problem, time):
        """The data at the grid times, each muscle's envelope at ``t - excitation_delay`` (see above)."""
        if self.target != "excitation" or self.clock != "emg" or problem.actuation != "muscle":
            return self.reference(time)
        d = problem.model.excitation_delay(problem.parameters)
        return np.array([np.interp(np.asarray(time) - d[i], self.time, v) for i, v in enumerate(self.values)])

    def validate(self, problem):
        super().validate(problem)
        if problem.actuation != "muscle":
            raise DataError("EMGTracking needs a muscle-driven problem")

    def integrand(self, s):
        x = s.excitation if self.target == "excitation" else s.a
        return sum((x[i] - s.reference[i]) ** 2 for i, m in enumerate(MUSCLES) if m in self.muscles)


class HeadStability(Goal):
    """Keep the head (HAT top) still in space: ``sum_axes v_axis^2`` or ``acc_axis^2``.

    The head's inertial velocity [m/s] or acceleration [m/s^2] is the time
    derivative of the ``points`` Function's ``head`` along the motion (joint
    angles and the deck's position), exact (CasADi ``jtimes``).

    Parameters
    ----------
    weight : float
    quantity : {"acceleration", "velocity"}
    axes : str
        ``"x"`` (surge direction), ``"y"`` (vertical) or ``"xy"``.

    Example
    -------
    >>> HeadStability(quantity="velocity", axes="x").axes
    'x'
    """

    name = "head_stability"

    def __init__(self, weight=1.0, quantity="acceleration", axes="xy"):
        super().__init__(weight)
        if quantity not in ("acceleration", "velocity"):
            raise DataError(f"HeadStability: quantity must be acceleration or velocity, got {quantity!r}")
        if axes not in ("x", "y", "xy"):
            raise DataError(f"HeadStability: axes must be 'x', 'y' or 'xy', got {axes!r}")
        self.quantity = quantity
        self.axes = axes

    def integrand(self, s):
        v = s.head_acceleration if self.quantity == "acceleration" else s.head_velocity
        return sum(v["xy".index(k)] ** 2 for k in self.axes)

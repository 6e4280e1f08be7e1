"""Sensor models of the dynamic estimation: each measurement compared where it was measured.

A recorded channel is the model's quantity seen through its sensor, with a declared noise:

* **joint angles** (motion capture, IK): ``q_meas_j(t) = q_j(t) + bias_j(t) + noise``, the
  bias a slow cubic B-spline per joint (knots every ``bias_knot_s`` s; a marker set slipping on
  the skin, an IMU's drift), the noise white with ``sigma_j`` [rad]. The angles are compared as
  angles, never differentiated.
* **EMG envelopes**: ``emg_m(t) = g_m (e_m(t) + sum_n c_mn e_n(t)) + b_m + noise``: ``e`` the
  excitations (decision variables on the grid), ``g_m`` the channel's gain (an MVC
  normalisation error), ``b_m`` its baseline (an electrode's DC, a bad rest level), ``c_mn`` the
  crosstalk from the declared anatomical neighbours (:data:`~nmsk_ocp.base.names.EMG_NEIGHBOURS`),
  noise with ``sigma_m`` [fraction of MVC]. The envelope at ``t`` is compared with the control
  at ``t + delay`` (the control's clock, docs/model.md section 1.5), every neighbour with the
  channel's own clock.
* **joint torques** where a trial carries them (an inverse-dynamics moment of a lab's pipeline):
  ``tau_meas_j(t) = tau_j(t) + noise`` with ``sigma_j`` [N m].

Each sensor is a goal of the transcription (:mod:`nmsk_ocp.ocp.goal_base`) whose integrand is
``0.5 sum_c ((meas_c - model_c) / sigma_c)^2`` at one grid point, weighted by ``1 / h`` so that
the trapezoidal quadrature is the sum over the samples (the end samples count half): the
objective is the negative log-likelihood up to its constant. ``1 / sigma`` rides in the goal's
reference rows, NLP parameters, so a re-estimated noise level re-solves without rebuilding.
:class:`Priors` adds ``0.5 sum_i ((e_i - mean_i) / sd_i)^2`` on the estimated variables: the
fit is the posterior mode.

Example
-------
>>> import numpy as np
>>> t = np.linspace(0.0, 10.0, 1001)
>>> bias_basis(t, knot_s=5.0).shape
(5, 1001)
"""

from __future__ import annotations

import abc

import numpy as np
from scipy.interpolate import BSpline

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import EMG_NEIGHBOURS, JOINTS, MUSCLES
from nmsk_ocp.ocp.goal_base import Goal

#: Crosstalk pairs ``(channel, neighbour)`` in MUSCLES order: the declared anatomical neighbours.
CROSSTALK_PAIRS = tuple((m, n) for m in MUSCLES for n in EMG_NEIGHBOURS[m])


def bias_basis(time, knot_s: float) -> np.ndarray:
    """Cubic B-spline basis (nb, N) over ``time`` [s] with uniform knots at most ``knot_s`` apart.

    The rows sum to 1 at every time, so equal coefficients make a constant bias.
    """
    t = np.asarray(time, float).ravel()
    if not knot_s > 0:
        raise DataError(f"the angle bias's knot spacing must be positive, got {knot_s!r} s")
    span = t[-1] - t[0]
    n_int = max(1, int(np.ceil(span / knot_s - 1e-9)))
    inner = np.linspace(t[0], t[-1], n_int + 1)
    knots = np.concatenate([[t[0]] * 3, inner, [t[-1]] * 3])
    B = BSpline.design_matrix(np.clip(t, t[0], t[-1]), knots, 3).toarray().T
    return B


def angle_bias_names(n_basis: int) -> list:
    """The estimated variables of the angle biases: ``angle_bias_<joint>_<k>`` [rad]."""
    return [f"angle_bias_{j}_{k}" for j in JOINTS for k in range(n_basis)]


def emg_parameter_names(crosstalk: bool = True) -> list:
    """The estimated variables of the EMG sensors: ``emg_gain_<M>`` [1], ``emg_baseline_<M>``
    [fraction of MVC] and, with ``crosstalk``, ``crosstalk_<M>_<N>`` [1] (N's envelope in M's)."""
    out = [f"emg_gain_{m}" for m in MUSCLES] + [f"emg_baseline_{m}" for m in MUSCLES]
    if crosstalk:
        out += [f"crosstalk_{m}_{n}" for m, n in CROSSTALK_PAIRS]
    return out


class _Sensor(Goal, abc.ABC):
    """A measured channel set on the estimator's grid: data rows, then ``1 / sigma`` rows."""

    rows: tuple = ()

    def __init__(self, time, values, sigma, weight, what):
        super().__init__(weight)
        self.time = np.asarray(time, float).ravel()
        self.values = np.atleast_2d(np.asarray(values, float))
        if self.values.shape != (len(self.rows), self.time.size):
            raise DataError(f"{type(self).__name__}: {what} must have shape ({len(self.rows)}, "
                            f"{self.time.size}), got {self.values.shape}")
        if not np.all(np.isfinite(self.values)):
            c, k = np.argwhere(~np.isfinite(self.values))[0]
            raise DataError(f"{type(self).__name__}: {what} has a non-finite value in channel "
                            f"{self.rows[c]} at t = {self.time[k]:g} s (row {k}); fill or cut the gap first")
        self.sigma = np.broadcast_to(np.asarray(sigma, float), (len(self.rows),)).copy()
        if not np.all(self.sigma > 0):
            raise DataError(f"{type(self).__name__}: every noise level must be positive, got {self.sigma}")

    def data(self, problem, time):
        """The data at the grid times (linear between samples)."""
        return np.array([np.interp(time, self.time, v) for v in self.values])

    def reference_for(self, problem, time):
        n = np.asarray(time).size
        return np.vstack([self.data(problem, time), np.repeat(1.0 / self.sigma[:, None], n, axis=1),
                          *self.extra_rows(time)])

    def extra_rows(self, time):
        return []

    @abc.abstractmethod
    def residuals(self, s):
        """``(measurement - model)`` per channel (SX list); the integrand scales them by 1/sigma."""

    def integrand(self, s):
        k = len(self.rows)
        inv = s.reference[k: 2 * k]
        return 0.5 * sum((r * inv[i]) ** 2 for i, r in enumerate(self.residuals(s)))


class AngleSensor(_Sensor):
    """Joint angles as recorded [rad], with a slow bias per joint and white noise ``sigma`` [rad].

    Parameters
    ----------
    time : array (N,)
        s.
    q : array (3, N)
        Measured angles [rad] (ankle, knee, hip; the geometry's convention).
    sigma : float or (3,)
        White-noise level per joint [rad].
    weight : float
        ``1 / h`` on a grid of step ``h`` (the sum over samples).
    knot_s : float or None
        The bias's knot spacing [s]; None: no bias.

    Example
    -------
    >>> import numpy as np
    >>> t = np.linspace(0, 2, 201)
    >>> AngleSensor(t, np.zeros((3, 201)), np.radians(0.05), knot_s=1.0).n_basis
    5
    """

    name = "angle_sensor"
    rows = JOINTS

    def __init__(self, time, q, sigma, weight=1.0, knot_s=None):
        super().__init__(time, q, sigma, weight, "q")
        self.knot_s = knot_s
        self.n_basis = 0 if knot_s is None else bias_basis(self.time, knot_s).shape[0]

    def extra_rows(self, time):
        if not self.n_basis:
            return []
        # the basis of the sensor's own span, evaluated at the grid times
        B = bias_basis(self.time, self.knot_s)
        return [np.array([np.interp(time, self.time, b) for b in B])]

    def residuals(self, s):
        out = []
        B = s.reference[6:6 + self.n_basis]
        for i, j in enumerate(JOINTS):
            bias = sum(s.estimate(f"angle_bias_{j}_{k}") * B[k] for k in range(self.n_basis)) if self.n_basis else 0
            out.append(s.reference[i] - (s.q[i] + bias))
        return out


class EMGSensor(_Sensor):
    """EMG envelopes as recorded [fraction of MVC]: gain, baseline, neighbour crosstalk, noise.

    The data row of muscle m at grid time ``t`` is the envelope at ``t - delay_m`` (the control's
    clock); a channel's neighbours are read on its clock.

    Parameters
    ----------
    time : array (N,)
        s.
    emg : array (7, N)
        Envelopes (names.MUSCLES order).
    sigma : float or (7,)
        Noise level per channel [fraction of MVC].
    weight : float
    crosstalk : bool
        Whether the neighbour crosstalk coefficients are in the model of the sensor.

    Example
    -------
    >>> import numpy as np
    >>> EMGSensor(np.linspace(0, 1, 11), np.full((7, 11), 0.1), 0.02).rows[0]
    'GLU'
    """

    name = "emg_sensor"
    rows = MUSCLES

    def __init__(self, time, emg, sigma, weight=1.0, crosstalk=True):
        super().__init__(time, emg, sigma, weight, "emg")
        self.crosstalk = bool(crosstalk)

    def data(self, problem, time):
        d = problem.model.excitation_delay(problem.parameters)
        return np.array([np.interp(np.asarray(time) - d[i], self.time, v) for i, v in enumerate(self.values)])

    def predicted(self, s):
        """The envelopes the sensor would record (SX list, MUSCLES order)."""
        e = s.excitation
        out = []
        for i, m in enumerate(MUSCLES):
            drive = e[i]
            if self.crosstalk:
                drive = drive + sum(s.estimate(f"crosstalk_{m}_{n}") * e[MUSCLES.index(n)] for n in EMG_NEIGHBOURS[m])
            out.append(s.estimate(f"emg_gain_{m}") * drive + s.estimate(f"emg_baseline_{m}"))
        return out

    def residuals(self, s):
        return [s.reference[i] - y for i, y in enumerate(self.predicted(s))]


class TorqueSensor(_Sensor):
    """Measured joint torques [N m] (e.g. a lab's inverse-dynamics moments), white noise ``sigma``.

    Example
    -------
    >>> import numpy as np
    >>> TorqueSensor(np.linspace(0, 1, 11), np.zeros((3, 11)), 5.0).sigma.tolist()
    [5.0, 5.0, 5.0]
    """

    name = "torque_sensor"
    rows = JOINTS

    def __init__(self, time, torque, sigma, weight=1.0):
        super().__init__(time, torque, sigma, weight, "torque")

    def residuals(self, s):
        tau = s.joint_torques
        return [s.reference[i] - tau[i] for i in range(3)]


class Priors(Goal):
    """Gaussian priors on estimated variables: ``0.5 sum_i ((e_i - mean_i) / sd_i)^2`` (an endpoint term).

    Parameters
    ----------
    priors : dict name -> (mean, sd)
        In each variable's own unit.

    Example
    -------
    >>> Priors({"emg_gain_VAS": (1.0, 0.1)}).priors["emg_gain_VAS"]
    (1.0, 0.1)
    """

    name = "priors"

    def __init__(self, priors):
        super().__init__(1.0)
        self.priors = {k: (float(m), float(sd)) for k, (m, sd) in priors.items()}
        bad = [k for k, (_, sd) in self.priors.items() if not sd > 0]
        if bad:
            raise DataError(f"priors: the sd of {', '.join(bad)} must be positive")

    def endpoint(self, start, end):
        if not self.priors:
            return None
        return 0.5 * sum(((start.estimate(k) - m) / sd) ** 2 for k, (m, sd) in self.priors.items())

"""Goals of an optimal-control problem: small classes with an integrand, an endpoint and a weight.

The objective is ``sum_g weight_g (integral integrand_g dt + endpoint_g)``.
A goal writes its terms as CasADi SX expressions of a :class:`Sample`, the
symbolic problem at one time (state, control, deck motion, parameters and
the model outputs derived from them); the transcription evaluates them at
every grid point with the quadrature of the scheme. A user goal is a
subclass that overrides :meth:`Goal.integrand` and/or :meth:`Goal.endpoint`.

The catalogue (``type`` in a YAML config in brackets):

* :class:`Effort` [effort]: ``sum_i w_i x_i^p``, x the excitations,
  activations or joint torques, p = 3 by default (thesis eq 1.5), w_i
  optionally the PCSA weighting;
* :class:`MetabolicEnergy` [metabolic_energy]: Umberger's whole-body rate [W]
  from the model's ``energetics`` (docs/model.md section 4);
* :class:`PostureTracking` [posture_tracking], :class:`KinematicsTracking`
  [kinematics_tracking], :class:`EMGTracking` [emg_tracking];
* :class:`HeadStability` [head_stability]: inertial velocity or acceleration
  of the HAT top;
* :class:`CoContraction` [co_contraction] and :class:`JointStiffness`
  [joint_stiffness]: the stiff, co-contracted strategy.

Example: a user goal penalizing the knee's angular speed
--------------------------------------------------------
>>> from nmsk_ocp.ocp.goals import Goal
>>> class KneeSpeed(Goal):
...     name = "knee_speed"
...     def integrand(self, s):
...         return s["knee_vel"] ** 2
>>> KneeSpeed(weight=0.1).weight
0.1
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from ..config.keys import nearest_hint
from ..errors import DataError
from ..names import JOINT_RANGES_DEG, JOINTS, MUSCLES, REFERENCE_POSTURE_DEG

#: Agonist-antagonist pairs per joint (the co-contraction terms and index).
#: Ankle: dorsiflexor TA against the plantarflexors; knee: extensor VAS against
#: the flexors BF and GAS; hip: flexor RF against the extensors GLU and BF.
ANTAGONIST_PAIRS = {"ankle": (("TA", "SOL"), ("TA", "GAS")),
                    "knee": (("VAS", "BF"), ("VAS", "GAS")),
                    "hip": (("RF", "GLU"), ("RF", "BF"))}
#: Short-range stiffness factor gamma [1] (k = gamma F / L0; Cui et al. 2008 J Biomech).
SHORT_RANGE_STIFFNESS = 23.4


class Sample:
    """The symbolic problem at one time: what a goal or a path constraint sees.

    Attributes
    ----------
    t : SX
        Time [s].
    x, u : SX
        State and control columns (``problem.state_names`` / ``control_names`` order).
    deck : SX (9,)
        Deck motion (names.DECK order).
    p : SX
        The model's parameter vector (``model.names`` order).
    reference : SX or None
        The goal's own time-varying data at this time (see :meth:`Goal.reference`).
    q, qdot, a, LM, excitation, torque_control : SX slices (None when absent).
    v : SX or None
        The algebraic variables (``problem.algebraic_names``: the implicit
        compliant tendon's normalized fibre velocities), None when absent.
    fibre_velocity : SX (7,) or None
        The normalized fibre velocity ``VM / Vmax`` of every muscle in the
        implicit form: the algebraic variable for the compliant muscles, the
        rigid fibre velocity for the others.
    tendon_equilibrium : SX or None
        The implicit form's equilibrium residuals of the compliant muscles
        (per Fiso; the transcription holds them at 0).

    Derived (built on first use): ``muscles`` (the ``musculotendon`` outputs
    by name, e.g. ``s.muscles["FT"]`` [N]), ``joint_torques`` [N m],
    ``xdot`` (the implicit-tendon ODE when ``v`` is given), ``qddot``, ``energetics``
    (by name, ``total`` [W]; with a compliant tendon computed from the fibre
    lengths by the explicit fibre velocity, which equals ``fibre_velocity``
    wherever the equilibrium holds and ``a >= 0.01``, up to the rounding of
    fV's kink), ``points``
    (knee, hip, head, com positions [m]), ``head_velocity`` [m/s],
    ``head_acceleration`` [m/s^2]. ``s["knee"]``, ``s["activation_VAS"]``
    index by variable name; ``s.param("VAS.Fiso")`` a model parameter.

    Example
    -------
    >>> s["knee_vel"] ** 2            # doctest: +SKIP
    """

    def __init__(self, problem, t, x, u, deck, p, reference=None, v=None):
        self.problem = problem
        self.model = problem.model
        self.t, self.x, self.u, self.deck, self.p = t, x, u, deck, p
        self.reference = reference
        alg = list(getattr(problem, "algebraic_names", []))
        self.v = v if alg else None
        self._index = {n: ("x", i) for i, n in enumerate(problem.state_names)}
        self._index.update({n: ("u", i) for i, n in enumerate(problem.control_names)})
        if self.v is not None:
            self._index.update({n: ("v", i) for i, n in enumerate(alg)})
        self.q, self.qdot = x[0:3], x[3:6]
        muscle = problem.actuation == "muscle"
        self.a = x[6:13] if muscle else None
        self.LM = x[13:20] if muscle and self.model.compliant else None
        self.excitation = u if muscle else None
        self.torque_control = None if muscle else u

    def __getitem__(self, name):
        if name not in self._index:
            raise DataError(f"no variable '{name}' in this problem{nearest_hint(name, self._index)}")
        kind, i = self._index[name]
        return {"x": self.x, "u": self.u, "v": self.v}[kind][i]

    def param(self, name):
        """The model parameter ``name`` as the physics uses it, e.g. ``"VAS.Fiso"`` [N].

        An effect may re-express a base parameter (``Model.P``); the value is
        then that expression, written in this sample's ``p``.
        """
        if name not in self.model.index:
            raise DataError(f"unknown model parameter '{name}'{nearest_hint(name, self.model.index)}")
        return ca.substitute(self.model.P(name), self.model.p, self.p)

    def _muscle_args(self):
        if self.a is None:
            raise DataError("this goal needs muscles; the problem is torque-driven")
        args = [self.q, self.qdot, self.a] + ([self.LM] if self.LM is not None else [])
        return args + [self.p]

    @cached_property
    def muscles(self) -> dict:
        f = self.model.function("musculotendon")
        return dict(zip(f.name_out(), f(*self._muscle_args())))

    @cached_property
    def joint_torques(self):
        if self.a is None:
            return self.torque_control
        return self.model.function("joint_torques")(*self._muscle_args())

    @cached_property
    def _implicit(self):
        if self.v is None:
            return None
        return self.problem.implicit_dynamics(self.x, self.u, self.v, self.deck, self.p)

    @cached_property
    def xdot(self):
        if self.v is not None:
            return self._implicit[0]
        return self.model.function(self.problem.ode_name)(self.x, self.u, self.deck, self.p)

    @property
    def tendon_equilibrium(self):
        return None if self.v is None else self._implicit[1]

    @cached_property
    def fibre_velocity(self):
        if self.v is None:
            return None
        comp = list(self.model.compliant_muscles)
        vM = self.muscles["vM"]
        return ca.vertcat(*[self.v[comp.index(m)] if m in comp else vM[i] for i, m in enumerate(MUSCLES)])

    @property
    def qddot(self):
        return self.xdot[3:6]

    @cached_property
    def energetics(self) -> dict:
        f = self.model.function("energetics")
        ins = [self.q, self.qdot, self.a, self.excitation] + ([self.LM] if self.LM is not None else [])
        if self.a is None:
            raise DataError("the energetics need muscles; the problem is torque-driven")
        return dict(zip(f.name_out(), f(*ins, self.p)))

    @cached_property
    def points(self) -> dict:
        f = self.model.function("points")
        return dict(zip(f.name_out(), f(self.q, self.deck, self.p)))

    @cached_property
    def head_velocity(self):
        # d/dt head(q, deck position) along (qdot, deck velocity)
        return ca.jtimes(self.points["head"], ca.vertcat(self.q, self.deck[0:3]),
                         ca.vertcat(self.qdot, self.deck[3:6]))

    @cached_property
    def head_acceleration(self):
        v = self.head_velocity
        return ca.jtimes(v, ca.vertcat(self.q, self.qdot, self.deck[0:6]),
                         ca.vertcat(self.qdot, self.qddot, self.deck[3:9]))


class Goal:
    """Base class of goals: ``weight * (integral integrand dt + endpoint)``.

    Subclasses override any of:

    * ``integrand(s) -> SX scalar`` (s a :class:`Sample`), or None;
    * ``endpoint(start, end) -> SX scalar`` (two Samples), or None;
    * ``reference(time) -> array (k, N)``: time-varying data the integrand
      reads as ``s.reference`` (k rows sampled at the N grid times [s]);
    * ``validate(problem)``: raise DataError before solving.

    Parameters
    ----------
    weight : float
        Multiplier of the goal in the objective.

    Example
    -------
    >>> class FinalKnee(Goal):
    ...     def endpoint(self, start, end):
    ...         return (end["knee"] - start["knee"]) ** 2
    >>> FinalKnee(weight=5.0).describe()["type"]
    'FinalKnee'
    """

    name = "goal"

    def __init__(self, weight: float = 1.0):
        w = float(weight)
        if not np.isfinite(w):
            raise DataError(f"goal {type(self).__name__}: weight must be finite, got {weight!r}")
        self.weight = w

    def integrand(self, s):
        return None

    def endpoint(self, start, end):
        return None

    def reference(self, time):
        return None

    def validate(self, problem):
        return None

    def describe(self) -> dict:
        """A plain dict of the goal's settings (for summary.json)."""
        out = {"type": type(self).__name__, "weight": self.weight}
        for k, v in vars(self).items():
            if k == "weight" or k.startswith("_"):
                continue
            if isinstance(v, np.ndarray):
                if v.size > 16:
                    continue
                v = v.tolist()
            if isinstance(v, (int, float, str, bool, list, tuple, dict)) or v is None:
                out[k] = v
        return out

    def __repr__(self):
        return f"{type(self).__name__}(weight={self.weight:g})"


def _check_muscles(muscles, where):
    if muscles is None:
        return list(MUSCLES)
    muscles = [muscles] if isinstance(muscles, str) else list(muscles)
    for m in muscles:
        if m not in MUSCLES:
            raise DataError(f"{where}: unknown muscle '{m}'{nearest_hint(m, MUSCLES)}")
    return muscles


def _check_joints(joints, where):
    if joints is None:
        return list(JOINTS)
    joints = [joints] if isinstance(joints, str) else list(joints)
    for j in joints:
        if j not in JOINTS:
            raise DataError(f"{where}: unknown joint '{j}'{nearest_hint(j, JOINTS)}")
    return joints


class Effort(Goal):
    """Muscle (or joint-torque) effort: ``sum_i w_i x_i^p`` [1 per s].

    Parameters
    ----------
    weight : float
    exponent : float
        p (3, thesis eq 1.5; 2 for the benchmarks).
    target : {"excitation", "activation", "torque"}
        What is raised to p. ``torque`` (torque-driven problems) uses
        ``tau_j / scale``.
    muscles : sequence of str, optional
        A subset of the muscles (default all).
    pcsa_weighting : bool
        Weight each muscle by its PCSA relative to the mean,
        ``w_i = Fiso_i / mean(Fiso)`` (PCSA = Fiso / specific tension), so
        large muscles count more (Crowninshield and Brand's volume weighting
        in its PCSA form).
    scale : float
        Torque normalization [N m] for ``target="torque"``.

    Example
    -------
    >>> Effort(exponent=2).exponent
    2.0
    """

    name = "effort"

    def __init__(self, weight=1.0, exponent=3.0, target="excitation", muscles=None, pcsa_weighting=False,
                 scale=100.0):
        super().__init__(weight)
        if target not in ("excitation", "activation", "torque"):
            raise DataError(f"Effort: target must be excitation, activation or torque, got {target!r}")
        self.exponent = float(exponent)
        if not self.exponent > 0:
            raise DataError(f"Effort: exponent must be > 0, got {exponent!r}")
        self.target = target
        self.muscles = _check_muscles(muscles, "Effort")
        self.pcsa_weighting = bool(pcsa_weighting)
        self.scale = float(scale)

    def _power(self, x):
        p = self.exponent
        if float(p).is_integer():
            return x ** int(p)
        # a non-integer power of a value Ipopt may push 1e-8 below 0 (bound relaxation)
        return ca.fmax(x, 0) ** p

    def validate(self, problem):
        if (self.target == "torque") != (problem.actuation == "torque"):
            raise DataError(f"Effort(target={self.target!r}) does not fit a {problem.actuation}-driven "
                            f"problem; use target='torque' for torque-driven problems, excitation or "
                            f"activation otherwise")

    def integrand(self, s):
        if self.target == "torque":
            return ca.sum1(self._power(s.torque_control / self.scale))
        x = s.excitation if self.target == "excitation" else s.a
        idx = [MUSCLES.index(m) for m in self.muscles]
        if self.pcsa_weighting:
            F = ca.vertcat(*[s.param(f"{m}.Fiso") for m in MUSCLES])
            w = F / ca.sum1(F) * len(MUSCLES)
        else:
            w = ca.DM.ones(len(MUSCLES))
        return sum(w[i] * self._power(x[i]) for i in idx)


class MetabolicEnergy(Goal):
    """Metabolic energy: the integral of Umberger's whole-body muscle energy rate [W] (docs/model.md section 4).

    ``legs * sum_i (hAM + hSL + Wdot)_i`` from the model's ``energetics``
    Function (so the integral is in J). ``per_mass=True`` divides by the body
    mass (W/kg, J/kg).

    Example
    -------
    >>> MetabolicEnergy(weight=1e-3).weight
    0.001
    """

    name = "metabolic_energy"

    def __init__(self, weight=1.0, per_mass=False):
        super().__init__(weight)
        self.per_mass = bool(per_mass)

    def validate(self, problem):
        if problem.actuation != "muscle":
            raise DataError("MetabolicEnergy needs a muscle-driven problem")

    def integrand(self, s):
        rate = s.energetics["total"]
        return rate / s.param("subject.mass") if self.per_mass else rate


def _posture(reference, where):
    if reference is None:
        return np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
    if isinstance(reference, dict):
        for k in reference:
            if k not in JOINTS:
                raise DataError(f"{where}: unknown joint '{k}'{nearest_hint(k, JOINTS)}")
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
        self.joints = _check_joints(joints, "PostureTracking")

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
        self.joints = _check_joints(joints, "KinematicsTracking")

    @classmethod
    def from_trial(cls, trial, weight=1.0, joints=None, cutoff_hz=6.0):
        """From a :class:`~nmsk_ocp.trial.Trial`: its angles filtered as docs/model.md section 7 says."""
        from ..processing import kinematics
        k = kinematics(trial, cutoff_hz=cutoff_hz)
        return cls(k.time, k.q, weight, joints)

    def integrand(self, s):
        return sum((s.q[i] - s.reference[i]) ** 2 for i, j in enumerate(JOINTS) if j in self.joints)


class EMGTracking(_SampledReference):
    """Track normalized EMG envelopes: ``sum_i (x_i - e_i(t))^2``, x the excitations or activations.

    Parameters
    ----------
    time : array (N,)
        s.
    emg : array (7, N)
        MVC-normalized envelopes (names.MUSCLES order).
    weight : float
    target : {"excitation", "activation"}
    muscles : sequence of str, optional

    Example
    -------
    >>> import numpy as np
    >>> g = EMGTracking(np.linspace(0, 1, 5), np.full((7, 5), 0.1), target="activation")
    >>> g.target
    'activation'
    """

    name = "emg_tracking"
    rows = MUSCLES

    def __init__(self, time, emg, weight=1.0, target="excitation", muscles=None):
        super().__init__(weight, time, emg, "emg")
        if target not in ("excitation", "activation"):
            raise DataError(f"EMGTracking: target must be excitation or activation, got {target!r}")
        self.target = target
        self.muscles = _check_muscles(muscles, "EMGTracking")

    @classmethod
    def from_trial(cls, trial, weight=1.0, target="excitation", muscles=None):
        """From a :class:`~nmsk_ocp.trial.Trial`'s EMG envelopes."""
        return cls(trial.time, trial.emg, weight, target, muscles)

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


class CoContraction(Goal):
    """Reward simultaneous activation of antagonists: ``-sum_pairs a_i a_j``.

    A positive weight *rewards* co-contraction (the term is negative); the
    product is a smooth stand-in for ``min(a_i, a_j)``. Combine it with an
    effort goal, which bounds it.

    Parameters
    ----------
    weight : float
    joints : sequence of str, optional
        Joints whose :data:`ANTAGONIST_PAIRS` count (default all).

    Example
    -------
    >>> len(CoContraction().pairs)
    6
    """

    name = "co_contraction"

    def __init__(self, weight=1.0, joints=None):
        super().__init__(weight)
        self.joints = _check_joints(joints, "CoContraction")
        self.pairs = [p for j in self.joints for p in ANTAGONIST_PAIRS[j]]

    def validate(self, problem):
        if problem.actuation != "muscle":
            raise DataError("CoContraction needs a muscle-driven problem")

    def integrand(self, s):
        return -sum(s.a[MUSCLES.index(i)] * s.a[MUSCLES.index(k)] for i, k in self.pairs)


class JointStiffness(Goal):
    """Keep the muscles' joint stiffness above a floor: ``sum_j (min(K_j - K_min_j, 0) / K_min_j)^2``.

    ``K_j = legs sum_i r_ij^2 gamma FM_i / L0_i`` [N m/rad], the short-range
    stiffness of the fibres (``gamma`` = 23.4, Cui et al. 2008) carried to
    the joint by the moment arms ``r``. Zero cost above the floor, quadratic
    below it (C1).

    Parameters
    ----------
    weight : float
    minimum : dict joint -> N m/rad
        The stiffness floor per joint (joints not listed are free).
    gamma : float
        Short-range stiffness factor [1].

    Example
    -------
    >>> JointStiffness(minimum={"ankle": 500.0}).minimum
    {'ankle': 500.0}
    """

    name = "joint_stiffness"

    def __init__(self, weight=1.0, minimum=None, gamma=SHORT_RANGE_STIFFNESS):
        super().__init__(weight)
        minimum = dict(minimum or {})
        _check_joints(list(minimum), "JointStiffness")
        if not minimum or any(float(v) <= 0 for v in minimum.values()):
            raise DataError("JointStiffness: give minimum = {joint: stiffness > 0 [N m/rad], ...}")
        self.minimum = {j: float(v) for j, v in minimum.items()}
        self.gamma = float(gamma)

    def validate(self, problem):
        if problem.actuation != "muscle":
            raise DataError("JointStiffness needs a muscle-driven problem")

    def integrand(self, s):
        R = s.model.geometry.moment_arm(s.q * (180.0 / np.pi))            # 7 x 3, m
        L0 = ca.vertcat(*[s.param(f"{m}.L0") for m in MUSCLES])
        k = self.gamma * s.muscles["FM"] / L0                             # N/m per fibre
        K = s.param("legs") * ca.mtimes((R ** 2).T, k)                    # N m/rad per joint
        return sum((ca.fmin(K[JOINTS.index(j)] - kmin, 0) / kmin) ** 2 for j, kmin in self.minimum.items())


#: YAML ``type`` -> goal class.
GOAL_TYPES = {c.name: c for c in (Effort, MetabolicEnergy, PostureTracking, KinematicsTracking, EMGTracking,
                                  HeadStability, CoContraction, JointStiffness)}

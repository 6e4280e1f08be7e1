"""The optimal-control problem: what is optimized, under which dynamics and bounds.

An :class:`OptimalControlProblem` only *describes*: the model, the deck
motion, the horizon, the goals, the bounds of every state and control by
name (Moco's triple: ``path``, ``initial``, ``final``), periodicity and user
path constraints. The transcription (:mod:`nmsk_ocp.ocp.transcription`)
turns it into an NLP once; :func:`nmsk_ocp.ocp.solve` runs Ipopt.
:meth:`OptimalControlProblem.validate` checks the request before anything
is built, so an impossible request (a posture outside the geometry's joint
ranges, an initial value outside the path bounds, a deck shorter than the
horizon) is a :class:`~nmsk_ocp.errors.DataError` that says what to change.

Variables, SI units, angles in rad (relative joint angles, geometry convention):

=====================  ==========================================  =========
name                   meaning                                     group
=====================  ==========================================  =========
``ankle, knee, hip``   joint angles [rad]                          angle
``<joint>_vel``        joint angular velocities [rad/s]            velocity
``activation_<M>``     muscle activations [1] (muscle actuation)   activation
``fibre_length_<M>``   fibre lengths [m] (``tendon_compliance``)   fibre_length
``excitation_<M>``     controls: muscle excitations [1]            excitation
``torque_<joint>``     controls: joint torques [N m] (torque act.)  torque
=====================  ==========================================  =========

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.ocp import OptimalControlProblem, goals
>>> model = nm.build_model("consistent")
>>> ocp = OptimalControlProblem(model, duration=1.0, goals=[goals.Effort(exponent=2)])
>>> ocp.initial_posture(np.radians([20.0, -40.0, 30.0]))
>>> ocp.bound("knee", path=np.radians([-90.0, -10.0]))
>>> ocp.validate()
"""

from __future__ import annotations

import numpy as np

from .._keys import nearest_hint
from ..errors import DataError
from ..names import JOINT_RANGES_DEG, JOINTS, MUSCLES, REFERENCE_POSTURE_DEG

#: Actuation kinds: muscles driven by excitations, or ideal joint torques.
ACTUATIONS = ("muscle", "torque")
#: Default joint-speed bound [rad/s] (spec/benchmarks.md).
MAX_SPEED = 50.0
#: Default joint-torque bound [N m] of torque-driven problems.
MAX_TORQUE = 1000.0


def variable_names(model, actuation="muscle"):
    """State and control names of a problem, in the order of the model's ODE.

    Returns ``(states, controls)``, lists of str (see the module table).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> states, controls = variable_names(nm.build_model("consistent"))
    >>> states[:4], controls[0]
    (['ankle', 'knee', 'hip', 'ankle_vel'], 'excitation_GLU')
    """
    states = list(JOINTS) + [f"{j}_vel" for j in JOINTS]
    if actuation == "torque":
        return states, [f"torque_{j}" for j in JOINTS]
    states += [f"activation_{m}" for m in MUSCLES]
    if model.compliant:
        states += [f"fibre_length_{m}" for m in MUSCLES]
    return states, [f"excitation_{m}" for m in MUSCLES]


def _groups(states, controls):
    names = states + controls
    g = {"angle": list(JOINTS), "velocity": [f"{j}_vel" for j in JOINTS]}
    for prefix in ("activation", "fibre_length", "excitation", "torque"):
        members = [n for n in names if n.startswith(prefix + "_")]
        if members:
            g[prefix] = members
    return g


def _interval(value, what):
    """(lo, hi) from a number (fixed value) or a pair; checks lo <= hi."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        lo = hi = float(v)
    elif v.shape == (2,):
        lo, hi = float(v[0]), float(v[1])
    else:
        raise DataError(f"{what}: expected a number or a (lower, upper) pair, got {value!r}")
    if np.isnan(lo) or np.isnan(hi):
        raise DataError(f"{what}: NaN in bound {value!r}")
    if lo > hi:
        raise DataError(f"{what}: lower bound {lo:g} exceeds upper bound {hi:g}")
    return lo, hi


def _unit(name):
    if name in JOINTS:
        return "rad"
    if name.endswith("_vel"):
        return "rad/s"
    if name.startswith("torque_"):
        return "N m"
    if name.startswith("fibre_length_"):
        return "m"
    return "1"


def _show(name, lo, hi):
    """A bound as a person reads it (angles also in degrees)."""
    if name in JOINTS:
        return f"[{np.degrees(lo):.4g}, {np.degrees(hi):.4g}] deg"
    return f"[{lo:.4g}, {hi:.4g}] {_unit(name)}"


class OptimalControlProblem:
    """A neuromusculoskeletal optimal-control problem on a moving deck (a description).

    Parameters
    ----------
    model : Model
        From :func:`nmsk_ocp.build_model`.
    deck : DeckMotion, optional
        Prescribed deck motion (default: a still deck).
    duration : float
        Horizon length [s].
    start : float, optional
        Initial time [s] (default: the deck motion's start, else 0).
    goals : sequence of Goal
        Cost terms (:mod:`nmsk_ocp.ocp.goals`), each with its weight.
    transcription : DirectCollocation, optional
        Default: Hermite-Simpson with 50 intervals.
    actuation : {"muscle", "torque"}
        ``muscle``: excitations drive the activation dynamics and muscles
        (``ode_excitation``); ``torque``: ideal joint torques (``ode_torque``).
    parameters : array, optional
        The model parameter vector ``p`` (default ``model.p0``); an NLP
        parameter, so changing it does not rebuild the transcription.
    name : str
        Label for results.

    Notes
    -----
    With the ``tendon_compliance`` effect the fibre lengths are states with
    the explicit fibre velocity of model.md section 3; that stiff, branched
    right-hand side transcribes correctly but Ipopt converges poorly on it
    (the implicit form, fibre velocity as a control, is not offered yet).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> from nmsk_ocp.deck import DeckMotion
    >>> from nmsk_ocp.ocp import OptimalControlProblem, goals
    >>> deck = DeckMotion.chirp("surge", 0.042, f0=0.5, kf=0.2, duration=4.0)
    >>> ocp = OptimalControlProblem(nm.build_model("consistent"), deck, duration=4.0,
    ...                             goals=[goals.Effort(), goals.PostureTracking(weight=10.0)])
    >>> ocp.state_names[-1], ocp.control_names[-1]
    ('activation_SOL', 'excitation_SOL')
    """

    def __init__(self, model, deck=None, duration: float = 1.0, start: float | None = None, goals=(),
                 transcription=None, actuation: str = "muscle", parameters=None, name: str = "ocp"):
        from .transcription import DirectCollocation
        if actuation not in ACTUATIONS:
            raise DataError(f"actuation must be one of {', '.join(ACTUATIONS)}, got {actuation!r}"
                            f"{nearest_hint(actuation, ACTUATIONS)}")
        self.model = model
        self.deck = deck
        self.duration = float(duration)
        self.start = float(start if start is not None else (getattr(deck, "start", 0.0) if deck else 0.0))
        self.goals = list(goals)
        self._transcription = transcription if transcription is not None else DirectCollocation()
        self.actuation = actuation
        self.parameters = np.array(model.p0 if parameters is None else parameters, dtype=float).ravel()
        if self.parameters.shape != model.p0.shape:
            raise DataError(f"parameters must have {model.p0.size} values (model.names), "
                            f"got {self.parameters.size}")
        self.name = name
        self.state_names, self.control_names = variable_names(model, actuation)
        self.groups = _groups(self.state_names, self.control_names)
        self._bounds = {n: {"path": None, "initial": None, "final": None}
                        for n in self.state_names + self.control_names}
        self.periodic_names: list[str] = []
        self.steady_start = False
        self.path_constraints: list = []
        self._transcript = None

    @property
    def transcription(self):
        """The :class:`DirectCollocation` settings; setting new ones rebuilds the NLP on the next solve."""
        return self._transcription

    @transcription.setter
    def transcription(self, value):
        self._transcription = value
        self._transcript = None

    # ------------------------------------------------------------------ naming
    @property
    def ode_name(self) -> str:
        """The model Function giving ``xdot``: ``ode_excitation`` or ``ode_torque``."""
        return "ode_torque" if self.actuation == "torque" else "ode_excitation"

    @property
    def end(self) -> float:
        """Final time [s]."""
        return self.start + self.duration

    def members(self, name) -> list[str]:
        """The variable names a name or group stands for, e.g. ``members("angle")``.

        Example
        -------
        >>> ocp.members("velocity")                 # doctest: +SKIP
        ['ankle_vel', 'knee_vel', 'hip_vel']
        """
        if name in self._bounds:
            return [name]
        if name in self.groups:
            return list(self.groups[name])
        known = list(self._bounds) + list(self.groups)
        raise DataError(f"no variable or group '{name}' in this problem{nearest_hint(name, known)}")

    # ------------------------------------------------------------------ bounds
    def bound(self, name: str, path=None, initial=None, final=None):
        """Bound a variable (or a group) over the path, at the start and at the end.

        Each of ``path``, ``initial``, ``final`` is a number (a fixed value), a
        ``(lower, upper)`` pair, or for a group one of those per member. SI
        units, angles in rad. A bound given replaces the earlier one; ``None``
        leaves it as it was.

        Example
        -------
        >>> ocp.bound("excitation", path=(0.0, 1.0))                       # doctest: +SKIP
        >>> ocp.bound("angle", initial=np.radians([20, -40, 30]))          # doctest: +SKIP
        """
        names = self.members(name)
        for key, value in (("path", path), ("initial", initial), ("final", final)):
            if value is None:
                continue
            v = np.asarray(value, dtype=float)
            if len(names) > 1 and v.ndim >= 1 and v.shape[0] == len(names):
                per = list(v)
            else:
                per = [v] * len(names)
            for n, vi in zip(names, per):
                self._bounds[n][key] = _interval(vi, f"bound '{n}' ({key})")
        self._transcript = None

    def default_path_bound(self, name):
        """The path bound a variable has when none is given (SI, a pair).

        Angles: the geometry's joint ranges (names.JOINT_RANGES_DEG); speeds
        +/-50 rad/s; activations and excitations [0, 1]; torques +/-1000 N m;
        fibre lengths [0.2, 1.8] L0.
        """
        if name in JOINTS:
            return tuple(np.radians(JOINT_RANGES_DEG[name]))
        if name.endswith("_vel"):
            return (-MAX_SPEED, MAX_SPEED)
        if name.startswith(("activation_", "excitation_")):
            return (0.0, 1.0)
        if name.startswith("torque_"):
            return (-MAX_TORQUE, MAX_TORQUE)
        L0 = self.model.values()[f"{name.rsplit('_', 1)[1]}.L0"]
        return (0.2 * L0, 1.8 * L0)

    def bounds(self, name) -> dict:
        """``{"path": (lo, hi), "initial": (lo, hi), "final": (lo, hi)}`` in force for a variable.

        Initial and final bounds default to the path bound.
        """
        b = self._bounds[self.members(name)[0]] if name in self._bounds else None
        if b is None:
            raise DataError(f"bounds() takes one variable name, got group '{name}'")
        path = b["path"] if b["path"] is not None else self.default_path_bound(name)
        return {"path": path, "initial": b["initial"] if b["initial"] is not None else path,
                "final": b["final"] if b["final"] is not None else path}

    def initial_posture(self, posture=None, velocity=0.0):
        """Start from a posture at rest: fix the initial joint angles [rad] and speeds [rad/s].

        ``posture`` is a 3-vector (ankle, knee, hip) or a dict by joint, in
        rad; default the reference semi-squat (20, -40, 30) deg. Activations
        stay free at the start (the optimizer picks the holding activations).

        Example
        -------
        >>> ocp.initial_posture(np.radians([20.0, -40.0, 30.0]))      # doctest: +SKIP
        """
        q = self._posture_vector(posture)
        self.bound("angle", initial=q)
        self.bound("velocity", initial=np.broadcast_to(np.asarray(velocity, float), (3,)))

    def start_steady(self, steady: bool = True):
        """Start with the activations at rest under the initial excitations: ``a(t0) = u(t0)``.

        The activation dynamics are then in steady state at the start, so the
        optimizer cannot begin from free, high activations that decay at no
        cost (Moco's "initial activation tied to the initial excitation").
        Muscle-driven problems only.

        Example
        -------
        >>> ocp.start_steady()                          # doctest: +SKIP
        """
        if self.actuation != "muscle":
            raise DataError("start_steady() ties activations to excitations; the problem is torque-driven")
        self.steady_start = bool(steady)
        self._transcript = None

    def final_posture(self, posture=None, velocity=0.0):
        """End in a posture at rest: fix the final joint angles [rad] and speeds [rad/s]."""
        q = self._posture_vector(posture)
        self.bound("angle", final=q)
        self.bound("velocity", final=np.broadcast_to(np.asarray(velocity, float), (3,)))

    @staticmethod
    def _posture_vector(posture):
        if posture is None:
            return np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
        if isinstance(posture, dict):
            unknown = set(posture) - set(JOINTS)
            if unknown:
                k = sorted(unknown)[0]
                raise DataError(f"posture: unknown joint '{k}'{nearest_hint(k, JOINTS)}")
            missing = [j for j in JOINTS if j not in posture]
            if missing:
                raise DataError(f"posture: missing joint(s) {missing}")
            return np.array([float(posture[j]) for j in JOINTS])
        q = np.asarray(posture, dtype=float).ravel()
        if q.shape != (3,):
            raise DataError(f"posture must have 3 joint angles (ankle, knee, hip) in rad, got {q.shape}")
        return q

    def set_periodic(self, names=None):
        """Make variables end where they start: ``x(end) = x(start)`` (default all states).

        Example
        -------
        >>> ocp.set_periodic(["angle", "velocity", "activation"])      # doctest: +SKIP
        """
        names = self.state_names if names is None else names
        out = []
        for n in ([names] if isinstance(names, str) else names):
            out += self.members(n)
        self.periodic_names = list(dict.fromkeys(out))
        self._transcript = None

    # ------------------------------------------------------------------ goals, constraints
    def add_goal(self, goal):
        """Add a cost term (a :class:`~nmsk_ocp.ocp.goals.Goal`)."""
        self.goals.append(goal)
        self._transcript = None

    def add_path_constraint(self, function, lower, upper, name: str = "path"):
        """Constrain ``lower <= function(sample) <= upper`` at every grid point.

        ``function`` takes a :class:`~nmsk_ocp.ocp.goals.Sample` (the
        symbolic state, control, deck motion and model outputs at one time)
        and returns an SX expression (scalar or column); ``lower``, ``upper``
        broadcast to its size (use ``-inf`` / ``inf`` for one-sided).

        Example: keep the hip above 0.9 m over the deck's ankle point

        >>> ocp.add_path_constraint(lambda s: s.points["hip"][1] - s.deck[1], 0.9, np.inf,
        ...                         name="hip_height")                     # doctest: +SKIP
        """
        self.path_constraints.append((name, function, lower, upper))
        self._transcript = None

    # ------------------------------------------------------------------ checks
    def validate(self):
        """Check the request before building anything; raise DataError naming what to change."""
        if not np.isfinite(self.duration) or self.duration <= 0:
            raise DataError(f"problem '{self.name}': the horizon must be > 0 s, got {self.duration}")
        if self.deck is not None:
            d0, d1 = self.deck.start, self.deck.end
            tol = 1e-9 * max(1.0, self.duration)
            if self.start < d0 - tol or self.end > d1 + tol:
                raise DataError(f"problem '{self.name}': the horizon [{self.start:g}, {self.end:g}] s is not "
                                f"inside the deck motion '{self.deck.name}' [{d0:g}, {d1:g}] s; shorten the "
                                f"horizon or lengthen the deck motion")
        if not self.goals:
            raise DataError(f"problem '{self.name}' has no goals; add at least one (e.g. goals.Effort())")
        for n in self.state_names + self.control_names:
            b = self.bounds(n)
            own = self._bounds[n]["path"]
            if n in JOINTS and own is not None:
                lo, hi = np.radians(JOINT_RANGES_DEG[n])
                if own[0] < lo - 1e-12 or own[1] > hi + 1e-12:
                    raise DataError(f"path bound of '{n}' {_show(n, *own)} extends outside the geometry's "
                                    f"valid range {_show(n, lo, hi)} (the length polynomials are not valid "
                                    f"there); narrow the bound")
            for key in ("initial", "final"):
                lo, hi = b[key]
                plo, phi = b["path"]
                if hi < plo - 1e-12 or lo > phi + 1e-12:
                    what = "posture" if n in JOINTS else "value"
                    raise DataError(f"{key} {what} of '{n}' {_show(n, lo, hi)} is outside its path bounds "
                                    f"{_show(n, plo, phi)}"
                                    + (" (the geometry's joint range)" if n in JOINTS
                                       and self._bounds[n]["path"] is None else "")
                                    + "; change the posture or the bound")
        for n in self.periodic_names:
            b = self.bounds(n)
            lo = max(b["initial"][0], b["final"][0])
            hi = min(b["initial"][1], b["final"][1])
            if lo > hi + 1e-12:
                raise DataError(f"'{n}' is periodic but its initial {_show(n, *b['initial'])} and final "
                                f"{_show(n, *b['final'])} bounds do not overlap")
        for g in self.goals:
            if not hasattr(g, "integrand") or not hasattr(g, "weight"):
                raise DataError(f"goal {g!r} is not a Goal (needs weight, integrand and endpoint)")
            g.validate(self)
        for name, fn, lo, hi in self.path_constraints:
            if not callable(fn):
                raise DataError(f"path constraint '{name}': expected a function of a Sample, got {fn!r}")
            if np.any(np.asarray(lo, float) > np.asarray(hi, float)):
                raise DataError(f"path constraint '{name}': lower bound exceeds upper bound")

    # ------------------------------------------------------------------ transcription
    @property
    def transcript(self):
        """The NLP of this problem, built once by the transcription (rebuilt only after a change)."""
        if self._transcript is None:
            self.validate()
            self._transcript = self.transcription.build(self)
        return self._transcript

    def __repr__(self):
        return (f"<OptimalControlProblem '{self.name}': {self.actuation}-driven, "
                f"[{self.start:g}, {self.end:g}] s, {len(self.goals)} goal(s), {self.transcription}>")

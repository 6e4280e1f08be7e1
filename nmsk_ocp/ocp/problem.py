"""The optimal-control problem: what is optimized, under which dynamics and bounds.

An :class:`OptimalControlProblem` only *describes*: the model, the deck
motion, the horizon, the goals, the bounds of every state and control by
name (Moco's triple: ``path``, ``initial``, ``final``), periodicity and user
path constraints. The transcription (:mod:`nmsk_ocp.ocp.transcription`)
turns it into an NLP once; :func:`nmsk_ocp.ocp.solve` runs Ipopt.
:meth:`OptimalControlProblem.validate` checks the request before anything
is built, so an impossible request (a posture outside the geometry's joint
ranges, an initial value outside the path bounds, a deck shorter than the
horizon) is a :class:`~nmsk_ocp.base.errors.DataError` that says what to change.

Variables, SI units, angles in rad (relative joint angles, geometry convention):

=====================  ==========================================  =========
name                   meaning                                     group
=====================  ==========================================  =========
``ankle, knee, hip``   joint angles [rad]                          angle
``<joint>_vel``        joint angular velocities [rad/s]            velocity
``twitch1_<M>``,       the EMG-to-activation chain's states [1]    twitch1,
``twitch2_<M>``        (thesis muscle; ``activation_dynamics_<M>``  twitch2, ...
                       and ``fatigue_<M>`` with those effects)
``activation_<M>``     muscle activations [1]: the chain's output   activation
                       (De Groote's muscle: a state)
``fibre_length_<M>``   fibre lengths [m] (``tendon_compliance``)   fibre_length
``excitation_<M>``     controls: the excitation reaching the        excitation
                       muscle, e(t - delay) [1] (docs/model.md 1.5)
``torque_<joint>``     controls: joint torques [N m] (torque act.)  torque
``fibre_velocity_<M>`` algebraic: normalized fibre velocity         fibre_velocity
                       ``VM / Vmax`` [1] (implicit compliant
                       tendon, compliant muscles only)
=====================  ==========================================  =========

The compliant tendon (``tendon_compliance``) is transcribed in the implicit
form of docs/model.md section 3 by default (``tendon_dynamics="implicit"``): for
each compliant muscle (``model.compliant_muscles``) the normalized fibre
velocity ``vM`` is an algebraic variable at every grid point (path bound
[-1, 1]), the fibre-length state obeys ``dLM/dt = vM Vmax``, and the
equilibrium ``fT(eps) - (a fL fV(vM) + fPE) cos(alpha) = 0`` (per Fiso, the
model's ``compliant_implicit`` Function) is a path constraint at every grid
point (block ``path:tendon_equilibrium``); activations and excitations are
bounded to [0.01, 1] by default (the explicit form's activation floor, so
that both forms are the same model). The rigid-tendon muscles of a
compliant model keep their fibre-length state following the rigid fibre
length. When the initial state is fixed (joint angles and speeds), the
fibre velocities start at 0, i.e. the initial fibre lengths are the static
equilibrium at the initial posture and activations
(``model.equilibrium_fibre_length``), and the rigid muscles' fibre lengths
start at the rigid fibre length. ``tendon_dynamics="explicit"`` keeps the
explicit fibre velocity in the ODE (converges poorly).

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

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import Layout
from nmsk_ocp.base.names import DECK, JOINT_RANGES_DEG, JOINTS, MUSCLES, REFERENCE_POSTURE_DEG
from nmsk_ocp.base.registry import TENDON_DYNAMICS
from nmsk_ocp.deck.motion import still_if_none
from nmsk_ocp.physics.contraction import MIN_ACTIVATION

from ..config.keys import nearest_hint
from . import chain
from .bound_values import bound_interval, show_bound
from .variables import algebraic_names, ode_name, variable_groups, variable_layouts, variable_names

__all__ = ["OptimalControlProblem", "ACTUATIONS", "MAX_SPEED", "MAX_TORQUE", "TENDON_DYNAMICS", "MAX_FIBRE_VELOCITY",
           "algebraic_names", "ode_name", "variable_groups", "variable_layouts", "variable_names"]

#: Actuation kinds: muscles driven by excitations, or ideal joint torques.
ACTUATIONS = ("muscle", "torque")
#: Default joint-speed bound [rad/s] (docs/benchmarks.md section 1).
MAX_SPEED = 50.0
#: Default joint-torque bound [N m] of torque-driven problems.
MAX_TORQUE = 1000.0
#: Default bound of the normalized fibre velocity VM / Vmax of the implicit form.
MAX_FIBRE_VELOCITY = 1.0


class OptimalControlProblem:
    """A neuromusculoskeletal optimal-control problem on a moving deck (a description).

    Parameters
    ----------
    model : Model
        From :func:`nmsk_ocp.build_model`.
    deck : DeckMotion, optional
        Prescribed deck motion; ``None`` (default) is ``DeckMotion.still`` over the horizon.
    duration : float
        Horizon length [s].
    start : float, optional
        Initial time [s] (default: the deck motion's start, else 0).
    goals : sequence of Goal
        Cost terms (:mod:`nmsk_ocp.ocp.goals`), each with its weight.
    transcription : DirectCollocation, optional
        Default: Hermite-Simpson with 50 intervals.
    actuation : {"muscle", "torque"}
        ``muscle``: excitations drive the EMG-to-activation chain and the
        muscles (``ode_excitation``); ``torque``: ideal joint torques (``ode_torque``).
    parameters : array, optional
        The model parameter vector ``p`` (default ``model.p0``); an NLP
        parameter, so changing it does not rebuild the transcription.
    name : str
        Label for results.
    tendon_dynamics : {"implicit", "explicit"}
        How a compliant tendon (``tendon_compliance``) is transcribed. ``implicit``
        (default): the normalized fibre velocities of the compliant muscles are
        algebraic variables (``fibre_velocity_<M>``, ``algebraic_names``) at
        every grid point, ``dLM/dt = vM Vmax``, and the tendon-fibre
        equilibrium is a path constraint at every grid point (see the module
        docstring). ``explicit``: the ODE's fibre velocity
        ``Vmax fV^-1(fA / (a fL))``; that stiff, branched right-hand side
        transcribes correctly but Ipopt converges poorly on it. Ignored
        without a compliant tendon.

    Notes
    -----
    The implicit tendon's constraint has fV's kink at vM = 0 rounded over |vM|
    ~ 1e-3 (the model's ``compliant_implicit``); the activation floor 0.01
    keeps the fibre velocity determined by the equilibrium. Ipopt runs with
    ``mu_strategy: adaptive`` on these problems (:func:`~nmsk_ocp.ocp.solve`).
    A model optimal control cannot carry (an effect without a continuous
    form, a twitch pole ``g >= 0``) is a DataError naming it.

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> from nmsk_ocp.deck import DeckMotion
    >>> from nmsk_ocp.ocp import OptimalControlProblem, goals
    >>> deck = DeckMotion.chirp("surge", 0.042, f0=0.5, kf=0.2, duration=4.0)
    >>> ocp = OptimalControlProblem(nm.build_model("consistent"), deck, duration=4.0,
    ...                             goals=[goals.Effort(), goals.PostureTracking(weight=10.0)])
    >>> ocp.state_names[-1], ocp.control_names[-1]
    ('twitch2_SOL', 'excitation_SOL')
    """

    def __init__(self, model, deck=None, duration: float = 1.0, start: float | None = None, goals=(),
                 transcription=None, actuation: str = "muscle", parameters=None, name: str = "ocp",
                 tendon_dynamics: str = "implicit"):
        from .transcription import DirectCollocation
        if actuation not in ACTUATIONS:
            raise DataError(f"actuation must be one of {', '.join(ACTUATIONS)}, got {actuation!r}"
                            f"{nearest_hint(actuation, ACTUATIONS)}")
        if tendon_dynamics not in TENDON_DYNAMICS:
            raise DataError(f"tendon_dynamics must be one of {', '.join(TENDON_DYNAMICS)}, got "
                            f"{tendon_dynamics!r}{nearest_hint(str(tendon_dynamics), TENDON_DYNAMICS)}")
        self.model = model
        self._deck = deck
        self.duration = float(duration)
        self.start = float(start if start is not None else (deck.start if deck is not None else 0.0))
        self.goals = list(goals)
        self._transcription = transcription if transcription is not None else DirectCollocation()
        self.actuation = actuation
        self.parameters = np.array(model.p0 if parameters is None else parameters, dtype=float).ravel()
        if self.parameters.shape != model.p0.shape:
            raise DataError(f"parameters must have {model.p0.size} values (model.names), "
                            f"got {self.parameters.size}")
        self.name = name
        self.tendon_dynamics = tendon_dynamics
        if actuation == "muscle":          # what optimal control cannot carry is refused, never dropped
            model.check_excitation_chain(self.parameters)
        self._layouts = variable_layouts(model, actuation, tendon_dynamics)
        self.state_names, self.control_names = list(self._layouts["x"].names), list(self._layouts["u"].names)
        #: Algebraic variables (at every grid point): the implicit tendon's fibre velocities.
        self.algebraic_names = list(self._layouts["v"].names)
        self.groups = variable_groups(self._layouts)
        self._bounds = {n: {"path": None, "initial": None, "final": None}
                        for n in self.state_names + self.control_names + self.algebraic_names}
        #: ``activation_<M>`` -> the EMG-to-activation chain's states it stands for (docs/model.md
        #: section 1.5; empty when the activation is a state); bounds on activations act on them
        self.chain_states = chain.chain_states(self)
        self._alias_bounds = {n: {"path": None, "initial": None, "final": None} for n in self.chain_states}
        if self.chain_states:
            self.groups["activation"] = list(self.chain_states)
        self._implicit_fn = None
        self.periodic_names: list[str] = []
        self.steady_start = False
        self.path_constraints: list = []
        #: Time-invariant unknowns beside the trajectories (an estimation's parameters;
        #: :class:`~nmsk_ocp.ocp.estimated.EstimatedVariables`), None in optimal control.
        self.estimated = None
        #: How far past the geometry's fitted range the angles may go [deg] (0 in optimal control; an
        #: estimation follows recorded angles up to physics.geometry.EXTENSION_TRUSTED_DEG past it)
        self.angle_margin_deg = 0.0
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
        return ode_name(self.actuation)

    def layout(self, part: str = "x") -> Layout:
        """The named rows of the problem's states (``"x"``), controls (``"u"``), algebraic variables
        (``"v"``) or all three stacked (``"z"``, one grid point's ``[x; u; v]``); names as
        ``state_names``, ``control_names``, ``algebraic_names``.

        Example
        -------
        >>> ocp.layout("x").activations                # doctest: +SKIP
        slice(6, 13, None)
        """
        if part == "z":
            return self._layouts["x"] + self._layouts["u"] + self._layouts["v"]
        if part not in self._layouts:
            raise DataError(f"layout part must be x, u, v or z, got {part!r}")
        return self._layouts[part]

    @property
    def point_layout(self) -> Layout:
        """The blocks ``x``, ``u``, ``v``, ``e`` of one grid point's stacked vector ``z = [x; u; v; e]``
        (``e`` the estimated variables, empty in optimal control)."""
        return Layout.sized("point", x=self._layouts["x"].size, u=self._layouts["u"].size,
                            v=self._layouts["v"].size, e=self.n_estimated)

    @property
    def n_estimated(self) -> int:
        """How many time-invariant unknowns the problem has (``estimated``; 0 in optimal control)."""
        return 0 if self.estimated is None else self.estimated.size

    @property
    def end(self) -> float:
        """Final time [s]."""
        return self.start + self.duration

    #: The deck motion: the one given, or ``DeckMotion.still`` over the horizon when it was None.
    deck = property(lambda self: still_if_none(self._deck, self.duration, self.start),
                    lambda self, value: setattr(self, "_deck", value))

    @property
    def implicit_tendon(self) -> bool:
        """Whether the compliant tendon is transcribed in the implicit form (algebraic fibre velocities)."""
        return bool(self.algebraic_names)

    @property
    def implicit_dynamics(self):
        """``(x, u, v, deck, p) -> (xdot, residual)`` of the implicit compliant tendon (SX Function).

        ``v`` holds the algebraic fibre velocities (``algebraic_names`` order,
        normalized by Vmax = ``curves.vmax`` L0). ``xdot``: joint speeds, the
        forward dynamics under the joint torques of the model's
        ``compliant_implicit`` Function (the tendon forces), the EMG-to-activation
        chain (``ode_excitation``), ``dLM/dt = vM Vmax`` for the compliant
        muscles and the rigid fibre velocity for the others (their fibre
        length follows the rigid one, as in ``ode_excitation``).
        ``residual``: the equilibrium of each compliant muscle, per Fiso.
        """
        if not self.implicit_tendon:
            raise DataError(f"problem '{self.name}' has no implicit compliant tendon")
        if self._implicit_fn is None:
            import casadi as ca
            m = self.model
            X, V = self.layout("x"), self.layout("v")
            x, u, v = ca.SX.sym("x", X.size), ca.SX.sym("u", self.layout("u").size), ca.SX.sym("v", V.size)
            deck, p = ca.SX.sym("deck", len(DECK)), ca.SX.sym("p", m.p0.size)
            q, qd, LM = x[X.q], x[X.qdot], x[X.fibre_lengths]
            a = chain.outputs(self, x, u, p)[0]
            comp = V.get("fibre_velocities").members
            vM = ca.vertcat(*[v[V.index(f"fibre_velocity_{mu}")] if mu in comp else ca.SX(0) for mu in MUSCLES])
            res, tau = m.function("compliant_implicit")(q, qd, a, LM, vM, p)
            qdd = m.function("forward_dynamics")(q, qd, tau, deck, p)
            xd = m.function("ode_excitation")(x, u, deck, p)   # the activation chain, rigid muscles' dLM/dt
            rates = X.split(xd)
            vmax = ca.substitute(m.P("curves.vmax"), m.p, p)
            LMdot = [vM[i] * vmax * ca.substitute(m.P(f"{mu}.L0"), m.p, p) if mu in comp
                     else rates["fibre_lengths"][i] for i, mu in enumerate(MUSCLES)]
            parts = {**rates, "q": qd, "qdot": qdd, "fibre_lengths": ca.vertcat(*LMdot)}
            xdot = ca.vertcat(*[parts[g] for g in X.group_names])
            residual = ca.vertcat(*[res[MUSCLES.index(mu)] for mu in comp])
            self._implicit_fn = ca.Function("ode_implicit", [x, u, v, deck, p], [xdot, residual],
                                            ["x", "u", "v", "deck", "p"], ["xdot", "residual"])
        return self._implicit_fn

    def members(self, name) -> list[str]:
        """The variable names a name or group stands for, e.g. ``members("angle")``.

        Example
        -------
        >>> ocp.members("velocity")                 # doctest: +SKIP
        ['ankle_vel', 'knee_vel', 'hip_vel']
        """
        if name in self._bounds or name in self._alias_bounds:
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
                (self._alias_bounds if n in self._alias_bounds else self._bounds)[n][key] = \
                    bound_interval(vi, f"bound '{n}' ({key})")
        self._transcript = None

    def default_path_bound(self, name):
        """The path bound a variable has when none is given (SI, a pair).

        Angles: the geometry's joint ranges (names.JOINT_RANGES_DEG), widened by
        ``angle_margin_deg`` on each side; speeds
        +/-50 rad/s; activations and excitations [0, 1] ([0.01, 1] with the
        implicit compliant tendon: the explicit form's activation floor, as
        Moco's minimum activation, so that both forms are the same model), the
        chain's states those activations through Lloyd's nonlinearity inverted,
        the fatigued fraction [0, 1]; torques +/-1000 N m; fibre lengths [0.2,
        1.8] L0; normalized fibre velocities [-1, 1].
        """
        if name in JOINTS:
            lo, hi = JOINT_RANGES_DEG[name]
            return tuple(np.radians([lo - self.angle_margin_deg, hi + self.angle_margin_deg]))
        if name.endswith("_vel"):
            return (-MAX_SPEED, MAX_SPEED)
        if name.startswith(("activation_", "excitation_")):
            return (MIN_ACTIVATION, 1.0) if self.implicit_tendon else (0.0, 1.0)
        if name.startswith("torque_"):
            return (-MAX_TORQUE, MAX_TORQUE)
        if name.startswith("fibre_velocity_"):
            return (-MAX_FIBRE_VELOCITY, MAX_FIBRE_VELOCITY)
        cb = chain.state_bounds(self, name, {"path": None, "initial": None, "final": None})
        if cb is not None:                 # the chain's states: the activation bounds through Lloyd's
            return cb["path"]
        L0 = self.model.values()[f"{name.rsplit('_', 1)[1]}.L0"]
        return (0.2 * L0, 1.8 * L0)

    def bounds(self, name) -> dict:
        """``{"path": (lo, hi), "initial": (lo, hi), "final": (lo, hi)}`` in force for a variable.

        Initial and final bounds default to the path bound; with the implicit tendon and a fixed
        initial state (angles and speeds), the initial fibre velocities default to 0 (static
        equilibrium), the rigid-tendon muscles' initial fibre lengths to the rigid fibre length.
        """
        if name in self._alias_bounds:
            return self.activation_bounds(name)
        b = self._bounds[self.members(name)[0]] if name in self._bounds else None
        if b is None:
            raise DataError(f"bounds() takes one variable name, got group '{name}'")
        cb = chain.state_bounds(self, name, b)
        if cb is not None:
            return cb
        path = b["path"] if b["path"] is not None else self.default_path_bound(name)
        initial = b["initial"] if b["initial"] is not None else path
        if b["initial"] is None and self.implicit_tendon:
            initial = self._implicit_initial_default(name, initial)
        return {"path": path, "initial": initial,
                "final": b["final"] if b["final"] is not None else path}

    def activation_bounds(self, name) -> dict:
        """The bounds of ``activation_<M>`` [1] where the activation is the chain's output (see
        :mod:`nmsk_ocp.ocp.chain`): as given, else ``[0, 1]`` (``[0.01, 1]`` implicit tendon)."""
        b = self._alias_bounds[name]
        path = b["path"] if b["path"] is not None else (chain.activation_floor(self), 1.0)
        return {"path": path} | {k: (b[k] if b[k] is not None else path) for k in ("initial", "final")}

    def fixed_initial_posture(self):
        """The initial joint angles [rad] (3,) when the initial state (angles and speeds) is fixed, else None."""
        X = self.layout("x")
        start = {}
        for n in X.get("q").names + X.get("qdot").names:
            b = self._bounds[n]
            path = b["path"] if b["path"] is not None else self.default_path_bound(n)
            ini = b["initial"] if b["initial"] is not None else path
            lo, hi = max(path[0], ini[0]), min(path[1], ini[1])
            if hi - lo > 1e-12:
                return None
            start[n] = 0.5 * (lo + hi)
        return np.array([start[n] for n in X.get("q").names])

    def _implicit_initial_default(self, name, initial):
        """Initial defaults of the implicit tendon at a fixed initial state (see :meth:`bounds`)."""
        is_v = name.startswith("fibre_velocity_")
        rigid_lm = name.startswith("fibre_length_") and name[len("fibre_length_"):] not in \
            self.model.compliant_muscles
        if not (is_v or rigid_lm):
            return initial
        q0 = self.fixed_initial_posture()
        if q0 is None:
            return initial
        if is_v:
            return (0.0, 0.0)
        LM = self.model.function("rigid_fibre_length")(q0, self.parameters)
        v = float(np.asarray(LM).ravel()[MUSCLES.index(name[len("fibre_length_"):])])
        return (v, v)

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
        """Start with the activation chain at rest under the initial excitations: each of its
        states (but the fatigued fraction) equals ``u(t0)`` (De Groote's muscle: ``a(t0) = u(t0)``), so the
        optimizer cannot begin from free, high activations that decay at no cost (Moco's "initial
        activation tied to the initial excitation"). Muscle-driven problems only.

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
            out += [k for a in self.members(n) for k in self.chain_states.get(a, [a])]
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
        if self.actuation == "muscle":                   # the parameters may have changed since
            self.model.check_excitation_chain(self.parameters)
        if not np.isfinite(self.duration) or self.duration <= 0:
            raise DataError(f"problem '{self.name}': the horizon must be > 0 s, got {self.duration}")
        d0, d1, tol = self.deck.start, self.deck.end, 1e-9 * max(1.0, self.duration)
        if self.start < d0 - tol or self.end > d1 + tol:
            raise DataError(f"problem '{self.name}': the horizon [{self.start:g}, {self.end:g}] s is not "
                            f"inside the deck motion '{self.deck.name}' [{d0:g}, {d1:g}] s; shorten the "
                            f"horizon or lengthen the deck motion")
        if not self.goals:
            raise DataError(f"problem '{self.name}' has no goals; add at least one (e.g. goals.Effort())")
        for n in self.state_names + self.control_names + self.algebraic_names:
            b = self.bounds(n)
            own = self._bounds[n]["path"]
            if n in JOINTS and own is not None:
                lo, hi = np.radians(np.add(JOINT_RANGES_DEG[n], [-self.angle_margin_deg, self.angle_margin_deg]))
                if own[0] < lo - 1e-12 or own[1] > hi + 1e-12:
                    raise DataError(f"path bound of '{n}' {show_bound(n, *own)} extends outside the geometry's "
                                    f"valid range {show_bound(n, lo, hi)} (the length polynomials are not valid "
                                    f"there); narrow the bound")
            for key in ("initial", "final"):
                lo, hi = b[key]
                plo, phi = b["path"]
                if hi < plo - 1e-12 or lo > phi + 1e-12:
                    what = "posture" if n in JOINTS else "value"
                    raise DataError(f"{key} {what} of '{n}' {show_bound(n, lo, hi)} is outside its path bounds "
                                    f"{show_bound(n, plo, phi)}"
                                    + (" (the geometry's joint range)" if n in JOINTS
                                       and self._bounds[n]["path"] is None else "")
                                    + "; change the posture or the bound")
        for n in self.periodic_names:
            b = self.bounds(n)
            lo = max(b["initial"][0], b["final"][0])
            hi = min(b["initial"][1], b["final"][1])
            if lo > hi + 1e-12:
                raise DataError(f"'{n}' is periodic but its initial {show_bound(n, *b['initial'])} and final "
                                f"{show_bound(n, *b['final'])} bounds do not overlap")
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

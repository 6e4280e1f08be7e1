"""The symbolic optimal-control problem at one time: what a goal or a path constraint sees.

:class:`Sample` holds the state, control (and algebraic) columns of one grid
point, the deck's 9-vector and the parameters, cut into named parts through
the problem's layouts (``problem.layout``), and derives the model's outputs
from them on first use (docs/optimal-control.md section 3).
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import DECK_LAYOUT
from nmsk_ocp.base.names import MUSCLES

from ..config.keys import nearest_hint
from . import chain


class Sample:
    """The symbolic problem at one time: what a goal or a path constraint sees.

    Attributes
    ----------
    t : SX
        Time [s].
    x, u : SX
        State and control columns (``problem.state_names`` / ``control_names`` order;
        ``problem.layout("x")`` names their rows).
    deck : SX (9,)
        Deck motion (names.DECK order).
    p : SX
        The model's parameter vector (``model.names`` order).
    reference : SX or None
        The goal's own time-varying data at this time (see :meth:`Goal.reference`).
    q, qdot, LM, excitation, torque_control : SX slices (None when absent).
    a : SX (7,) or None
        The muscles' activations: the EMG-to-activation chain's output
        (docs/model.md section 1.5), or the state with De Groote's muscle.
    neural_excitation : SX (7,) or None
        The chain's neural excitation (the twitch filter's output), the
        excitation of the energetics; the control with De Groote's muscle.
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
    e : SX or None
        The problem's estimated variables (``problem.estimated``; None without); ``p`` is then
        already the parameter vector they make (:meth:`EstimatedVariables.effective_parameters`),
        and ``s.estimate("emg_gain_VAS")`` reads one by name.

    Derived (built on first use): ``muscles`` (the ``musculotendon`` outputs
    by name, e.g. ``s.muscles["FT"]`` [N]), ``joint_torques`` [N m],
    ``xdot`` (the implicit-tendon ODE when ``v`` is given), ``qddot``, ``energetics``
    (by name, ``total`` [W]; with a compliant tendon computed from the fibre
    lengths by the explicit fibre velocity, which equals ``fibre_velocity``
    wherever the equilibrium holds and ``a >= 0.01``, up to the rounding of
    fV's kink), ``points``
    (knee, hip, head, com positions [m]), ``head_velocity`` [m/s],
    ``head_acceleration`` [m/s^2]. ``s["knee"]``, ``s["activation_VAS"]``
    index by variable name (the activations also where they are the chain's
    output); ``s.param("VAS.Fiso")`` a model parameter.

    Example
    -------
    >>> s["knee_vel"] ** 2            # doctest: +SKIP
    """

    def __init__(self, problem, t, x, u, deck, p, reference=None, v=None, e=None):
        self.problem = problem
        self.e = e
        self.model = problem.model
        self.t, self.x, self.u, self.deck, self.p = t, x, u, deck, p
        self.reference = reference
        alg = list(getattr(problem, "algebraic_names", []))
        self.v = v if alg else None
        self._index = {n: ("x", i) for i, n in enumerate(problem.state_names)}
        self._index.update({n: ("u", i) for i, n in enumerate(problem.control_names)})
        if self.v is not None:
            self._index.update({n: ("v", i) for i, n in enumerate(alg)})
        X = self._x_layout = problem.layout("x")
        self.q, self.qdot = x[X.q], x[X.qdot]
        muscle = problem.actuation == "muscle"
        self.a = self.neural_excitation = None
        if muscle:
            self.a, self.neural_excitation = chain.outputs(problem, x, u, p)
            self._index.update({n: ("a", MUSCLES.index(n[len("activation_"):])) for n in problem.chain_states})
        self.LM = x[X.fibre_lengths] if muscle and X.fibre_lengths is not None else None
        self.excitation = u if muscle else None
        self.torque_control = None if muscle else u

    def __getitem__(self, name):
        if name not in self._index:
            raise DataError(f"no variable '{name}' in this problem{nearest_hint(name, self._index)}")
        kind, i = self._index[name]
        return {"x": self.x, "u": self.u, "v": self.v, "a": self.a}[kind][i]

    def estimate(self, name):
        """The estimated variable ``name`` (``problem.estimated``), e.g. ``"emg_gain_VAS"``."""
        est = self.problem.estimated
        if self.e is None or est is None or name not in est.names:
            names = () if est is None else est.names
            raise DataError(f"no estimated variable '{name}' in this problem{nearest_hint(name, names)}")
        return self.e[est.names.index(name)]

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
        V = self.problem.layout("v")
        comp = V.get("fibre_velocities").members
        vM = self.muscles["vM"]
        return ca.vertcat(*[self.v[V.index(f"fibre_velocity_{m}")] if m in comp else vM[i]
                            for i, m in enumerate(MUSCLES)])

    @property
    def qddot(self):
        return self.xdot[self._x_layout.qdot]

    @cached_property
    def energetics(self) -> dict:
        f = self.model.function("energetics")
        ins = [self.q, self.qdot, self.a, self.neural_excitation] + ([self.LM] if self.LM is not None else [])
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
        D = DECK_LAYOUT
        return ca.jtimes(self.points["head"], ca.vertcat(self.q, self.deck[D.deck_position]),
                         ca.vertcat(self.qdot, self.deck[D.deck_velocity]))

    @cached_property
    def head_acceleration(self):
        v = self.head_velocity
        D = DECK_LAYOUT
        return ca.jtimes(v, ca.vertcat(self.q, self.qdot, self.deck[D.span("deck_position", "deck_velocity")]),
                         ca.vertcat(self.qdot, self.qddot, self.deck[D.span("deck_velocity", "deck_acceleration")]))

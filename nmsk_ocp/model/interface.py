"""What the model's parts may use of a :class:`~nmsk_ocp.model.Model`: the declared interface.

The model is assembled from part modules (:mod:`~nmsk_ocp.model.muscle_functions`,
:mod:`~nmsk_ocp.model.skeleton_functions`, :mod:`~nmsk_ocp.model.ode_functions`,
:mod:`~nmsk_ocp.model.excitation_chain`, :mod:`~nmsk_ocp.model.tendon_functions`,
:mod:`~nmsk_ocp.model.activation_series`) of plain functions ``f(model, ...)``. A part reaches
the model only through the members of :class:`ModelInterface`, all public, and never through
another part's private helpers; so a part can be read, tested and replaced on its own, and the
model's internals (its caches, its overrides) stay the assembly's business. Effects' hooks
(:mod:`~nmsk_ocp.model.effects`) are handed the same model and keep to the same members.

The members are the parameters (``p``, ``P``, ``raw``, ``muscle_vector``, ...), the model's
structure (``effects``, ``compliant``, ``muscle_model``, ...), fresh symbols (``symbols``),
the state layouts (``layout``), the cache (``cached``, ``function``) and the expressions the
parts offer each other through the model (``musculotendon_expressions``,
``forward_dynamics_expression``, ``chain_expressions``, ...).

Example
-------
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.model.interface import interface_members
>>> model = nm.build_model("consistent")
>>> all(hasattr(model, n) for n in interface_members())
True
"""

from __future__ import annotations

from typing import Protocol

import casadi as ca
import numpy as np

from nmsk_ocp.base.layout import Layout
from nmsk_ocp.physics.geometry import Geometry
from nmsk_ocp.physics.skeleton import Skeleton

__all__ = ["ModelInterface", "interface_members"]


class ModelInterface(Protocol):
    """The members of a model that the part modules use (all of them public).

    Symbolic values are CasADi SX; lengths in m, angles in rad (joint angles
    relative, the geometry convention), forces in N, times in s.
    """

    # ---------------------------------------------------------------- parameters
    #: the parameter vector's symbol (SX, one entry per name of ``names``), every Function's last input
    p: ca.SX
    #: the model's own parameter values, in ``names`` order
    p0: np.ndarray
    #: the parameter names, in ``p`` order
    names: list

    def P(self, name: str) -> ca.SX:
        """The symbolic value of parameter ``name`` (an effect's override where there is one)."""

    def raw(self, name: str) -> ca.SX:
        """The entry ``name`` of ``p`` itself, ignoring effects' overrides."""

    def values(self, p=None) -> dict:
        """Parameter values by name (of ``p`` or of ``p0``)."""

    def effective_values(self, p=None) -> dict:
        """Parameter values by name with effects' overrides applied."""

    def muscle_vector(self, key: str) -> ca.SX:
        """The 7 symbolic per-muscle values of ``key`` (e.g. ``"L0"``) as an SX column."""

    def fiso_vector(self) -> ca.SX:
        """The muscles' Fiso [N] with effects' factors applied (SX column)."""

    @property
    def curves(self) -> dict:
        """The symbolic curve parameters (``kPE``, ``e0``, ``gammaL``, ``Sf``, ``Flen``, ``vmax``, ``e0T``)."""

    @property
    def legs(self) -> ca.SX:
        """How many legs the seven muscles stand for (symbolic)."""

    # ---------------------------------------------------------------- structure
    #: the effect objects switched on
    effects: list
    #: whether the ``tendon_compliance`` effect is on (the fibre lengths are then a state)
    compliant: bool
    #: the muscles whose tendon is compliant (empty with the rigid tendon)
    compliant_muscles: tuple
    #: whether the first-order activation dynamics sit in the EMG-to-activation chain
    activation_dynamics: bool
    #: tanh width of the activation-dynamics switch, or None (unsmoothed)
    activation_smoothing: float | None
    #: "thesis" or "degroote2016"
    muscle_model: str
    #: the compliant fibre velocity's form: "inverse" or "thelen"
    fibre_velocity_form: str
    #: the muscle paths: lengths, their gradients and moment arms at joint angles in degrees
    geometry: Geometry
    #: the EMG rate [Hz] the twitch filter's coefficients belong to, when the model file gives it (else None)
    emg_rate_hz: float | None

    @property
    def muscle_inputs(self) -> list:
        """Input names of the muscle Functions: ``q, qdot, a`` (and ``LM`` when compliant)."""

    @property
    def skeleton(self) -> Skeleton:
        """The three-link skeleton with the model's symbolic segment properties."""

    @property
    def chain_groups(self) -> list:
        """The state groups of the EMG-to-activation chain, in :meth:`layout` order."""

    @property
    def emg_rate(self) -> float:
        """The EMG sampling rate [Hz] the twitch filter's coefficients belong to."""

    # ---------------------------------------------------------------- symbols, layouts, caches
    def symbols(self) -> dict:
        """Fresh SX symbols of one sample by name (``q``, ``qdot``, ``a``, ``LM``, ``deck``, ...)."""

    def layout(self, kind: str, part: str = "x") -> Layout:
        """The named rows of a vector of ODE Function ``kind``."""

    def cached(self, key, build):
        """The object cached under ``key`` with this model, built by ``build()`` on first use."""

    def function(self, name: str) -> ca.Function:
        """The per-sample Function ``name``, built once."""

    # ---------------------------------------------------------------- expressions the parts share
    def musculotendon_expressions(self, q, qdot, a, LM=None) -> dict:
        """Symbolic musculotendon quantities at one sample (dict of 7x1 SX)."""

    def muscle_torque_expression(self, mus: dict) -> ca.SX:
        """The muscles' joint torques [N m] (3x1 SX) from ``musculotendon_expressions``."""

    def joint_effect_torque(self, q, qdot, a) -> ca.SX:
        """The joint effects' torques [N m] (3x1 SX)."""

    def joint_torque_expression(self, mus: dict, q, qdot, a) -> ca.SX:
        """Joint torques [N m] (3x1 SX): the muscles' plus the joint effects'."""

    def forward_dynamics_expression(self, q, qdot, tau, deck) -> ca.SX:
        """Joint accelerations [rad/s^2] (3x1 SX) under joint torques ``tau`` on the deck."""

    def chain_expressions(self, xs: dict, e) -> tuple:
        """The EMG-to-activation chain at one time: ``(rates by group, a, u)``."""


def interface_members() -> list:
    """The names of :class:`ModelInterface`'s members (attributes, properties and methods), sorted.

    Example
    -------
    >>> from nmsk_ocp.model.interface import interface_members
    >>> {"P", "p", "symbols", "musculotendon_expressions"} <= set(interface_members())
    True
    """
    names = set(ModelInterface.__annotations__)
    names |= {n for n, v in vars(ModelInterface).items()
              if not n.startswith("_") and (callable(v) or isinstance(v, property))}
    return sorted(names)

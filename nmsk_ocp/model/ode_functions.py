"""The model's ODE Functions (docs/model.md sections 1.5 and 6): a part of :class:`~nmsk_ocp.model.Model`.

The skeleton on the moving deck driven three ways, each state vector stacked
in :meth:`~nmsk_ocp.model.Model.layout` order: ``ode_torque`` (joint torques
[N m] as the control), ``ode_activation`` (muscle activations [1]) and
``ode_excitation`` (normalized excitations [1] through the EMG-to-activation
chain of :mod:`~nmsk_ocp.model.excitation_chain`); with the compliant tendon
the fibre lengths [m] are states too. Functions: :data:`FUNCTIONS`. Every
function here takes the model first and uses only its
:class:`~nmsk_ocp.model.interface.ModelInterface`.

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent")
>>> x = np.concatenate([np.radians([20.0, -40.0, 30.0]), np.zeros(3)])
>>> xdot = model.evaluate("ode_torque", x=x, tau=np.zeros(3), deck=np.zeros(9))["xdot"]
>>> xdot.shape, bool(np.all(xdot[:3] == 0))         # at rest: q does not move yet, gravity pulls qdot
((6, 1), True)
"""

from __future__ import annotations

import casadi as ca

from nmsk_ocp.base.layout import GROUPS
from nmsk_ocp.model.interface import ModelInterface

#: The ODE Functions whose state vectors ``Model.layout`` names, and their controls (a group of
#: :data:`~nmsk_ocp.base.layout.GROUPS`).
ODE_CONTROLS = {"ode_torque": "torques", "ode_activation": "activations", "ode_excitation": "excitations",
                "excitation_chain": "excitations"}


def _ode_function(model: ModelInterface, kind: str, s: dict, rates: dict) -> ca.Function:
    """The ODE Function ``kind``: ``(x, control, deck, p) -> xdot``, ``x`` stacked in ``model.layout(kind)``
    order from the symbols ``s`` (``model.symbols()``), ``rates`` its derivatives by group."""
    lay = model.layout(kind)
    x = ca.vertcat(*[s[GROUPS[g].symbol] for g in lay.group_names])
    xdot = ca.vertcat(*[rates[g] for g in lay.group_names])
    u = GROUPS[ODE_CONTROLS[kind]].symbol
    return ca.Function(kind, [x, s[u], s["deck"], model.p], [xdot], ["x", u, "deck", "p"], ["xdot"])


def _muscle_ode_parts(model: ModelInterface, s: dict, a):
    """``(qddot, LMdot)``: joint accelerations [rad/s^2] and, with the compliant tendon, the fibre
    velocities [m/s] (else None), driven by activations ``a`` at the symbols ``s`` on the deck."""
    mus = model.musculotendon_expressions(s["q"], s["qdot"], a, s["LM"] if model.compliant else None)
    tau = model.muscle_torque_expression(mus) + model.joint_effect_torque(s["q"], s["qdot"], a)
    qdd = model.forward_dynamics_expression(s["q"], s["qdot"], tau, s["deck"])
    return qdd, (mus["VM"] if model.compliant else None)


def build_ode_torque(model: ModelInterface) -> ca.Function:
    """``ode_torque``: ``(x = [q; qdot], torques, deck, p) -> xdot``, driven by joint torques [N m]."""
    s = model.symbols()
    qdd = model.forward_dynamics_expression(s["q"], s["qdot"], s["tau"], s["deck"])
    return _ode_function(model, "ode_torque", s, {"q": s["qdot"], "qdot": qdd})


def build_ode_activation(model: ModelInterface) -> ca.Function:
    """``ode_activation``: ``(x = [q; qdot (; LM)], activations, deck, p) -> xdot``."""
    s = model.symbols()
    qdd, LMdot = _muscle_ode_parts(model, s, s["a"])
    return _ode_function(model, "ode_activation", s, {"q": s["qdot"], "qdot": qdd, "fibre_lengths": LMdot})


def build_ode_excitation(model: ModelInterface) -> ca.Function:
    """``ode_excitation``: ``(x = [q; qdot; chain (; LM)], excitations, deck, p) -> xdot``: the
    EMG-to-activation chain (:mod:`~nmsk_ocp.model.excitation_chain`) driving the muscles and the
    skeleton; De Groote's muscle keeps its own activation dynamics."""
    s = model.symbols()
    rates, a, _ = model.chain_expressions({g: s[GROUPS[g].symbol] for g in model.chain_groups}, s["u"])
    qdd, LMdot = _muscle_ode_parts(model, s, a)
    return _ode_function(model, "ode_excitation", s, {"q": s["qdot"], "qdot": qdd, "fibre_lengths": LMdot,
                                                     **rates})


#: This part's per-sample Functions: name -> ``build(model)``.
FUNCTIONS = {
    "ode_torque": build_ode_torque,
    "ode_activation": build_ode_activation,
    "ode_excitation": build_ode_excitation,
}

"""The model's skeleton Functions (docs/model.md section 6): a part of :class:`~nmsk_ocp.model.Model`.

The three-link skeleton on the moving deck, its symbols substituted by the
relative joint angles and the deck's 9-vector. Functions (:data:`FUNCTIONS`):
``inverse_dynamics``, ``forward_dynamics``, ``energy``, ``mass_matrix``,
``points`` and ``centre_of_mass``. Every function here takes the model first
and uses only its :class:`~nmsk_ocp.model.interface.ModelInterface`.

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent")
>>> q = np.radians([[20.0], [-40.0], [30.0]])
>>> model.evaluate("centre_of_mass", q=q, deck=np.zeros((9, 1)))["com"].shape
(2, 1)
"""

from __future__ import annotations

import casadi as ca

from nmsk_ocp.base.layout import DECK_LAYOUT
from nmsk_ocp.base.names import DECK, N_JOINTS, SEGMENTS
from nmsk_ocp.model.interface import ModelInterface
from nmsk_ocp.physics.skeleton import (
    Skeleton,
    generalized_forces,
    joint_to_segment,
    joint_torques_from_generalized,
    segment_properties,
    segment_to_joint_acc,
)


def deck_pitch(deck):
    """The deck's pitch angle, rate and acceleration (the entries ``joint_to_segment`` takes)."""
    D = DECK_LAYOUT
    return tuple(deck[D.index(n)] for n in ("platform_pitch", "platform_pitch_vel", "platform_pitch_acc"))


def _symbols():
    return (ca.SX.sym("q", N_JOINTS), ca.SX.sym("qdot", N_JOINTS), ca.SX.sym("deck", len(DECK)))


def skeleton_of(model: ModelInterface) -> Skeleton:
    """The three-link skeleton of the model (``Model.skeleton``, built once per model).

    Segment masses [kg], lengths [m], centres of mass and radii of gyration
    from the anthropometry parameters and the subject's height and mass,
    changed by effects' ``segments`` hooks; gravity [m/s^2] from ``gravity``.
    Its symbols are segment angles; the Functions substitute joint angles.

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> m = nm.build_model("consistent")
    >>> len(m.skeleton.seg["mass"])
    3
    """
    anthro = {f"{s}.{k}": model.P(f"anthropometry.{s}.{k}") for s in SEGMENTS
              for k in ("mass", "length", "com", "gyration")}
    seg = segment_properties(model.P("subject.height"), model.P("subject.mass"), anthro, model.legs)
    for eff in model.effects:
        if hasattr(eff, "segments"):
            seg = eff.segments(model, seg)
    return Skeleton(seg, model.P("gravity"))


def _skeleton_subs(model: ModelInterface, expr, th, thd, thdd, deck):
    """Substitute the skeleton's own symbols by expressions of q and the deck."""
    sk = model.skeleton
    D = DECK_LAYOUT
    old = [sk.th, sk.thd, sk.base, sk.based, sk.basedd]
    new = [th, thd, deck[D.span("platform_x", "platform_y")], deck[D.span("platform_x_vel", "platform_y_vel")],
           deck[D.span("platform_x_acc", "platform_y_acc")]]
    if thdd is not None:
        old.append(sk.thdd)
        new.append(thdd)
    return ca.substitute([expr], old, new)[0] if not isinstance(expr, list) else ca.substitute(expr, old, new)


def inverse_dynamics_expression(model: ModelInterface, q, qdot, qddot, deck):
    """Joint torques [N m] (3x1 SX) that produce ``qddot`` [rad/s^2] at ``(q, qdot)`` [rad, rad/s] on
    the deck (``deck``: the 9-vector of ``names.DECK``).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> m = nm.build_model("consistent")
    >>> s = m.symbols()
    >>> m.inverse_dynamics_expression(s["q"], s["qdot"], s["qddot"], s["deck"]).shape
    (3, 1)
    """
    th, thd, thdd = joint_to_segment(q, qdot, qddot, *deck_pitch(deck))
    Q = _skeleton_subs(model, model.skeleton.generalized_residual(), th, thd, thdd, deck)
    return joint_torques_from_generalized(Q)


def forward_dynamics_expression(model: ModelInterface, q, qdot, tau, deck):
    """Joint accelerations [rad/s^2] (3x1 SX) under joint torques ``tau`` [N m] at ``(q, qdot)``
    [rad, rad/s] on the deck (``deck``: the 9-vector of ``names.DECK``).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> m = nm.build_model("consistent")
    >>> s = m.symbols()
    >>> m.forward_dynamics_expression(s["q"], s["qdot"], s["tau"], s["deck"]).shape
    (3, 1)
    """
    pitch = deck_pitch(deck)
    th, thd = joint_to_segment(q, qdot, None, *pitch)
    M = _skeleton_subs(model, model.skeleton.mass_matrix, th, thd, None, deck)
    b = _skeleton_subs(model, model.skeleton.bias, th, thd, None, deck)
    thdd = ca.solve(M, generalized_forces(tau) - b)
    return segment_to_joint_acc(thdd, pitch[2])


# ---------------------------------------------------------------------- Functions
def build_inverse_dynamics(model: ModelInterface) -> ca.Function:
    """``inverse_dynamics``: ``(q, qdot, qddot, deck, p) -> tau`` [N m]."""
    q, qdot, deck = _symbols()
    qddot = ca.SX.sym("qddot", N_JOINTS)
    tau = inverse_dynamics_expression(model, q, qdot, qddot, deck)
    return ca.Function("inverse_dynamics", [q, qdot, qddot, deck, model.p], [tau],
                       ["q", "qdot", "qddot", "deck", "p"], ["tau"])


def build_forward_dynamics(model: ModelInterface) -> ca.Function:
    """``forward_dynamics``: ``(q, qdot, tau, deck, p) -> qddot`` [rad/s^2]."""
    q, qdot, deck = _symbols()
    tau = ca.SX.sym("tau", N_JOINTS)
    qdd = forward_dynamics_expression(model, q, qdot, tau, deck)
    return ca.Function("forward_dynamics", [q, qdot, tau, deck, model.p], [qdd],
                       ["q", "qdot", "tau", "deck", "p"], ["qddot"])


def build_energy(model: ModelInterface) -> ca.Function:
    """``energy``: ``(q, qdot, deck, p) -> (kinetic, potential)`` [J]."""
    q, qdot, deck = _symbols()
    th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
    T, V = _skeleton_subs(model, [model.skeleton.kinetic, model.skeleton.potential], th, thd, None, deck)
    return ca.Function("energy", [q, qdot, deck, model.p], [T, V], ["q", "qdot", "deck", "p"],
                       ["kinetic", "potential"])


def build_mass_matrix(model: ModelInterface) -> ca.Function:
    """``mass_matrix``: ``(q, deck, p) -> M`` [kg m^2], in absolute (segment) coordinates."""
    q, qdot, deck = _symbols()
    th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
    M = _skeleton_subs(model, model.skeleton.mass_matrix, th, thd, None, deck)
    return ca.Function("mass_matrix", [q, deck, model.p], [M], ["q", "deck", "p"], ["M"])


def build_points(model: ModelInterface) -> ca.Function:
    """``points``: ``(q, deck, p) -> (knee, hip, head, com)`` [m], inertial x and y (com: 2x3, one per segment)."""
    q, qdot, deck = _symbols()
    th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
    pts = model.skeleton.points_expr
    exprs = [pts["knee"], pts["hip"], pts["head"], ca.horzcat(*pts["com"])]
    exprs = _skeleton_subs(model, exprs, th, thd, None, deck)
    return ca.Function("points", [q, deck, model.p], exprs, ["q", "deck", "p"], ["knee", "hip", "head", "com"])


def build_centre_of_mass(model: ModelInterface) -> ca.Function:
    """``centre_of_mass``: ``(q, deck, p) -> com``: the whole body's centre of mass [m] (2x1, inertial x and y)."""
    q, qdot, deck = _symbols()
    th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
    masses = model.skeleton.seg["mass"]
    coms = model.skeleton.points_expr["com"]
    com = sum((m * c for m, c in zip(masses, coms)), ca.SX.zeros(2)) / sum(masses)
    com = _skeleton_subs(model, com, th, thd, None, deck)
    return ca.Function("centre_of_mass", [q, deck, model.p], [com], ["q", "deck", "p"], ["com"])


#: This part's per-sample Functions: name -> ``build(model)``, in :attr:`Model.function_names` order.
FUNCTIONS = {
    "inverse_dynamics": build_inverse_dynamics,
    "forward_dynamics": build_forward_dynamics,
    "energy": build_energy,
    "mass_matrix": build_mass_matrix,
    "points": build_points,
    "centre_of_mass": build_centre_of_mass,
}

"""The model's skeleton Functions (docs/model.md section 6): a part of :class:`~nmsk_ocp.model.Model`.

The three-link skeleton on the moving deck, its symbols substituted by the
relative joint angles and the deck's 9-vector: ``inverse_dynamics``,
``forward_dynamics``, ``energy``, ``mass_matrix``, ``points`` and
``centre_of_mass``.
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca

from nmsk_ocp.base.layout import DECK_LAYOUT
from nmsk_ocp.base.names import DECK, N_JOINTS, SEGMENTS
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


class SkeletonFunctions:
    """The skeleton Functions of a :class:`~nmsk_ocp.model.Model` (a mixin)."""

    @cached_property
    def skeleton(self) -> Skeleton:
        anthro = {f"{s}.{k}": self.P(f"anthropometry.{s}.{k}") for s in SEGMENTS
                  for k in ("mass", "length", "com", "gyration")}
        seg = segment_properties(self.P("subject.height"), self.P("subject.mass"), anthro, self.legs)
        for eff in self.effects:
            if hasattr(eff, "segments"):
                seg = eff.segments(self, seg)
        return Skeleton(seg, self.P("gravity"))

    def _skeleton_subs(self, expr, th, thd, thdd, deck):
        """Substitute the skeleton's own symbols by expressions of q and the deck."""
        sk = self.skeleton
        D = DECK_LAYOUT
        old = [sk.th, sk.thd, sk.base, sk.based, sk.basedd]
        new = [th, thd, deck[D.span("platform_x", "platform_y")], deck[D.span("platform_x_vel", "platform_y_vel")],
               deck[D.span("platform_x_acc", "platform_y_acc")]]
        if thdd is not None:
            old.append(sk.thdd)
            new.append(thdd)
        return ca.substitute([expr], old, new)[0] if not isinstance(expr, list) else ca.substitute(expr, old, new)

    def inverse_dynamics_expression(self, q, qdot, qddot, deck):
        """Joint torques [N m] (3x1 SX) that produce ``qddot`` at ``(q, qdot)`` on the deck."""
        th, thd, thdd = joint_to_segment(q, qdot, qddot, *deck_pitch(deck))
        Q = self._skeleton_subs(self.skeleton.generalized_residual(), th, thd, thdd, deck)
        return joint_torques_from_generalized(Q)

    def forward_dynamics_expression(self, q, qdot, tau, deck):
        """Joint accelerations [rad/s^2] (3x1 SX) under joint torques ``tau`` on the deck."""
        pitch = deck_pitch(deck)
        th, thd = joint_to_segment(q, qdot, None, *pitch)
        M = self._skeleton_subs(self.skeleton.mass_matrix, th, thd, None, deck)
        b = self._skeleton_subs(self.skeleton.bias, th, thd, None, deck)
        thdd = ca.solve(M, generalized_forces(tau) - b)
        return segment_to_joint_acc(thdd, pitch[2])

    def _build_inverse_dynamics(self):
        q, qdot, deck = _symbols()
        qddot = ca.SX.sym("qddot", N_JOINTS)
        tau = self.inverse_dynamics_expression(q, qdot, qddot, deck)
        return ca.Function("inverse_dynamics", [q, qdot, qddot, deck, self.p], [tau],
                           ["q", "qdot", "qddot", "deck", "p"], ["tau"])

    def _build_forward_dynamics(self):
        q, qdot, deck = _symbols()
        tau = ca.SX.sym("tau", N_JOINTS)
        qdd = self.forward_dynamics_expression(q, qdot, tau, deck)
        return ca.Function("forward_dynamics", [q, qdot, tau, deck, self.p], [qdd],
                           ["q", "qdot", "tau", "deck", "p"], ["qddot"])

    def _build_energy(self):
        q, qdot, deck = _symbols()
        th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
        T, V = self._skeleton_subs([self.skeleton.kinetic, self.skeleton.potential], th, thd, None, deck)
        return ca.Function("energy", [q, qdot, deck, self.p], [T, V], ["q", "qdot", "deck", "p"],
                           ["kinetic", "potential"])

    def _build_mass_matrix(self):
        q, qdot, deck = _symbols()
        th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
        M = self._skeleton_subs(self.skeleton.mass_matrix, th, thd, None, deck)
        return ca.Function("mass_matrix", [q, deck, self.p], [M], ["q", "deck", "p"], ["M"])

    def _build_points(self):
        q, qdot, deck = _symbols()
        th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
        pts = self.skeleton.points_expr
        exprs = [pts["knee"], pts["hip"], pts["head"], ca.horzcat(*pts["com"])]
        exprs = self._skeleton_subs(exprs, th, thd, None, deck)
        return ca.Function("points", [q, deck, self.p], exprs, ["q", "deck", "p"], ["knee", "hip", "head", "com"])

    def _build_centre_of_mass(self):
        """``(q, deck, p) -> com``: the whole body's centre of mass [m] (2x1, inertial x and y)."""
        q, qdot, deck = _symbols()
        th, thd = joint_to_segment(q, qdot, None, *deck_pitch(deck))
        masses = self.skeleton.seg["mass"]
        coms = self.skeleton.points_expr["com"]
        com = sum((m * c for m, c in zip(masses, coms)), ca.SX.zeros(2)) / sum(masses)
        com = self._skeleton_subs(com, th, thd, None, deck)
        return ca.Function("centre_of_mass", [q, deck, self.p], [com], ["q", "deck", "p"], ["com"])

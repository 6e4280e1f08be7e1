"""The skeleton: a 3-link pendulum on a moving deck, from its Lagrangian (docs/model.md section 6).

Links (bilaterally lumped, ``legs`` = 2): 1 both shanks, 2 both thighs, 3 HAT.
Generalized coordinates are the absolute segment angles ``th`` (rad from the
vertical, forward tilt positive); the ankle point follows the deck's surge
``x`` and heave ``y``. The kinetic and potential energies are written once and
the equations of motion ``M(th) thdd + b(th, thd, deck) = Q`` are derived by
CasADi (Lagrange, 2.67); eqs 2.68-2.70 are not transcribed (they have typos).

Relative joint angles (geometry convention): ``ankle = th1 - ths``,
``knee = th2 - th1``, ``hip = th3 - th2``. Generalized forces from joint
torques: ``Q1 = TA - TK``, ``Q2 = TK - TH``, ``Q3 = TH``.

Example
-------
>>> import numpy as np
>>> from nmsk_ocp.physics.skeleton import segment_properties
>>> seg = segment_properties(height=1.75, mass=75.0)
>>> [round(m, 3) for m in seg["mass"]]        # kg: both shanks, both thighs, HAT
[6.975, 15.0, 50.85]
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.names import SEGMENTS


def segment_properties(height, mass, anthropometry=None, legs=2):
    """Link masses [kg], lengths [m], CoM distances from the lower joint [m], inertias [kg m^2].

    ``anthropometry`` maps ``"<segment>.<mass|length|com|gyration>"`` to the
    Table 2.3 fractions (per leg; default Table 2.3). Shank and thigh are
    multiplied by ``legs``; ``I = m (gyration * length)^2`` (2.55). Works on
    numbers and on CasADi symbols.
    """
    if anthropometry is None:
        anthropometry = {
            "shank.mass": 0.0465, "shank.length": 0.246, "shank.com": 0.567, "shank.gyration": 0.302,
            "thigh.mass": 0.100, "thigh.length": 0.245, "thigh.com": 0.567, "thigh.gyration": 0.323,
            "hat.mass": 0.678, "hat.length": 0.288, "hat.com": 0.626, "hat.gyration": 0.496,
        }
    out = {"mass": [], "length": [], "com": [], "inertia": []}
    for s in SEGMENTS:
        n = legs if s in ("shank", "thigh") else 1
        m = n * anthropometry[f"{s}.mass"] * mass
        length = anthropometry[f"{s}.length"] * height
        out["mass"].append(m)
        out["length"].append(length)
        out["com"].append(anthropometry[f"{s}.com"] * length)
        out["inertia"].append(m * (anthropometry[f"{s}.gyration"] * length) ** 2)
    return out


class Skeleton:
    """Symbolic Lagrangian mechanics of the deck-mounted 3-link pendulum.

    Parameters are the dict returned by :func:`segment_properties` (numbers or
    SX; an optional ``com_forward`` (3,) [m] offsets each CoM perpendicular to its
    link, forward) and ``gravity`` [m/s^2]. Symbols: ``th``, ``thd``, ``thdd`` (3x1) and
    the deck's ``x, y`` with velocities and accelerations.
    """

    def __init__(self, segments, gravity=9.81):
        self.seg = segments
        self.g = gravity
        self.th = ca.SX.sym("th", 3)
        self.thd = ca.SX.sym("thd", 3)
        self.thdd = ca.SX.sym("thdd", 3)
        self.base = ca.SX.sym("base", 2)        # ankle point x, y [m]
        self.based = ca.SX.sym("based", 2)      # its velocity [m/s]
        self.basedd = ca.SX.sym("basedd", 2)    # its acceleration [m/s^2]
        self._derive()

    def points(self, th, base):
        """Joint positions and CoM positions (2x1 each): ankle, knee, hip, head (HAT top), com1..3."""
        l, k = self.seg["length"], self.seg["com"]
        d = self.seg.get("com_forward", (0, 0, 0))      # CoM offset perpendicular to the link, forward
        e = [ca.vertcat(ca.sin(th[i]), ca.cos(th[i])) for i in range(3)]
        nrm = [ca.vertcat(ca.cos(th[i]), -ca.sin(th[i])) for i in range(3)]
        ankle = base
        knee = ankle + l[0] * e[0]
        hip = knee + l[1] * e[1]
        head = hip + l[2] * e[2]
        coms = [ankle + k[0] * e[0] + d[0] * nrm[0], knee + k[1] * e[1] + d[1] * nrm[1],
                hip + k[2] * e[2] + d[2] * nrm[2]]
        return {"ankle": ankle, "knee": knee, "hip": hip, "head": head, "com": coms}

    def _derive(self):
        th, thd, base, based = self.th, self.thd, self.base, self.based
        pts = self.points(th, base)
        T = 0
        V = 0
        for i, c in enumerate(pts["com"]):
            # velocity of a point that depends on th and on the moving base
            v = ca.jtimes(c, th, thd) + ca.jtimes(c, base, based)
            T += 0.5 * self.seg["mass"][i] * ca.dot(v, v) + 0.5 * self.seg["inertia"][i] * thd[i] ** 2
            V += self.seg["mass"][i] * self.g * c[1]
        self.kinetic = T
        self.potential = V
        L = T - V
        dL_dthd = ca.gradient(L, thd)
        self.mass_matrix = ca.jacobian(dL_dthd, thd)
        # d/dt(dL/dthd) minus the thdd term, minus dL/dth
        self.bias = (ca.jtimes(dL_dthd, th, thd) + ca.jtimes(dL_dthd, based, self.basedd)
                     - ca.gradient(L, th))
        self.points_expr = pts

    def generalized_residual(self):
        """``M thdd + b`` (3x1): equals the generalized forces Q at a motion."""
        return ca.mtimes(self.mass_matrix, self.thdd) + self.bias


def joint_to_segment(q, qd, qdd, pitch, pitch_d, pitch_dd):
    """Absolute segment angles and derivatives from relative joint angles (rad) and deck pitch."""
    th1 = q[0] + pitch
    th2 = q[1] + th1
    th3 = q[2] + th2
    thd1 = qd[0] + pitch_d
    thd2 = qd[1] + thd1
    thd3 = qd[2] + thd2
    out = [ca.vertcat(th1, th2, th3), ca.vertcat(thd1, thd2, thd3)]
    if qdd is not None:
        thdd1 = qdd[0] + pitch_dd
        thdd2 = qdd[1] + thdd1
        out.append(ca.vertcat(thdd1, thdd2, thdd2 + qdd[2]))
    return out


def segment_to_joint_acc(thdd, pitch_dd):
    """Relative joint accelerations from absolute segment accelerations."""
    return ca.vertcat(thdd[0] - pitch_dd, thdd[1] - thdd[0], thdd[2] - thdd[1])


def generalized_forces(tau):
    """Q (3x1) from joint torques (ankle, knee, hip) [N m]: ``Q1 = TA - TK, Q2 = TK - TH, Q3 = TH``."""
    return ca.vertcat(tau[0] - tau[1], tau[1] - tau[2], tau[2])


def joint_torques_from_generalized(Q):
    """Inverse of :func:`generalized_forces`: ``TH = Q3, TK = Q2 + Q3, TA = Q1 + Q2 + Q3``."""
    return ca.vertcat(Q[0] + Q[1] + Q[2], Q[1] + Q[2], Q[2])


def hand_mass_matrix(th, seg):
    """An independent, hand-written mass matrix of the 3-link pendulum (numpy), for tests.

    With ``c_ij = cos(th_i - th_j)``:
    ``M11 = I1 + m1 k1^2 + (m2 + m3) l1^2``, ``M22 = I2 + m2 k2^2 + m3 l2^2``,
    ``M33 = I3 + m3 k3^2``, ``M12 = (m2 k2 + m3 l2) l1 c12``, ``M13 = m3 k3 l1 c13``,
    ``M23 = m3 k3 l2 c23``.
    """
    m, l, k, I = (np.asarray(seg[key], float) for key in ("mass", "length", "com", "inertia"))
    c = lambda i, j: np.cos(th[i] - th[j])  # noqa: E731
    M = np.zeros((3, 3))
    M[0, 0] = I[0] + m[0] * k[0] ** 2 + (m[1] + m[2]) * l[0] ** 2
    M[1, 1] = I[1] + m[1] * k[1] ** 2 + m[2] * l[1] ** 2
    M[2, 2] = I[2] + m[2] * k[2] ** 2
    M[0, 1] = M[1, 0] = (m[1] * k[1] + m[2] * l[1]) * l[0] * c(0, 1)
    M[0, 2] = M[2, 0] = m[2] * k[2] * l[0] * c(0, 2)
    M[1, 2] = M[2, 1] = m[2] * k[2] * l[1] * c(1, 2)
    return M

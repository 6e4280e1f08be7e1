"""Effort and energy goals, and the co-contracted strategy's (docs/optimal-control.md section 3).

:class:`Effort` (``sum_i w_i x_i^p``), :class:`MetabolicEnergy` (Umberger's
whole-body rate from the model's ``energetics``), :class:`CoContraction`
(rewarding antagonist co-activation) and :class:`JointStiffness` (a floor on
the muscles' short-range joint stiffness).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES

from .goal_base import ANTAGONIST_PAIRS, SHORT_RANGE_STIFFNESS, Goal, check_joints, check_muscles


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
        self.muscles = check_muscles(muscles, "Effort")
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
        self.joints = check_joints(joints, "CoContraction")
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
        check_joints(list(minimum), "JointStiffness")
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

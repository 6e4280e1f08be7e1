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

from nmsk_ocp.base.registry import GOAL_NAMES, check_library

from .effort_goals import CoContraction, Effort, JointStiffness, MetabolicEnergy
from .goal_base import ANTAGONIST_PAIRS, SHORT_RANGE_STIFFNESS, Goal, check_joints, check_muscles
from .sample import Sample
from .tracking_goals import EMGTracking, HeadStability, KinematicsTracking, PostureTracking

__all__ = ["ANTAGONIST_PAIRS", "SHORT_RANGE_STIFFNESS", "GOAL_TYPES", "Sample", "Goal", "Effort", "MetabolicEnergy",
           "PostureTracking", "KinematicsTracking", "EMGTracking", "HeadStability", "CoContraction",
           "JointStiffness", "check_joints", "check_muscles"]

#: YAML ``type`` -> goal class.
GOAL_TYPES = {c.name: c for c in (Effort, MetabolicEnergy, PostureTracking, KinematicsTracking, EMGTracking,
                                  HeadStability, CoContraction, JointStiffness)}
check_library("goal", GOAL_TYPES, GOAL_NAMES)       # the config layer's names (nmsk_ocp.base.registry)

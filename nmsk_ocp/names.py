"""The only place where the orderings and ranges of the model's named things live.

Everything else in the package indexes muscles, joints and segments through
these tuples, never by bare positions (docs/model.md section 0).
"""

#: Muscles, in the order of every 7-vector in the package (docs/model.md section 0).
MUSCLES = ("GLU", "RF", "VAS", "BF", "TA", "GAS", "SOL")

#: Joints, in the order of every 3-vector of relative joint angles/torques.
JOINTS = ("ankle", "knee", "hip")

#: Skeleton links (absolute segment angles th1, th2, th3 from the vertical).
SEGMENTS = ("shank", "thigh", "hat")

#: Valid range of each relative joint angle, degrees (geometry convention):
#: ankle + dorsiflexion, knee 0 = full extension and - flexion, hip + flexion.
JOINT_RANGES_DEG = {"ankle": (-30.0, 30.0), "knee": (-120.0, 0.0), "hip": (-10.0, 95.0)}

#: Deck-motion input vector of every dynamics Function, SI units
#: (m, m/s, m/s^2 for surge x and heave y; rad, rad/s, rad/s^2 for pitch).
DECK = ("platform_x", "platform_y", "platform_pitch",
        "platform_x_vel", "platform_y_vel", "platform_pitch_vel",
        "platform_x_acc", "platform_y_acc", "platform_pitch_acc")

#: The reference semi-squat posture of the thesis and of the benchmarks (docs/benchmarks.md section 1), degrees.
REFERENCE_POSTURE_DEG = {"ankle": 20.0, "knee": -40.0, "hip": 30.0}

N_MUSCLES = len(MUSCLES)
N_JOINTS = len(JOINTS)

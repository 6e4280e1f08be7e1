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


#: Each EMG channel's anatomical neighbours, the muscles whose signal its electrodes pick up:
#: the two heads of the quadriceps on the front of the thigh (RF, VAS); the gluteus and the
#: proximal hamstrings behind the hip (GLU, BF); the triceps surae on the calf (GAS, SOL); and
#: SOL under TA across the lower leg, the crosstalk most reported in TA recordings.
EMG_NEIGHBOURS = {"GLU": ("BF",), "RF": ("VAS",), "VAS": ("RF",), "BF": ("GLU",), "TA": ("SOL",),
                  "GAS": ("SOL",), "SOL": ("GAS", "TA")}


def crosstalk_matrix(c: float):
    """The (7, 7) mixing ``I + c A`` of neighbour crosstalk (``A``: :data:`EMG_NEIGHBOURS`'s
    adjacency, rows and columns in MUSCLES order); ``c`` a fraction.

    Example
    -------
    >>> M = crosstalk_matrix(0.03)
    >>> float(M[MUSCLES.index("SOL"), MUSCLES.index("GAS")]), float(M[0, 0])
    (0.03, 1.0)
    """
    import numpy as np  # here, not at the top: checking a synth config imports no NumPy
    M = np.eye(len(MUSCLES))
    for k, m in enumerate(MUSCLES):
        for n in EMG_NEIGHBOURS[m]:
            M[k, MUSCLES.index(n)] += float(c)
    return M

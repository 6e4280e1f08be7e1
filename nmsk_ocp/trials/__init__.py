"""Trials: the one trajectory container (time, joint angles, EMG, deck, torques and named
extras), and the file formats it reads and writes (CSV, OpenSim storage, BVH).
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "bvh": "bvh", "storage": "storage", "trial": "trial", "trajectory": "trajectory", "Trajectory": "trajectory",
}

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

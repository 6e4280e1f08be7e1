"""Export to other tools: the calibrated subject and its motion as an OpenSim model, and the
check of that model against OpenSim itself.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "opensim": "opensim", "opensim_check": "opensim_check",
}

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

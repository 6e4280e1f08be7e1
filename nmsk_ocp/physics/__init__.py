"""The physics, each relation written once as a CasADi expression with its thesis equation:
activation, contraction (the Hill muscle), De Groote's curves, energetics, geometry and the
skeleton's Lagrangian. The leaves of the package: they import only ``nmsk_ocp.base``.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "activation": "activation", "contraction": "contraction", "degroote": "degroote",
    "energetics": "energetics", "geometry": "geometry", "skeleton": "skeleton",
}

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

"""Signal processing of sampled data: filtering and differentiation, alignment of recordings,
Winter's residual analysis, statistics of residuals and respirometry. NumPy/SciPy only, no model.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "alignment": "alignment", "processing": "processing", "residual_analysis": "residual_analysis",
    "respirometry": "respirometry", "statistics": "statistics",
}

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

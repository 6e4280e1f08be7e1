"""Inverse optimal control: which weighted mix of goals explains a measured trial
(inverse KKT, then the OCP at those weights; ``nmsk identify-strategy``).
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "candidates": "candidates", "config": "config", "data": "data", "identify": "identify", "kkt": "kkt",
    "report": "report", "identify_strategy": "identify", "Identification": "identify", "Setup": "identify",
    "Measurement": "identify", "measured_trajectory": "identify", "reconstruct": "identify",
    "pure_optima": "identify", "forward": "identify", "refine": "identify", "prediction_errors": "identify",
}

__all__ = [n for n, m in PUBLIC.items() if m == "identify"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

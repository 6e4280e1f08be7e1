"""The deck: one :class:`DeckMotion` for every moving (or still) platform, its profiles
(chirp, multisine, sampled) and the motion platform's limits.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "limits": "limits", "motion": "motion", "profiles": "profiles", "AXES": "motion", "AXIS_COLUMN": "motion",
    "AXIS_UNIT": "motion", "STANDARD_GRAVITY": "motion", "PLATFORM_LIMITS": "motion", "QUANTITIES": "motion",
    "PROFILES": "motion", "Zero": "motion", "Chirp": "motion", "Multisine": "motion", "Sampled": "motion",
    "DeckMotion": "motion", "LimitViolation": "motion", "LimitReport": "motion",
    "check_platform_limits": "motion", "chirp_expression": "motion", "multisine_expression": "motion",
    "still_if_none": "motion",
}

__all__ = [n for n, m in PUBLIC.items() if m == "motion"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

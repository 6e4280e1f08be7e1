"""The model: parameter sets, subjects, the effects library and the measurement effects, and
the :class:`Model` that assembles the physics into named, cached CasADi Functions; its
config section, forward simulation and the operating-range check.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "activation_series": "activation_series", "assembly": "assembly", "check": "check", "config": "config",
    "effects": "effects", "excitation_chain": "excitation_chain", "interface": "interface",
    "measurement_effects": "measurement_effects", "muscle_functions": "muscle_functions",
    "ode_functions": "ode_functions",
    "parameters": "parameters", "series": "series", "forward_simulation": "forward_simulation",
    "simulate": "forward_simulation",
    "skeleton_functions": "skeleton_functions", "subject": "subject", "tendon_functions": "tendon_functions",
    "Model": "assembly", "build_model": "assembly", "DEG": "assembly", "MAX_DELAY": "assembly",
    "MIN_COMPLIANT_LS": "assembly", "MUSCLE_MODELS": "assembly",
}

__all__ = [n for n, m in PUBLIC.items() if m == "assembly"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

"""Estimation from measurements: calibration of named parameters (Ipopt, exact Jacobians),
its setup, report and job, and state tracking of measured angles with the model's dynamics.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "calibration": "calibration", "calibration_job": "calibration_job", "config": "config",
    "calibration_report": "calibration_report", "calibration_setup": "calibration_setup",
    "gauss_newton": "gauss_newton", "tracking": "tracking",
}

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

"""Estimation from measurements: calibration of named parameters (Ipopt, exact Jacobians),
its setup, report and job, state tracking of measured angles with the model's dynamics, and the
dynamic estimation (trajectories, model and sensor parameters at once; docs/estimation.md).
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "calibration": "calibration", "calibration_job": "calibration_job", "config": "config",
    "calibration_report": "calibration_report", "calibration_setup": "calibration_setup",
    "gauss_newton": "gauss_newton", "tracking": "tracking",
    "dynamic": "dynamic", "dynamic_result": "dynamic_result", "dynamic_job": "dynamic_job",
    "joint_nlp": "joint_nlp", "sensors": "sensors",
    "DynamicEstimation": "dynamic", "DynamicEstimate": "dynamic_result", "EstimationSettings": "config",
}

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

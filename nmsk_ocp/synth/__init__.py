"""Synthetic data with a known truth: trial specifications, noise models, hidden truths, the
generator and the lab-recording demo.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "config": "config", "generator": "generator", "lab_demo": "lab_demo", "specs": "specs", "truths": "truths",
    "result": "result", "SynthResult": "result",
    "TrialSpec": "generator", "NoiseSpec": "generator", "generate_trial": "generator",
    "static_optimization": "generator", "invert_activation_chain": "generator", "synthesize": "generator",
    "truth_model": "generator", "hidden_effect_truth": "generator", "hidden_truth": "generator",
    "MODERATE_NOISE": "generator", "MODERATE_RANGES": "generator", "NOISE_LEVELS": "generator",
    "PARAMETER_RANGES": "generator", "SYNTH_KEYS": "generator", "SUBJECT_KEYS": "generator",
    "TRIAL_KEYS": "generator", "NOISE_KEYS": "generator", "PAD": "generator", "SMOOTHNESS": "generator",
    "INVERSE_TOL": "generator", "SQUAT_COM_FORWARD": "generator", "subject_from": "generator",
}

__all__ = [n for n, m in PUBLIC.items() if m == "generator"] + ["SynthResult"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

"""Diagnosis: which physical effect or parameter the model is missing, ranked by held-out
error against the noise floor, with detectability and greedy selection of several causes.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "analysis": "analysis", "config": "config", "detect": "detect", "diagnose": "diagnose", "fits": "fits",
    "hypotheses": "hypotheses", "measurement": "measurement", "noise": "noise", "report": "report",
    "run_diagnosis": "diagnose", "load_config": "diagnose", "normalize_config": "diagnose",
    "check_candidates": "diagnose", "Criterion": "diagnose", "Hypothesis": "diagnose",
    "effect_hypothesis": "diagnose", "parameter_hypothesis": "diagnose", "residuals": "diagnose",
    "pooled": "diagnose", "bic": "diagnose", "analyse_residuals": "diagnose", "analyse_unexplained": "diagnose",
    "state_regressors": "diagnose", "regression_table": "diagnose", "evidence_text": "diagnose",
    "rank_together": "diagnose", "held_out_torques": "diagnose", "mapped_function": "diagnose",
    "unexplained_hint": "diagnose", "format_ranking": "diagnose", "write_outputs": "diagnose",
    "CROSSING": "diagnose", "GROUP_SCALE": "diagnose", "GROUP_SHIFT": "diagnose",
    "ANTHROPOMETRY_BAND": "diagnose", "RANK_TOGETHER_SIMILARITY": "diagnose", "UNEXPLAINED_R2": "diagnose",
    "PARAMETER_PREFIX": "diagnose", "DEFAULT_PARAMETERS": "diagnose", "GREEDY_CANDIDATES": "diagnose",
    "CONFIG_KEYS": "diagnose", "CANDIDATE_KEYS": "diagnose", "default_workers": "diagnose",
    "MEASUREMENT_HYPOTHESES": "diagnose", "measurement_hypothesis": "diagnose",
}

__all__ = [n for n, m in PUBLIC.items() if m == "diagnose"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

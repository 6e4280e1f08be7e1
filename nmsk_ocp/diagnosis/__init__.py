"""Diagnosis: which physical effect or parameter the model is missing, ranked by held-out
error against the noise floor, with detectability and greedy selection of several causes.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "analysis": "analysis", "config": "config", "detect": "detect", "ranking": "ranking", "fits": "fits",
    "diagnose": "ranking",
    "hypotheses": "hypotheses", "measurement": "measurement", "noise": "noise", "report": "report",
    "result": "result",
    "run_diagnosis": "ranking", "load_config": "ranking", "normalize_config": "ranking",
    "check_candidates": "ranking", "Criterion": "ranking", "Hypothesis": "ranking",
    "effect_hypothesis": "ranking", "parameter_hypothesis": "ranking", "residuals": "ranking",
    "pooled": "ranking", "bic": "ranking", "analyse_residuals": "ranking", "analyse_unexplained": "ranking",
    "state_regressors": "ranking", "regression_table": "ranking", "evidence_text": "ranking",
    "rank_together": "ranking", "held_out_torques": "ranking", "mapped_function": "ranking",
    "unexplained_hint": "ranking", "format_ranking": "ranking", "write_outputs": "ranking",
    "CROSSING": "ranking", "GROUP_SCALE": "ranking", "GROUP_SHIFT": "ranking",
    "ANTHROPOMETRY_BAND": "ranking", "RANK_TOGETHER_SIMILARITY": "ranking", "UNEXPLAINED_R2": "ranking",
    "PARAMETER_PREFIX": "ranking", "DEFAULT_PARAMETERS": "ranking", "GREEDY_CANDIDATES": "ranking",
    "CONFIG_KEYS": "ranking", "CANDIDATE_KEYS": "ranking", "default_workers": "ranking",
    "MEASUREMENT_HYPOTHESES": "ranking", "measurement_hypothesis": "ranking",
}

__all__ = [n for n, m in PUBLIC.items() if m == "ranking"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())

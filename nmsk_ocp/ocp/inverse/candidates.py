"""The YAML form of an inverse optimal control of bracing (what ``nmsk identify-strategy CONFIG.yaml`` reads).

The checking half (every key, the sections, :class:`IdentifyConfig`, :func:`load_identify_config`)
lives in :mod:`nmsk_ocp.ocp.inverse.config`, which imports no CasADi; its module docstring lists the
sections. Every name stays importable from here. This module adds the building half: the
candidate goals as Goal objects (:func:`candidate_goals`), whose values (an exponent, a reference
posture, a tracked trial) are checked when they are built.

Example
-------
>>> cfg = load_identify_config("configs/identify_strategy_demo.yaml")      # doctest: +SKIP
>>> [type(g).__name__ for g in candidate_goals(cfg)]                        # doctest: +SKIP
['Effort', 'HeadStability', 'PostureTracking']
"""

from __future__ import annotations

from nmsk_ocp.ocp.build import make_goal
from nmsk_ocp.ocp.inverse.config import (
    INITIAL,
    KKT,
    MEASUREMENT,
    OUTPUT,
    REFINEMENT,
    TOP_KEYS,
    TRANSCRIPTION_DEFAULT,
    IdentifyConfig,
    identify_config_from_dict,
    load_identify_config,
)

__all__ = ["TOP_KEYS", "MEASUREMENT", "KKT", "REFINEMENT", "INITIAL", "OUTPUT", "TRANSCRIPTION_DEFAULT",
           "IdentifyConfig", "load_identify_config", "identify_config_from_dict", "candidate_goals"]


def candidate_goals(cfg: IdentifyConfig, weights=None) -> list:
    """Fresh Goal objects of the config's candidate goals (``weights``: their raw weights, default 1);
    a bad value is a DataError naming the file and the goal (``goals[1]``)."""
    where = cfg.source or "identification config"
    weights = [1.0] * len(cfg.goals) if weights is None else [float(w) for w in weights]
    return [make_goal({**g, "weight": w}, cfg.base_dir, f"{where}: goals[{i}]")
            for i, (g, w) in enumerate(zip(cfg.goals, weights))]

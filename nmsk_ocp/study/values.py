"""Reading a case's result figures: the number at a dotted path of a table row, and the units
``study.png`` writes on its axis.

Example
-------
>>> metric_value({"case": "S1", "rmse": {"training1": {"knee": 3.5}}}, "rmse.training1.knee")
3.5
"""

from __future__ import annotations

from collections.abc import Mapping

#: Units of result figures, for the axis of study.png (the last part of the dotted path).
METRIC_UNITS = {"rmse_training_norm": "N m", "norm": "N m", "solve_time_s": "s", "total_time_s": "s",
                "solve_s": "s", "energy_J": "J", "mean_metabolic_power_W": "W", "wall_time_s": "s"}


def metric_value(row: dict, dotted: str) -> float | None:
    """The number at the dotted path ``dotted`` of a table row (a figure shadowed by a variable is
    found as ``result.<name>``), or None when it is missing or not a number.

    Examples
    --------
    >>> metric_value({"case": "a", "baseline": {"norm": 2}}, "baseline.norm")
    2.0
    >>> metric_value({"case": "a", "status": "ok"}, "status") is None
    True
    """
    node = row
    for part in dotted.split("."):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, Mapping) and f"result.{part}" in node and node is row:
            node = node[f"result.{part}"]
        else:
            return None
    return float(node) if isinstance(node, (int, float)) and not isinstance(node, bool) else None

"""What :func:`~nmsk_ocp.ocp.inverse.identify.identify_strategy` found, with the result protocol of
:mod:`nmsk_ocp.base.result` around it: its ``summary`` is ``strategy.json``
(docs/inverse-optimal-control.md section 5).

Tables: ``weights`` (one row per candidate goal: the normalized weight, the inverse KKT's weight,
the weight's interval, whether the trial determines it, the goal's scale and where it came from)
and ``pure`` (one row per pure strategy: its status and forward-check errors: joint angles RMSE
[deg], EMG RMSE [1], head RMSE [mm]). ``success``: the forward solve at the identified weights
converged; ``status`` the weights.

Example
-------
>>> found = Identification.load("results/identify_strategy_demo")      # doctest: +SKIP
>>> found.status                                                       # doctest: +SKIP
'effort 0.412, head_stability 0.305, posture 0.283 (Solve_Succeeded)'
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nmsk_ocp.base.object_result import ObjectResult
from nmsk_ocp.ocp.solver import SUCCESS_STATUSES


def weight_rows(document) -> list:
    """One row per candidate goal: ``goal``, ``weight``, ``kkt_weight``, ``interval_low``,
    ``interval_high``, ``determined``, ``scale``, ``scale_source``."""
    intervals, determined = document.get("weight_intervals", {}), document.get("determined", {})
    return [{"goal": g, "weight": w, "kkt_weight": document.get("kkt_weights", {}).get(g),
             "interval_low": intervals.get(g, [None, None])[0], "interval_high": intervals.get(g, [None, None])[1],
             "determined": determined.get(g), "scale": document.get("scales", {}).get(g),
             "scale_source": document.get("scale_sources", {}).get(g)} for g, w in document["weights"].items()]


def pure_rows(document) -> list:
    """One row per pure strategy: ``goal``, ``status``, ``angles_rmse_deg`` (all joints) [deg],
    ``emg_rmse`` [1], ``head_rmse`` [mm] (None without a head measurement)."""
    return [{"goal": g, "status": e.get("status"), "angles_rmse_deg": e.get("angles_rmse_deg", {}).get("all"),
             "emg_rmse": e.get("emg_rmse"), "head_rmse": e.get("head_rmse")}
            for g, e in document.get("pure", {}).items()]


@dataclass
class Identification(ObjectResult):
    """What :func:`identify_strategy` found (``strategy.json`` is :meth:`to_json`).

    Attributes: ``labels`` (the candidate goals), ``weights`` (label -> normalized weight, the
    final answer: refined when ``refine``), ``kkt_weights``, ``scales`` (label -> the goal's value
    at its pure optimum), ``kkt`` (:class:`~nmsk_ocp.ocp.inverse.kkt.KKTFit`), ``prediction`` (the
    errors of the forward check at ``weights``), ``pure`` (label -> errors of the pure strategy),
    ``results`` (name -> Result: ``reconstruction``, ``identified``, ``pure:<label>``),
    ``refinement`` (or None), ``timing`` [s], ``config``, ``setup`` (the :class:`Setup`: measurement and
    problems, for further forward solves), ``first_answer`` (step 1's weights with the
    goals scaled by their values on the measurement, before the pure optima are known, expressed in
    the pure-optimum normalization).

    The result protocol: see the module docstring. :meth:`save` writes ``strategy.json``;
    :meth:`load` reads one back (a loaded identification has no ``kkt``, ``results`` or
    ``setup``: its summary and tables are the file's).
    """

    labels: list
    weights: dict
    kkt_weights: dict
    scales: dict
    scale_sources: dict
    kkt: object
    prediction: dict
    pure: dict
    results: dict = field(default_factory=dict)
    refinement: dict | None = None
    timing: dict = field(default_factory=dict)
    config: object = None
    first_answer: dict = field(default_factory=dict)
    setup: object = None

    FILENAME = "strategy.json"
    TABLES = {"weights": weight_rows, "pure": pure_rows}
    INFINITY = 1e308

    def to_json(self) -> dict:
        """The ``strategy.json`` content (see docs/inverse-optimal-control.md section 5)."""
        from nmsk_ocp.ocp.inverse.report import strategy_json
        return strategy_json(self)

    def to_document(self) -> dict:
        return self.to_json()

    @property
    def final_status(self) -> str:
        """The status of the forward solve at the identified weights (the refined one's, when refined)."""
        statuses = self.document.get("statuses", {})
        return statuses.get("refined") or statuses.get("identified") or "unknown"

    @property
    def success(self) -> bool:
        return self.final_status in SUCCESS_STATUSES

    @property
    def status(self) -> str:
        weights = ", ".join(f"{g} {w:.3f}" for g, w in self.document["weights"].items())
        return f"{weights} ({self.final_status})"

    def summary_text(self, figures) -> str:
        lines = [f"identified weights ({self.final_status}); KKT relative residual "
                 f"{figures.get('kkt_residual', float('nan')):.3g}"]
        for r in weight_rows(figures):
            lines.append(f"  {r['goal']:20s} {r['weight']:.3f} in [{r['interval_low']:.3f}, {r['interval_high']:.3f}]"
                         f"{'' if r['determined'] else '  (not determined by the trial)'}")
        return "\n".join(lines)

    @classmethod
    def from_document(cls, document, folder):
        return cls(list(document["weights"]), dict(document["weights"]), dict(document.get("kkt_weights", {})),
                   dict(document.get("scales", {})), dict(document.get("scale_sources", {})), None,
                   document.get("prediction", {}), document.get("pure", {}), refinement=document.get("refinement"),
                   timing=dict(document.get("timing_s", {})), first_answer=document.get("first_answer", {}))

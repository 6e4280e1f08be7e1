"""The result of a diagnosis (``nmsk diagnose``): the ``diagnosis.json`` document, read as itself,
with the result protocol of :mod:`nmsk_ocp.base.result` around it.

Its keys are those of ``diagnosis.json`` (``baseline``, ``ranking``, ``verdict``, ``greedy``,
``noise_floor``, ``unexplained``, ...; docs/calibration.md section 8). Tables: ``ranking`` (one row
per candidate hypothesis, best first: held-out norm [N m], improvement [fraction], dBIC,
significant) and ``greedy`` (one row per step of the forward selection, when it ran).

Example
-------
>>> res = DiagnosisResult({"verdict": "none", "baseline": {"norm": 4.0},
...                        "ranking": [{"effect": "joint_damping", "norm": 3.9, "improvement": 0.025,
...                                     "delta_bic": 2.0, "significant": False}]})
>>> res["verdict"], res.success, res.table("ranking")[0]["effect"]
('none', True, 'joint_damping')
"""

from __future__ import annotations

from nmsk_ocp.base.result import DocumentResult

#: The columns of the ``ranking`` table, in order.
RANKING_COLUMNS = ("effect", "norm", "improvement", "delta_bic", "significant", "iterations", "seconds", "error")


def ranking_rows(document) -> list:
    """One row per ranked hypothesis: :data:`RANKING_COLUMNS` (None where a fit failed)."""
    return [{c: e.get(c) for c in RANKING_COLUMNS} for e in document.get("ranking", [])]


def greedy_rows(document) -> list:
    """One row per greedy step: the set of effects, its held-out norm [N m] and what changed."""
    steps = (document.get("greedy") or {}).get("steps", [])
    return [{"effects": " + ".join(s.get("effects", [])), "norm": s.get("norm"), "added": s.get("added"),
             "removed": s.get("removed"), "improvement": s.get("improvement"),
             "significant": s.get("significant"), "delta_bic": s.get("delta_bic")} for s in steps]


class DiagnosisResult(DocumentResult):
    """A diagnosis: which hypothesis explains the held-out error (see the module docstring).

    ``success`` is True when the base model's fit and at least one candidate's fit succeeded;
    ``status`` is ``"verdict: <name>"`` (``"verdict: none"`` when no candidate is significant).
    """

    FILENAME = "diagnosis.json"
    TABLES = {"ranking": ranking_rows, "greedy": greedy_rows}

    @property
    def success(self) -> bool:
        ranked = self.document.get("ranking", [])
        return "verdict" in self.document and (not ranked or any(e.get("norm") is not None for e in ranked))

    @property
    def status(self) -> str:
        return f"verdict: {self.document.get('verdict', 'unknown')}"

    def summary_text(self, figures) -> str:
        from nmsk_ocp.diagnosis.report import format_ranking
        return format_ranking(figures)

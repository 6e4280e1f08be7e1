"""The result of ``nmsk synth``: the ``synth_summary.json`` document, read as itself, with the
result protocol of :mod:`nmsk_ocp.base.result` around it.

Its keys are those of ``synth_summary.json``: ``out`` (the data set's folder) and ``subjects``
(subject -> its ``trials`` files, the ``fiso_scale`` it was generated with per muscle, and its
truth ``effects``). Tables: ``subjects`` (one row per subject: the number of trials, the
effects, the Fiso scale of each muscle) and ``trials`` (one row per trial file: subject, trial
name, path).

Example
-------
>>> res = SynthResult({"out": "d", "subjects": {"S1": {"trials": ["d/S1/S1_squat.csv.gz"],
...                                                     "fiso_scale": {"SOL": 1.1}, "effects": {}}}})
>>> res.status, res.table("trials")[0]["trial"]
('wrote 1 trial for 1 subject', 'S1_squat')
"""

from __future__ import annotations

from nmsk_ocp.base.result import DocumentResult


def subject_rows(document) -> list:
    """One row per subject: ``subject``, ``trials`` (how many), ``effects`` (comma-separated),
    ``fiso_scale_<M>`` per muscle."""
    return [{"subject": name, "trials": len(s.get("trials", [])), "effects": ", ".join(s.get("effects", {})),
             **{f"fiso_scale_{m}": v for m, v in s.get("fiso_scale", {}).items()}}
            for name, s in document.get("subjects", {}).items()]


def trial_rows(document) -> list:
    """One row per trial file: ``subject``, ``trial`` (the file's stem), ``path``."""
    from nmsk_ocp.trials.trial import trial_stem
    return [{"subject": name, "trial": trial_stem(path), "path": path}
            for name, s in document.get("subjects", {}).items() for path in s.get("trials", [])]


class SynthResult(DocumentResult):
    """A synthetic data set written by :func:`~nmsk_ocp.synth.generator.synthesize` (see the
    module docstring); ``status`` says how many trials and subjects it holds."""

    FILENAME = "synth_summary.json"
    TABLES = {"subjects": subject_rows, "trials": trial_rows}

    @property
    def status(self) -> str:
        subjects = self.document.get("subjects", {})
        n = sum(len(s.get("trials", [])) for s in subjects.values())
        return (f"wrote {n} trial{'s' if n != 1 else ''} for {len(subjects)} "
                f"subject{'s' if len(subjects) != 1 else ''}")

    @property
    def success(self) -> bool:
        return bool(self.document.get("subjects"))

    def summary_text(self, figures) -> str:
        lines = [f"{self.status} in {figures.get('out', self.folder or '')}"]
        for row in subject_rows(figures):
            lines.append(f"  {row['subject']}: {row['trials']} trials, effects: {row['effects'] or 'none'}")
        return "\n".join(lines)

"""What :func:`~nmsk_ocp.recording.pipeline.import_recording` made: the trial, the files written
beside it and every check, with the result protocol of :mod:`nmsk_ocp.base.result` around it.

``summary``: the trial (name, path, samples, rate [Hz], span [s]), the files, the deck's source
and largest rigid-fit residual [m], the synchronisation (method, lag [s]), the warnings and the
wall time per stage [s]. Tables: ``channels`` (every analog channel's checks: RMS [V], dead,
clipped, mains, SNR [dB]), ``mvc_peaks`` (per muscle the normalizing peak [V], its file and
time [s]), ``gaps`` (the markers' missing runs: frames, kind, time and duration [s]) and
``stages`` (seconds per stage). :meth:`ImportResult.save` writes ``<trial>.import_result.json``
in a folder; :meth:`ImportResult.load` reads it back (with the trial, when its file is still
there).

Example
-------
>>> res = import_recording(load_import_config("configs/import_demo.yaml"))       # doctest: +SKIP
>>> res.status, res.table("channels")[0]["label"]                                # doctest: +SKIP
('imported S3_lab: 1001 samples at 100 Hz', 'EMG1')
"""

from __future__ import annotations

import dataclasses
import glob
import os
from dataclasses import dataclass, field

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.jsonio import write_json
from nmsk_ocp.base.object_result import ObjectResult, read_document

from .sync import SyncResult

#: The columns of the ``channels`` table, in order.
CHANNEL_COLUMNS = ("label", "rms_v", "dead", "flat_top_samples", "clipped", "mains", "snr_db", "snr_how")


def channel_rows(document) -> list:
    """One row per analog channel: :data:`CHANNEL_COLUMNS`."""
    return [{c: q.get(c) for c in CHANNEL_COLUMNS} for q in document.get("channels", [])]


def mvc_rows(document) -> list:
    """One row per muscle: ``muscle``, ``value_v`` [V], ``file``, ``time_s`` [s] of its normalizing peak."""
    return [{"muscle": m, **{k: p.get(k) for k in ("value_v", "file", "time_s")}}
            for m, p in document.get("mvc_peaks", {}).items()]


def gap_rows(document) -> list:
    """One row per marker gap: ``marker``, ``start``, ``stop`` (frames), ``kind``, ``time``, ``duration`` [s]."""
    return [dict(g) for g in document.get("gaps", [])]


def stage_rows(document) -> list:
    """One row per stage: ``stage`` and its wall time ``seconds`` [s]."""
    return [{"stage": k, "seconds": v} for k, v in document.get("seconds", {}).items()]


def _plain(obj):
    return dataclasses.asdict(obj) if dataclasses.is_dataclass(obj) else dict(obj)


@dataclass
class ImportResult(ObjectResult):
    """What :func:`~nmsk_ocp.recording.pipeline.import_recording` made.

    Attributes
    ----------
    trial : Trial
        The trial as written (and as :func:`nmsk_ocp.trials.trial.load_trial` reads it back).
    trial_path, report_path : str
    subject_path : str or None
        The subject template written beside the trial (None when a subject was given
        or a template already existed).
    figures : list of str
    quality : dict[str, ChannelQuality]
        Every analog channel's checks.
    mvc_peaks : dict[str, dict]
        Muscle -> ``{"value_v", "file", "time_s"}`` of the normalizing peak.
    deck : DeckPose
        On the trial's time base (residual in m for markers).
    gaps : list of Gap
        Of the body and the deck markers.
    sync : SyncResult
    warnings : list of str
    report : str
        The report's Markdown text.
    seconds : dict[str, float]
        Wall time per stage.

    ``success`` is True (an import that fails raises), ``status`` names the trial, its samples
    and rate. A result read back by :meth:`load` holds the checks as plain mappings and no
    deck pose (its ``summary`` and tables are those saved).
    """

    trial: object
    trial_path: str
    report_path: str
    subject_path: str | None
    figures: list
    quality: dict
    mvc_peaks: dict
    deck: object
    gaps: list
    sync: SyncResult
    warnings: list = field(default_factory=list)
    report: str = ""
    seconds: dict = field(default_factory=dict)

    TABLES = {"channels": channel_rows, "mvc_peaks": mvc_rows, "gaps": gap_rows, "stages": stage_rows}
    #: the end of the file's name :meth:`save` writes: ``<trial>.import_result.json``
    SUFFIX = ".import_result.json"

    @property
    def name(self) -> str:
        """The trial's name (its file's stem)."""
        from nmsk_ocp.trials.trial import trial_stem
        return self.trial.name if self.trial is not None else trial_stem(self.trial_path)

    @property
    def success(self) -> bool:
        return True if self.saved_document is None else bool(self.saved_document.get("success", True))

    @property
    def status(self) -> str:
        if self.saved_document is not None:
            return str(self.saved_document.get("status"))
        return f"imported {self.name}: {self.trial.n_samples} samples at {self.trial.rate:.6g} Hz"

    def to_document(self) -> dict:
        t = self.trial
        residual = getattr(self.deck, "residual", None)
        return {"status": self.status, "success": self.success,
                "trial": {"name": self.name, "path": self.trial_path, "n_samples": t.n_samples, "rate_hz": t.rate,
                          "start_s": float(t.time[0]), "end_s": float(t.time[-1])},
                "report_path": self.report_path, "subject_path": self.subject_path, "figures": list(self.figures),
                "deck": {"source": getattr(self.deck, "source", ""),
                         "max_residual_m": None if residual is None else float(np.max(residual))},
                "sync": _plain(self.sync), "warnings": list(self.warnings), "seconds": dict(self.seconds),
                "mvc_peaks": {m: dict(p) for m, p in self.mvc_peaks.items()},
                "channels": [_plain(q) for q in self.quality.values()], "gaps": [_plain(g) for g in self.gaps]}

    def summary_text(self, figures) -> str:
        lines = [f"{figures['status']}, {figures['trial']['start_s']:.3f}-{figures['trial']['end_s']:.3f} s",
                 f"wrote {figures['trial']['path']} and {figures['report_path']}",
                 f"sync: {figures['sync']['method']} (lag {figures['sync']['lag']:.4g} s); "
                 f"deck: {figures['deck']['source'] or 'still'}"]
        bad = [q["label"] for q in figures["channels"] if q.get("dead") or q.get("clipped") or q.get("mains")]
        if bad:
            lines.append(f"channels to look at (dead, clipped or mains): {', '.join(bad)}")
        return "\n".join(lines + [f"warning: {w}" for w in figures["warnings"]])

    def save(self, folder) -> str:
        """Write ``<trial>.import_result.json`` in ``folder``; returns its path."""
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, self.name + self.SUFFIX)
        write_json(path, self.document)
        self.folder = os.fspath(folder)
        return path

    @classmethod
    def from_document(cls, document, folder):
        from nmsk_ocp.trials.trial import load_trial
        path = document["trial"]["path"]
        trial = load_trial(path) if os.path.exists(path) else None
        return cls(trial, path, document["report_path"], document["subject_path"], document["figures"],
                   {q["label"]: q for q in document["channels"]}, document["mvc_peaks"], None, document["gaps"],
                   SyncResult(**document["sync"]), document["warnings"], "", document["seconds"])

    @classmethod
    def load(cls, folder):
        """Read a result :meth:`save` wrote: ``folder`` holds one ``<trial>.import_result.json``
        (or give that file's path)."""
        folder = os.fspath(folder)
        if folder.endswith(cls.SUFFIX):
            files = [folder]
        else:
            files = sorted(glob.glob(os.path.join(glob.escape(folder), "*" + cls.SUFFIX)))
        if len(files) != 1:
            raise DataError(f"{folder}: {'no' if not files else len(files)} *{cls.SUFFIX} files here; "
                            f"give the folder of one saved import, or the file itself")
        where, name = os.path.split(files[0])
        document = read_document(where, name)
        result = cls.from_document(document, where)
        result.saved_document, result.folder = document, where
        return result

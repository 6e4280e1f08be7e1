"""The ``nmsk synth`` config, checked before anything is generated: types, ranges and units of
every value, and the size of the data set against a cap.

The keys are the generator's own: the fields of :class:`~nmsk_ocp.synth.specs.TrialSpec` and
:class:`~nmsk_ocp.synth.specs.NoiseSpec` (so a field the generator gains is known here too), and
:data:`SYNTH_KEYS`, :data:`SUBJECT_KEYS` (the tests assert :mod:`nmsk_ocp.synth` uses the same).
Checking imports none of the generator's CasADi and SciPy.

Example
-------
>>> check_synth_config({"subjects": ["S1"], "trials": [{"name": "squat", "duration": 10.0}]})["samples"]
1001
"""

from __future__ import annotations

import dataclasses
import os

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.config.files import read_yaml, resolve_path
from nmsk_ocp.config.keys import check_keys
from nmsk_ocp.config.schema import ConfigRecord, Field, check_range_pair
from nmsk_ocp.synth.specs import NoiseSpec, TrialSpec

#: Top-level keys of a synth config, and those of one ``subjects`` entry.
SYNTH_KEYS = ("out", "rate", "seed", "noise", "cocontraction_floor", "write_torques", "subjects", "trials")
SUBJECT_KEYS = ("subject", "model", "fiso_scale", "fiso_scale_range", "parameters", "effects", "trials")
TRIAL_KEYS = tuple(TrialSpec.__dataclass_fields__)
NOISE_KEYS = tuple(NoiseSpec.__dataclass_fields__)

#: Data sets above this many samples (subjects x trials x duration x rate) are refused unless allowed.
MAX_SAMPLES = 5_000_000
MAX_RATE_HZ = 10_000.0

_TRIAL_FIELDS = {
    "name": Field(str, ""), "kind": Field(str, "squat", choices=("squat", "sway")),
    "duration": Field(float, 10.0, lo=0.0, lo_open=True, hi=3600.0, unit="s"),
    "period": Field(float, 2.5, lo=0.0, lo_open=True, hi=60.0, unit="s"),
    "depth_deg": Field(float, -65.0, lo=-120.0, hi=0.0, unit="deg"),
    "sway_gain": Field(float, 1.5, lo=0.0, hi=20.0, unit="deg per m/s^2"),
    "deck_start": Field(float, 0.0, lo=0.0, unit="s"),
    "kinematics_cutoff_hz": Field(float, 6.0, lo=0.1, hi=40.0, unit="Hz"),
    "deck": Field(dict, nullable=True), "posture_deg": Field(list, nullable=True),
}


def check_synth_config(cfg: dict, where: str = "synth config", allow_large: bool = False) -> dict:
    """Check a synth config's values; returns ``{"samples": n}``, the data set's size.

    Raises :class:`DataError` naming the dotted key, the value and what is allowed; a data
    set over :data:`MAX_SAMPLES` samples is refused unless ``allow_large`` (``--allow-large``).
    """
    check_keys(cfg, SYNTH_KEYS, where)
    rate = Field(float, 100.0, lo=0.0, lo_open=True, hi=MAX_RATE_HZ, unit="Hz").check(cfg.get("rate", 100.0),
                                                                                     "rate", where)
    Field(int, 0, lo=0, hi=2**32 - 1).check(cfg.get("seed", 0), "seed", where)
    Field(float, 0.02, lo=0.0, hi=0.5, unit="(activation)").check(cfg.get("cocontraction_floor", 0.02),
                                                             "cocontraction_floor", where)
    Field(bool, False).check(cfg.get("write_torques", False), "write_torques", where)
    Field(str, "synth_out").check(cfg.get("out", "synth_out"), "out", where)
    noise = cfg.get("noise") or {}
    check_keys(noise, NOISE_KEYS, f"{where}: noise")
    for k, v in noise.items():
        if k == "emg_offset" and isinstance(v, list):
            # one baseline per channel, in MUSCLES order
            if len(v) != len(MUSCLES):
                raise DataError(f"{where}: noise.emg_offset must be one number or a list of {len(MUSCLES)} "
                                f"({', '.join(MUSCLES)}), got {len(v)} values")
            for i, vi in enumerate(v):
                Field(float, 0.0, lo=0.0, hi=1.0, unit="fraction of MVC").check(vi, f"noise.emg_offset[{i}]", where)
            continue
        Field(float, 0.0, lo=0.0, hi=10.0).check(v, f"noise.{k}", where)

    def trials_of(lst, key):
        lst = Field(list, []).check([] if lst is None else lst, key, where)
        for i, t in enumerate(lst):
            check_keys(t, TRIAL_KEYS, f"{where}: {key}[{i}]")
            if "name" not in t:
                raise DataError(f"{where}: {key}[{i}] needs a 'name'")
            for k, v in t.items():
                if k in _TRIAL_FIELDS:
                    _TRIAL_FIELDS[k].check(v, f"{key}[{i}].{k}", where)
        return lst

    default_trials = trials_of(cfg.get("trials"), "trials")
    subjects = Field(list, [], min_items=1).check(cfg.get("subjects", []), "subjects", where)
    samples = 0
    for i, entry in enumerate(subjects):
        entry = {"subject": entry} if isinstance(entry, str) else entry
        check_keys(entry, SUBJECT_KEYS, f"{where}: subjects[{i}]")
        if "subject" not in entry:
            raise DataError(f"{where}: subjects[{i}] needs 'subject' (a thesis subject S1-S7 or a subject YAML)")
        Field(str, "").check(entry["subject"], f"subjects[{i}].subject", where)
        if "fiso_scale_range" in entry:
            check_range_pair(entry["fiso_scale_range"], f"subjects[{i}].fiso_scale_range", where, lo=0.05, hi=5.0)
        fs = entry.get("fiso_scale")
        if fs is not None and fs != "random" and not isinstance(fs, dict):
            raise DataError(f"{where}: subjects[{i}].fiso_scale must be 'random' or a mapping muscle -> scale, "
                            f"got {fs!r}")
        if isinstance(fs, dict):
            for m, v in fs.items():
                Field(float, 1.0, lo=0.05, hi=5.0).check(v, f"subjects[{i}].fiso_scale.{m}", where)
        eff = entry.get("effects")
        if isinstance(eff, str):
            raise DataError(f"{where}: subjects[{i}].effects must be a list or mapping of effects, got the "
                            f"string {eff!r} (write [{eff}])")
        trials = trials_of(entry["trials"], f"subjects[{i}].trials") if "trials" in entry else default_trials
        samples += sum(int(float(t.get("duration", 10.0)) * rate) + 1 for t in trials)
    if samples > MAX_SAMPLES and not allow_large:
        raise DataError(f"{where}: the data set would hold {samples:,} samples ({samples * 8 * 24 / 1e6:,.0f} MB of "
                        f"columns; the cap is {MAX_SAMPLES:,}); lower rate or durations, or pass --allow-large")
    return {"samples": samples}


@dataclasses.dataclass
class SynthConfig(ConfigRecord):
    """A checked synth config: the YAML keys with the top-level defaults filled, ``out`` and the
    subjects' and models' files absolute; read as a mapping too (``cfg["rate"]``).

    ``folder`` (the config file's folder) and ``samples`` (the data set's size) are not YAML keys.

    Example
    -------
    >>> load_synth_config("configs/synth_demo.yaml").rate            # doctest: +SKIP
    100.0
    """

    subjects: list
    out: str
    rate: float = 100.0
    seed: int = 0
    cocontraction_floor: float = 0.02
    write_torques: bool = False
    noise: dict = dataclasses.field(default_factory=dict)
    trials: list = dataclasses.field(default_factory=list)
    folder: str = dataclasses.field(default=".", metadata={"yaml": False})
    samples: int = dataclasses.field(default=0, metadata={"yaml": False})


def _entry_paths(entry, folder):
    """A ``subjects`` entry with its subject YAML and model YAML absolute (names kept)."""
    from nmsk_ocp.model.subject import THESIS_SUBJECTS
    entry = {"subject": entry} if isinstance(entry, str) else dict(entry)
    subj = entry.get("subject")
    if isinstance(subj, str) and subj not in THESIS_SUBJECTS:
        entry["subject"] = resolve_path(subj, folder)
    model = entry.get("model")
    if isinstance(model, str) and model.endswith(".yaml"):
        entry["model"] = resolve_path(model, folder)
    return entry


def synth_config(cfg: dict, folder: str = ".", where: str = "synth config", allow_large: bool = False) -> SynthConfig:
    """Check a synth config mapping (:func:`check_synth_config`) and return its :class:`SynthConfig`
    (paths relative to ``folder``).

    Example
    -------
    >>> synth_config({"subjects": ["S1"], "trials": [{"name": "squat"}]}, "/data").out
    '/data/synth_out'
    """
    samples = check_synth_config(cfg, where, allow_large)["samples"]
    d = dict(cfg)
    d["out"] = resolve_path(d.get("out", "synth_out"), folder, "out", where)
    d["subjects"] = [_entry_paths(e, folder) for e in d.get("subjects", [])]
    for key in ("rate", "cocontraction_floor"):
        if key in d:
            d[key] = float(d[key])
    d["noise"], d["trials"] = dict(d.get("noise") or {}), list(d.get("trials") or [])
    return SynthConfig(**d, folder=os.path.abspath(folder), samples=samples)


def load_synth_config(path, allow_large: bool = False) -> SynthConfig:
    """Read and check a synth YAML (paths relative to its folder; errors name the file and key).

    Example
    -------
    >>> load_synth_config("configs/synth_demo.yaml").subjects[0]["subject"]   # doctest: +SKIP
    'S1'
    """
    path = os.fspath(path)
    return synth_config(read_yaml(path, "synth config"), os.path.dirname(os.path.abspath(path)), path, allow_large)


def resolved_config(cfg: SynthConfig, **options):
    """``(output folder, YAML mapping)`` of a checked synth config."""
    return cfg.out, cfg.to_yaml()

"""What ``nmsk animate`` can be given, read into motions: a trial, a calibration output folder,
an OCP result folder or a bracing-study folder (see :func:`load_input`).

Reading lives here, apart from :mod:`nmsk_ocp.plots.scenes` (the geometry of a drawn body) and
:mod:`nmsk_ocp.plots.animation` (the drawing), so that drawing never depends on the readers
of results.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, MUSCLES
from nmsk_ocp.ocp.result import model_for_result
from nmsk_ocp.plots.scenes import HEAD_TOLERANCE, motion_from_result, motion_from_trial


@dataclass
class Loaded:
    """What :func:`load_input` found: the kind of input, the model, the motions (one per panel)."""

    kind: str
    model: object
    motions: list
    title: str
    notes: list = field(default_factory=list)


def input_kind(path) -> str:
    """``trial``, ``calibration``, ``result`` or ``study``, from what the path holds."""
    path = os.fspath(path)
    if os.path.isfile(path):
        if path.endswith((".csv", ".csv.gz")):
            return "trial"
        raise DataError(f"{path}: not a trial file (.csv or .csv.gz); give a trial, a calibration output folder, "
                        "an optimal-control result folder or a bracing-study folder")
    if not os.path.isdir(path):
        raise DataError(f"{path}: no such file or folder")
    if os.path.exists(os.path.join(path, "trajectories.csv")):
        return "result"
    if os.path.exists(os.path.join(path, "model_calibrated.yaml")):
        return "calibration"
    if _study_strategies(path):
        return "study"
    raise DataError(f"{path}: neither a result folder (trajectories.csv), a calibration folder "
                    "(model_calibrated.yaml) nor a study folder (comparison.json and one result folder per strategy)")


def _study_strategies(folder) -> list:
    names = []
    cmp_path = os.path.join(folder, "comparison.json")
    if os.path.exists(cmp_path):
        with open(cmp_path) as f:
            names = list(json.load(f))
    else:
        names = sorted(d for d in os.listdir(folder) if os.path.exists(os.path.join(folder, d, "trajectories.csv")))
    return [n for n in names if os.path.exists(os.path.join(folder, n, "trajectories.csv"))]


def subject_beside(trial_path):
    """A subject YAML next to a trial, named by the trial's prefix (``S1.yaml`` for
    ``S1_squat.csv.gz``), as the demo data are laid out; None if there is none."""
    folder = os.path.dirname(os.path.abspath(trial_path))
    stem = os.path.basename(trial_path).split(".")[0]
    for cand in (stem.split("_")[0], os.path.basename(folder)):
        p = os.path.join(folder, f"{cand}.yaml")
        if os.path.exists(p):
            return p
    return None


def _find_trial(name, folders):
    for d in folders:
        for ext in (".csv.gz", ".csv"):
            p = os.path.join(d, name + ext)
            if os.path.exists(p):
                return p
    return None


def _demo_folders():
    root = resources.files("nmsk_ocp") / "data" / "demo"
    return [str(root / d.name) for d in root.iterdir() if d.is_dir()] if root.is_dir() else []


def _check_head(model, result, name):
    tr = result.trajectories
    if "head_x" not in tr:
        return
    m = motion_from_result(result)
    D = np.zeros((len(DECK), m.time.size))
    D[:3] = m.deck
    head = np.asarray(model.evaluate("points", q=m.q, deck=D)["head"]).reshape(2, -1)
    keep = np.concatenate([[True], np.diff(np.asarray(result.time)) > 1e-12])
    err = float(np.max(np.hypot(head[0] - tr["head_x"][keep], head[1] - tr["head_y"][keep])))
    if err > HEAD_TOLERANCE:
        raise DataError(f"{name}: the model's head is {1e3 * err:.0f} mm from the result's own head trajectory: "
                        "not the model the result was solved with; give it with --model/--subject/--height/--mass")


def load_input(path, model=None, trial=None) -> Loaded:
    """Read what ``nmsk animate INPUT`` draws.

    Parameters
    ----------
    path : str
        A trial file, a calibration output folder, an optimal-control result folder or a
        bracing-study folder (``comparison.json`` and one result folder per strategy).
    model : Model, optional
        The body to draw. Default: a trial's subject YAML beside it (``S1.yaml`` for
        ``S1_squat.csv.gz``) else the default 1.75 m, 75 kg body; a calibration's
        ``model_calibrated.yaml``; a result's model rebuilt from the config its
        summary names (checked against the result's own head trajectory).
    trial : str, optional
        For a calibration folder: which trial (a path, or a trial name it fitted or
        validated on; default its first training trial, looked for beside the folder and
        in the packaged demo data).
    """
    from nmsk_ocp.model.assembly import build_model
    from nmsk_ocp.trials.trial import load_trial
    path = os.fspath(path)
    kind = input_kind(path)
    notes = []
    if kind == "trial":
        if model is None:
            sub = subject_beside(path)
            if sub:
                from nmsk_ocp.model.config import model_config
                model = model_config({"subject": sub}, os.getcwd(), "animate").build()
                notes.append(f"body: subject {sub}")
            else:
                model = build_model("consistent")
                notes.append("body: the default 1.75 m, 75 kg subject (no subject YAML beside the trial; "
                             "give --subject)")
        tr = load_trial(path)
        return Loaded(kind, model, [motion_from_trial(model, tr)], tr.name, notes)
    if kind == "calibration":
        if model is None:
            model = build_model(os.path.join(path, "model_calibrated.yaml"))
        summary = {}
        if os.path.exists(os.path.join(path, "summary.json")):
            with open(os.path.join(path, "summary.json")) as f:
                summary = json.load(f)
        names = list(summary.get("training", [])) + list(summary.get("validation", []))
        if trial is not None and os.path.isfile(trial):
            trial_path = trial
        else:
            name = trial or (names[0] if names else None)
            if name is None:
                raise DataError(f"{path}: summary.json names no trial; give the trial file with --trial")
            folders = [path, os.path.dirname(os.path.abspath(path)), os.getcwd()] + _demo_folders()
            trial_path = _find_trial(name, folders)
            if trial_path is None:
                raise DataError(f"{path}: cannot find the trial file of '{name}' (looked beside the folder and in "
                                "the packaged demo data); give it with --trial")
        tr = load_trial(trial_path)
        sto = os.path.join(path, f"{tr.name}_activations.sto")
        A = None
        if os.path.exists(sto):
            from nmsk_ocp.trials.storage import read_storage
            _, labels, data = read_storage(sto)
            if all(m in labels for m in MUSCLES) and data.shape[0] == tr.n_samples:
                A = np.array([data[:, labels.index(m)] for m in MUSCLES])
        notes.append(f"trial: {trial_path}; activations of the calibrated model")
        return Loaded(kind, model, [motion_from_trial(model, tr, A)], f"{tr.name} (calibrated)", notes)
    from nmsk_ocp.ocp.result import Result
    if kind == "result":
        res = Result.load(path)
        if model is None:
            model = model_for_result(path, res.summary) or build_model("consistent")
        _check_head(model, res, path)
        return Loaded(kind, model, [motion_from_result(res)], motion_from_result(res).name, notes)
    names = _study_strategies(path)
    results = [Result.load(os.path.join(path, n)) for n in names]
    if model is None:
        model = model_for_result(path, results[0].summary) or build_model("consistent")
    for n, r in zip(names, results):
        _check_head(model, r, os.path.join(path, n))
    motions = [motion_from_result(r, n) for n, r in zip(names, results)]
    return Loaded(kind, model, motions, os.path.basename(os.path.normpath(path)), notes)


"""``import_opensim``: OpenSim's outputs (IK angles, ID moments, EMG envelopes) to a trial and a report.

Labs that process their recordings with OpenSim have, per trial, the IK ``.mot`` (joint
angles), the inverse-dynamics ``.sto`` (joint moments) and EMG envelopes (a ``.sto``/``.mot``
of one column per channel). An OpenSim map (:mod:`.opensim_map`) says which column is which
joint and muscle, with its sign. The stages:

1. read the three Storage files (:func:`nmsk_ocp.trials.storage.read_storage`: every header
   OpenSim 3 and 4 write) and the map;
2. joint angles from the IK file (degrees or radians as its ``inDegrees`` says), in the
   model's convention (docs/model.md section 0); the time base is the IK's own samples;
3. moments from the ID file, multiplied by ``model legs / map legs`` so that the trial's torques
   are what the model's muscles of all its legs must make (docs/model.md section 0: the seven
   muscles stand for ``legs`` legs); these are the trial's measured torques;
4. EMG envelopes: each muscle the mean of its channels times its ``emg_scale``, sampled at the
   IK's times (low-passed first when the envelopes are sampled faster);
5. checks that no number can fail: peak-normalised envelopes, envelopes that never fall near
   zero, moments of one leg against a two-leg model (:mod:`.input_checks`);
6. the trial (still deck), a subject template when none is given, ``import_report.md``.

Nothing is extrapolated: the trial spans the times where all files have samples (and
``window_s``, when given). An angle up to ``EXTENSION_TRUSTED_DEG`` (10 deg) outside the model's
range is kept, where the muscle paths are extended, with a warning of how much of the trial is
there; further out it is an error naming the file, the column, the row and the time, with what
to do.

Example
-------
>>> res = import_opensim({"opensim_ik": "tests/data/opensim/moco_coordinates.mot",
...                       "opensim_emg": "tests/data/opensim/moco_emg.sto",
...                       "map": "tests/data/opensim/moco_map.yaml", "window_s": [1.0, 1.45],
...                       "out": "/tmp/moco/walk.csv.gz"}, progress=None)     # doctest: +SKIP
>>> res.trial.n_samples                                                    # doctest: +SKIP
46
"""

from __future__ import annotations

import os

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES
from nmsk_ocp.physics.geometry import EXTENSION_TRUSTED_DEG, range_report, range_warnings
from nmsk_ocp.signals.processing import butter_lowpass, resample
from nmsk_ocp.trials.storage import angles_in_degrees, check_angle_unit, read_storage
from nmsk_ocp.trials.trial import trial_stem

from . import input_checks as ic
from .config import normalize_opensim_config
from .deck_pose import still_deck
from .opensim_map import load_opensim_map, mapped_column, opensim_map_from_dict
from .pipeline import ImportResult, subject_template
from .readers import check_uniform_time
from .report import StageClock
from .sync import SyncResult

N_STAGES = 6
#: Envelopes sampled faster than this multiple of the IK rate are low-passed at 0.4 x the IK rate first.
ANTI_ALIAS_RATIO = 2.5


def _table(path, what):
    """A Storage file's header, labels, data and times (strictly increasing), checked."""
    header, labels, data = read_storage(path)
    if not labels or labels[0].lower() != "time":
        raise DataError(f"{path}: the first column is '{labels[0] if labels else ''}', not 'time'; an OpenSim "
                        f"{what} file starts with a time column")
    t = data[:, 0]
    if t.size < 2:
        raise DataError(f"{path}: {t.size} data row(s); the {what} needs two or more")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise DataError(f"{path}: data row {k + 2}: time {t[k + 1]:.6g} s does not increase (row {k + 1}: "
                        f"{t[k]:.6g} s); sort the rows or remove the repeated sample")
    return header, labels, data, t


def _inside_range(angles, T, margin_deg=0.0):
    """The longest span [t0, t1] where every joint is within ``margin_deg`` of its range, or None."""
    ok = np.ones(T.size, bool)
    for i, j in enumerate(JOINTS):
        lo, hi = JOINT_RANGES_DEG[j]
        ok &= (angles[i] >= lo - margin_deg) & (angles[i] <= hi + margin_deg)
    best, start = None, None
    for k, v in enumerate(np.append(ok, False)):
        if v and start is None:
            start = k
        elif not v and start is not None:
            if best is None or k - start > best[1] - best[0]:
                best = (start, k)
            start = None
    return None if best is None or best[1] - best[0] < 2 else (float(T[best[0]]), float(T[best[1] - 1]))


def _check_angle_ranges(angles, T, rows, ik_path, omap):
    """Refuse an angle more than EXTENSION_TRUSTED_DEG past the model's range (a sign or unit error,
    most often); the warnings for the joints that leave the range by less, where the muscle paths
    are extended (physics.geometry)."""
    for i, j in enumerate(JOINTS):
        lo, hi = JOINT_RANGES_DEG[j]
        bad = np.flatnonzero((angles[i] < lo - EXTENSION_TRUSTED_DEG) | (angles[i] > hi + EXTENSION_TRUSTED_DEG))
        if not bad.size:
            continue
        k = int(bad[0])
        col = omap.describe(j)
        hint = []
        if j == "knee" and np.mean(angles[i] > 0) > 0.5:
            hint.append("the knee is positive in flexion here: this OpenSim model's knee_angle_r is positive in "
                        "flexion (Rajagopal-type), so write knee: -knee_angle_r in the map's coordinates (and "
                        "-knee_angle_r_moment in its moments)")
        span = _inside_range(angles, T, EXTENSION_TRUSTED_DEG)
        if span is not None:
            hint.append(f"import the part within it (window_s: [{span[0]:.3f}, {span[1]:.3f}] in "
                        f"the config, --window {span[0]:.3f} {span[1]:.3f} on the command line)")
        hint.append("check the map's signs against docs/model.md section 0 (docs/tutorial_opensim.md)")
        raise DataError(f"{ik_path}: column '{col}' (coordinates.{j} in {omap.source}) gives a {j} angle of "
                        f"{angles[i, k]:.2f} deg at t = {T[k]:.3f} s (data row {rows[k] + 1}), more than "
                        f"{EXTENSION_TRUSTED_DEG:g} deg outside the model's range [{lo:g}, {hi:g}] deg, beyond which "
                        f"the muscle paths are not trusted ({bad.size} of {T.size} samples); " + "; ".join(hint))
    warnings = range_warnings(range_report(angles), str(ik_path))
    span = _inside_range(angles, T)
    if warnings and span is not None:
        warnings[-1] += (f"; to keep to the fitted range, import the part inside it (--window {span[0]:.3f} "
                         f"{span[1]:.3f})")
    return warnings


def _sample(t_src, x, T, fs_target):
    """``x(t_src)`` at the times ``T`` (inside ``t_src`` up to rounding), anti-aliased when faster."""
    Tc = np.clip(T, t_src[0], t_src[-1])
    steps = np.diff(t_src)
    fs = 1.0 / float(np.median(steps))
    if fs > ANTI_ALIAS_RATIO * fs_target and np.ptp(steps) <= 1e-3 * float(np.median(steps)) and x.size > 12:
        x = butter_lowpass(x, fs, 0.4 * fs_target)
    return resample(t_src, x, Tc)


def _model_for(cfg):
    """The subject's model (for the gravity check of moments) and its legs; without a subject or
    moments (None, the legs of the subject's or the default parameter set)."""
    if cfg.get("subject") and cfg.get("opensim_id"):
        from nmsk_ocp.model.assembly import build_model
        from nmsk_ocp.model.subject import load_subject
        s = load_subject(cfg["subject"])
        model = build_model(s.model or "consistent", s)
        return model, int(round(float(model.p0[model.index["legs"]])))
    from nmsk_ocp.model.parameters import load_parameters
    model = "consistent"
    if cfg.get("subject"):
        from nmsk_ocp.model.subject import load_subject
        model = load_subject(cfg["subject"]).model or model
    return None, int(round(float(load_parameters(model).values["legs"])))


def import_opensim(config: dict, progress=print) -> ImportResult:
    """Import OpenSim's IK, ID and EMG-envelope files as a trial, as the config says.

    Parameters
    ----------
    config : dict
        ``opensim_ik``, ``opensim_emg``, ``map`` and ``out`` (required), ``opensim_id``,
        ``subject``, ``name``, ``window_s`` (:func:`~nmsk_ocp.recording.config.normalize_opensim_config`);
        paths relative to the working folder unless already resolved.
    progress : callable or None
        Receives one line per stage and each warning (default ``print``).

    Returns
    -------
    ImportResult
        ``warnings`` holds what is wrong with the input (also in the report);
        ``quality`` and ``mvc_peaks`` are empty (the envelopes were made elsewhere).

    Raises
    ------
    DataError
        A file that cannot be read, a column the map names that is not there (the nearest one
        named), an angle more than 10 deg outside the model's range (file, column, row, time), files that do not
        overlap in time.

    Example
    -------
    >>> res = import_opensim({"opensim_ik": "ik.mot", "opensim_id": "id.sto", "opensim_emg": "emg.sto",
    ...                       "map": "map.yaml", "subject": "S1.yaml", "out": "S1_walk.csv.gz"})  # doctest: +SKIP
    >>> res.trial.torque.shape                                                              # doctest: +SKIP
    (3, 73)
    """
    cfg = normalize_opensim_config(config, os.getcwd(), "import config")
    say = progress or (lambda s: None)
    warnings, notes = [], []
    stage = StageClock(N_STAGES, say)
    seconds = stage.seconds

    out = os.path.abspath(cfg["out"])
    stem = cfg.get("name") or trial_stem(out)
    folder = os.path.dirname(out)
    os.makedirs(folder, exist_ok=True)
    omap = opensim_map_from_dict(cfg["map"], "map") if isinstance(cfg["map"], dict) else load_opensim_map(cfg["map"])
    ik_path, id_path, emg_path = cfg["opensim_ik"], cfg["opensim_id"], cfg["opensim_emg"]
    if id_path and not omap.moments:
        raise DataError(f"{omap.source}: opensim_id {id_path} is given but the map has no 'moments'; map ankle, "
                        "knee and hip to the moment columns (e.g. knee: knee_angle_r_moment) and say legs: 1 or 2")

    # 1. the files ---------------------------------------------------------------------------
    h_ik, lab_ik, d_ik, t_ik = _table(ik_path, "IK")
    h_e, lab_e, d_e, t_e = _table(emg_path, "EMG envelope")
    tables = [(ik_path, h_ik), (emg_path, h_e)]
    if id_path:
        h_id, lab_id, d_id, t_id = _table(id_path, "inverse dynamics")
        tables.append((id_path, h_id))
    for _, h in tables:
        notes += h["notes"]
    stage(1, "read", f"read {os.path.basename(ik_path)} ({t_ik.size} rows), {os.path.basename(emg_path)} "
          f"({t_e.size} rows)" + (f", {os.path.basename(id_path)} ({t_id.size} rows)" if id_path else ""))

    # 2. joint angles ------------------------------------------------------------------------
    in_degrees, unit_note = angles_in_degrees(h_ik, ik_path)
    if in_degrees is None:
        raise DataError(f"{ik_path}: the header has no inDegrees line, so the angles' unit is unknown; add "
                        "inDegrees=yes (degrees) or inDegrees=no (radians) before endheader")
    if unit_note:
        notes.append(unit_note)
    rate = check_uniform_time(t_ik, ik_path)
    t_u = t_ik[0] + np.arange(t_ik.size) / rate
    angles = np.array([mapped_column(lab_ik, d_ik, [omap.coordinates[j]], ik_path,
                                     f"coordinates.{j} in {omap.source}") for j in JOINTS])
    for j, row in zip(JOINTS, angles):
        check_angle_unit(row, in_degrees, ik_path, omap.describe(j))
    if not in_degrees:
        angles = np.degrees(angles)
    unit = "degrees" if in_degrees else "radians (converted to degrees)"
    stage(2, "kinematics", f"joint angles at {rate:g} Hz, {unit}: " + ", ".join(
        f"{j} = {omap.describe(j)}" for j in JOINTS))

    # 3. time base ---------------------------------------------------------------------------
    tol = 1e-3 / rate
    spans = {"IK": (t_u[0], t_u[-1]), "EMG": (t_e[0], t_e[-1])}
    if id_path:
        spans["ID"] = (t_id[0], t_id[-1])
    if cfg["window_s"] is not None:
        spans["window_s"] = tuple(cfg["window_s"])
    lo = max(s[0] for s in spans.values())
    hi = min(s[1] for s in spans.values())
    keep = (t_u >= lo - tol) & (t_u <= hi + tol)
    if keep.sum() < 2:
        raise DataError("the OpenSim files do not overlap in time: " + "; ".join(
            f"{k} {a:.3f}-{b:.3f} s" for k, (a, b) in spans.items()) + "; they must share one clock")
    rows = np.flatnonzero(keep)
    T = t_u[keep]
    angles = angles[:, keep]
    limits = [k for k, s in spans.items() if abs(s[0] - lo) <= tol] + \
             [k for k, s in spans.items() if abs(s[1] - hi) <= tol]
    warnings += _check_angle_ranges(angles, T, rows, ik_path, omap)
    stage(3, "time base", f"time base: {T.size} IK samples, {T[0]:.3f}-{T[-1]:.3f} s (limited by "
          f"{', '.join(dict.fromkeys(limits))})")

    # 4. moments and EMG ---------------------------------------------------------------------
    model, legs_model = _model_for(cfg)
    torque = None
    if id_path:
        mom = np.array([mapped_column(lab_id, d_id, omap.moments[j], id_path, f"moments.{j} in {omap.source}")
                        for j in JOINTS])
        torque = np.array([_sample(t_id, mom[i], T, rate) for i in range(3)]) * (legs_model / omap.legs)
    channels = {}
    for m in MUSCLES:
        for lab in omap.emg[m]:
            channels[lab] = mapped_column(lab_e, d_e, [(lab, 1.0)], emg_path, f"emg.{m} in {omap.source}")
    warnings += ic.peak_normalised_channels(channels, emg_path)
    warnings += ic.raised_floor_channels(channels, emg_path, t_e)
    mvc = _mvc_peaks(cfg.get("opensim_emg_mvc") or [], channels, omap)
    for lab, p in mvc.items():
        channels[lab] = channels[lab] / p["value"]
    E = np.array([omap.emg_scale[m] * _sample(t_e, np.mean([channels[lab] for lab in omap.emg[m]], axis=0), T, rate)
                  for m in MUSCLES])
    negative = int((E < 0).sum())
    if negative:
        notes.append(f"{emg_path}: {negative} envelope samples below zero (at most {E.min():.3g}) set to 0: an "
                     "excitation cannot be negative")
        E = np.maximum(E, 0.0)
    over = np.flatnonzero(E.max(axis=1) > 1.5)
    for i in over:
        m = MUSCLES[i]
        warnings.append(f"{emg_path}: the {m} envelope ({' + '.join(omap.emg[m])} x {omap.emg_scale[m]:g}) reaches "
                        f"{E[i].max():.2f} x the MVC peak: emg_scale.{m} does not turn the file's values into "
                        "fractions of the MVC (1 = MVC); check it")
    legs = {}
    if torque is not None and model is not None:
        legs = ic.moment_legs_check(model, angles, torque, omap.legs, legs_model, id_path)
        if legs["warning"]:
            warnings.append(legs["warning"])
        elif legs.get("note"):
            notes.append(legs["note"])
    stage(4, "signals", (f"moments x {legs_model}/{omap.legs} (model legs / map legs); " if id_path else "no moments; ")
          + f"{len(MUSCLES)} envelopes from {len(channels)} channels")
    for w in warnings:
        say("warning: " + w)

    # 5. the trial ---------------------------------------------------------------------------
    from nmsk_ocp.trials.trial import Trial, save_trial
    try:
        trial = Trial.from_arrays(T, np.zeros((3, T.size)), angles, E, torque=torque, name=stem, source=out)
    except DataError as e:
        raise DataError(f"the imported trial is not valid: {e}") from None
    save_trial(trial, out)
    subject_path, subject_lines = subject_template(cfg, folder, stem)
    stage(5, "trial", f"wrote {out}")

    # 6. the report --------------------------------------------------------------------------
    report_path = os.path.join(folder, "import_report.md")
    report = _report(cfg, omap, h_ik, rate, T, angles, torque, E, legs_model, legs, mvc, spans, notes,
                     warnings, subject_lines, out)
    with open(report_path, "w", encoding="utf-8") as f:
        f.write(report)
    stage(6, "write", f"wrote {os.path.basename(report_path)}"
          + (f", subject template {os.path.basename(subject_path)}" if subject_path else ""))
    return ImportResult(trial, out, report_path, subject_path, [], {}, {}, still_deck(T), [],
                        SyncResult("none", 0.0, "one clock (the OpenSim files share it)"), warnings, report, seconds)


def _mvc_peaks(paths, channels, omap) -> dict:
    """Per channel its peak over the MVC envelope files, and where: ``{label: {value, file, time_s}}``."""
    peaks = {}
    for path in paths:
        _, labels, data, t = _table(path, "MVC envelope")
        for lab in channels:
            m = next(mm for mm in MUSCLES if lab in omap.emg[mm])
            x = mapped_column(labels, data, [(lab, 1.0)], path, f"emg.{m} in {omap.source} (MVC file)")
            k = int(np.nanargmax(x))
            if lab not in peaks or x[k] > peaks[lab]["value"]:
                peaks[lab] = {"value": float(x[k]), "file": path, "time_s": float(t[k])}
    for lab, p in peaks.items():
        if not p["value"] > 0:
            raise DataError(f"{p['file']}: channel '{lab}' never rises above zero in the MVC files: it cannot "
                            "normalise the envelope")
    return peaks


def _report(cfg, omap, h_ik, rate, T, angles, torque, E, legs_model, legs, mvc, spans, notes, warnings,
            subject_lines, out):
    """The import report (Markdown)."""
    L = [f"# Import report: {os.path.basename(out)}", "",
         f"OpenSim outputs imported with the map {omap.source}.", "",
         "## Files", "", "| role | file | rows |", "|---|---|---|"]
    for role, key in (("IK angles", "opensim_ik"), ("ID moments", "opensim_id"), ("EMG envelopes", "opensim_emg")):
        if cfg.get(key):
            a, b = spans["IK" if key == "opensim_ik" else "ID" if key == "opensim_id" else "EMG"]
            L.append(f"| {role} | {cfg[key]} | {a:.3f}-{b:.3f} s |")
    L += ["", f"Trial: {T.size} samples at {rate:g} Hz, {T[0]:.3f}-{T[-1]:.3f} s (the IK's own samples where every "
          "file has data" + (f", inside window_s {spans['window_s'][0]:g}-{spans['window_s'][1]:g} s" if
                             "window_s" in spans else "") + "); the deck is still (zeros).", "",
          "## Map and signs", "",
          "The model's joints (docs/model.md section 0): ankle + dorsiflexion, knee 0 at full extension and "
          "negative in flexion, hip + flexion; a positive torque turns the joint toward its positive angle.", "",
          "| joint | IK column | range in the trial [deg] | moment columns | torque range [N m] |",
          "|---|---|---|---|---|"]
    for i, j in enumerate(JOINTS):
        mom = omap.describe(j, "moments") if omap.moments else "-"
        tr = f"{torque[i].min():.1f} .. {torque[i].max():.1f}" if torque is not None else "-"
        L.append(f"| {j} | {omap.describe(j)} | {angles[i].min():.1f} .. {angles[i].max():.1f} | {mom} | {tr} |")
    L += ["", f"Angles in the IK file: {'radians' if h_ik['inDegrees'] is False else 'degrees'} "
          f"({'inDegrees' if h_ik['inDegrees'] is not None else 'SIMM motion file'})."]
    if torque is not None:
        L.append(f"Moments: the map says the columns stand for {omap.legs} leg(s); the model stands for "
                 f"{legs_model}, so they are multiplied by {legs_model / omap.legs:g}. They are the trial's "
                 "measured torques (a calibration fits them instead of its own inverse dynamics).")
        if legs:
            L.append(f"Body-weight check: measured = {legs['ratio']:.2f} x the model's gravity moments at the "
                     f"recorded posture (R^2 {legs['r2']:.2f}): {legs['verdict']}.")
        else:
            L.append("Body-weight check: not made (no subject: the model's gravity moments need its height and mass).")
    if mvc:
        L += ["", "EMG normalised by the MVC envelope files: each channel divided by its peak there "
              "(" + ", ".join(f"{lab} {p['value']:.4g} in {os.path.basename(p['file'])} at {p['time_s']:.2f} s"
                              for lab, p in mvc.items()) + "), then multiplied by emg_scale."]
    L += ["", "| muscle | channels (mean) | scale | peak | mean |", "|---|---|---|---|---|"]
    for k, m in enumerate(MUSCLES):
        L.append(f"| {m} | {', '.join(omap.emg[m])} | {omap.emg_scale[m]:g} | {E[k].max():.3f} | {E[k].mean():.3f} |")
    L += ["", "## Warnings", ""] + ([f"- {w}" for w in warnings] or ["none"])
    L += ["", "## Notes", ""] + ([f"- {n}" for n in notes] or ["none"])
    L += ["", "## Subject", ""] + [f"- {s}" for s in subject_lines]
    subject = cfg.get("subject") or os.path.join(os.path.dirname(out), f"{trial_stem(out)}_subject.yaml")
    L += ["", "## Next", "",
          f"    nmsk calibrate --trial {out} --subject {subject} --cutoff auto --out results/calibrate", ""]
    return "\n".join(L)

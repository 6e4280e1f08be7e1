"""``import_recording``: a lab recording to a trial CSV, a subject template and a report.

The stages, each a module of this package (a user can call or replace any):

1. read the recording (:mod:`.readers`) and check the channel map (:mod:`.channel_map`);
2. kinematics: markers gap-filled and turned to model axes (:mod:`.markers`),
   or joint angles from a .mot/.sto/.bvh file;
3. the deck's pose (:mod:`.deck_pose`): its markers, a motion-base log or an
   IMU (:mod:`.deck_logs`), or none (a still deck: zeros, said in the report);
4. EMG quality checks on every analog channel, envelopes of the mapped ones,
   normalization by the MVC recordings (:mod:`.emg`);
5. joint angles (docs/model.md section 0), then synchronisation (:mod:`.sync`);
6. the time base: the kinematics' own samples over the span where EMG,
   kinematics and deck all exist; the envelopes are decimated onto it with
   an anti-aliasing filter, the deck pose interpolated. Nothing is
   extrapolated, and what limits the span is reported;
7. the trial (:func:`nmsk_ocp.trials.trial.save_trial`), a subject YAML to fill in
   when none is given, figures and ``import_report.md`` beside the trial
   (:mod:`.report`).

Example
-------
>>> from nmsk_ocp.recording import import_recording, load_import_config
>>> res = import_recording(load_import_config("configs/import_demo.yaml"))   # doctest: +SKIP
>>> res.trial.n_samples, res.report_path                                    # doctest: +SKIP
(1001, '.../results/import_demo/import_report.md')
"""

from __future__ import annotations

import os

import numpy as np
from scipy.signal import resample_poly

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES
from nmsk_ocp.physics.geometry import EXTENSION_TRUSTED_DEG, range_report, range_warnings
from nmsk_ocp.signals.processing import resample
from nmsk_ocp.trials.trial import trial_stem

from . import deck_pose as dp
from . import emg as em
from . import markers as mk
from .channel_map import channel_map_from_dict, check_emg_labels, load_channel_map, require_label
from .config import normalize_import_config
from .deck_logs import read_deck_log, read_imu_csv
from .import_result import ImportResult
from .readers import read_c3d, read_csv_analogs, read_csv_markers, read_joint_angles, read_trc
from .report import StageClock, draw_figures, write_report
from .sync import SyncResult, stomp_lag, sync_from_trigger

N_STAGES = 7
#: Table 2.3 length fractions of body height (docs/model.md section 6), for the marker checks.
_LENGTH_FRACTION = {"shank": 0.246, "thigh": 0.245}


def read_recording(path, csv_units=None):
    """A .c3d, a .trc or a CSV (analog channels, or ``<marker>_x/_y/_z`` markers) as a Recording.

    Examples
    --------
    >>> rec = read_recording("S3_lab.c3d")                      # doctest: +SKIP
    """
    units = {"markers": "mm", "analogs": "V", **(csv_units or {})}
    low = str(path).lower()
    if low.endswith(".c3d"):
        return read_c3d(path)
    if low.endswith(".trc"):
        return read_trc(path)
    if low.endswith(".csv"):
        with open(path, encoding="utf-8-sig") as f:
            header = [c.strip() for c in f.readline().split(",")]
        cols = [c for c in header if c != "time"]
        if cols and all(c.rpartition("_")[2].lower() in ("x", "y", "z") for c in cols):
            return read_csv_markers(path, units["markers"])
        return read_csv_analogs(path, units["analogs"])
    raise DataError(f"{path}: a recording is a .c3d, .trc or .csv file")


def import_recording(config: dict, progress=print) -> ImportResult:
    """Import a lab recording as the config says (:mod:`nmsk_ocp.recording.config`).

    Parameters
    ----------
    config : dict
        An import config; paths relative to the working folder unless it came
        from :func:`~nmsk_ocp.recording.config.load_import_config`. A config with
        ``opensim_ik`` (OpenSim's IK, ID and EMG-envelope files) is for
        :func:`~nmsk_ocp.recording.opensim_import.import_opensim`.
    progress : callable or None
        Receives one line per stage (default ``print``).

    Returns
    -------
    ImportResult

    Raises
    ------
    DataError
        Any input problem, naming the file, the channel or marker, the frame
        and the time (see docs/recording.md).

    Examples
    --------
    >>> res = import_recording({"c3d": "S3_lab.c3d", "mvc": ["S3_mvc.c3d"], "map": "S3_map.yaml",
    ...                         "out": "out/S3_lab.csv.gz"})               # doctest: +SKIP
    """
    if any(config.get(k) for k in ("opensim_ik", "opensim_id", "opensim_emg")):
        raise DataError("import config: opensim_ik/opensim_id/opensim_emg are OpenSim's outputs, imported by "
                        "nmsk_ocp.recording.import_opensim (nmsk import picks it); import_recording reads lab "
                        "recordings (c3d)")
    cfg = normalize_import_config(config, os.getcwd(), "import config")
    say = progress or (lambda s: None)
    warnings, notes = [], []
    stage = StageClock(N_STAGES, say)
    seconds = stage.seconds

    ecfg, mcfg, dcfg, scfg = cfg["emg"], cfg["markers"], cfg["deck"], cfg["sync"]
    out = os.path.abspath(cfg["out"])
    stem = cfg.get("name") or trial_stem(out)
    folder = os.path.dirname(out)
    os.makedirs(folder, exist_ok=True)

    # 1. the recording and the channel map ------------------------------------------------
    rec = read_recording(cfg["c3d"], cfg["csv_units"])
    notes += rec.notes
    if not rec.analogs:
        raise DataError(f"{rec.path}: no analog channels; the EMG must be in this recording")
    cmap = channel_map_from_dict(cfg["map"], "map") if isinstance(cfg["map"], dict) else load_channel_map(cfg["map"])
    check_emg_labels(cmap, rec.analogs, rec.path)
    fs = rec.analog_rate
    stage(1, "read", f"read {os.path.basename(rec.path)}: {len(rec.points)} markers"
          + (f" at {rec.point_rate:g} Hz" if rec.points else "")
          + f", {len(rec.analogs)} analog channels at {fs:g} Hz, {rec.n_analog_samples / fs:.1f} s")

    # 2. kinematics -------------------------------------------------------------------------
    markerset = mk.load_markerset(cfg["markerset"])
    kin_path = cfg["kinematics"] or cfg["c3d"]
    from_markers = kin_path.lower().endswith((".c3d", ".trc", ".csv"))
    rec_k = md = ja = None
    deck_file = dcfg["file"]
    deck_source = dcfg["source"]
    if deck_source == "auto" and deck_file is not None:
        deck_source = _deck_file_kind(deck_file)
    if from_markers:
        rec_k = rec if kin_path == cfg["c3d"] else read_recording(kin_path, cfg["csv_units"])
        if not rec_k.points:
            raise DataError(f"{rec_k.path}: no markers; give the joint angles (kinematics: a .mot, .sto or .bvh "
                            "file) or a marker recording")
        if rec_k is not rec:
            notes += rec_k.notes
        deck_labels = []
        if deck_source in ("auto", "markers") and deck_file is None:
            deck_labels = list(cmap.deck_markers) if cmap.deck_markers is not None else \
                markerset.deck_labels(rec_k.points)
        md = mk.prepare_markers(rec_k, markerset, cmap.point_label, deck_labels, mcfg["max_gap_s"], mcfg["axes"])
        rate = rec_k.point_rate
        i0, i1 = md.span
        t_kin = rec_k.point_time[i0:i1]
        kin_text = (f"markers of {os.path.basename(rec_k.path)}: {len(md.points)} body + {len(md.deck)} deck "
                    f"markers, {sum(g.kind == 'interior' for g in md.gaps)} gaps filled")
    else:
        ja = read_joint_angles(kin_path)
        notes += list(ja.notes)
        rate = ja.rate
        t_kin = ja.time
        kin_text = f"joint angles of {os.path.basename(kin_path)} at {rate:g} Hz"
    # the rates must divide before any heavy work
    ratio = fs / rate
    if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
        first = next(iter(cmap.emg.values()))
        raise DataError(f"{rec.path}: channel '{first}' is sampled at {fs:g} Hz, which is not a whole multiple "
                        f"of the kinematics rate {rate:g} Hz ({kin_path}); resample one of the two recordings "
                        "so that the rates divide")
    q = int(round(ratio))
    eps = 1e-6 / rate
    spans = {"kinematics": (t_kin[0], t_kin[-1])}
    stage(2, "kinematics", kin_text)

    # 3. the deck -----------------------------------------------------------------------------
    pose, md_deck = _deck_stage(cfg, rec, md, deck_source, deck_file, cmap, markerset, t_kin, notes)
    if pose.time.size > 1:
        spans["deck"] = (pose.time[0], pose.time[-1])
        inside = (t_kin >= pose.time[0] - eps) & (t_kin <= pose.time[-1] + eps)
    else:
        inside = np.ones(t_kin.size, bool)
    stage(3, "deck", f"deck: {pose.source}")

    # 4. EMG ------------------------------------------------------------------------------------
    mapped = {lab: m for m, lab in cmap.emg.items()}
    for lab, m in mapped.items():
        if rec.analog_units.get(lab, "V") != "V":
            raise DataError(f"{rec.path}: channel '{lab}' (mapped to {m}) is in '{rec.analog_units[lab]}', not a "
                            "voltage; map the EMG channels")
    quality = {}
    for lab, x in rec.analogs.items():
        if lab in mapped:
            em.check_finite(x, lab, rec.path, rec.start_time, fs)
        elif rec.analog_units.get(lab, "V") != "V":
            continue                                  # a force or angle channel: no EMG checks
        elif not np.all(np.isfinite(x)):
            quality[lab] = em.ChannelQuality(lab, float("nan"), False, mains_ratio={},
                                             snr_how="has NaN samples; not checked")
            continue
        quality[lab] = em.channel_quality(x, fs, lab, ecfg)
    dead_mapped = [(mapped[lab], lab) for lab, qq in quality.items() if lab in mapped and qq.dead]
    if dead_mapped:
        m, lab = dead_mapped[0]
        raise DataError(f"{rec.path}: channel '{lab}' (mapped to {m} in {cmap.source}) is dead: RMS "
                        f"{quality[lab].rms_v:.3g} V (below emg.dead_rms_v = {ecfg['dead_rms_v']:g} V) or a constant; "
                        "the electrode was disconnected or the map names the wrong channel"
                        + (f" (also dead: {', '.join(f'{b} -> {a}' for a, b in dead_mapped[1:])})"
                           if len(dead_mapped) > 1 else ""))
    env_fs = {}
    for m in MUSCLES:
        lab = cmap.emg[m]
        env_fs[m] = em.envelope(rec.analogs[lab], fs, ecfg)
        quality[lab].snr_db, quality[lab].snr_how = em.snr_db(env_fs[m], fs, rec.start_time,
                                                              ecfg["rest_window_s"], ecfg["snr_window_s"])
    peaks = _normalizers(cfg, cmap, env_fs, fs, rec, warnings, say)
    n_dead = sum(qq.dead for qq in quality.values())
    stage(4, "emg", f"EMG: {len(MUSCLES)} envelopes, normalized by "
          + ("the MVC recordings" if ecfg["normalize"] == "mvc" else "their own peaks")
          + f"; {n_dead} dead channel(s) of {len(rec.analogs)}")

    # 5. joint angles and synchronisation ---------------------------------------------------
    t_kin = t_kin[inside]
    if md is not None:
        sel = np.arange(i0, i1)[inside]
        seg = {k: v[sel] for k, v in mk.segment_angles(md.points, markerset).items()}
        pitch_k = dp.pose_at(pose, t_kin, rate).pitch if pose.time.size > 1 else np.zeros(t_kin.size)
        angles = mk.joint_angles(seg, pitch_k)
    else:
        angles = ja.angles_deg[:, inside]
    decim = {m: (resample_poly(env_fs[m] / peaks[m]["value_v"], 1, q, padtype="line") if q > 1
                 else env_fs[m] / peaks[m]["value_v"]) for m in MUSCLES}
    t_dec = rec.start_time + np.arange(decim[MUSCLES[0]].size) / rate
    sync = _sync(scfg, rec, rec_k, t_kin, angles, t_dec, decim, notes)
    spans["EMG"] = (t_dec[0] + sync.lag, t_dec[-1] + sync.lag)
    stage(5, "sync", f"joint angles; synchronisation: {sync.detail}")

    # 6. the time base -------------------------------------------------------------------------
    lo = max(s[0] for s in spans.values())
    hi = min(s[1] for s in spans.values())
    keep = (t_kin >= lo - eps) & (t_kin <= hi + eps)
    if keep.sum() < 2:
        raise DataError("the recordings do not overlap: " + "; ".join(
            f"{k} {a:.3f}-{b:.3f} s" for k, (a, b) in spans.items()) + " (kinematics clock)")
    T = t_kin[keep]
    angles = angles[:, keep]
    deck_T = dp.pose_at(pose, T, rate) if pose.time.size > 1 else dp.still_deck(T)
    if pose.time.size <= 1:
        deck_T.source = pose.source
    E = np.array([resample(t_dec + sync.lag, decim[m], T) for m in MUSCLES])
    limits = {"start": [k for k, s in spans.items() if abs(s[0] - lo) <= eps],
              "end": [k for k, s in spans.items() if abs(s[1] - hi) <= eps]}
    negative = int((E < 0).sum())
    E = np.maximum(E, 0.0)
    warnings += _check_ranges(E, angles, T, peaks, cmap, rec.path, kin_path, markerset if md is not None else None)
    stage(6, "time base", f"time base: {T.size} samples at {rate:g} Hz, {T[0]:.3f}-{T[-1]:.3f} s "
          f"(start set by {', '.join(limits['start'])}, end by {', '.join(limits['end'])})")

    # 7. the trial, subject, figures, report ------------------------------------------------
    from nmsk_ocp.trials.trial import Trial, save_trial
    try:
        trial = Trial.from_arrays(T, deck_T.as_rows(), angles, E, name=stem, source=out)
    except DataError as e:
        raise DataError(f"the imported trial is not valid: {e}") from None
    save_trial(trial, out)
    subject_path, subject_lines = subject_template(cfg, folder, stem, md, markerset)
    figures = []
    if cfg["figures"]:
        figures = draw_figures(folder, stem, rec, cmap, env_fs, peaks, T, E, sync, md, md_deck, angles, deck_T)
    report_path = os.path.join(folder, "import_report.md")
    report = write_report(report_path, cfg, rec, rec_k, ja, cmap, markerset, md, md_deck, quality, mapped, peaks, pose,
                          deck_T, sync, spans, limits, T, angles, E, negative, notes, warnings, subject_path,
                          subject_lines, figures, out, kin_path, q)
    stage(7, "write", f"wrote {out}, {os.path.basename(report_path)}"
          + (f", {len(figures)} figures" if figures else "")
          + (f", subject template {os.path.basename(subject_path)}" if subject_path else ""))
    gaps = (md.gaps if md is not None else []) + (md_deck.gaps if md_deck is not None and md_deck is not md else [])
    return ImportResult(trial, out, report_path, subject_path, figures, quality, peaks, deck_T, gaps, sync, warnings,
                        report, seconds)


# ---------------------------------------------------------------------------- stage helpers


def _deck_file_kind(path):
    """What a deck file holds: 'markers' (.c3d, .trc, a marker CSV), 'log' or 'imu' (CSV by its header)."""
    low = str(path).lower()
    if low.endswith((".c3d", ".trc")):
        return "markers"
    if not low.endswith(".csv"):
        raise DataError(f"{path}: a deck file is a .c3d or .trc with the deck markers, or a CSV (log or IMU)")
    with open(path, encoding="utf-8-sig") as f:
        header = [c.strip() for c in f.readline().split(",")]
    cols = [c for c in header if c != "time"]
    if cols and all(c.rpartition("_")[2].lower() in ("x", "y", "z") for c in cols):
        return "markers"
    if "pitch" in header:
        return "log"
    if "acc_x" in header:
        return "imu"
    raise DataError(f"{path}: a deck CSV is a motion-base log (time, x, y, pitch) or an IMU file (time, acc_x, "
                    f"acc_y, gyro); its header is {', '.join(header)}")


def _deck_stage(cfg, rec, md, source, deck_file, cmap, markerset, t_kin, notes):
    """The deck's pose on its own time base, and the marker data it came from (or None)."""
    dcfg = cfg["deck"]
    mcfg = cfg["markers"]
    ref_pitch = np.radians(float(dcfg["reference_pitch_deg"]))
    if source in ("auto", "markers"):
        md_d = None
        if deck_file is not None:
            rec_d = read_recording(deck_file, cfg["csv_units"])
            labels = list(cmap.deck_markers) if cmap.deck_markers is not None else markerset.deck_labels(rec_d.points)
            md_d = mk.prepare_markers(rec_d, markerset, cmap.point_label, labels, mcfg["max_gap_s"], mcfg["axes"],
                                      body=False)
        elif md is not None and md.deck:
            md_d = md
        elif md is None and rec.points:
            labels = list(cmap.deck_markers) if cmap.deck_markers is not None else markerset.deck_labels(rec.points)
            if labels:
                md_d = mk.prepare_markers(rec, markerset, cmap.point_label, labels, mcfg["max_gap_s"],
                                          mcfg["axes"], body=False)
        if md_d is None or not md_d.deck:
            if source == "markers":
                raise DataError(f"deck.source is 'markers' but no deck markers were found (marker set "
                                f"'{markerset.name}' deck: {markerset.deck!r}; channel map deck_markers: "
                                f"{cmap.deck_markers}); name them in the map's deck_markers")
            notes.append("no deck source (no deck markers, log or IMU): the deck columns are zero, a still deck")
            return dp.still_deck(np.asarray(t_kin[:1])), None
        i0, i1 = md_d.span
        ref = i0 if dcfg["reference_frame"] is None else int(dcfg["reference_frame"])
        if not i0 <= ref < i1:
            raise DataError(f"deck.reference_frame {ref} is outside the frames {i0}..{i1 - 1} where every deck "
                            "marker is present")
        carried = None
        if md_d is md and markerset.ankle in md.points:
            carried = md.points[markerset.ankle][ref]
        elif md is not None and markerset.ankle in md.points and md_d.rate == md.rate \
                and md_d.time.size == md.time.size and np.allclose(md_d.time, md.time):
            carried = md.points[markerset.ankle][ref]
        pts = {k: v[i0:i1] for k, v in md_d.deck.items()}
        neutral = None
        if dcfg["static"]:
            neutral = _static_deck(dcfg["static"], list(md_d.deck), cfg)
            if dcfg["reference_frame"] is not None:
                notes.append("deck.reference_frame only picks the ankle's frame when deck.static gives the "
                             "neutral pose")
        pose = dp.deck_from_markers(md_d.time[i0:i1], pts, carried, ref - i0, ref_pitch, neutral,
                                    where=deck_file or rec.path)
        if dcfg["static"]:
            pose.notes.append(f"neutral pose: mean of {os.path.basename(dcfg['static'])}")
        if carried is None:
            pose.notes.append("no ankle marker on the deck's clock: the displacement is that of the deck markers' "
                              "centroid")
        mean_res = float(pose.residual.mean())
        if mean_res * 1e3 > dcfg["max_residual_mm"]:
            worst = int(np.argmax(pose.residual))
            raise DataError(f"deck markers: the rigid-body fit's mean residual is {mean_res * 1e3:.2f} mm (largest "
                            f"{pose.residual[worst] * 1e3:.2f} mm at t = {pose.time[worst]:.3f} s), above "
                            f"deck.max_residual_mm = {dcfg['max_residual_mm']:g}: a deck marker is loose, mislabelled "
                            "or swapped")
        return pose, md_d
    if source == "log":
        log = read_deck_log(deck_file, dcfg["pitch_unit"], dcfg["length_unit"])
        return dp.deck_from_log(log, dcfg["ankle_offset_m"], float(dcfg["time_offset_s"])), None
    if source == "imu":
        if deck_file is not None:
            t, ax, ay, g = read_imu_csv(deck_file, dcfg["acc_unit"], dcfg["gyro_unit"])
            where = os.path.basename(deck_file)
        else:
            ch = dcfg["imu_channels"] or {}
            from ..config import check_keys
            check_keys(ch, ("acc_x", "acc_y", "gyro"), "deck.imu_channels")
            for k in ("acc_x", "acc_y", "gyro"):
                if k not in ch:
                    raise DataError(f"deck.imu_channels: '{k}' is missing (acc_x, acc_y, gyro: analog labels)")
                require_label(ch[k], rec.analogs, "analog channel", rec.path, f"deck.imu_channels.{k}")
            sa = {"m/s2": 1.0, "g": 9.80665}[dcfg["acc_unit"]]
            sg = {"rad/s": 1.0, "deg/s": np.pi / 180}[dcfg["gyro_unit"]]
            t = rec.analog_time
            ax, ay, g = (rec.analogs[ch["acc_x"]] * sa, rec.analogs[ch["acc_y"]] * sa, rec.analogs[ch["gyro"]] * sg)
            where = f"{os.path.basename(rec.path)} channels {ch['acc_x']}, {ch['acc_y']}, {ch['gyro']}"
        pose = dp.deck_from_imu(t, ax, ay, g, float(dcfg["highpass_hz"]), where=where)
        pose.time = pose.time + float(dcfg["time_offset_s"])
        return pose, None
    notes.append("deck.source is 'none': the deck columns are zero, a still deck")
    return dp.still_deck(np.asarray(t_kin[:1])), None


def _static_deck(path, labels, cfg):
    """Mean model-frame positions (k, 3) of the deck markers in a static recording of the neutral deck."""
    rec = read_recording(path, cfg["csv_units"])
    R = mk.lab_rotation(cfg["markers"]["axes"]["forward"], cfg["markers"]["axes"]["up"])
    out = []
    for lab in labels:
        require_label(lab, rec.points, "marker", rec.path, "deck marker of the static recording")
        p = rec.points[lab]
        ok = np.all(np.isfinite(p), axis=1)
        if not ok.any():
            raise DataError(f"{rec.path}: deck marker '{lab}' never appears in the static recording")
        spread = float(np.max(np.std(p[ok], axis=0))) if ok.sum() > 1 else 0.0
        if spread > 2e-3:
            raise DataError(f"{rec.path}: deck marker '{lab}' moves by {spread * 1e3:.1f} mm (SD) in the static "
                            "recording; the deck must stand still at its neutral pose there")
        out.append(p[ok].mean(axis=0) @ R.T)
    return np.array(out)


def _normalizers(cfg, cmap, env_fs, fs, rec, warnings, say):
    """Per muscle the value (V) the envelope is divided by, and where it came from."""
    ecfg = cfg["emg"]
    peaks = {}
    if ecfg["normalize"] == "peak":
        msg = ("EMG normalized by each channel's own peak in this trial (emg.normalize: peak): every muscle then "
               "reaches 1 here, whatever its effort; envelopes are not comparable across trials or muscles")
        warnings.append(msg)
        say("warning: " + msg)
        for m in MUSCLES:
            i = int(np.argmax(env_fs[m]))
            peaks[m] = {"value_v": float(env_fs[m][i]), "file": rec.path, "time_s": rec.start_time + i / fs}
        return peaks
    for path in cfg["mvc"]:
        r = read_recording(path, cfg["csv_units"])
        check_emg_labels(cmap, r.analogs, r.path)
        for m in MUSCLES:
            lab = cmap.emg[m]
            x = r.analogs[lab]
            em.check_finite(x, lab, r.path, r.start_time, r.analog_rate)
            e = em.envelope(x, r.analog_rate, ecfg)
            value, i = em.mvc_peak(e, r.analog_rate, ecfg["mvc_window_s"], ecfg["mvc_ignore_edges_s"])
            if m not in peaks or value > peaks[m]["value_v"]:
                peaks[m] = {"value_v": value, "file": r.path, "time_s": r.start_time + i / r.analog_rate}
    for m in MUSCLES:
        if peaks[m]["value_v"] < ecfg["dead_rms_v"]:
            raise DataError(f"{peaks[m]['file']}: channel '{cmap.emg[m]}' ({m}) has no MVC activity (peak "
                            f"{peaks[m]['value_v']:.3g} V): the MVC recordings cannot normalize it")
    return peaks


def _sync(scfg, rec, rec_k, t_kin, angles, t_dec, decim, notes):
    method = scfg["method"]
    if method == "trigger":
        return sync_from_trigger(rec, scfg)
    if method == "stomp":
        env = np.array([decim[m] for m in MUSCLES])
        return stomp_lag(t_kin, angles[JOINTS.index("knee")], t_dec, env, scfg["window_s"], scfg["max_lag_s"])
    if rec_k is not None and rec_k is not rec:
        notes.append(f"sync.method is 'none': the clocks of {os.path.basename(rec.path)} and "
                     f"{os.path.basename(rec_k.path)} are taken as one")
    return SyncResult("none", 0.0, "none (one clock)")


def _check_ranges(E, angles, T, peaks, cmap, emg_path, kin_path, markerset):
    hi = 1.5
    for i, m in enumerate(MUSCLES):
        k = int(np.argmax(E[i]))
        if E[i, k] > hi:
            p = peaks[m]
            raise DataError(f"{emg_path}: the {m} envelope (channel '{cmap.emg[m]}') reaches {E[i, k]:.2f} x its "
                            f"normalizing peak at t = {T[k]:.3f} s, above {hi}: the MVC peak "
                            f"({p['value_v'] * 1e3:.4g} mV, {os.path.basename(p['file'])} at {p['time_s']:.2f} s) is "
                            "not this muscle's maximal effort; check the MVC recording and the channel map")
    # up to EXTENSION_TRUSTED_DEG past the model's range the muscle paths are extended: kept and
    # reported (the returned warnings); further out an angle is refused (axes or labels, most often)
    for i, j in enumerate(JOINTS):
        lo_, hi_ = JOINT_RANGES_DEG[j]
        bad = np.flatnonzero((angles[i] < lo_ - EXTENSION_TRUSTED_DEG) | (angles[i] > hi_ + EXTENSION_TRUSTED_DEG))
        if bad.size:
            k = int(bad[0])
            how = (f"from the markers ({', '.join(markerset.segments['shank'] + markerset.segments['thigh'])}, ...)"
                   if markerset is not None else f"from {kin_path}")
            raise DataError(f"{kin_path}: the {j} angle {how} is {angles[i, k]:.2f} deg at t = {T[k]:.3f} s, "
                            f"more than {EXTENSION_TRUSTED_DEG:g} deg outside the model's range [{lo_:g}, {hi_:g}] "
                            f"deg ({bad.size} samples); check markers.axes (forward, up), the marker labels, and "
                            "docs/model.md section 0's signs")
    return range_warnings(range_report(angles), str(kin_path))


def subject_template(cfg, folder, stem, md=None, markerset=None):
    """Check the config's subject against the markers, or write a subject template to fill in.

    Returns ``(path, lines)``: the template written beside the trial as
    ``<stem>_subject.yaml`` (None when ``cfg["subject"]`` is given or the file exists) and the
    report's lines about the subject (its height and mass; the markers' segment lengths when
    ``md`` holds markers).

    Example
    -------
    >>> path, lines = subject_template({"subject": None}, "/tmp/out", "walk")    # doctest: +SKIP
    >>> lines                                                                   # doctest: +SKIP
    ['no subject given: wrote walk_subject.yaml to fill in (sex, height, mass)']
    """
    lines = []
    est = None
    if md is not None:
        lengths = {}
        for s in ("shank", "thigh"):
            a, b = markerset.segments[s]
            d = np.linalg.norm(md.points[b] - md.points[a], axis=1)
            lengths[s] = float(np.nanmean(d))
        est = float(np.mean([lengths[s] / f for s, f in _LENGTH_FRACTION.items()]))
        lines.append("marker segment lengths: " + ", ".join(f"{s} {v * 100:.1f} cm" for s, v in lengths.items())
                     + f" (a height of about {est:.2f} m by Table 2.3's fractions)")
    if cfg.get("subject"):
        from nmsk_ocp.model.subject import load_subject
        s = load_subject(cfg["subject"])
        lines.append(f"subject {s.name} ({cfg['subject']}): height {s.height:g} m, mass {s.mass:g} kg")
        if est is not None and abs(est - s.height) > 0.1 * s.height:
            lines.append(f"note: the marker lengths suggest {est:.2f} m, {s.height:g} m is given: check the subject "
                         "file or the marker placement")
        return None, lines
    path = os.path.join(folder, f"{stem}_subject.yaml")
    if os.path.exists(path):
        lines.append(f"no subject given; {os.path.basename(path)} exists and was left as it is")
        return None, lines
    hint = f"  # the markers suggest about {est:.2f} m" if est is not None else ""
    text = (f"# Subject of {stem}: fill in sex, height and mass, then give this file to nmsk calibrate.\n"
            "# (docs/recording.md; the format: name, sex F|M, age [years], height [m], mass [kg], model)\n"
            f"name: {stem}\n"
            "sex: null        # F or M\n"
            "age: null        # years, optional\n"
            f"height: null     # m{hint}\n"
            "mass: null       # kg\n"
            "model: consistent\n")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    lines.append(f"no subject given: wrote {os.path.basename(path)} to fill in (sex, height, mass)")
    return path, lines

"""The import of lab recordings (nmsk_ocp.recording): physics and recovery on synthetic C3D files with a
known truth, the real pyomeca recording in tests/data, and bad input."""

import os

import numpy as np
import pytest
from scipy.signal import butter, filtfilt

from nmsk_ocp import DataError, load_trial
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.recording import deck_pose as dp
from nmsk_ocp.recording import emg as em
from nmsk_ocp.recording import import_recording, read_c3d
from nmsk_ocp.recording import markers as mk
from nmsk_ocp.recording.readers import read_trc
from nmsk_ocp.recording.writers import write_c3d, write_trc
from nmsk_ocp.synth import lab_demo as demo
from nmsk_ocp.trials.storage import write_storage

HERE = os.path.dirname(os.path.abspath(__file__))
REAL = os.path.join(HERE, "data", "markers_analogs.c3d")
#: Seven live surface EMG channels of the real recording, standing in for the model's muscles.
REAL_EMG = {"GLU": "Delt_ant.EMG1", "RF": "Delt_med.EMG2", "VAS": "Delt_post.EMG3", "BF": "Biceps.EMG4",
            "TA": "Triceps.EMG5", "GAS": "Trap_sup.EMG6", "SOL": "Supra.EMG9"}
#: The EMG settings of the synthetic recordings: their 50 Hz hum is notched out; the MVC contractions are
#: held 5 s, so the MVC peak is the highest 4 s mean (a shorter window rides on the envelope's noise).
EMG_CFG = {"notch_hz": 50, "mvc_window_s": 4.0}


def _write_lab(folder, model, duration=20.0, gaps=None, seed=1, **kw):
    """A synthetic session, its C3D, an MVC C3D of the same electrodes, and the channel map."""
    s = demo.analytic_session(duration, seed=seed, deck_phase=kw.pop("deck_phase", 0.0))
    lab = os.path.join(folder, "lab.c3d")
    truth = demo.write_lab_recording(lab, s["time"], s["angles_deg"], s["deck"], s["envelopes"], model,
                                     gaps=gaps, seed=seed, **kw)
    tm, e = demo.mvc_envelopes()
    mvc = os.path.join(folder, "mvc.c3d")
    demo.write_lab_recording(mvc, tm, np.tile([[5.0], [-10.0], [10.0]], (1, tm.size)), np.zeros((3, tm.size)), e,
                             model, gains_v=truth["gains_v"], dead_channels=(), markers=False, seed=seed + 100)
    cmap = os.path.join(folder, "map.yaml")
    with open(cmap, "w") as f:
        f.write(demo.channel_map_text())
    return s, truth, lab, mvc, cmap


@pytest.fixture(scope="module")
def lab(tmp_path_factory, model):
    """A 20 s session with a 60 ms gap in RKNE, imported once (with its report and figures)."""
    folder = str(tmp_path_factory.mktemp("lab"))
    s, truth, c3d, mvc, cmap = _write_lab(folder, model, gaps={"RKNE": [(5.0, 0.06)]})
    res = import_recording({"c3d": c3d, "mvc": [mvc], "map": cmap, "out": os.path.join(folder, "out", "lab.csv.gz"),
                            "emg": EMG_CFG}, progress=None)
    idx = np.round(res.trial.time * 100).astype(int)
    return {"s": s, "truth": truth, "res": res, "idx": idx, "folder": folder, "c3d": c3d, "mvc": mvc, "map": cmap}


def _config(lab, **changes):
    cfg = {"c3d": lab["c3d"], "mvc": [lab["mvc"]], "map": lab["map"], "emg": EMG_CFG, "figures": False,
           "out": os.path.join(lab["folder"], "other", "x.csv.gz")}
    cfg.update(changes)
    return cfg


# ---------------------------------------------------------------------------- recovery of a known motion

def test_joint_angles_recovered(lab):
    """Markers from the model's forward kinematics, 0.2 mm of noise, a gap: the angles within 0.2 deg RMS."""
    err = lab["res"].trial.angles_deg - lab["s"]["angles_deg"][:, lab["idx"]]
    rms = np.sqrt(np.mean(err ** 2, axis=1))
    assert np.all(rms < 0.2), rms


def test_deck_pose_recovered(lab):
    """Four deck markers moving in surge/heave/pitch: the pose within 1 mm and 0.1 deg at every sample, and the
    fit residual at the level of the marker noise."""
    tr, s = lab["res"].trial, lab["s"]
    err = tr.platform - s["deck"][:, lab["idx"]]
    assert np.abs(err[0]).max() < 1e-3 and np.abs(err[1]).max() < 1e-3, np.abs(err[:2]).max(axis=1)
    assert np.degrees(np.abs(err[2]).max()) < 0.1
    res = lab["res"].deck.residual
    assert 0.05e-3 < res.mean() < 0.5e-3


def test_envelopes_recovered(lab):
    """White noise modulated by a known envelope (0.05-0.6 of MVC), with DC and 50 Hz hum, normalized by an MVC
    recording written the same way: correlation above 0.95 and gain within 5 %."""
    tr, s = lab["res"].trial, lab["s"]
    for i, m in enumerate(MUSCLES):
        e, truth = tr.emg[i], s["envelopes"][i, lab["idx"]]
        assert truth.min() >= 0.05 - 1e-9 and truth.max() <= 0.6 + 1e-9
        gain = (e @ truth) / (truth @ truth)
        assert np.corrcoef(e, truth)[0, 1] > 0.95, m
        assert abs(gain - 1) < 0.05, (m, gain)


def test_hum_is_reported_and_the_notch_matters(lab):
    """The mains check sees the 50 Hz hum; without the notch it leaks into the envelope as a floor."""
    q = lab["res"].quality
    assert all(q[demo.EMG_LABELS[m]].mains for m in MUSCLES)
    res = import_recording(_config(lab, emg={"mvc_window_s": 4.0}), progress=None)
    floor_with = lab["res"].trial.emg.min(axis=1)
    floor_without = res.trial.emg.min(axis=1)
    assert np.all(floor_without > floor_with)


def test_short_gap_filled(lab, model):
    """The 60 ms RKNE gap is reported as filled and the spline lands within a millimetre of the truth."""
    g = [x for x in lab["res"].gaps if x.marker == "RKNE"]
    assert len(g) == 1 and g[0].kind == "interior" and abs(g[0].duration - 0.06) < 1e-9
    rec = read_c3d(lab["c3d"])
    md = mk.prepare_markers(rec, mk.load_markerset(), max_gap_s=0.1)
    truth = lab["truth"]["markers"]["RKNE"] @ mk.lab_rotation("+x", "+z").T
    gap = slice(g[0].start, g[0].stop)
    assert np.abs(md.points["RKNE"][gap] - truth[gap]).max() < 1e-3


def test_long_gap_is_an_error_naming_marker_frame_time(tmp_path, model):
    _, _, c3d, mvc, cmap = _write_lab(str(tmp_path), model, duration=8.0, gaps={"RKNE": [(5.0, 0.5)]})
    with pytest.raises(DataError) as e:
        import_recording({"c3d": c3d, "mvc": [mvc], "map": cmap, "out": str(tmp_path / "x.csv.gz"), "emg": EMG_CFG,
                          "figures": False}, progress=None)
    msg = str(e.value)
    assert "'RKNE'" in msg and "frame 501" in msg and "t = 5.000 s" in msg and "0.5 s" in msg


def test_trial_report_subject_and_figures(lab):
    """The trial loads as calibrate and diagnose read it; the report, the figures and a subject template are
    beside it; the template must be filled in before it loads."""
    res = lab["res"]
    tr = load_trial(res.trial_path)
    np.testing.assert_array_equal(tr.emg, res.trial.emg)
    assert tr.rate == pytest.approx(100.0)
    text = open(res.report_path).read()
    for part in ("## Time base", "## EMG", "Sensor 8.EMG8: dead", "## Markers", "RKNE", "Skin motion", "## Deck",
                 "rigid-body fit residual", "Foot on the deck"):
        assert part in text, part
    assert len(res.figures) == 4 and all(os.path.getsize(p) > 1000 for p in res.figures)
    assert res.subject_path and os.path.basename(res.subject_path) == "lab_subject.yaml"
    from nmsk_ocp import load_subject
    with pytest.raises(DataError, match="sex"):
        load_subject(res.subject_path)


def test_static_deck_recording_gives_the_neutral_pose(tmp_path, model):
    """A deck that starts away from neutral: a static recording of the deck at neutral still gives its pose."""
    s, _, c3d, mvc, cmap = _write_lab(str(tmp_path), model, duration=8.0, deck_phase=0.9)
    static = str(tmp_path / "static.c3d")
    demo.write_deck_static(static, model)
    res = import_recording({"c3d": c3d, "mvc": [mvc], "map": cmap, "out": str(tmp_path / "x.csv.gz"), "emg": EMG_CFG,
                            "figures": False, "deck": {"static": static}}, progress=None)
    idx = np.round(res.trial.time * 100).astype(int)
    err = res.trial.platform - s["deck"][:, idx]
    assert np.abs(err[:2]).max() < 1e-3 and np.degrees(np.abs(err[2]).max()) < 0.1
    assert np.sqrt(np.mean((res.trial.angles_deg - s["angles_deg"][:, idx]) ** 2, axis=1)).max() < 0.2


def test_still_deck_is_zero_and_said(lab):
    res = import_recording(_config(lab, deck={"source": "none"}), progress=None)
    assert np.all(res.trial.platform == 0.0)
    assert "still deck" in res.report


def test_deck_from_a_motion_base_log(tmp_path, lab):
    """A motion-base log (pitch in degrees, lengths in mm) instead of the deck markers: the trial's deck is the
    log's, and the ankle angle uses its pitch."""
    s = lab["s"]
    log = str(tmp_path / "moog.csv")
    with open(log, "w") as f:
        f.write("time,x,y,pitch\n")
        for k in range(0, s["time"].size, 2):                      # logged at 50 Hz
            row = (s["time"][k], s["deck"][0, k] * 1e3, s["deck"][1, k] * 1e3, np.degrees(s["deck"][2, k]))
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    res = import_recording(_config(lab, deck={"file": log, "pitch_unit": "deg", "length_unit": "mm"}), progress=None)
    assert "motion-base log" in res.deck.source
    idx = np.round(res.trial.time * 100).astype(int)
    assert np.abs(res.trial.platform[:2] - s["deck"][:2, idx]).max() < 1e-4
    assert np.sqrt(np.mean((res.trial.angles_deg - s["angles_deg"][:, idx]) ** 2, axis=1)).max() < 0.2


def test_trigger_sync_with_kinematics_from_a_mot_file(tmp_path, model):
    """Joint angles from a .mot on the motion-capture clock, which starts at the trigger's rising edge 1.25 s
    into the EMG recording: the envelopes land on the right samples."""
    s = demo.analytic_session(10.0, seed=3)
    n_emg = s["time"].size * 20
    trigger = np.where(np.arange(n_emg) / 2000.0 >= 1.2502, 5.0, 0.0)
    c3d = str(tmp_path / "emg.c3d")
    truth = demo.write_lab_recording(c3d, s["time"], s["angles_deg"], s["deck"], s["envelopes"], model,
                                     extra_analogs={"Trigger": trigger}, seed=3)
    tm, e = demo.mvc_envelopes()
    mvc = str(tmp_path / "mvc.c3d")
    demo.write_lab_recording(mvc, tm, np.tile([[5.0], [-10.0], [10.0]], (1, tm.size)), np.zeros((3, tm.size)), e,
                             model, gains_v=truth["gains_v"], dead_channels=(), markers=False, seed=4)
    t_mot = np.arange(int(8.0 * 100) + 1) / 100.0                # kinematics clock: 0 at the trigger
    ang = np.array([np.interp(t_mot + 1.2502, s["time"], a) for a in s["angles_deg"]])
    mot = str(tmp_path / "ik.mot")
    write_storage(mot, t_mot, {"ankle": ang[0], "knee": ang[1], "hip": ang[2]}, in_degrees=True)
    cmap = str(tmp_path / "map.yaml")
    with open(cmap, "w") as f:
        f.write(demo.channel_map_text())
    res = import_recording({"c3d": c3d, "kinematics": mot, "mvc": [mvc], "map": cmap, "out": str(tmp_path / "x.csv.gz"),
                            "emg": EMG_CFG, "figures": False, "deck": {"source": "none"},
                            "sync": {"method": "trigger", "channel": "Trigger"}}, progress=None)
    assert res.sync.lag == pytest.approx(-1.2502, abs=5e-4)
    tr = res.trial
    assert tr.time[0] == pytest.approx(0.0) and tr.time[-1] == pytest.approx(8.0)
    for i in range(len(MUSCLES)):
        truth_e = np.interp(tr.time + 1.2502, s["time"], s["envelopes"][i])
        assert np.corrcoef(tr.emg[i], truth_e)[0, 1] > 0.95
    np.testing.assert_allclose(tr.angles_deg, ang, atol=1e-9)


def test_rates_that_do_not_divide_are_an_error(tmp_path, lab):
    t = np.arange(0, 5.0, 1 / 120.0)
    mot = str(tmp_path / "ik120.mot")
    write_storage(mot, t, {"ankle": 10 + 0 * t, "knee": -30 + 0 * t, "hip": 20 + 0 * t}, in_degrees=True)
    with pytest.raises(DataError, match=r"lab\.c3d.*'Glut_max\.EMG1'.*2000 Hz.*120 Hz"):
        import_recording(_config(lab, kinematics=mot, deck={"source": "none"}), progress=None)


def test_imu_deck_has_no_dc_but_follows_the_motion():
    """An IMU on the deck (specific force, pitch rate): the oscillation is recovered, a held offset is not."""
    t = np.arange(0, 40, 0.01)
    w = 2 * np.pi * 0.8
    x, y, p = 0.04 * np.sin(w * t), 0.02 * np.sin(w * t + 1.0) + 0.01, np.radians(2.0) * np.sin(w * t + 0.5)
    ax_in, ay_in = -0.04 * w ** 2 * np.sin(w * t), -0.02 * w ** 2 * np.sin(w * t + 1.0)
    fx_in, fy_in = ax_in, ay_in + 9.80665                      # specific force in the inertial frame
    c, s = np.cos(p), np.sin(p)                                 # to the deck's axes
    fx, fy = fx_in * c - fy_in * s, fx_in * s + fy_in * c
    gyro = np.radians(2.0) * w * np.cos(w * t + 0.5)
    pose = dp.deck_from_imu(t, fx, fy, gyro, highpass_hz=0.2)
    assert pose.time[0] == pytest.approx(10.0)                 # the drift filters' edges are left out
    k = np.searchsorted(t, pose.time)
    assert np.abs(pose.x - x[k]).max() < 1e-3
    assert np.abs(pose.y - (y[k] - 0.01)).max() < 1e-3         # the 10 mm held offset is not seen
    assert np.degrees(np.abs(pose.pitch - p[k]).max()) < 0.05


def test_trc_round_trip(tmp_path):
    pts = {"RKNE": np.array([[0.1, 0.2, 0.3], [np.nan] * 3, [0.11, 0.21, 0.31]])}
    path = str(tmp_path / "m.trc")
    write_trc(path, pts, 100.0, unit="mm")
    rec = read_trc(path)
    assert rec.point_rate == pytest.approx(100.0)
    np.testing.assert_allclose(rec.points["RKNE"], pts["RKNE"], rtol=1e-12)


# ---------------------------------------------------------------------------- the real recording


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    """The pyomeca recording imported with joint angles from a .mot, the box as a moving deck, peak
    normalization (it has no MVC trial)."""
    folder = tmp_path_factory.mktemp("real")
    rec = read_c3d(REAL)
    t = rec.point_time
    mot = str(folder / "angles.mot")
    write_storage(mot, t, {"ankle": 10 + 2 * np.sin(t), "knee": -30 + 5 * np.sin(2 * t), "hip": 20 + 3 * np.cos(t)},
                  in_degrees=True)
    box = [lab for lab in rec.points if lab.startswith("boite:")]
    res = import_recording({"c3d": REAL, "kinematics": mot, "map": {"emg": REAL_EMG, "deck_markers": box},
                            "out": str(folder / "real.csv.gz"), "emg": {"normalize": "peak"}, "figures": False},
                           progress=None)
    return {"rec": rec, "res": res, "box": box, "mot": mot}


def test_real_reader(real):
    rec = real["rec"]
    assert len(rec.points) == 51 and rec.point_rate == 100.0 and rec.n_frames == 580
    assert len(rec.analogs) == 38 and rec.analog_rate == 2000.0 and rec.n_analog_samples == 11600
    assert set(rec.analog_units.values()) == {"V"}
    missing = np.mean([np.isnan(p).any(axis=1).mean() for p in rec.points.values()])
    assert 0.002 < missing < 0.03                                # real gaps, about 1 % of the frames
    xyz = np.concatenate([p[np.isfinite(p).all(axis=1)] for p in rec.points.values()])
    assert np.abs(xyz).max() < 3.0 and np.ptp(xyz[:, 2]) > 0.3   # metres, a person-sized volume
    emg = rec.analogs["Delt_ant.EMG1"]
    assert 1e-5 < emg.std() < 1e-2                               # surface EMG in volts


def test_real_dead_channels_all_found(real):
    zero = {lab for lab, x in real["rec"].analogs.items() if np.all(x == 0)}
    dead = {lab for lab, q in real["res"].quality.items() if q.dead}
    assert len(zero) >= 10 and dead == zero
    for lab in zero:
        assert f"{lab}: dead" in real["res"].report


def test_real_envelopes_match_an_independent_scipy_computation(real):
    """Band-pass 30-450 Hz, rectify, low-pass 6 Hz written directly with scipy (b, a) filtfilt, normalized
    by its peak and sampled at the frames: the import's envelopes correlate above 0.95."""
    rec, tr = real["rec"], real["res"].trial
    fs = 2000.0
    bb, ab = butter(2, [30.0, 450.0], btype="bandpass", fs=fs)
    bl, al = butter(2, 6.0, btype="lowpass", fs=fs)
    k = np.round((tr.time - rec.start_time) * fs).astype(int)
    for i, m in enumerate(MUSCLES):
        x = rec.analogs[REAL_EMG[m]]
        env = filtfilt(bl, al, np.abs(filtfilt(bb, ab, x - x.mean())))
        ref = env[k] / env.max()
        assert np.corrcoef(tr.emg[i], ref)[0, 1] > 0.95, m
        assert abs(tr.emg[i].max() - ref.max()) < 0.05


def test_real_box_as_a_moving_deck(real):
    """The eight box markers fitted as one rigid body: millimetre residuals, reported."""
    res = real["res"]
    r = res.deck.residual
    assert r.mean() < 1e-3 and r.max() < 5e-3
    assert np.ptp(res.trial.platform[0]) > 0.1 or np.ptp(res.trial.platform[1]) > 0.1   # the box is lifted
    assert "rigid-body fit residual: mean" in res.report
    assert sum(g.kind == "interior" for g in res.gaps) >= 4       # the box's real gaps, filled
    rec = real["rec"]
    md = mk.prepare_markers(rec, mk.load_markerset(), deck_labels=real["box"], body=False)
    pose = dp.deck_from_markers(md.time, md.deck)
    np.testing.assert_allclose(pose.residual, r, atol=1e-12)


# ---------------------------------------------------------------------------- bad input


def test_missing_label_names_the_nearest_match(tmp_path):
    emg = dict(REAL_EMG, VAS="Delt_post.EMG")
    with pytest.raises(DataError) as e:
        import_recording({"c3d": REAL, "map": {"emg": emg}, "out": str(tmp_path / "never.csv.gz"),
                          "emg": {"normalize": "peak"}}, progress=None)
    msg = str(e.value)
    assert "'Delt_post.EMG'" in msg and "emg.VAS" in msg and "nearest match 'Delt_post.EMG3'" in msg
    assert "'Supra.EMG9'" in msg                                 # the labels the file has


def test_mapped_dead_channel_is_an_error(tmp_path, real):
    emg = dict(REAL_EMG, SOL="Sensor 9.IM EMG9")
    with pytest.raises(DataError, match=r"'Sensor 9\.IM EMG9' \(mapped to SOL.*dead"):
        import_recording({"c3d": REAL, "kinematics": real["mot"], "map": {"emg": emg}, "figures": False,
                          "out": str(tmp_path / "never.csv.gz"), "emg": {"normalize": "peak"}}, progress=None)


def test_nan_run_in_emg_names_file_channel_time(tmp_path):
    n = 2000
    x = 1e-4 * np.random.default_rng(0).standard_normal(n * 20)
    x[30000:30400] = np.nan
    path = str(tmp_path / "nan.c3d")
    analogs = {demo.EMG_LABELS[m]: x.copy() if m == "BF" else 1e-4 * np.random.default_rng(1).standard_normal(n * 20)
               for m in MUSCLES}
    write_c3d(path, {}, 100.0, analogs, 2000.0)
    with pytest.raises(DataError) as e:
        em.check_finite(read_c3d(path).analogs["Biceps_fem.EMG4"], "Biceps_fem.EMG4", path, 0.0, 2000.0)
    assert "nan.c3d" in str(e.value) and "'Biceps_fem.EMG4'" in str(e.value) and "t = 15 s" in str(e.value)
    mot = str(tmp_path / "k.mot")
    t = np.arange(2000) / 100.0
    write_storage(mot, t, {"ankle": 10 + 0 * t, "knee": -30 + 0 * t, "hip": 20 + 0 * t}, in_degrees=True)
    cmap = {"emg": demo.EMG_LABELS}
    with pytest.raises(DataError, match=r"nan\.c3d: channel 'Biceps_fem\.EMG4'.*t = 15 s"):
        import_recording({"c3d": path, "kinematics": mot, "map": cmap, "out": str(tmp_path / "x.csv.gz"),
                          "emg": {"normalize": "peak"}, "figures": False}, progress=None)


def test_marker_that_never_appears(tmp_path, model):
    _, _, c3d, mvc, cmap = _write_lab(str(tmp_path), model, duration=4.0, gaps={"RACR": [(0.0, 4.01)]})
    with pytest.raises(DataError, match="marker 'RACR' never appears"):
        import_recording({"c3d": c3d, "mvc": [mvc], "map": cmap, "out": str(tmp_path / "x.csv.gz"), "emg": EMG_CFG,
                          "figures": False}, progress=None)


def test_config_and_flags_refuse_what_they_cannot_honour(lab):
    with pytest.raises(DataError, match="did you mean 'notch_hz'"):
        import_recording(_config(lab, emg={"noch_hz": 50}), progress=None)
    with pytest.raises(DataError, match="normalize: peak"):
        import_recording(_config(lab, mvc=[], emg={}), progress=None)
    from nmsk_ocp.cli import build_parser
    from nmsk_ocp.cli.import_recording import config_from_args
    args = build_parser().parse_args(["import", "--c3d", lab["c3d"], "--map", lab["map"], "--out", "x.csv.gz"])
    with pytest.raises(DataError, match="--normalize peak"):
        config_from_args(args)
    args = build_parser().parse_args(["import", "--c3d", lab["c3d"], "--map", lab["map"], "--out", "x.csv.gz",
                                      "--mvc", lab["mvc"]])
    assert config_from_args(args)["emg"]["normalize"] == "mvc"


# ---------------------------------------------------------------------------- the shipped demo


def test_shipped_demo_imports(tmp_path):
    """The shipped lab demo (under 1.5 MB) imports through configs/import_demo.yaml."""
    from nmsk_ocp.recording.config import load_import_config
    root = os.path.dirname(HERE)
    folder = os.path.join(root, "nmsk_ocp", "data", "demo", "lab")
    assert sum(os.path.getsize(os.path.join(folder, f)) for f in os.listdir(folder)) < 1.5e6
    cfg = load_import_config(os.path.join(root, "configs", "import_demo.yaml"))
    cfg.update(out=str(tmp_path / "S3_lab.csv.gz"), figures=False)
    res = import_recording(cfg, progress=None)
    tr = res.trial
    assert tr.n_samples == 1001 and res.subject_path is None
    assert np.ptp(tr.angles_deg[1]) > 40                         # the squats
    assert np.degrees(np.ptp(tr.platform[2])) > 5                # the deck pitches
    assert "Sensor 8.EMG8: dead" in res.report


def test_lab_angles_past_the_range_are_kept_within_the_trusted_span(tmp_path, model):
    """Joint angles from a .mot whose hip dips 5 deg past the geometry's -10 deg for part of the trial:
    imported (the muscle paths are extended there) with a warning of how much; a knee 15 deg into
    hyperextension, past the 10 deg the extension is trusted, is refused naming the joint."""
    s = demo.analytic_session(6.0, seed=3)
    c3d = str(tmp_path / "emg.c3d")
    truth = demo.write_lab_recording(c3d, s["time"], s["angles_deg"], s["deck"], s["envelopes"], model, seed=3)
    tm, e = demo.mvc_envelopes()
    mvc = str(tmp_path / "mvc.c3d")
    demo.write_lab_recording(mvc, tm, np.tile([[5.0], [-10.0], [10.0]], (1, tm.size)), np.zeros((3, tm.size)), e,
                             model, gains_v=truth["gains_v"], dead_channels=(), markers=False, seed=4)
    cmap = str(tmp_path / "map.yaml")
    with open(cmap, "w") as f:
        f.write(demo.channel_map_text())
    t = s["time"]
    ang = np.array(s["angles_deg"], float)
    ang[2] = np.where((t > 2.0) & (t < 3.0), -15.0, ang[2])
    cfg = {"c3d": c3d, "mvc": [mvc], "map": cmap, "out": str(tmp_path / "x.csv.gz"), "emg": EMG_CFG,
           "figures": False, "deck": {"source": "none"}, "sync": {"method": "none"}}
    mot = str(tmp_path / "ik.mot")
    write_storage(mot, t, {"ankle": ang[0], "knee": ang[1], "hip": ang[2]}, in_degrees=True)
    res = import_recording({**cfg, "kinematics": mot}, progress=None)
    hip = [w for w in res.warnings if "hip outside the geometry's fitted range" in w]
    assert len(hip) == 1 and "at most 5 deg past it" in hip[0], res.warnings
    assert res.trial.angles_deg[2].min() == pytest.approx(-15.0)
    ang[1] = np.where((t > 2.0) & (t < 2.5), 15.0, ang[1])
    write_storage(mot, t, {"ankle": ang[0], "knee": ang[1], "hip": ang[2]}, in_degrees=True)
    with pytest.raises(DataError, match="the knee angle .* more than 10 deg outside the model's range"):
        import_recording({**cfg, "kinematics": mot}, progress=None)

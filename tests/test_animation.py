"""nmsk animate: the head drawn where forward kinematics puts it, frame counts, study panels, inputs."""

import importlib.util
import json
import os

import numpy as np
import pytest
from PIL import Image

import nmsk_ocp as nm
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES
from nmsk_ocp.jobs.animation_inputs import load_input
from nmsk_ocp.plots.animation import HEAD_COLOUR, Animation, animate
from nmsk_ocp.plots.scenes import Motion, build_scene, frame_times, load_attachments, motion_from_trial

MAGENTA = tuple(int(HEAD_COLOUR[i:i + 2], 16) for i in (1, 3, 5))


def head_pixels(rgb):
    """Centroid (column, row) of the pixels of the head marker's colour."""
    close = np.all(np.abs(rgb.astype(int) - np.array(MAGENTA)) < 40, axis=2)
    rows, cols = np.nonzero(close)
    assert rows.size > 10, "no head marker in the frame"
    return cols.mean(), rows.mean()


def still_motion(q_deg, deck, n=11, duration=1.0, activation=0.2):
    t = np.linspace(0.0, duration, n)
    q = np.radians(np.asarray(q_deg, float)).reshape(3, 1) + 0 * t
    d = np.asarray(deck, float).reshape(3, 1) + 0 * t
    return Motion("still", t, q, d, np.full((7, n), activation))


@pytest.mark.parametrize("q_deg, deck", [((20.0, -40.0, 30.0), (0.0, 0.0, 0.0)),
                                         ((-10.0, -90.0, 70.0), (0.05, -0.03, 0.08))])
def test_head_marker_is_where_forward_kinematics_puts_it(model, q_deg, deck):
    motion = still_motion(q_deg, deck)
    times = motion.time[:2]
    anim = Animation([build_scene(model, motion, times)], "test", dpi=100)
    try:
        rgb = anim.frame(0)
        D = np.zeros((len(DECK), 1))
        D[:3, 0] = deck
        head = model.evaluate("points", q=np.radians(q_deg).reshape(3, 1), deck=D)["head"].ravel()
        expected = anim.pixel(0, head)
        found = head_pixels(rgb)
        assert np.hypot(found[0] - expected[0], found[1] - expected[1]) <= 2.0, (found, expected)
        # and the ankle is drawn at the deck's point: the body's first vertex
        assert np.allclose(anim.artists[0]["body"].get_xydata()[0], deck[:2])
    finally:
        anim.close()


def test_gif_of_a_2s_trial_at_30fps_has_60_frames(model, tmp_path, capsys):
    n = 200                                   # 2 s at 100 Hz
    t = np.arange(n) * 0.01
    angles = np.array([20 + 5 * np.sin(2 * np.pi * t), -40 + 10 * np.sin(2 * np.pi * t), 30 + 0 * t])
    deck = np.array([0.04 * np.sin(2 * np.pi * 0.5 * t), 0 * t, 0 * t])
    trial = nm.Trial.from_arrays(t, deck, angles, np.full((7, n), 0.1), name="two_seconds")
    path = animate(model, [motion_from_trial(model, trial)], tmp_path / "t.gif", fps=30, dpi=40, progress=True)
    with Image.open(path) as im:
        assert im.n_frames == 60
    assert "rendering 60/60 frames" in capsys.readouterr().err


def test_frame_times():
    assert frame_times(2.0, fps=30).size == 60
    assert frame_times(2.0, fps=30, speed=2.0).size == 30
    np.testing.assert_allclose(frame_times(1.0, start=5.0, fps=4)[-1], 5.75)


def test_attachments_table_names_every_muscle_on_a_known_segment():
    table = load_attachments()
    assert set(table["muscles"]) == set(MUSCLES)


def _fake_result(model, folder, knee_deg, amplitude):
    """A result folder in the format Result.save writes (no solve): a swaying semi-squat."""
    from nmsk_ocp.ocp.result import Result
    t = np.linspace(0.0, 1.0, 41)
    q = np.radians(np.array([20 + 0 * t, knee_deg + 3 * np.sin(2 * np.pi * t), 30 + 0 * t]))
    D = np.zeros((9, t.size))
    D[0] = amplitude * np.sin(2 * np.pi * t)
    head = model.evaluate("points", q=q, deck=D)["head"]
    traj = dict(zip(JOINTS, q))
    traj.update({n: D[i] for i, n in enumerate(DECK)})
    traj.update({f"activation_{m}": 0.1 + 0.05 * i * t for i, m in enumerate(MUSCLES)})
    traj.update(head_x=head[0], head_y=head[1])
    Result(t, traj, {"status": "Solve_Succeeded", "success": True}).save(str(folder), plot=False)


def test_study_animation_has_one_panel_per_strategy(tmp_path):
    model = nm.build_model("consistent")
    names = ["min_effort", "co_contracted", "head_stability"]
    for k, n in enumerate(names):
        _fake_result(model, tmp_path / n, -40.0 - 5 * k, 0.04)
    (tmp_path / "comparison.json").write_text(json.dumps({n: {"status": "Solve_Succeeded"} for n in names}))
    loaded = load_input(str(tmp_path))
    assert loaded.kind == "study" and [m.name for m in loaded.motions] == names
    times = frame_times(1.0, fps=10)
    anim = Animation([build_scene(loaded.model, m, times) for m in loaded.motions], "study")
    try:
        assert [ax.get_title() for ax in anim.axes] == names
        anim.frame(3)
    finally:
        anim.close()
    from nmsk_ocp.cli import main
    out = tmp_path / "study.png"
    assert main(["animate", str(tmp_path), "--out", str(out), "--dpi", "50"]) == 0
    assert Image.open(out).size[0] > Image.open(out).size[1]       # panels side by side


def test_result_with_another_body_is_refused(tmp_path):
    _fake_result(nm.build_model("consistent", height=1.55, mass=46.0), tmp_path / "r", -40.0, 0.0)
    with pytest.raises(nm.DataError, match="head"):
        load_input(str(tmp_path / "r"))
    loaded = load_input(str(tmp_path / "r"), model=nm.build_model("consistent", height=1.55, mass=46.0))
    assert loaded.kind == "result"


def test_calibration_folder_finds_its_trial_and_activations(tmp_path):
    from nmsk_ocp.model.parameters import load_parameters
    from nmsk_ocp.trials.storage import write_storage
    load_parameters("consistent").with_subject(1.55, 46.0).save(tmp_path / "model_calibrated.yaml")
    (tmp_path / "summary.json").write_text(json.dumps({"training": ["S1_squat"], "validation": []}))
    trial = nm.load_trial(os.path.join(os.path.dirname(nm.__file__), "data", "demo", "S1", "S1_squat.csv.gz"))
    write_storage(tmp_path / "S1_squat_activations.sto", trial.time, {m: 0.3 + 0 * trial.time for m in MUSCLES},
                  in_degrees=False)
    loaded = load_input(str(tmp_path))
    assert loaded.kind == "calibration"
    np.testing.assert_allclose(loaded.motions[0].activation, 0.3)
    assert loaded.model.values()["subject.height"] == 1.55


@pytest.mark.allowed_skip(reason="video extra (imageio-ffmpeg) not installed")
@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="imageio-ffmpeg not installed")
def test_mp4(model, tmp_path):
    path = animate(model, [still_motion((20, -40, 30), (0, 0, 0))], tmp_path / "s.mp4", fps=10, dpi=40)
    assert os.path.getsize(path) > 1000


def test_mp4_without_the_extra_says_how_to_get_it(model, tmp_path, monkeypatch):
    import builtins
    real_import = builtins.__import__

    def no_ffmpeg(name, *args, **kwargs):
        if name == "imageio_ffmpeg":
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ffmpeg)
    with pytest.raises(nm.DataError, match=r"nmsk_ocp\[video\]"):
        animate(model, [still_motion((20, -40, 30), (0, 0, 0))], tmp_path / "s.mp4", fps=10, dpi=40)


def test_trial_and_result_animate(model, tmp_path):
    t = np.arange(50) * 0.02
    trial = nm.Trial.from_arrays(t, np.zeros((3, 50)), np.tile([[20.0], [-40.0], [30.0]], 50),
                                 np.full((7, 50), 0.1), name="short")
    path = trial.animate(model, tmp_path / "trial.png", dpi=40)
    assert Image.open(path).size[0] > 100
    from nmsk_ocp.ocp.result import Result
    _fake_result(model, tmp_path / "r", -40.0, 0.02)
    res = Result.load(str(tmp_path / "r"))
    with pytest.raises(nm.DataError, match="model="):
        res.animate(tmp_path / "r.png")                 # no config to rebuild the model from
    with Image.open(res.animate(tmp_path / "r.gif", model=model, fps=10, dpi=40)) as im:
        assert im.n_frames == 10

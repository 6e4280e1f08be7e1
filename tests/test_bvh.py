"""BVH: parsing, forward kinematics with declared channel orders, sagittal angles
of known poses (docs/model.md section 0 conventions), and the trial columns."""

import numpy as np
import pytest

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.trials.bvh import bvh_to_trial_columns, forward_kinematics, read_bvh, sagittal_angles, write_bvh
from nmsk_ocp.trials.trial import Trial

TOE_DOWN_DEG = np.degrees(np.arctan2(6.0, 14.0))   # ankle->toe line on a level deck


def poses(n=40):
    """Known absolute angles, degrees: shank, thigh, HAT, deck pitch (0 at frame 0)."""
    s = np.linspace(0.0, 1.0, n)
    th1 = 5 + 20 * s
    th2 = 0 - 30 * s
    th3 = -5 + 35 * s**2
    ths = 5 * np.sin(2 * np.pi * s)
    return th1, th2, th3, ths


def skeleton_text(th1, th2, th3, ths, z_up=False, names=None):
    """A BVH of a sagittal leg + trunk; the lateral axis carries the rotations.

    Y-up file: forward +z, up +y, lateral x (rotation about X).
    Z-up file: forward +x, up +z, lateral y (rotation about Y).
    A positive rotation about the lateral axis tilts a segment forward.
    """
    n = names or {"hip": "RightUpLeg", "knee": "RightLeg", "ankle": "RightFoot",
                  "toe": "RightToeBase", "neck": "Neck"}

    def v(fwd, up, lat=0.0):
        return f"{fwd} {lat} {up}" if z_up else f"{lat} {up} {fwd}"   # file x y z

    rot = "Zrotation Yrotation Xrotation" if z_up else "Zrotation Xrotation Yrotation"
    text = f"""HIERARCHY
ROOT Hips
{{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition {rot}
\tJOINT Spine
\t{{
\t\tOFFSET {v(0, 0)}
\t\tCHANNELS 3 {rot}
\t\tJOINT {n['neck']}
\t\t{{
\t\t\tOFFSET {v(0, 50)}
\t\t\tCHANNELS 3 {rot}
\t\t\tEnd Site
\t\t\t{{
\t\t\t\tOFFSET {v(0, 10)}
\t\t\t}}
\t\t}}
\t}}
\tJOINT {n['hip']}
\t{{
\t\tOFFSET {v(0, 0, -9)}
\t\tCHANNELS 3 {rot}
\t\tJOINT {n['knee']}
\t\t{{
\t\t\tOFFSET {v(0, -43)}
\t\t\tCHANNELS 3 {rot}
\t\t\tJOINT {n['ankle']}
\t\t\t{{
\t\t\t\tOFFSET {v(0, -43)}
\t\t\t\tCHANNELS 3 {rot}
\t\t\t\tJOINT {n['toe']}
\t\t\t\t{{
\t\t\t\t\tOFFSET {v(14, -6)}
\t\t\t\t\tCHANNELS 3 {rot}
\t\t\t\t\tEnd Site
\t\t\t\t\t{{
\t\t\t\t\t\tOFFSET {v(5, 0)}
\t\t\t\t\t}}
\t\t\t\t}}
\t\t\t}}
\t\t}}
\t}}
}}
MOTION
Frames: {th1.size}
Frame Time: 0.01
"""
    rows = []
    for k in range(th1.size):
        surge, heave = 3.0 * np.sin(0.2 * k), 90.0 + 2.0 * np.cos(0.3 * k)   # the deck moves
        pos = [surge, 0.0, heave] if z_up else [0.0, heave, surge]
        lat_rot = lambda a: [0.0, a, 0.0]   # noqa: E731  (Z, lateral, other) in both files
        # Root carries the HAT tilt; each child rotates by the difference to its parent.
        chans = pos + lat_rot(th3[k]) + lat_rot(0.0) + lat_rot(0.0)
        chans += lat_rot(th2[k] - th3[k]) + lat_rot(th1[k] - th2[k])
        chans += lat_rot(ths[k] - th1[k]) + [15.0, 0.0, 0.0]   # toe roll: moves only its End Site
        rows.append(" ".join(repr(float(c)) for c in chans))
    return text + "\n".join(rows) + "\n"


@pytest.mark.parametrize("z_up", [False, True])
def test_sagittal_angles_of_known_poses(tmp_path, z_up):
    th1, th2, th3, ths = poses()
    path = tmp_path / "pose.bvh"
    path.write_text(skeleton_text(th1, th2, th3, ths, z_up=z_up))
    bvh = read_bvh(path)
    assert bvh.n_frames == 40 and bvh.frame_time == 0.01
    kw = {"forward_axis": "x", "up_axis": "z"} if z_up else {}
    a = sagittal_angles(bvh, **kw)
    np.testing.assert_allclose(a["time"], np.arange(40) * 0.01)
    for key, expected in [("shank", th1), ("thigh", th2), ("hat", th3), ("deck_pitch", ths),
                          ("foot", ths + TOE_DOWN_DEG), ("ankle", th1 - ths),
                          ("knee", th2 - th1), ("hip", th3 - th2)]:
        np.testing.assert_allclose(a[key], expected, atol=1e-9, err_msg=key)


def test_squat_pose_has_model_signs(tmp_path):
    # Shank forward 20 deg, thigh back 25 deg, trunk forward 10 deg: a semi-squat.
    one = lambda x: np.array([x])   # noqa: E731
    path = tmp_path / "squat.bvh"
    path.write_text(skeleton_text(one(20.0), one(-25.0), one(10.0), one(0.0)))
    a = sagittal_angles(read_bvh(path))
    assert a["ankle"][0] == pytest.approx(20.0)      # dorsiflexion +
    assert a["knee"][0] == pytest.approx(-45.0)      # flexion -
    assert a["hip"][0] == pytest.approx(35.0)        # flexion +


def test_foot_offset_is_used_when_given(tmp_path):
    th1, th2, th3, ths = poses(10)
    path = tmp_path / "p.bvh"
    path.write_text(skeleton_text(th1, th2, th3, ths + 2.0))     # deck pitched 2 deg at start
    a = sagittal_angles(read_bvh(path), foot_offset_deg=TOE_DOWN_DEG)
    np.testing.assert_allclose(a["deck_pitch"], ths + 2.0, atol=1e-9)
    np.testing.assert_allclose(a["ankle"], th1 - ths - 2.0, atol=1e-9)


def test_arena_names_fallback_and_unknown_name(tmp_path):
    th1, th2, th3, ths = poses(5)
    arena = {"hip": "RHip", "knee": "RKnee", "ankle": "RAnkle", "toe": "RToe", "neck": "Neck"}
    path = tmp_path / "arena.bvh"
    path.write_text(skeleton_text(th1, th2, th3, ths, names=arena))
    bvh = read_bvh(path)
    np.testing.assert_allclose(sagittal_angles(bvh)["knee"], th2 - th1, atol=1e-9)
    with pytest.raises(DataError, match="did you mean 'RKnee'"):
        sagittal_angles(bvh, joints={**arena, "knee": "RKnea"})


def test_channel_order_is_respected(tmp_path):
    # R = Rz(90) Rx(90) for "Zrotation Xrotation": (1,0,0) -> (0,1,0);
    # R = Rx(90) Rz(90) for "Xrotation Zrotation": (1,0,0) -> (0,0,1).
    for order, expected in [("Zrotation Xrotation", [0, 1, 0]), ("Xrotation Zrotation", [0, 0, 1])]:
        path = tmp_path / "o.bvh"
        path.write_text("HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 5 Xposition Yposition "
                        f"Zposition {order}\n End Site\n {{\n  OFFSET 1 0 0\n }}\n}}\nMOTION\n"
                        "Frames: 1\nFrame Time: 0.1\n1 2 3 90 90\n")
        p = forward_kinematics(read_bvh(path))
        np.testing.assert_allclose(p["A"][0], [1, 2, 3])
        np.testing.assert_allclose(p["A_End"][0], np.array([1, 2, 3]) + expected, atol=1e-12)


def test_write_read_round_trip(tmp_path):
    th1, th2, th3, ths = poses(7)
    src = tmp_path / "a.bvh"
    src.write_text(skeleton_text(th1, th2, th3, ths))
    bvh = read_bvh(src)
    write_bvh(bvh, tmp_path / "b.bvh")
    back = read_bvh(tmp_path / "b.bvh")
    assert [(j.name, j.parent, j.offset, j.channels) for j in back.joints] == \
           [(j.name, j.parent, j.offset, j.channels) for j in bvh.joints]
    assert np.array_equal(back.motion, bvh.motion) and back.frame_time == bvh.frame_time


def test_malformed_motion_is_reported(tmp_path):
    th1, th2, th3, ths = poses(3)
    text = skeleton_text(th1, th2, th3, ths).replace("Frames: 3", "Frames: 4")
    (tmp_path / "m.bvh").write_text(text)
    with pytest.raises(DataError, match="'Frames: 4' but 3 frame lines follow"):
        read_bvh(tmp_path / "m.bvh")


def test_trial_columns_resampled_make_a_valid_trial(tmp_path):
    th1, th2, th3, ths = poses(41)         # 0.4 s at 100 Hz
    path = tmp_path / "t.bvh"
    path.write_text(skeleton_text(th1, th2, th3, ths))
    cols = bvh_to_trial_columns(read_bvh(path), rate=50.0, include_pitch=True)
    assert cols["time"].tolist() == pytest.approx(np.arange(21) / 50.0)
    np.testing.assert_allclose(cols["knee"], (th2 - th1)[::2], atol=1e-6)
    np.testing.assert_allclose(cols["platform_pitch"], np.radians(ths[::2]), atol=1e-6)
    n = cols["time"].size
    tr = Trial.from_arrays(cols["time"], np.zeros((3, n)),
                           np.array([cols["ankle"], cols["knee"], cols["hip"]]),
                           np.zeros((7, n)))
    assert tr.rate == pytest.approx(50.0)

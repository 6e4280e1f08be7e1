"""OpenSim Storage (.sto/.mot): round trip, header variants, kinematics conversion."""

import numpy as np
import pytest

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.trials.storage import (
    angles_in_degrees,
    kinematics_from_storage,
    knee_sign_from_data,
    read_storage,
    write_storage,
)


@pytest.fixture
def opensim_data():
    from pathlib import Path
    return Path(__file__).parent / "data" / "opensim"


def test_round_trip_exact(tmp_path):
    rng = np.random.default_rng(3)
    t = np.arange(101) / 100.0
    cols = {"knee_angle_r": rng.normal(size=101), "force": 1e-7 * rng.normal(size=101)}
    path = tmp_path / "ik.mot"
    write_storage(path, t, cols, in_degrees=True, name="Coordinates")
    text = path.read_text().splitlines()
    # The header OpenSim 4's Storage reader expects.
    assert text[:7] == ["Coordinates", "version=1", "nRows=101", "nColumns=3", "inDegrees=yes",
                        "endheader", "time\tknee_angle_r\tforce"]
    header, labels, data = read_storage(path)
    assert header["name"] == "Coordinates" and header["inDegrees"] is True
    assert header["nRows"] == 101 and header["nColumns"] == 3 and header["version"] == 1
    assert labels == ["time", "knee_angle_r", "force"]
    assert np.array_equal(data[:, 0], t)
    assert np.array_equal(data[:, 1], cols["knee_angle_r"])
    assert np.array_equal(data[:, 2], cols["force"])


def test_reads_simm_era_header_with_free_text(tmp_path):
    path = tmp_path / "old.mot"
    path.write_text("walk.mot\ndatacolumns 3\ndatarows 2\nrange 0 0.01\n"
                    "Units are S.I. units (second, meters, Newtons, ...)\n"
                    "endheader\ntime   ankle   knee\n0.0   10.0  -40.0\n0.01  11.0  -41.0\n")
    header, labels, data = read_storage(path)
    assert header["name"] == "walk.mot" and header["nColumns"] == 3 and header["nRows"] == 2
    assert header["range"] == (0.0, 0.01) and header["inDegrees"] is None
    assert header["comments"] == ["Units are S.I. units (second, meters, Newtons, ...)"]
    assert labels == ["time", "ankle", "knee"] and data[1].tolist() == [0.01, 11.0, -41.0]


def test_reads_opensim4_table_header_and_path_labels(tmp_path):
    path = tmp_path / "states.sto"
    path.write_text(
        "inDegrees=no\nDataType=double\nversion=3\nOpenSimVersion=4.4\nendheader\n"
        "time\t/jointset/ankle_r/ankle_angle_r/value\t/jointset/knee_r/knee_angle_r/value\t"
        "/jointset/hip_r/hip_flexion_r/value\n"
        "0\t0.1\t0.7\t0.5\n0.01\t0.2\t0.8\t0.6\n")
    header, labels, _ = read_storage(path)
    assert header["name"] is None and header["version"] == 3 and header["DataType"] == "double"
    t, q = kinematics_from_storage(path)
    assert t.tolist() == [0.0, 0.01]
    # radians -> degrees; OpenSim knee flexion-positive -> ours negative in flexion.
    np.testing.assert_allclose(q[:, 0], np.degrees([0.1, -0.7, 0.5]), rtol=1e-15)
    np.testing.assert_allclose(q[:, 1], np.degrees([0.2, -0.8, 0.6]), rtol=1e-15)


def test_kinematics_opensim_names_in_degrees(tmp_path):
    t = np.linspace(0, 1, 11)
    path = tmp_path / "ik.mot"
    write_storage(path, t, {"pelvis_tilt": 0 * t, "hip_flexion_r": 30 + t, "knee_angle_r": 40 + t,
                            "ankle_angle_r": 20 - t, "knee_angle_l": 0 * t}, in_degrees=True)
    tt, q = kinematics_from_storage(path)
    np.testing.assert_array_equal(tt, t)
    np.testing.assert_array_equal(q[0], 20 - t)          # ankle
    np.testing.assert_array_equal(q[1], -(40 + t))       # knee negated
    np.testing.assert_array_equal(q[2], 30 + t)          # hip


def test_kinematics_own_names_are_not_negated(tmp_path):
    t = np.linspace(0, 1, 5)
    path = tmp_path / "k.sto"
    write_storage(path, t, {"ankle": 0.1 + 0 * t, "knee": -0.7 + 0 * t, "hip": 0.5 + 0 * t},
                  in_degrees=False)
    _, q = kinematics_from_storage(path)
    np.testing.assert_allclose(q[:, 0], np.degrees([0.1, -0.7, 0.5]))


def test_missing_in_degrees_needs_override(tmp_path):
    path = tmp_path / "no_flag.mot"
    path.write_text("x\nendheader\ntime\tankle\tknee\thip\n0\t10\t-40\t30\n")
    with pytest.raises(DataError, match="no inDegrees line") as e:
        kinematics_from_storage(path)
    assert str(path) in str(e.value)
    _, q = kinematics_from_storage(path, in_degrees=True)
    assert q[:, 0].tolist() == [10.0, -40.0, 30.0]


def test_missing_joint_column_lists_labels(tmp_path):
    path = tmp_path / "partial.mot"
    write_storage(path, [0.0, 0.01], {"knee_angle_r": [1.0, 2.0]}, in_degrees=True)
    with pytest.raises(DataError, match="no column for the ankle angle") as e:
        kinematics_from_storage(path)
    assert "ankle_angle_r" in str(e.value) and "knee_angle_r" in str(e.value)


def test_bad_cell_names_line_and_column(tmp_path):
    path = tmp_path / "bad.sto"
    path.write_text("bad\nversion=1\nnRows=2\nnColumns=2\ninDegrees=yes\nendheader\n"
                    "time\tknee\n0\t-40\n0.01\tabc\n")
    with pytest.raises(DataError) as e:
        read_storage(path)
    msg = str(e.value)
    assert str(path) in msg and "line 9 (data row 2)" in msg and "column 'knee'" in msg


def test_header_counts_that_disagree_are_noted_not_refused(tmp_path):
    # OpenSim 4.5 writes nColumns=40 over 32 labels in some analyses; OpenSim reads the table.
    path = tmp_path / "coordinates.sto"
    path.write_text("Coordinates\nversion=1\nnRows=3\nnColumns=40\ninDegrees=yes\nendheader\n"
                    "time\tknee_angle_r\n0\t-40\n0.01\t-41\n")
    header, labels, data = read_storage(path)
    assert labels == ["time", "knee_angle_r"] and data[:, 1].tolist() == [-40.0, -41.0]
    assert len(header["notes"]) == 2
    assert "nRows=3, the file has 2 data rows" in header["notes"][0]
    assert "nColumns=40, the label row (line 7) has 2 columns" in header["notes"][1]
    path.write_text("s\nversion=1\ntime\tx\n0\t1\n")
    with pytest.raises(DataError, match="no 'endheader'"):
        read_storage(path)


def test_row_with_wrong_value_count_is_refused(tmp_path):
    path = tmp_path / "ragged.sto"
    path.write_text("r\nendheader\ntime knee hip\n0 -40 30\n0.01 -41\n")
    with pytest.raises(DataError, match="line 5 has 2 values, the label row .line 3. has 3 columns"):
        read_storage(path)


def test_quaternion_table_is_refused_by_name(tmp_path):
    path = tmp_path / "orientations.sto"
    path.write_text("DataType=Quaternion\nversion=3\nendheader\ntime\ttorso_imu\n0\t0.5,0.4,-0.6,0.2\n")
    with pytest.raises(DataError, match="DataType=Quaternion"):
        read_storage(path)


# ------------------------------------------------------------------ OpenSim's own example files


def test_opensim3_ik_file_gait2354(opensim_data):
    header, labels, data = read_storage(opensim_data / "gait2354_subject01_walk1_ik.mot")
    assert header["name"] == "Coordinates" and header["inDegrees"] is True and header["version"] == 1
    assert header["comments"] == ["Units are S.I. units (second, meters, Newtons, ...)", "Angles are in degrees."]
    assert header["notes"] == [] and data.shape == (73, 24) and labels[10] == "knee_angle_r"
    assert data[0, 0] == 0.4 and data[0, 10] == -55.24623342
    # gait2354's knee is negative in flexion, as ours: kept, not negated.
    t, q = kinematics_from_storage(opensim_data / "gait2354_subject01_walk1_ik.mot")
    assert q[1].min() < -60.0 and q[1].max() < 10.0
    np.testing.assert_array_equal(q[1], data[:, 10])


def test_opensim_id_file_gait2354(opensim_data):
    header, labels, data = read_storage(opensim_data / "gait2354_inverse_dynamics.sto")
    assert header["name"] == "Inverse Dynamics Generalized Forces" and header["inDegrees"] is False
    assert labels[7] == "hip_flexion_r_moment" and data.shape == (73, 24)
    assert data[0, 7] == 25.83422421


def test_opensim_tutorial_file_with_wrong_nrows(opensim_data):
    header, labels, data = read_storage(opensim_data / "crouch1.mot")
    assert data.shape[0] == 119 and header["nRows"] == 120
    assert "nRows=120, the file has 119 data rows" in header["notes"][0]


def test_opensim4_table_with_empty_first_line_and_trailing_tabs(opensim_data):
    header, labels, data = read_storage(opensim_data / "moco_emg.sto")
    assert header["name"] is None and header["version"] == 3 and header["inDegrees"] is None
    assert header["OpenSimVersion"].startswith("4.3")
    assert labels == ["time", "soleus", "gastrocnemius", "tibialis_anterior", "hamstrings", "biceps_femoris",
                      "vastus", "rectus_femoris", "gluteus"]
    assert data.shape == (235, 9) and data[0, 0] == 0.83
    header, labels, data = read_storage(opensim_data / "muscle_emg.sto")
    assert header["name"] == "muscle_emg" and header["nRows"] == 11 and header["notes"] == []
    assert labels == ["time", "BIClong.activation"] and data[8].tolist() == [0.8, 1.0]


def test_knee_sign_follows_the_opensim_model(opensim_data):
    # Rajagopal-type model (Moco example): knee_angle_r positive in flexion -> negated.
    _, q = kinematics_from_storage(opensim_data / "moco_coordinates.mot")
    assert q[1].max() <= 0.0 and q[1].min() < -60.0
    # gait10dof18musc: negative in flexion -> kept (up to 4.9 deg of hyperextension in the file).
    _, q = kinematics_from_storage(opensim_data / "gait10dof18musc_subject01_walk_IK.mot")
    assert q[1].min() < -60.0 and 4.9 < q[1].max() < 5.0
    assert knee_sign_from_data([1.0, 70.0]) == -1.0 and knee_sign_from_data([2.0, -70.0]) == 1.0


def test_knee_sign_of_a_standing_trial_must_be_given(tmp_path):
    path = tmp_path / "stand.mot"
    write_storage(path, [0.0, 0.01], {"ankle_angle_r": [2.0, 2.0], "knee_angle_r": [3.0, 4.0],
                                      "hip_flexion_r": [5.0, 5.0]}, in_degrees=True)
    with pytest.raises(DataError, match="cannot tell whether the OpenSim model's knee") as e:
        kinematics_from_storage(path)
    assert str(path) in str(e.value) and "'knee_angle_r'" in str(e.value)
    _, q = kinematics_from_storage(path, knee_sign=-1.0)
    assert q[1].tolist() == [-3.0, -4.0]


def test_simm_motion_file_without_in_degrees_is_in_degrees(tmp_path):
    # the header of opensim-models' Gait2392 OutputReference/subject01_walk1_ik.mot
    path = tmp_path / "simm.mot"
    path.write_text("first trial\nnRows=2\nnColumns=4\n\n# SIMM Motion File Header:\nname first trial\n"
                    "datacolumns 4\ndatarows 2\notherdata 1\nrange 0.0 0.01\nendheader\n"
                    "time\tankle_angle_r\tknee_angle_r\thip_flexion_r\n0\t5\t-30\t20\n0.01\t6\t-31\t21\n")
    header, _, _ = read_storage(path)
    assert header["inDegrees"] is None and header["simm"] is True
    assert angles_in_degrees(header, str(path)) == (True, f"{path}: a SIMM motion file without inDegrees: its "
                                                          "angles are taken in degrees (SIMM's unit)")
    _, q = kinematics_from_storage(path)
    assert q[:, 1].tolist() == [6.0, -31.0, 21.0]


def test_degrees_under_a_radians_header_are_refused(tmp_path):
    # OpenSim 3's RRA Kinematics_q.sto: inDegrees=no over degrees (knee -17.99 at the first row)
    path = tmp_path / "rra_q.sto"
    path.write_text("Coordinates\nversion=1\nnRows=2\nnColumns=4\ninDegrees=no\nendheader\n"
                    "time\tankle_angle_r\tknee_angle_r\thip_flexion_r\n"
                    "0.5\t-0.81\t-17.99\t18.96\n0.501\t-0.81\t-17.61\t18.93\n")
    with pytest.raises(DataError, match="column 'knee_angle_r' reaches -17.99 at data row 1, more than a turn") as e:
        kinematics_from_storage(path)
    assert "inDegrees=yes" in str(e.value)

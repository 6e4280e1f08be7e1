"""Trial CSV: exact round trips and one test per kind of bad input.

Every error must name the file, the column, the first offending data row
(1-based) and its time.
"""

import gzip

import numpy as np
import pytest

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.trials.trial import Trial, load_trial, save_trial

RATE = 100.0


def make_trial(n=200, **kw):
    rng = np.random.default_rng(1)
    t = np.arange(n) / RATE
    w = 2 * np.pi * 0.5
    angles = np.array([10 + 5 * np.sin(w * t), -40 + 10 * np.sin(w * t), 30 + 8 * np.cos(w * t)])
    platform = np.array([0.04 * np.sin(w * t), 0.03 * np.cos(w * t), 0.05 * np.sin(2 * w * t)])
    emg = rng.uniform(0.0, 1.0, (7, n))          # awkward doubles: tests exact repr round trip
    return Trial.from_arrays(t, platform, angles, emg, name="demo", **kw)


def full_trial(n=200):
    rng = np.random.default_rng(2)
    t = np.arange(n) / RATE
    met = np.full(n, np.nan)
    met[::50] = rng.normal(300.0, 20.0, met[::50].size)
    return make_trial(
        n, torque=rng.normal(0, 50, (3, n)), metabolic_power=met,
        derivatives={"ankle_vel": rng.normal(size=n), "platform_pitch_acc": rng.normal(size=n)},
        extra={"marker_gap": rng.normal(size=n), "phase": np.where(t < 1, "pre", "post")})


def assert_same(a, b):
    for (ka, va), (kb, vb) in zip(a.columns().items(), b.columns().items()):
        assert ka == kb
        if va.dtype.kind == "f":
            assert np.array_equal(va, vb, equal_nan=True), ka
        else:
            assert list(va) == list(vb), ka


@pytest.mark.parametrize("suffix", [".csv", ".csv.gz"])
def test_round_trip_exact(tmp_path, suffix):
    tr = full_trial()
    path = tmp_path / f"S1_pitch{suffix}"
    save_trial(tr, path)
    back = load_trial(path)
    assert back.name == "S1_pitch" and back.source == str(path)
    assert_same(tr, back)
    assert back.rate == pytest.approx(RATE, rel=1e-12) and back.dt == pytest.approx(0.01)
    assert np.isnan(back.metabolic_power).sum() == 196      # sparse cells stay empty
    assert list(back.extra) == ["marker_gap", "phase"]
    if suffix == ".csv.gz":
        with gzip.open(path, "rt") as f:
            assert f.readline().startswith("time,platform_x,platform_y,platform_pitch,ankle")


def test_minimal_trial_round_trip(tmp_path):
    tr = make_trial()
    save_trial(tr, tmp_path / "m.csv")
    back = load_trial(tmp_path / "m.csv")
    assert back.torque is None and back.metabolic_power is None and back.derivatives == {}
    assert_same(tr, back)


def write_csv(tmp_path, tr, edit=None, name="bad.csv"):
    """Write tr, then apply edit(header, rows) to the text cells."""
    path = tmp_path / name
    save_trial(tr, path)
    lines = path.read_text().splitlines()
    header, rows = lines[0].split(","), [r.split(",") for r in lines[1:]]
    if edit:
        header, rows = edit(header, rows)
    path.write_text("\n".join([",".join(header)] + [",".join(r) for r in rows]) + "\n")
    return str(path)


def set_cell(column, row, value):
    def edit(header, rows):
        rows[row - 1][header.index(column)] = value
        return header, rows
    return edit


def error_of(path):
    with pytest.raises(DataError) as e:
        load_trial(path)
    return str(e.value)


def test_missing_required_column(tmp_path):
    def drop(header, rows):
        j = header.index("emg_TA")
        return header[:j] + header[j + 1:], [r[:j] + r[j + 1:] for r in rows]
    path = write_csv(tmp_path, make_trial(), drop)
    msg = error_of(path)
    assert path in msg and "missing required column(s) emg_TA" in msg


@pytest.mark.parametrize("value", ["", "nan", "NaN"])
def test_nan_or_empty_in_required_column(tmp_path, value):
    path = write_csv(tmp_path, make_trial(), set_cell("knee", 37, value))
    msg = error_of(path)
    assert path in msg and "column 'knee'" in msg and "data row 37 (time 0.36 s)" in msg


def test_non_numeric_cell(tmp_path):
    path = write_csv(tmp_path, make_trial(), set_cell("platform_y", 12, "0.01m"))
    msg = error_of(path)
    assert path in msg and "column 'platform_y'" in msg and "data row 12 (time 0.11 s)" in msg
    assert "'0.01m' is not a number" in msg


def test_non_numeric_metabolic_power(tmp_path):
    path = write_csv(tmp_path, full_trial(), set_cell("metabolic_power", 3, "n/a"))
    msg = error_of(path)
    assert "column 'metabolic_power'" in msg and "data row 3 (time 0.02 s)" in msg


def test_non_increasing_time(tmp_path):
    path = write_csv(tmp_path, make_trial(), set_cell("time", 81, "0.79"))
    msg = error_of(path)
    assert path in msg and "column 'time'" in msg and "data row 81" in msg
    assert "does not increase" in msg


def test_non_uniform_time(tmp_path):
    # A 1 ms jitter on one sample: both neighbouring steps are off; the first is reported.
    path = write_csv(tmp_path, make_trial(), set_cell("time", 120, "1.191"))
    msg = error_of(path)
    assert path in msg and "column 'time'" in msg and "data row 120 (time 1.191 s)" in msg
    assert "uniform" in msg and "resample" in msg


def test_tiny_rounding_in_time_is_accepted(tmp_path):
    # 1e-9 s on a 10 ms step is below the 1e-6 dt tolerance.
    path = write_csv(tmp_path, make_trial(), set_cell("time", 50, repr(0.49 + 1e-9)))
    assert load_trial(path).n_samples == 200


def test_angle_outside_geometry_range(tmp_path):
    # more than 10 deg past the range (where the extended muscle paths end being trusted): refused
    path = write_csv(tmp_path, make_trial(), set_cell("knee", 30, "15.0"))
    msg = error_of(path)
    assert path in msg and "column 'knee'" in msg and "data row 30 (time 0.29 s)" in msg
    assert "[-120, 0] deg" in msg and "negative in flexion" in msg and "more than 10 deg" in msg
    # 5 deg past it: read as it is
    assert load_trial(write_csv(tmp_path, make_trial(), set_cell("knee", 30, "5.0"), "ok.csv")).angles_deg[1, 29] == 5.0


def test_a_motion_partly_past_the_range_is_prepared_and_reported():
    # a hip that dips to -14 deg (4 deg past the fitted range) for part of the trial: prepared for
    # calibration (the paths extended), with the share of samples outside in geometry_range
    from nmsk_ocp.estimation.calibration_setup import prepare_trial
    from nmsk_ocp.physics.geometry import range_warnings
    n = 400
    t = np.arange(n) / RATE
    angles = np.array([np.full(n, 5.0), np.full(n, -30.0), 2.0 - 16.0 * np.sin(2 * np.pi * 0.25 * t) ** 2])
    tr = Trial.from_arrays(t, np.zeros((3, n)), angles, np.full((7, n), 0.1), name="dip")
    prepared = prepare_trial(tr, cutoff_hz=6.0)
    rep = prepared.geometry_range["hip"]
    expected = float(np.mean(angles[2] < -10.0))
    assert abs(rep["outside"] - expected) < 0.02 and 3.9 < rep["worst_deg"] < 4.1, rep
    assert prepared.geometry_range["knee"]["outside"] == 0.0
    assert "dip: hip outside the geometry's fitted range" in range_warnings(prepared.geometry_range, "dip")[0]


def test_emg_outside_range(tmp_path):
    path = write_csv(tmp_path, make_trial(), set_cell("emg_VAS", 150, "2.7"))
    msg = error_of(path)
    assert path in msg and "column 'emg_VAS'" in msg and "data row 150 (time 1.49 s)" in msg
    assert "MVC-normalized" in msg
    path = write_csv(tmp_path, make_trial(), set_cell("emg_SOL", 2, "-0.2"), name="neg.csv")
    assert "column 'emg_SOL', data row 2" in error_of(path)


def test_partial_torque_columns(tmp_path):
    def drop_hip_torque(header, rows):
        j = header.index("torque_hip")
        return header[:j] + header[j + 1:], [r[:j] + r[j + 1:] for r in rows]
    path = write_csv(tmp_path, full_trial(), drop_hip_torque)
    msg = error_of(path)
    assert "torque_hip" in msg and "set of three" in msg


def test_row_with_wrong_number_of_cells(tmp_path):
    def cut(header, rows):
        rows[9] = rows[9][:-1]
        return header, rows
    msg = error_of(write_csv(tmp_path, make_trial(), cut))
    assert "data row 10 (line 11 of the file)" in msg


def test_from_arrays_validates_and_accepts_mappings():
    t = np.arange(50) / 50.0
    angles = {"hip": np.full(50, 30.0), "knee": np.full(50, -40.0), "ankle": np.full(50, 20.0)}
    emg = {m: np.full(50, 0.2) for m in MUSCLES}
    tr = Trial.from_arrays(t, np.zeros((3, 50)), angles, emg)
    assert tr.angles_deg[:, 0].tolist() == [20.0, -40.0, 30.0]       # JOINTS order
    assert tr.rate == pytest.approx(50.0)
    bad = dict(angles, hip=np.full(50, 120.0))
    with pytest.raises(DataError, match=r"column 'hip', data row 1 \(time 0 s\)"):
        Trial.from_arrays(t, np.zeros((3, 50)), bad, emg, name="gen")
    with pytest.raises(DataError, match=r"shape \(3, N\)"):
        Trial.from_arrays(t, np.zeros((2, 50)), angles, emg)


def test_slice_keeps_times_and_values():
    tr = full_trial()
    part = tr.slice(0.5, 1.0)
    assert part.time[0] == pytest.approx(0.5) and part.time[-1] == pytest.approx(1.0)
    assert part.n_samples == 51
    i0 = 50
    assert np.array_equal(part.emg, tr.emg[:, i0:i0 + 51])
    assert np.array_equal(part.derivatives["ankle_vel"], tr.derivatives["ankle_vel"][i0:i0 + 51])
    assert list(part.extra["phase"][:2]) == ["pre", "pre"] and part.extra["phase"][-1] == "post"
    with pytest.raises(DataError, match="holds 0 samples"):
        tr.slice(5.0, 6.0)


def test_joint_order_is_names_order(tmp_path):
    tr = make_trial()
    save_trial(tr, tmp_path / "o.csv")
    header = (tmp_path / "o.csv").read_text().splitlines()[0].split(",")
    assert header[4:7] == list(JOINTS) and header[7:14] == [f"emg_{m}" for m in MUSCLES]


def test_trial_as_trajectory_and_back():
    """The trajectory view is SI (angles and their derivative columns in rad), the way back the
    trial format (deg); the deck, the torques and the numeric extras keep their values."""
    tr = full_trial()
    traj = tr.to_trajectory()
    assert traj.unit("knee") == "rad" and traj.unit("ankle_vel") == "rad/s"
    np.testing.assert_array_equal(traj["knee"], np.radians(tr.angles_deg[1]))
    np.testing.assert_array_equal(traj["ankle_vel"], np.radians(tr.derivatives["ankle_vel"]))
    np.testing.assert_array_equal(traj.platform, tr.platform)
    np.testing.assert_array_equal(traj["platform_pitch_acc"], tr.derivatives["platform_pitch_acc"])
    np.testing.assert_array_equal(traj.rows([f"joint_torque_{j}" for j in JOINTS]), tr.torque)
    assert "phase" not in traj and "marker_gap" in traj            # text extras have no SI column
    back = Trial.from_trajectory(traj)
    np.testing.assert_array_max_ulp(back.angles_deg, tr.angles_deg, maxulp=2)
    np.testing.assert_array_max_ulp(back.derivatives["ankle_vel"], tr.derivatives["ankle_vel"], maxulp=2)
    for a, b in ((back.platform, tr.platform), (back.emg, tr.emg), (back.torque, tr.torque),
                 (back.extra["marker_gap"], tr.extra["marker_gap"])):
        assert np.array_equal(a, b)
    assert np.array_equal(back.metabolic_power, tr.metabolic_power, equal_nan=True)
    assert set(back.derivatives) == {"ankle_vel", "platform_pitch_acc"}
    no_emg = traj.slice(0.0, 1.0)
    for m in MUSCLES:
        no_emg.trajectories.pop(f"emg_{m}")
    with pytest.raises(DataError, match="needs the EMG envelopes"):
        Trial.from_trajectory(no_emg)
    assert Trial.from_trajectory(no_emg, emg=np.zeros((7, no_emg.time.size))).n_samples == 101

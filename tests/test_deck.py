"""Deck motion: analytic chirp/multisine derivatives, Table 3.4 profiles,
configuration, trial tables, and the Table 3.3 platform-limit report."""

import numpy as np
import pytest

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK
from nmsk_ocp.deck.motion import PLATFORM_LIMITS, PROFILES, Chirp, DeckMotion, check_platform_limits
from nmsk_ocp.trials.trial import Trial

IX = {n: i for i, n in enumerate(DECK)}


def central_differences(f, t, h):
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize("deck", [PROFILES["surge_chirp"], PROFILES["combined"]],
                         ids=["chirp", "multisine"])
def test_analytic_derivatives_match_finite_differences(deck):
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(1.0, deck.duration - 1.0, 50))
    h = 1e-4
    d = deck.evaluate(t)
    for col in DECK[:3]:
        x = lambda s, c=col: deck.evaluate(s)[IX[c]]          # noqa: E731
        v = lambda s, c=col: deck.evaluate(s)[IX[c + "_vel"]]  # noqa: E731
        scale_v = max(np.abs(d[IX[col + "_vel"]]).max(), 1e-12)
        scale_a = max(np.abs(d[IX[col + "_acc"]]).max(), 1e-12)
        np.testing.assert_allclose(d[IX[col + "_vel"]], central_differences(x, t, h),
                                   atol=1e-6 * scale_v)
        np.testing.assert_allclose(d[IX[col + "_acc"]], central_differences(v, t, h),
                                   atol=1e-6 * scale_a)


def test_chirp_velocity_uses_instantaneous_frequency():
    c = Chirp(amplitude=0.03, f0=0.01, kf=0.0079)
    # At a zero crossing of the phase, sin = 0 and cos = +-1: |v| = 2 pi (f0 + kf t) A.
    t = 150.0
    f = 0.01 + 0.0079 * t
    phase = 2 * np.pi * (0.01 * t + 0.5 * 0.0079 * t**2)
    x, v, a = c.evaluate(np.array([t]))
    assert v[0] == pytest.approx(2 * np.pi * f * 0.03 * np.cos(phase), rel=1e-12)
    assert a[0] == pytest.approx(-(2 * np.pi * f) ** 2 * 0.03 * np.sin(phase)
                                 + 2 * np.pi * 0.0079 * 0.03 * np.cos(phase), rel=1e-12)


@pytest.mark.parametrize("name,col,peak", [
    ("pitch_chirp", "platform_pitch_acc", 4.25),    # rad/s^2 (243 deg/s^2)
    ("surge_chirp", "platform_x_acc", 5.77),        # m/s^2 (0.59 g)
    ("heave_chirp", "platform_y_acc", 2.98),        # m/s^2 (0.3 g)
])
def test_table_3_4_chirp_peak_accelerations(name, col, peak):
    deck = PROFILES[name]
    assert deck.duration == 200.0
    t = np.linspace(0.0, 200.0, 400001)
    a = deck.evaluate(t)[IX[col]]
    assert np.abs(a).max() == pytest.approx(peak, rel=0.01)
    # ... reached near the end, where the instantaneous frequency is highest.
    assert t[np.argmax(np.abs(a))] > 195.0
    # The other two axes stay still (rows in names.DECK order).
    base = col[: -len("_acc")]
    d = deck.evaluate(t[::1000])
    for c in DECK:
        assert np.any(d[IX[c]] != 0) == c.startswith(base), c


def test_combined_profile_matches_table_3_4():
    deck = PROFILES["combined"]
    assert deck.duration == 100.0
    t = np.linspace(0.0, 100.0, 200001)
    d = deck.evaluate(t)
    assert np.abs(d[IX["platform_pitch_acc"]]).max() == pytest.approx(1.0, rel=1e-3)
    assert np.abs(d[IX["platform_x_acc"]]).max() == pytest.approx(0.55, rel=1e-3)
    assert np.abs(d[IX["platform_y_acc"]]).max() == pytest.approx(0.59, rel=1e-3)
    # w0 = 2 pi / 100 s: the profile is periodic over the trial.
    np.testing.assert_allclose(d[:, 0], d[:, -1], atol=1e-12)
    # Reproducible: the same seed gives the same phases.
    again = DeckMotion.multisine(100.0, peak_acceleration={"pitch": 1.0, "surge": 0.55,
                                                           "heave": 0.59}, seed=2024)
    assert again.pitch == deck.pitch


def test_presets_respect_platform_limits():
    for name, deck in PROFILES.items():
        report = check_platform_limits(deck)
        assert report.ok, f"{name}: {report}"
    # The thesis chirps were designed at the velocity limits: 29.95 deg/s, 0.2997 m/s.
    usage = check_platform_limits(PROFILES["pitch_chirp"]).usage
    assert usage[("pitch", "velocity")] == pytest.approx(2 * np.pi * 0.064 * 1.3 / np.radians(30),
                                                         rel=1e-6)


def test_limit_report_on_profile_breaking_limits():
    # Heave 0.2 m at 0.5 Hz: displacement > 0.18 m first when sin(pi t) = 0.9; velocity
    # 0.2 pi = 0.63 m/s > 0.3 m/s already at t = 0; acceleration 0.2 pi^2 = 1.97 m/s^2 < 0.5 g.
    deck = DeckMotion.chirp("heave", 0.2, f0=0.5, kf=0.0, duration=4.0)
    rep = check_platform_limits(deck, rate=10000.0)
    assert not rep.ok
    found = {(v.axis, v.quantity): v for v in rep.violations}
    assert set(found) == {("heave", "displacement"), ("heave", "velocity")}
    disp = found[("heave", "displacement")]
    assert disp.limit == 0.18 and abs(disp.worst) == pytest.approx(0.2, rel=1e-6)
    assert disp.first_time == pytest.approx(np.arcsin(0.9) / np.pi, abs=2e-4)
    assert found[("heave", "velocity")].first_time == 0.0
    assert rep.usage[("heave", "acceleration")] == pytest.approx(0.2 * np.pi**2 / (0.5 * 9.80665),
                                                                 rel=1e-6)
    text = str(rep)
    assert "breaks 2" in text and "heave displacement: limit ±0.18 m" in text
    assert f"first broken at t = {disp.first_time:.3f} s" in text


def test_limit_report_pitch_velocity_in_degrees():
    # The pitch chirp with A = 0.1 rad passes 30 deg/s when 2 pi A (f0 + kf t) = 30 deg/s,
    # i.e. t = 127.6 s; the first sample above is at the next crest of cos(phase).
    deck = DeckMotion.chirp("pitch", 0.1, f0=0.01, kf=0.00645, duration=200.0)
    rep = check_platform_limits(deck)
    (v,) = rep.violations
    assert (v.axis, v.quantity) == ("pitch", "velocity")
    assert 127.6 < v.first_time < 128.5 and v.worst_time > 199.0
    assert "limit ±30 deg/s" in str(v) and v.limit == PLATFORM_LIMITS["pitch"][1]


def test_limits_of_an_array_need_times():
    t = np.linspace(0, 1, 11)
    arr = np.zeros((9, 11))
    arr[IX["platform_x_acc"]] = 7.0                       # > 0.6 g
    rep = check_platform_limits(arr, t)
    assert [(v.axis, v.quantity) for v in rep.violations] == [("surge", "acceleration")]
    assert "0.7138 g" in str(rep) or "+0.7138 g" in str(rep)
    with pytest.raises(DataError, match="times t are needed"):
        check_platform_limits(arr)


def test_evaluate_is_not_extrapolated_and_still_is_zero():
    with pytest.raises(DataError, match=r"defined on \[0, 10\] s"):
        PROFILES["surge_chirp"].truncated(10.0).evaluate([10.5])
    assert np.all(DeckMotion.still(3.0).evaluate(np.linspace(0, 3, 7)) == 0.0)


def test_from_config_forms_and_errors():
    c = DeckMotion.from_config({"profile": "chirp", "heave_amplitude": 0.05, "f0": 0.2, "kf": 0.1,
                                "duration": 10.0})
    assert c.heave == Chirp(0.05, 0.2, 0.1) and c.duration == 10.0
    c = DeckMotion.from_config({"profile": "chirp", "axis": "pitch", "amplitude": 0.02, "f0": 0.1,
                                "kf": 0.0, "duration": 5.0})
    assert c.pitch.amplitude == 0.02
    assert DeckMotion.from_config({"profile": "preset", "name": "pitch_chirp",
                                   "duration": 30.0}).duration == 30.0
    assert DeckMotion.from_config({"profile": "heave_chirp"}).heave.kf == 0.0079
    m = DeckMotion.from_config({"profile": "multisine", "duration": 50.0,
                                "peak_acceleration": {"surge": 0.3}, "harmonics": [5, 10, 15],
                                "seed": 1})
    a = m.evaluate(np.arange(0, 50, 1e-3))[IX["platform_x_acc"]]
    assert np.abs(a).max() == pytest.approx(0.3, rel=1e-9)
    assert DeckMotion.from_config({"profile": "still", "duration": 2.0}).duration == 2.0
    with pytest.raises(DataError, match="unknown key 'amplitdue'.*did you mean 'amplitude'"):
        DeckMotion.from_config({"profile": "chirp", "axis": "surge", "amplitdue": 0.1, "f0": 0.1,
                                "kf": 0.1, "duration": 1.0})
    with pytest.raises(DataError, match="did you mean 'multisine'"):
        DeckMotion.from_config({"profile": "multisin", "duration": 1.0})
    with pytest.raises(DataError, match="unknown key 'seed'"):
        DeckMotion.from_config({"profile": "chirp", "seed": 1})
    with pytest.raises(DataError, match="did you mean 'surge'"):
        DeckMotion.chirp("surg", 0.1, f0=0.1, kf=0.0, duration=1.0)


def test_from_trial_sampled_table():
    t = np.arange(0, 20.0001, 0.01)
    chirp = Chirp(0.04, 0.1, 0.02)
    x, v, a = chirp.evaluate(t)
    tr = Trial.from_arrays(t, np.array([x, 0 * t, 0 * t]),
                           np.tile([[10.0], [-40.0], [30.0]], t.size), np.zeros((7, t.size)))
    deck = DeckMotion.from_trial(tr)
    te = np.linspace(1.0, 19.0, 333)                           # between samples
    d = deck.evaluate(te)
    xe, ve, ae = chirp.evaluate(te)
    np.testing.assert_allclose(d[IX["platform_x"]], xe, atol=1e-9)
    np.testing.assert_allclose(d[IX["platform_x_vel"]], ve, atol=1e-7)
    np.testing.assert_allclose(d[IX["platform_x_acc"]], ae, atol=1e-5)
    # Given derivative columns are interpolated themselves.
    tr2 = Trial.from_arrays(t, tr.platform, tr.angles_deg, tr.emg,
                            derivatives={"platform_x_vel": v, "platform_x_acc": a})
    d2 = DeckMotion.from_trial(tr2).evaluate(te)
    np.testing.assert_allclose(d2[IX["platform_x_acc"]], ae, atol=1e-9)


def test_deck_pose_is_a_deck_motion():
    """A recorded deck pose becomes the one DeckMotion: splines through its samples, still when at rest."""
    from nmsk_ocp.recording.deck_pose import DeckPose, still_deck
    t = np.arange(0, 5.0001, 0.01)
    chirp = Chirp(0.03, 0.2, 0.1)
    x, v, a = chirp.evaluate(t)
    pose = DeckPose(t, x, 0.5 * x, 0.1 * x, None, "test log")
    deck = pose.to_deck_motion()
    assert (deck.start, deck.end, deck.name) == (0.0, 5.0, "test log")
    np.testing.assert_allclose(deck.evaluate(t)[:3], pose.as_rows(), atol=1e-15)
    te = np.linspace(0.5, 4.5, 77)
    np.testing.assert_allclose(deck.evaluate(te)[IX["platform_x_vel"]], chirp.evaluate(te)[1], atol=1e-7)
    still = still_deck(t + 2.0).to_deck_motion()
    assert still == DeckMotion.still(still.duration, name=still.name, start=2.0)     # Zero axes
    assert still.duration == pytest.approx(5.0, abs=1e-12)
    assert not np.any(still.evaluate(t + 2.0))
    with pytest.raises(DataError, match="six or more"):
        DeckPose(t[:3], x[:3], x[:3], x[:3]).to_deck_motion()

"""The first calibration a newcomer runs works: every muscle the report calls determined is
within 5% of the scale the data were generated with, and no held-out error rises. And the MAP
fit with a Gaussian prior is the precision-weighted combination of data and prior."""

from __future__ import annotations

import json
import os

import pytest

from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.estimation.calibration_job import load_config, run_calibration

ROOT = os.path.join(os.path.dirname(__file__), "..")
DEMO = os.path.join(ROOT, "nmsk_ocp", "data", "demo", "S1")


def _run(tmp_path, changes=None):
    cfg = load_config(os.path.join(ROOT, "configs", "calibrate_demo.yaml"))
    cfg["out"] = str(tmp_path)
    for key, value in (changes or {}).items():
        cfg[key] = value
    return run_calibration(cfg, progress=False, show_summary=False)


def test_the_quick_start_calibration_recovers_every_determined_muscle(tmp_path):
    summary = _run(tmp_path).summary
    truth = json.load(open(os.path.join(DEMO, "S1_squat.truth.json")))["fiso_scale"]
    determined = [m for m in MUSCLES if f"{m}.Fiso" not in summary["not_identifiable"]
                  and f"{m}.Fiso" not in summary["at_bounds"]]
    assert len(determined) >= 4, summary["not_identifiable"]
    # the README's claim: within 3 % (measured: 0.1-2.2 %), and the muscles it flags are the ones
    # it gets least right
    error = {m: abs(summary["scale"][m] / truth[m] - 1) for m in MUSCLES}
    for m in determined:
        assert error[m] < 0.03, (m, error[m])
    flagged = [m for m in MUSCLES if m not in determined]
    assert flagged and min(error[m] for m in flagged) > max(error[m] for m in determined), error
    for t in summary["validation"]:
        for j in JOINTS:
            assert summary["rmse"][t][j] <= summary["rmse_nominal"][t][j], (t, j)
    assert summary["held_out_worse"] == []
    # auto: Winter's residual analysis per trial, recorded with its reason
    assert summary["cutoff_hz"] == {"S1_squat": 6.09, "S1_surge_chirp": 2.89, "S1_combined": 2.35}
    assert summary["cutoff_reason"]["S1_squat"].startswith("6.09 Hz by Winter's residual analysis")


def test_a_gaussian_prior_gives_the_conjugate_posterior(tmp_path):
    others = [m for m in MUSCLES if m != "RF"]
    free = [{"parameter": "Fiso", "muscles": others, "bounds": [0.5, 1.5]},
            {"parameter": "Fiso", "muscles": ["RF"], "bounds": [0.5, 1.5]}]
    plain = _run(tmp_path / "plain", {"calibrate": free}).summary
    prior = {"mean": 1.0, "sd": 0.1}
    post = _run(tmp_path / "map", {"calibrate": [free[0], {**free[1], "prior": prior}]}).summary
    x, se = plain["scale"]["RF"], plain["standard_error"]["RF.Fiso"]
    # the Gaussian conjugate: precisions add, the mean is precision-weighted (the other scales
    # move a little with RF, so allow a few percent of the shift)
    w_data, w_prior = 1 / se**2, 1 / prior["sd"] ** 2
    expected = (w_data * x + w_prior * prior["mean"]) / (w_data + w_prior)
    assert post["scale"]["RF"] == pytest.approx(expected, abs=0.05 * abs(expected - x) + 1e-3)
    assert post["standard_error"]["RF.Fiso"] == pytest.approx((w_data + w_prior) ** -0.5, rel=0.05)
    assert post["priors"]["RF.Fiso"]["mean"] == 1.0 and post["prior_weight"] > 0


def test_a_held_out_joint_made_worse_is_said():
    from nmsk_ocp.estimation.calibration_job import held_out_worse
    summary = {"validation": ["walk"], "rmse": {"walk": {"ankle": 3.0, "knee": 12.0, "hip": 21.9}},
               "rmse_nominal": {"walk": {"ankle": 4.0, "knee": 12.0, "hip": 16.0}}}
    lines = held_out_worse(summary)
    assert len(lines) == 1 and lines[0].startswith("walk: the held-out hip error rose from 16.0 to 21.9 N m")

"""Calibration: recovery of known Fiso scales from data the model itself generated, bounds,
gradients against finite differences, identifiability, config errors, outputs."""

import json

import numpy as np
import pytest
import yaml

import nmsk_ocp as nm
from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.estimation.calibration import Calibration, free_parameters, prepare_trial
from nmsk_ocp.model.subject import Subject
from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial, truth_model

SUBJECT = Subject(name="T1", sex="M", height=1.75, mass=75.0)
SCALES = {"GLU": 1.2, "RF": 0.85, "VAS": 1.1, "BF": 0.9, "TA": 1.15, "GAS": 0.8, "SOL": 1.05}
QUIET = NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0)


@pytest.fixture(scope="module")
def clean_data():
    truth = truth_model(SUBJECT, "consistent", fiso_scale=SCALES)
    squat, _ = generate_trial(truth, TrialSpec("squat", "squat", duration=6.0), noise=QUIET, seed=3)
    sway, _ = generate_trial(truth, TrialSpec("sway", "sway", duration=6.0, deck={"profile": "combined"}),
                             noise=QUIET, seed=4)
    return truth, squat, sway


def test_recovers_known_scales_within_2_percent(clean_data):
    _, squat, sway = clean_data
    model = nm.build_model("consistent", SUBJECT)
    trials = [prepare_trial(squat, model), prepare_trial(sway, model)]
    res = Calibration(model, trials).solve()
    for m in MUSCLES:
        assert abs(res.scale[m] - SCALES[m]) < 0.02 * SCALES[m], (m, res.scale[m], SCALES[m])
    # noise-free data: the error falls to the truth model's own (the kinematics pipeline's
    # filtering and spline ends), far below the nominal model's
    from nmsk_ocp.estimation.calibration import rmse_table
    truth, _, _ = clean_data
    floor = rmse_table(truth, trials[:1])["squat"]
    for j, v in res.rmse_after["squat"].items():
        assert v <= 1.02 * floor[j] + 0.01, (j, v, floor[j])
    assert max(res.rmse_before["squat"].values()) > 10 * max(floor.values())


def test_bounds_are_respected_and_reported(clean_data):
    _, squat, _ = clean_data
    model = nm.build_model("consistent", SUBJECT)
    free = free_parameters(model, [{"parameter": "Fiso", "bounds": [0.95, 1.05]}])
    res = Calibration(model, [prepare_trial(squat, model)], free).solve()
    on_bound = 0
    for m in MUSCLES:
        v = res.scale[m]
        assert 0.95 - 1e-12 <= v <= 1.05 + 1e-12     # (scale = calibrated / nominal, rounding only)
        at = min(v - 0.95, 1.05 - v) < 1e-4
        assert (f"{m}.Fiso" in res.at_bounds) == at, (m, v, res.at_bounds)
        on_bound += at
    assert on_bound >= 2        # the truth (0.8 .. 1.2) lies outside these bounds
    free_all = free_parameters(model)
    wide = Calibration(model, [prepare_trial(squat, model)], free_all).solve()
    assert res.cost > wide.cost


def test_cost_gradient_matches_finite_differences(clean_data):
    _, squat, _ = clean_data
    model = nm.build_model("consistent", SUBJECT)
    free = free_parameters(model, [{"parameter": "Fiso"}, {"parameter": "delay", "per_muscle": False,
                                                            "bounds": [0.0, 0.15]}])
    cal = Calibration(model, [prepare_trial(squat, model)], free)
    _, resid, jac, _, _ = cal._build()
    lo, w = cal._scaling()          # the solver's variables: z in [0, 1], x = lo + w z
    x = (np.array([1.1, 0.9, 1.05, 0.95, 1.0, 1.02, 0.97, 0.043]) - lo) / w
    r = np.array(resid(x)[0]).ravel()
    grad = np.array(jac(x)).T @ r                       # gradient of 0.5 |r|^2 from CasADi's Jacobian
    cost = lambda z: 0.5 * float(np.sum(np.array(resid(z)[0]) ** 2))  # noqa: E731
    for j in range(x.size):
        h = 1e-6
        d = np.zeros_like(x)
        d[j] = h
        fd = (cost(x + d) - cost(x - d)) / (2 * h)
        assert abs(grad[j] - fd) < 1e-4 * max(1.0, abs(fd)), (j, grad[j], fd)


def test_empty_emg_channel_is_not_identifiable(clean_data):
    _, squat, _ = clean_data
    model = nm.build_model("consistent", SUBJECT)
    tr = prepare_trial(squat, model)
    tr.emg = tr.emg.copy()
    tr.emg[MUSCLES.index("BF")] = 0.0
    res = Calibration(model, [tr]).solve()
    assert "BF.Fiso" in res.not_identifiable
    assert "near zero" in res.not_identifiable["BF.Fiso"]
    # the empty channel is BF's alone: no other muscle is blamed for it (with BF's force missing
    # from the fit, the others may still be poorly determined, and are said to be so)
    assert all("near zero" not in why for name, why in res.not_identifiable.items() if name != "BF.Fiso")


def test_calibrated_model_yaml_reopens_with_same_errors(clean_data, tmp_path):
    _, squat, _ = clean_data
    model = nm.build_model("consistent", SUBJECT)
    tr = prepare_trial(squat, model)
    res = Calibration(model, [tr]).solve()
    path = tmp_path / "cal.yaml"
    res.calibrated_parameters().save(path)
    again = nm.build_model(str(path))
    from nmsk_ocp.estimation.calibration import rmse_table
    r = rmse_table(again, [tr])["squat"]
    for j, v in res.rmse_after["squat"].items():
        assert abs(r[j] - v) < 1e-9


def _write_trials(tmp_path, clean_data):
    from nmsk_ocp.model.subject import save_subject
    from nmsk_ocp.trials.trial import save_trial
    _, squat, sway = clean_data
    save_trial(squat, tmp_path / "C.csv")
    save_trial(sway, tmp_path / "V.csv.gz")
    save_subject(SUBJECT, tmp_path / "S.yaml")


def test_cli_flags_write_summary_with_interface_keys(clean_data, tmp_path):
    from nmsk_ocp.cli import main
    _write_trials(tmp_path, clean_data)
    out = tmp_path / "out"
    rc = main(["calibrate", "--subject", str(tmp_path / "S.yaml"), "--trial", str(tmp_path / "C.csv"),
               "--validation", str(tmp_path / "V.csv.gz"), "--out", str(out), "--quiet"])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "Solve_Succeeded"
    assert set(s["scale"]) == set(MUSCLES) and set(s["fiso"]) == set(MUSCLES)
    assert set(s["rmse"]) == {"C", "V"} and set(s["rmse"]["V"]) == {"ankle", "knee", "hip"}
    assert abs(s["fiso"]["VAS"] - 4530.0 * s["scale"]["VAS"]) < 1e-6
    for f in ("model_calibrated.yaml", "table_4_1_fiso.csv", "table_4_2_rmse.csv", "torques_C.png",
              "muscles_V.png", "energetics_C.png", "C_muscle_forces.sto", "report.md"):
        assert (out / f).exists(), f
    nm.load_parameters(str(out / "model_calibrated.yaml"))


@pytest.mark.parametrize("patch, message", [
    ({"trails": ["C.csv"]}, "unknown key 'trails'; did you mean 'trials'"),
    ({"calibrate": [{"parameter": "Fiso", "bounds": [1.5, 0.5]}]}, "bounds \\[1.5, 0.5\\] are empty"),
    ({"calibrate": [{"parameter": "Fsio"}]}, "unknown parameter 'Fsio'; did you mean 'Fiso'"),
    ({"trials": ["missing.csv"]}, "missing.csv does not exist"),
    ({"solver": {"max_iters": 5}}, "unknown key 'solver.max_iters'; did you mean 'max_iter'"),
])
def test_malformed_config_gives_clear_error(clean_data, tmp_path, patch, message):
    from nmsk_ocp.estimation.calibration_job import build_from_config, load_config
    _write_trials(tmp_path, clean_data)
    cfg = {"subject": "S.yaml", "trials": ["C.csv"], "out": "o", **patch}
    path = tmp_path / "cal.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(DataError, match=message):
        c = load_config(str(path))
        model, _, train, _ = build_from_config(c)
        free_parameters(model, c.get("calibrate"))


def test_gauss_newton_terms_are_the_exact_gradient_and_evaluate_the_jacobian_once_per_point():
    import casadi as ca

    from nmsk_ocp.estimation.gauss_newton import GaussNewtonTerms
    # Rosenbrock's residual: J^T r is the exact gradient of 0.5 |r|^2, J^T J its Gauss-Newton Hessian
    x = ca.MX.sym("x", 2)
    r = ca.vertcat(1 - x[0], 10 * (x[1] - x[0] ** 2))
    J = ca.jacobian(r, x)
    terms = GaussNewtonTerms(ca.Function("rJ", [x], [r, J.T]))
    exact = ca.Function("exact", [x], [0.5 * ca.sumsqr(r), ca.gradient(0.5 * ca.sumsqr(r), x), J.T @ J])
    for point in ([-1.2, 1.0], [0.3, -0.7]):
        for got, want in zip(terms(np.array(point)), exact(np.array(point))):
            assert np.allclose(np.array(got), np.array(want), rtol=1e-14, atol=1e-14)
    terms(np.array([0.3, -0.7]))                        # the same point again: served from the last one
    assert terms.evaluations == 2


def test_a_calibration_evaluates_its_jacobian_once_per_point(clean_data):
    _, squat, _ = clean_data
    model = nm.build_model("consistent", SUBJECT)
    cal = Calibration(model, [prepare_trial(squat, model)])
    res = cal.solve()
    # Ipopt asks for the gradient and the Gauss-Newton Hessian at every iterate: one evaluation of
    # (r, J) serves both (line-search trial points need r alone)
    assert res.iterations >= 3 and cal.gauss_newton_terms.evaluations <= res.iterations + 2


def test_a_wall_time_limit_stops_the_solve_and_says_so(clean_data):
    # solver.max_wall_time: a limit far below one iteration's time stops Ipopt with its own status;
    # check=True turns that into an error naming it, check=False returns the point reached
    from nmsk_ocp.base.errors import SolverError
    _, squat, _ = clean_data
    model = nm.build_model("consistent", SUBJECT)
    trials = [prepare_trial(squat, model)]
    stopped = Calibration(model, trials, max_wall_time=1e-6).solve(check=False)
    assert not stopped.success and stopped.status == "Maximum_WallTime_Exceeded", stopped.status
    with pytest.raises(SolverError, match="Maximum_WallTime_Exceeded"):
        Calibration(model, trials, max_wall_time=1e-6).solve()
    assert Calibration(model, trials, max_wall_time=600.0).solve().success

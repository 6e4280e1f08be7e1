"""Calibrating the 7 Fiso scales on a 10 s squat trial at 100 Hz.

Times our path (CasADi NLP, Ipopt, exact Jacobian, Gauss-Newton Hessian) and, in
the same run, scipy's least_squares with finite-difference Jacobians on the
same residual from the same start (what a user without CasADi writes), as a
ratio; then a 4-trial joint fit (squat + surge chirp + combined of S1, and S2's
squat rescaled to S1: four 10-30 s trials). Data: the shipped demo set.

The first calibration of a model in a process also builds the model's Functions
(the activation series over the trial's length, the mapped torques): that is
``first_s``. The ratio compares the steady state, once those are built, which
both paths share: ours (``ipopt_s``: build of the NLP + solve) against scipy's
setup (activations, inverse-dynamics target) + its least squares (``scipy_fd_s``).

    python benchmarks/bench_calibration.py

Last line: {"ipopt_s": ..., "ipopt_iterations": ..., "scipy_fd_s": ..., "ratio": ...,
            "first_s": ..., "joint_fit_4_trials_s": ...}
"""

import json
import os
import sys
import time
from importlib import resources

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

import nmsk_ocp as nm  # noqa: E402
from nmsk_ocp.estimation.calibration import Calibration, load_calibration_trial, parameter_map  # noqa: E402


def demo(*parts):
    return str(resources.files("nmsk_ocp") / "data" / "demo" / os.path.join(*parts))


def main():
    print_machine()
    subject = nm.load_subject(demo("S1", "S1.yaml"))
    model = nm.build_model("consistent", subject)
    squat = load_calibration_trial(demo("S1", "S1_squat.csv.gz"), model)
    print(f"trial: {squat.name}, {squat.n} samples at {1 / squat.dt:.0f} Hz")
    t0 = time.perf_counter()
    Calibration(model, [squat]).solve()
    first_s = time.perf_counter() - t0
    print(f"ours, first calibration of this model in the process (builds its Functions): {first_s:.3f} s")
    t0 = time.perf_counter()
    res = Calibration(model, [squat]).solve()
    ipopt_s = time.perf_counter() - t0
    print(f"ours (build of the NLP + solve): {ipopt_s:.3f} s, {res.iterations} Ipopt iterations, status {res.status}")

    # scipy: the same residual evaluated numerically, Jacobian by finite differences. A careful
    # user computes what does not change with the Fiso scales once (activations, inverse dynamics):
    # that setup is timed with it, as ours includes building its NLP.
    t0 = time.perf_counter()
    base, A = parameter_map(model, res.free)
    act = model.activations(squat.emg, squat.dt)
    target = np.asarray(model.evaluate("inverse_dynamics", q=squat.q, qdot=squat.qdot, qddot=squat.qddot,
                                       deck=squat.deck)["tau"])
    torques = model.mapped("joint_torques", squat.n)

    def residual(x):
        tau = np.array(torques(squat.q, squat.qdot, act, base + A @ x))
        return ((target - tau) / np.sqrt(squat.n)).ravel()

    ls = least_squares(residual, np.ones(7), bounds=(0.5, 1.5), jac="2-point", xtol=1e-10, ftol=1e-10)
    scipy_s = time.perf_counter() - t0
    xs = np.array([res.x[f.name] for f in res.free])
    print(f"scipy least_squares, finite differences: {scipy_s:.3f} s, {ls.nfev} residual evaluations "
          f"(+ Jacobian columns), status {ls.status}; max |x_scipy - x_ours| = {np.max(np.abs(ls.x - xs)):.2e}")

    trials = [squat] + [load_calibration_trial(demo("S1", f"S1_{k}.csv.gz"), model)
                        for k in ("surge_chirp", "combined")]
    trials.append(load_calibration_trial(demo("S2", "S2_squat.csv.gz"), model))
    trials[-1].name = "S2_squat_as_extra_trial"
    t0 = time.perf_counter()
    joint = Calibration(model, trials).solve()
    joint_s = time.perf_counter() - t0
    print(f"joint fit of 4 trials ({sum(t.n for t in trials)} samples): {joint_s:.3f} s, "
          f"{joint.iterations} iterations")
    print(json.dumps({"ipopt_s": ipopt_s, "ipopt_iterations": res.iterations, "scipy_fd_s": scipy_s,
                      "ratio": scipy_s / ipopt_s, "first_s": first_s, "joint_fit_4_trials_s": joint_s}))


if __name__ == "__main__":
    main()

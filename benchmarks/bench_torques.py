"""Muscle forces and joint torques for a 200 s trial at 100 Hz (20,000 samples, 7 muscles).

Times the mapped CasADi Function on the whole trial, and in the same run the same
Function called sample by sample from a Python loop (what a naive user writes).
The thesis reports under 10 s for this work on a 2.3 GHz i7.

    python benchmarks/bench_torques.py

Last line: {"samples": 20000, "mapped_s": ..., "loop_s": ..., "ratio": ...}
"""

import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

import nmsk_ocp as nm  # noqa: E402


def best_of(fun, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fun()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    print_machine()
    n = 20000
    rng = np.random.default_rng(0)
    t = np.arange(n) / 100.0
    q = np.radians(np.vstack([20 + 5 * np.sin(0.5 * t), -40 + 10 * np.sin(0.7 * t), 30 + 8 * np.sin(0.3 * t)]))
    qd = np.gradient(q, t, axis=1)
    a = rng.uniform(0.02, 0.6, (7, n))
    model = nm.build_model("consistent", height=1.75, mass=75.0)
    f = model.function("muscle_torques")
    F = model.mapped("muscle_torques", n)
    p = model.p0
    F(q, qd, a, p)      # warm up
    mapped = best_of(lambda: F(q, qd, a, p), 5)
    m = 2000            # the loop is slow: time a slice, scale to the trial
    loop = best_of(lambda: [f(q[:, k], qd[:, k], a[:, k], p) for k in range(m)], 2) * n / m
    tau = np.array(F(q, qd, a, p))
    print(f"mapped CasADi Function: {mapped * 1e3:.2f} ms per 200 s trial ({n} samples)")
    print(f"Python loop over samples: {loop:.2f} s per trial (timed on {m} samples, scaled)")
    print(f"ratio loop/mapped: {loop / mapped:.0f}x; thesis: < 10 s; torque RMS (N m): "
          + ", ".join(f"{v:.1f}" for v in np.sqrt(np.mean(tau**2, axis=1))))
    print(json.dumps({"samples": n, "mapped_s": mapped, "loop_s": loop, "ratio": loop / mapped}))


if __name__ == "__main__":
    main()

"""Problems P1 and P2 of docs/benchmarks.md sections 2-3, beside OpenSim Moco's numbers.

Each problem is solved with both muscle models:

* ``degroote``: De Groote 2016 curves and activation dynamics (Moco's
  DeGrooteFregly2016Muscle) on the benchmark model, i.e. Moco's physics;
  its objective is comparable with Moco's;
* ``thesis``: the thesis's curves (docs/model.md section 2) and activation dynamics
  (10/40 ms, the switch smoothed by tanh of width 0.1, see below), the
  toolkit's own variant; a different model, so a different objective.

Hermite-Simpson, Ipopt with MUMPS, exact Hessian, tolerances 1e-6 (as Moco).
``time_s`` is the wall time of ``solve()``: building the transcription and
the Ipopt instance plus the Ipopt run (the model is built once beforehand;
its build time is printed too). Best of three runs, each on a fresh problem.

    python benchmarks/bench_ocp.py [--repeats 3]

Last line: {"P1": {"degroote": {"time_s", "iterations", "objective", "status"},
"thesis": {...}}, "P2": {...}}
"""

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

import nmsk_ocp as nm  # noqa: E402
from nmsk_ocp.deck import DeckMotion  # noqa: E402
from nmsk_ocp.ocp import DirectCollocation, IpoptOptions, OptimalControlProblem, goals, solve  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
MODELS = os.path.join(HERE, "..", "configs", "models")
#: OpenSim Moco 4.6 (docs/benchmarks.md section 4): wall time [s], iterations, objective.
MOCO = {"P1": (79.9, 106, 0.01491558), "P2": (148.4, 84, 0.09999152)}
#: tanh width of the thesis's activation switch in these solves (docs/model.md section 1 Decision).
THESIS_SMOOTHING = 0.2
Q_STAR = np.radians([20.0, -40.0, 30.0])


def build_models():
    t = time.perf_counter()
    models = {
        "degroote": nm.build_model(os.path.join(MODELS, "benchmark_moco.yaml"), muscle_model="degroote2016"),
        "thesis": nm.build_model(os.path.join(MODELS, "benchmark_thesis.yaml"), muscle_model="thesis",
                                 activation_smoothing=THESIS_SMOOTHING),
    }
    for m in models.values():
        m.function("ode_excitation")
    return models, time.perf_counter() - t


def problem(name, model):
    """P1 or P2 exactly as docs/benchmarks.md sections 2-3 state them."""
    if name == "P1":
        ocp = OptimalControlProblem(model, duration=1.0, goals=[goals.Effort(weight=1.0, exponent=2)],
                                    transcription=DirectCollocation("hermite-simpson", 50), name="P1")
        ocp.initial_posture(Q_STAR)
        ocp.final_posture(Q_STAR)
    else:
        deck = DeckMotion.chirp("surge", 0.042, f0=1.0, kf=0.0, duration=2.0, name="surge 0.042 sin(2 pi t)")
        ocp = OptimalControlProblem(model, deck, duration=2.0,
                                    goals=[goals.Effort(weight=1.0, exponent=2),
                                           goals.PostureTracking(weight=10.0, reference=Q_STAR)],
                                    transcription=DirectCollocation("hermite-simpson", 100), name="P2")
        ocp.initial_posture(Q_STAR)
    return ocp


def run(name, model, repeats):
    best, res = np.inf, None
    for _ in range(repeats):
        ocp = problem(name, model)
        t = time.perf_counter()
        r = solve(ocp, IpoptOptions(tol=1e-6, constr_viol_tol=1e-6), resimulate=False)
        dt = time.perf_counter() - t
        if dt < best:
            best, res = dt, r
    return best, res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    print_machine()
    models, t_models = build_models()
    print(f"model build (both muscle models): {t_models:.2f} s")
    out = {}
    for name in ("P1", "P2"):
        mt, mi, mo = MOCO[name]
        print(f"\n{name}  (Moco: {mt:.1f} s, {mi} iterations, objective {mo:.8f})")
        print(f"  {'model':9s} {'time [s]':>9s} {'iter':>5s} {'objective':>12s} {'vs Moco':>9s} {'speed-up':>9s}"
              f"  status")
        out[name] = {}
        for key, model in models.items():
            t, r = run(name, model, args.repeats)
            # only the identical physics has an objective comparable with Moco's
            rel = f"{100 * (r.objective - mo) / mo:+8.3f}%" if key == "degroote" else "  (other)"
            gv = ", ".join(f"{k.split(':')[1]} {v:.7f}" for k, v in r.summary["goal_values"].items())
            print(f"  {key:9s} {t:9.3f} {r.iterations:5d} {r.objective:12.8f} {rel} "
                  f"{mt / t:8.1f}x  {r.status}  [{gv}; ipopt {r.wall_time['ipopt_s']:.3f} s]")
            out[name][key] = {"time_s": round(t, 4), "iterations": r.iterations,
                              "objective": r.objective, "status": r.status}
    print("\nthesis: a different muscle model (docs/model.md curves, 10/40 ms activation, switch smoothed by "
          f"tanh width {THESIS_SMOOTHING}); its objective is not comparable with Moco's.")
    print(json.dumps(out))


if __name__ == "__main__":
    main()

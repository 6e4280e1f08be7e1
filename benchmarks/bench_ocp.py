"""Problems P1 and P2 of docs/benchmarks.md sections 2-3, beside OpenSim Moco's numbers; and the
bracing study on a calibrated subject beside the nominal model.

Each problem is solved with both muscle models:

* ``degroote``: De Groote 2016 curves and activation dynamics (Moco's
  DeGrooteFregly2016Muscle) on the benchmark model, i.e. Moco's physics;
  its objective is comparable with Moco's;
* ``thesis``: the thesis's curves (docs/model.md section 2) and its
  EMG-to-activation chain in continuous time (twitch filter and Lloyd's
  nonlinearity, docs/model.md section 1.5), the toolkit's own variant; a
  different model, so a different objective.

Hermite-Simpson, Ipopt with MUMPS, exact Hessian, tolerances 1e-6 (as Moco).
``time_s`` is the wall time of ``solve()``: building the transcription and
the Ipopt instance plus the Ipopt run (the model is built once beforehand;
its build time is printed too). Best of three runs, each on a fresh problem.

The bracing study (``configs/bracing_surge.yaml``, its four strategies) is then
solved on the nominal model and on subject S3 (``nmsk_ocp/data/demo/hidden/S3``)
calibrated with its diagnosed effect, ``electromechanical_delay`` (the delay
free with the seven Fiso scales, on its squat and sway trials), the model file
written as ``nmsk calibrate`` writes it and loaded unchanged; and, for what the
chain's effects cost, on the nominal model with ``activation_dynamics`` and with
``activation_dynamics`` and ``fatigue``. One solve each, on CasADi's virtual
machine (``NMSK_FAST_CORE=0`` for these, so that the times do not depend on
what an earlier run compiled); fatigue at ``F = 0.04 1/s`` (its default 0 is no
fatigue). ``--no-bracing`` skips it, ``--no-effects`` the effect rows,
``--bracing-only`` P1 and P2. The load average is recorded with the times.

    python benchmarks/bench_ocp.py [--repeats 3] [--no-bracing] [--no-effects] [--bracing-only]

Last line: {"P1": {"degroote": {"time_s", "iterations", "objective", "status"},
"thesis": {...}}, "P2": {...}, "bracing": {"calibration": {...}, "nominal": {<strategy>:
{"time_s", "iterations", "status", "energy_J", "peak_force_N", "co_contraction", "head_acc_rms"}},
"calibrated_S3": {...}, "activation_dynamics": {...}, "activation_dynamics+fatigue": {...}}}
"""

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

import nmsk_ocp as nm  # noqa: E402
from nmsk_ocp.deck.motion import DeckMotion  # noqa: E402
from nmsk_ocp.ocp import DirectCollocation, IpoptOptions, OptimalControlProblem, goals, solve  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
MODELS = os.path.join(HERE, "..", "configs", "models")
#: OpenSim Moco 4.6 (docs/benchmarks.md section 4): wall time [s], iterations, objective.
MOCO = {"P1": (79.9, 106, 0.01491558), "P2": (148.4, 84, 0.09999152)}
#: tanh width of the thesis's activation switch in these solves (docs/model.md section 1 Decision); with
#: the EMG-to-activation chain it matters only where the activation_dynamics effect is on.
THESIS_SMOOTHING = 0.2
BRACING = os.path.join(HERE, "..", "configs", "bracing_surge.yaml")
S3 = os.path.join(HERE, "..", "nmsk_ocp", "data", "demo", "hidden", "S3")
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


def calibrate_S3(folder):
    """S3 calibrated with electromechanical_delay (its diagnosed effect) on its squat and sway, as
    ``nmsk calibrate`` would (``model_calibrated.yaml``); returns the path and the calibration's figures."""
    from nmsk_ocp.estimation import calibration_job as cio
    from nmsk_ocp.estimation.calibration import Calibration, free_parameters
    cfg = cio.normalize_config({"subject": os.path.join(S3, "S3.yaml"), "model": "consistent",
                                "effects": ["electromechanical_delay"],
                                "trials": [os.path.join(S3, "S3_squat.csv.gz"), os.path.join(S3, "S3_sway.csv.gz")],
                                "calibrate": [{"parameter": "Fiso", "bounds": [0.5, 1.5]}],
                                "kinematics": {"cutoff_hz": "auto"}, "out": folder}, folder)
    t = time.perf_counter()
    model, _, train, _ = cio.build_from_config(cfg)
    res = Calibration(model, train, free_parameters(model, cfg["calibrate"]), progress=False).solve(check=True)
    path = cio.save_calibrated_model(res, train, os.path.join(folder, "model_calibrated.yaml"))
    return path, {"time_s": round(time.perf_counter() - t, 2), "iterations": res.iterations,
                  "delay_s": res.x["electromechanical_delay.delay"],
                  "fiso_scale": {m: round(float(v), 4) for m, v in res.scale.items()},
                  "rmse_Nm": res.rmse_after}


def bracing(model_section):
    """The four strategies of configs/bracing_surge.yaml with ``model_section`` as the config's model."""
    from nmsk_ocp.ocp.build import build_deck, build_model_from_config, build_problem, load_config
    cfg = dataclasses.replace(load_config(BRACING), model=model_section)
    model, deck = build_model_from_config(cfg), build_deck(cfg)
    out = {}
    for name, st in cfg.strategies.items():
        ocp = build_problem(cfg, goals=st["goals"], model=model, deck=deck, name=name)
        t = time.perf_counter()
        r = solve(ocp, cfg.solver_for(name), resimulate=False)
        m = r.metrics()
        out[name] = {"time_s": round(time.perf_counter() - t, 3), "iterations": r.iterations, "status": r.status,
                     "energy_J": round(m["energy_J"], 1),
                     "peak_force_N": {k: round(v, 1) for k, v in m["peak_muscle_force_N"].items()},
                     "co_contraction": {k: round(v, 3) for k, v in m["co_contraction_index"].items()},
                     "head_acc_rms": {k: round(v, 3) for k, v in m["head_acceleration_rms"].items()},
                     "n_variables": r.summary["n_variables"]}
        print(f"  {name:21s} {out[name]['time_s']:8.2f} {r.iterations:5d} {m['energy_J']:9.0f} "
              f"{m['co_contraction_index']['ankle']:6.2f} {m['co_contraction_index']['knee']:6.2f} "
              f"{m['peak_muscle_force_N']['SOL']:7.0f} {m['peak_muscle_force_N']['VAS']:7.0f}  {r.status}")
    return out


def run_bracing(with_effects=True):
    os.environ["NMSK_FAST_CORE"] = "0"          # the virtual machine: times independent of earlier compiles
    from nmsk_ocp.ocp.build import load_config
    nominal = dict(load_config(BRACING).model)
    header = (f"  {'strategy':21s} {'time [s]':>8s} {'iter':>5s} {'energy [J]':>9s} {'CCI a':>6s} {'CCI k':>6s} "
              f"{'SOL [N]':>7s} {'VAS [N]':>7s}  status")
    out = {"load_average_start": [round(v, 2) for v in os.getloadavg()]}
    with tempfile.TemporaryDirectory() as folder:
        path, out["calibration"] = calibrate_S3(folder)
        c = out["calibration"]
        print(f"\nS3 calibrated with electromechanical_delay in {c['time_s']} s: delay {c['delay_s'] * 1e3:.1f} ms "
              f"(truth 100), Fiso scales {c['fiso_scale']}")
        runs = [("nominal", nominal), ("calibrated_S3", {"parameters": path, "activation_smoothing": THESIS_SMOOTHING})]
        if with_effects:
            # fatigue's default rate is 0 (no fatigue): the middle of its realistic range, so it acts
            runs += [("activation_dynamics", {**nominal, "effects": ["activation_dynamics"]}),
                     ("activation_dynamics+fatigue", {**nominal, "effects": {"activation_dynamics": {},
                                                                             "fatigue": {"F": 0.04}}})]
        for key, section in runs:
            print(f"\nbracing study, {key} model\n{header}")
            out[key] = bracing(section)
    out["load_average_end"] = [round(v, 2) for v in os.getloadavg()]
    print(f"\nload average (1, 5, 15 min) at the start {out['load_average_start']}, at the end "
          f"{out['load_average_end']} on {os.cpu_count()} cores: the times scale with it")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-bracing", action="store_true", help="skip the bracing study")
    ap.add_argument("--no-effects", action="store_true", help="skip the bracing rows with the chain's effects")
    ap.add_argument("--bracing-only", action="store_true", help="skip P1 and P2")
    args = ap.parse_args(argv)
    print_machine()
    models, t_models = build_models()
    print(f"model build (both muscle models): {t_models:.2f} s")
    out = {}
    for name in () if args.bracing_only else ("P1", "P2"):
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
    if not args.bracing_only:
        print("\nthesis: a different muscle model (docs/model.md curves, the EMG-to-activation chain of "
              "docs/model.md section 1.5); its objective is not comparable with Moco's.")
    if not args.no_bracing:
        out["bracing"] = run_bracing(not args.no_effects)
    print(json.dumps(out))


if __name__ == "__main__":
    main()

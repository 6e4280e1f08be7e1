"""Generated C code vs CasADi's virtual machine (VM): torques of a 200 s trial and two NLP solves.

Run: ``/work/venv/bin/python benchmarks/bench_codegen.py [--quick]``. Prints the
machine, one line per measurement, and as its LAST line one JSON object::

    {"torques_200s_c_s", "torques_200s_vm_s", "calibration_c_s", "calibration_vm_s",
     "ocp_P1_c_s", "ocp_P1_vm_s", "compile_s", ...}

What is timed (best of several calls for evaluations; one solve each for NLPs):

* ``torques_200s_*``: the 7-muscle torques of a 200 s, 100 Hz trial (20,000
  samples) from numpy arrays q, qdot, a. VM: ``model.mapped("muscle_torques",
  20000)(q, qdot, a, p0)``. C: :func:`nmsk_ocp.codegen.compiled_map` (shared
  ``p`` read in place; the faster of 1 thread and one per core) called through
  :func:`nmsk_ocp.codegen.fast_evaluator` (numpy in and out without DM
  conversion). The JSON also gives the single-thread time and the plain
  ``compiled(model.mapped(...))`` external called like the VM.
* ``calibration_*``: the real calibration (7 Fiso scales on demo subject
  S1's 10 s squat, build + solve) with ``fast_core=False`` (VM) and
  ``fast_core=True`` (per-sample residual and Jacobian compiled, from the
  cache); the compile time apart.
* ``ocp_P1_*``: P1 of docs/benchmarks.md section 2 (hold the semi-squat on a still deck
  for 1 s, minimize the integral of squared excitations, Hermite-Simpson with
  50 intervals, De Groote 2016 muscles) built by ``nmsk_ocp.ocp``; when that
  module is absent or its API differs, the same problem transcribed in this
  file. ``ocp_P1_timed`` in the JSON says which.
* ``compile_s``: total generation + compilation time of the three C paths
  above (each also reported alone), in a fresh temporary cache.

Nothing is written into the repository; the temporary cache is removed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import casadi as ca
import numpy as np

import nmsk_ocp as nm
from nmsk_ocp import codegen
from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, REFERENCE_POSTURE_DEG

RATE_HZ, DURATION_S = 100.0, 200.0
N_SAMPLES = int(RATE_HZ * DURATION_S)
IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-8, "ipopt.max_iter": 500}


def machine_info() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    compiler = codegen.find_compiler()
    cc_version = None
    if compiler:
        out = subprocess.run([*compiler, "--version"], capture_output=True, text=True).stdout
        cc_version = out.splitlines()[0] if out else compiler[0]
    return {"cpu": cpu, "cores": os.cpu_count(), "casadi": ca.__version__, "python": platform.python_version(),
            "numpy": np.__version__, "compiler": cc_version}


def best_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def trial(n: int, seed: int = 1):
    """A smooth synthetic trial around the semi-squat: q, qdot [rad, rad/s] (3, n), a (7, n)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE_HZ
    q0 = np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])[:, None]
    amp, freq, phase = np.radians(5.0), rng.uniform(0.2, 1.0, (3, 1)), rng.uniform(0, 2 * np.pi, (3, 1))
    q = q0 + amp * np.sin(2 * np.pi * freq * t + phase)
    qdot = amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t + phase)
    a = 0.1 + 0.05 * (1 + np.sin(2 * np.pi * rng.uniform(0.1, 0.5, (7, 1)) * t + rng.uniform(0, 6, (7, 1))))
    return q, qdot, a


# ---------------------------------------------------------------------------- torques
def bench_torques(model, repeats: int) -> dict:
    """VM and compiled torques of the 20,000-sample trial; the C time is the faster of 1 and all threads."""
    q, qdot, a = trial(N_SAMPLES)
    f = model.function("muscle_torques")
    vm = model.mapped("muscle_torques", N_SAMPLES)
    ref = np.array(vm(q, qdot, a, model.p0))
    out = {"torques_200s_vm_s": best_time(lambda: vm(q, qdot, a, model.p0), max(2, repeats // 4))}

    cores = os.cpu_count() or 1
    t0 = time.perf_counter()
    serial = codegen.fast_evaluator(codegen.compiled_map(f, N_SAMPLES, broadcast=("p",), threads=1))
    out["compile_torques_s"] = time.perf_counter() - t0
    parallel = codegen.fast_evaluator(codegen.compiled_map(f, N_SAMPLES, broadcast=("p",), threads=cores))
    err = max(np.max(np.abs(serial(q, qdot, a, model.p0) - ref)), np.max(np.abs(parallel(q, qdot, a, model.p0) - ref)))
    out["torques_200s_c_1thread_s"] = best_time(lambda: serial(q, qdot, a, model.p0), repeats)
    out[f"torques_200s_c_{cores}threads_s"] = best_time(lambda: parallel(q, qdot, a, model.p0), repeats)
    out["torques_200s_c_threads"] = 1 if out["torques_200s_c_1thread_s"] <= out[f"torques_200s_c_{cores}threads_s"] \
        else cores
    out["torques_200s_c_s"] = min(out["torques_200s_c_1thread_s"], out[f"torques_200s_c_{cores}threads_s"])

    plain = codegen.compiled(vm)
    out["torques_200s_c_mapped_s"] = best_time(lambda: plain(q, qdot, a, model.p0), max(2, repeats // 4))
    out["torques_max_abs_diff_Nm"] = float(err)
    return out


# ---------------------------------------------------------------------------- NLP stand-ins
def bench_calibration(repeats: int = 3) -> dict:
    """The real calibration (7 Fiso scales, demo subject S1's 10 s squat) on the VM and on the fast
    core (its per-sample residual and Jacobian as compiled C); compile timed apart (first solve
    minus a cached one)."""
    import time
    from importlib import resources

    from nmsk_ocp.estimation.calibration import Calibration, load_calibration_trial
    demo = resources.files("nmsk_ocp") / "data" / "demo" / "S1"
    model = nm.build_model("consistent", nm.load_subject(str(demo / "S1.yaml")))
    tr = load_calibration_trial(str(demo / "S1_squat.csv.gz"), model)
    Calibration(model, [tr], fast_core=False).solve()          # builds the model's Functions once

    def one(fast):
        t0 = time.perf_counter()
        r = Calibration(model, [tr], fast_core=fast).solve()
        return time.perf_counter() - t0, r
    first_c, rc = one(True)                                     # compiles into the fresh cache
    vm = min(one(False)[0] for _ in range(repeats))
    c = min(one(True)[0] for _ in range(repeats))
    rv = one(False)[1]
    return {"calibration_vm_s": vm, "calibration_c_s": c, "compile_calibration_s": max(first_c - c, 0.0),
            "calibration_iterations_vm": rv.iterations, "calibration_iterations_c": rc.iterations,
            "calibration_status": rc.status,
            "calibration_max_scale_diff": max(abs(rc.scale[m] - rv.scale[m]) for m in nm.MUSCLES)}


def ocp_p1_module():
    """docs/benchmarks.md P1 from nmsk_ocp.ocp (Moco's physics: benchmark_moco.yaml, De Groote 2016 muscles)."""
    from nmsk_ocp.ocp import DirectCollocation, IpoptOptions, OptimalControlProblem, goals, initial_guess
    here = os.path.dirname(os.path.abspath(__file__))
    model = nm.build_model(os.path.join(here, "..", "configs", "models", "benchmark_moco.yaml"),
                           muscle_model="degroote2016")
    q_star = np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
    ocp = OptimalControlProblem(model, duration=1.0, goals=[goals.Effort(weight=1.0, exponent=2)],
                                transcription=DirectCollocation("hermite-simpson", 50), name="P1")
    ocp.initial_posture(q_star)
    ocp.final_posture(q_star)
    tr = ocp.transcript
    opts = IpoptOptions(tol=1e-6, constr_viol_tol=1e-6, print_level=0).nlpsol_options(tr)
    args = {"x0": initial_guess(ocp, None), "p": tr.parameter_values(), "lbx": tr.lbx, "ubx": tr.ubx,
            "lbg": tr.lbg, "ubg": tr.ubg}
    return tr.nlp, args, opts, ("nmsk_ocp.ocp: P1 (De Groote 2016 muscles, benchmark_moco.yaml), "
                                "Hermite-Simpson 50 intervals, structured exact derivatives")


def ocp_p1_standin(n_intervals: int = 50):
    """P1 transcribed here (separated Hermite-Simpson on ``ode_excitation``), for when nmsk_ocp.ocp is absent."""
    here = os.path.dirname(os.path.abspath(__file__))
    model = nm.build_model(os.path.join(here, "..", "configs", "models", "benchmark_moco.yaml"),
                           muscle_model="degroote2016")
    f = model.function("ode_excitation")
    nx, nu, m = f.nnz_in(0), f.nnz_in(1), 2 * n_intervals + 1
    h = 1.0 / n_intervals
    X, U = ca.MX.sym("X", nx, m), ca.MX.sym("U", nu, m)          # columns: mesh, midpoint, mesh, ...
    Xd = f.map("ode", "serial", m, [2, 3], [])(X, U, np.zeros(f.nnz_in(2)), model.p0)
    xk, xm, xk1 = X[:, 0:m - 1:2], X[:, 1:m:2], X[:, 2:m:2]
    fk, fm, fk1 = Xd[:, 0:m - 1:2], Xd[:, 1:m:2], Xd[:, 2:m:2]
    g = ca.vertcat(ca.vec(xm - (xk + xk1) / 2 - h / 8 * (fk - fk1)), ca.vec(xk1 - xk - h / 6 * (fk + 4 * fm + fk1)))
    L = ca.sum1(U ** 2)
    J = ca.sum2(h / 6 * (L[0:m - 1:2] + 4 * L[1:m:2] + L[2:m:2]))
    q0 = np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
    lo_q = np.radians([JOINT_RANGES_DEG[j][0] for j in JOINTS])
    hi_q = np.radians([JOINT_RANGES_DEG[j][1] for j in JOINTS])
    lbx = np.tile(np.concatenate([lo_q, -50 * np.ones(3), np.zeros(7)])[:, None], (1, m))
    ubx = np.tile(np.concatenate([hi_q, 50 * np.ones(3), np.ones(7)])[:, None], (1, m))
    for col in (0, m - 1):                                          # q(0) = q(1) = q*, qdot(0) = qdot(1) = 0
        lbx[:6, col] = ubx[:6, col] = np.concatenate([q0, np.zeros(3)])
    x0 = np.tile(np.concatenate([q0, np.zeros(3), np.full(7, 0.1)])[:, None], (1, m))
    nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(U)), "f": J, "g": g}
    args = {"x0": np.concatenate([x0.ravel(order="F"), np.full(nu * m, 0.1)]),
            "lbx": np.concatenate([lbx.ravel(order="F"), np.zeros(nu * m)]),
            "ubx": np.concatenate([ubx.ravel(order="F"), np.ones(nu * m)]), "lbg": 0, "ubg": 0}
    opts = dict(IPOPT, **{"ipopt.tol": 1e-6, "ipopt.max_iter": 1000})
    return nlp, args, opts, (f"stand-in: P1 transcribed in this file (De Groote 2016 muscles), Hermite-Simpson "
                             f"{n_intervals} intervals, casadi AD")


def bench_nlp(label: str, nlp, args, opts, flags) -> dict:
    """Build and solve with the VM and with compiled_nlpsol; same options, so the same iterates."""
    t0 = time.perf_counter()
    vm = ca.nlpsol(label, "ipopt", nlp, opts)
    vm_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    r_vm = vm(**args)
    vm_solve = time.perf_counter() - t0
    t0 = time.perf_counter()
    c = codegen.compiled_nlpsol(label, "ipopt", nlp, opts, flags=flags)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    r_c = c(**args)
    c_solve = time.perf_counter() - t0
    st_vm, st_c = vm.stats(), c.stats()
    return {f"{label}_vm_s": vm_solve, f"{label}_c_s": c_solve, f"compile_{label}_s": compile_s,
            f"{label}_vm_build_s": vm_build, f"{label}_iterations_vm": st_vm["iter_count"],
            f"{label}_iterations_c": st_c["iter_count"], f"{label}_status": st_c["return_status"],
            f"{label}_objective": float(r_c["f"]),
            f"{label}_x_max_diff": float(np.max(np.abs(np.array(r_c["x"]) - np.array(r_vm["x"]))))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a shorter calibration trial")
    args = ap.parse_args(argv)
    repeats = 5 if args.quick else 20
    info = machine_info()
    print(f"machine: {info['cpu']}, {info['cores']} cores; python {info['python']}, casadi {info['casadi']}, "
          f"numpy {info['numpy']}; compiler: {info['compiler']}")
    if codegen.find_compiler() is None:
        print("no C compiler: nothing to compare", file=sys.stderr)
        return 1
    cache = tempfile.mkdtemp(prefix="nmsk-bench-codegen-")
    os.environ[codegen.CACHE_ENV] = cache            # a fresh cache, so compile times are real
    try:
        model = nm.build_model("consistent", height=1.75, mass=75.0)
        res = bench_torques(model, repeats)
        cores = info["cores"] or 1
        print(f"torques, 200 s at 100 Hz ({N_SAMPLES:,} samples, 7 muscles): "
              f"VM {res['torques_200s_vm_s'] * 1e3:.1f} ms; "
              f"C {res['torques_200s_c_1thread_s'] * 1e3:.2f} ms (1 thread), "
              f"{res[f'torques_200s_c_{cores}threads_s'] * 1e3:.2f} ms ({cores} threads), "
              f"{res['torques_200s_c_mapped_s'] * 1e3:.1f} ms (compiled(model.mapped) called like the VM); "
              f"ratio VM/C {res['torques_200s_vm_s'] / res['torques_200s_c_s']:.0f}; "
              f"compile {res['compile_torques_s']:.2f} s; max |C - VM| {res['torques_max_abs_diff_Nm']:.1e} N m")

        cal = bench_calibration(2 if args.quick else 3)
        res.update(cal)
        print(f"calibration [nmsk_ocp.estimation.calibration, 7 Fiso scales, S1's 10 s squat, build + solve]: "
              f"VM {cal['calibration_vm_s']:.3f} s, C {cal['calibration_c_s']:.3f} s "
              f"(ratio {cal['calibration_vm_s'] / cal['calibration_c_s']:.1f}); "
              f"{cal['calibration_iterations_c']} iterations (VM {cal['calibration_iterations_vm']}), "
              f"{cal['calibration_status']}; max scale difference {cal['calibration_max_scale_diff']:.1e}; "
              f"compile {cal['compile_calibration_s']:.2f} s")

        try:
            nlp, solve_args, opts, what = ocp_p1_module()
            res["ocp_P1_timed"] = "nmsk_ocp.ocp"
        except (ImportError, AttributeError, TypeError) as e:     # the OCP module is still being written
            print(f"nmsk_ocp.ocp unusable here ({type(e).__name__}: {e}); timing the stand-in")
            nlp, solve_args, opts, what = ocp_p1_standin()
            res["ocp_P1_timed"] = "stand-in"
        ocp = bench_nlp("ocp_P1", nlp, solve_args, opts, flags=("-O1",))
        res.update(ocp)
        print(f"ocp_P1 [{what}]: VM {ocp['ocp_P1_vm_s']:.3f} s, C {ocp['ocp_P1_c_s']:.3f} s "
              f"(ratio {ocp['ocp_P1_vm_s'] / ocp['ocp_P1_c_s']:.1f}); {ocp['ocp_P1_iterations_c']} iterations "
              f"(VM {ocp['ocp_P1_iterations_vm']}), {ocp['ocp_P1_status']}, objective {ocp['ocp_P1_objective']:.8f};"
              f" compile {ocp['compile_ocp_P1_s']:.2f} s")
        res["compile_s"] = res["compile_torques_s"] + res["compile_calibration_s"] + res["compile_ocp_P1_s"]
        res["calibration_timed"] = "nmsk_ocp.estimation.calibration"
        res.update({"machine_" + k: v for k, v in info.items()})
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The fast core: calibration and optimal control on generated C give the answers the virtual
machine gives, and a second run takes its library from the cache."""

import pytest

import nmsk_ocp as nm
from nmsk_ocp import codegen
from nmsk_ocp.estimation.calibration import Calibration, load_calibration_trial

# Not allowed_skip: the compiled paths must be checked, so under CI a machine without a compiler fails.
pytestmark = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NMSK_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("NMSK_COMPILE", "wait")       # these tests check the compiled code itself
    return tmp_path / "cache"


def _wait_for_library(cache, pattern, seconds=240.0):
    import time
    t0 = time.time()
    while time.time() - t0 < seconds:
        libs = list(cache.glob(pattern))
        if libs and not list(cache.glob(".pending-*")):
            return libs
        time.sleep(0.5)
    raise AssertionError(f"no library {pattern} in {cache} after {seconds} s")


def test_a_first_solve_does_not_wait_for_the_compiler(cache, monkeypatch):
    """Background policy: the first call runs on the virtual machine while a detached process
    generates and compiles; the next call loads that library and gives the same numbers."""
    import casadi as ca
    import numpy as np
    monkeypatch.setenv("NMSK_COMPILE", "background")
    x = ca.MX.sym("x", 3)
    nlp = {"x": x, "f": ca.sumsqr(x - ca.DM([1, 2, 3])) + ca.sumsqr(x) ** 2, "g": x[0] + x[1]}
    opts = {"ipopt.print_level": 0, "print_time": False}
    first = codegen.compiled_nlpsol("bg_test", "ipopt", nlp, opts, background=True)
    assert first.is_a("Nlpsol") and not list(cache.glob("nlpsol_bg_test-*/*.so"))  # not waited for
    ref = first(x0=[0, 0, 0], lbg=-1, ubg=1)
    _wait_for_library(cache, "nlpsol_bg_test-*/*.so")
    again = codegen.compiled_nlpsol("bg_test", "ipopt", nlp, opts, background=True)
    out = again(x0=[0, 0, 0], lbg=-1, ubg=1)
    np.testing.assert_allclose(np.array(out["x"]), np.array(ref["x"]), rtol=1e-12, atol=1e-14)
    # a Function: the same; the background library answers like the Function itself
    y = ca.SX.sym("y", 2)
    f = ca.Function("bg_f", [y], [ca.sin(y) * y[0]])
    assert codegen.compiled(f, background=True) is f
    _wait_for_library(cache, "bg_f-*/*.so")
    ext = codegen.compiled(f, background=True)
    assert ext is not f
    np.testing.assert_allclose(np.array(ext([0.3, -1.2])), np.array(f([0.3, -1.2])), rtol=1e-15)


def test_compiles_asked_for_while_one_runs_wait_in_its_queue(cache, monkeypatch):
    """One background compile at a time per cache: the second and third are queued and compiled
    by the same process after the first, and each library then answers like its Function."""
    import casadi as ca
    monkeypatch.setenv("NMSK_COMPILE", "background")
    y = ca.SX.sym("y", 2)
    fns = [ca.Function(f"bg_q{k}", [y], [ca.sin(y) * y[0] + k]) for k in range(3)]
    for f in fns:
        assert codegen.compiled(f, background=True) is f          # the virtual machine's, for now
    # no further request: without the queue only the first would be compiled (one at a time)
    _assert_all_compiled(cache, fns)


def _assert_all_compiled(cache, fns):
    """Every Function of ``fns`` gets its library from the background, the queue empties, and each
    library answers like its Function."""
    import numpy as np
    for f in fns:
        _wait_for_library(cache, f"{f.name()}-*/*.so")
    assert not list((cache / ".queue").glob("*.json"))
    for f in fns:
        ext = codegen.compiled(f, background=True)
        assert ext is not f
        np.testing.assert_allclose(np.array(ext([0.3, -1.2])), np.array(f([0.3, -1.2])), rtol=1e-15)


def test_compiles_held_during_a_parallel_run_start_when_it_ends(cache, monkeypatch):
    """Inside compiles_held (a parallel study's workers), asked-for compiles, also from a forked
    worker, only queue: no compiler runs beside the workers. On leaving, one background process
    compiles them all, and each library answers like its Function."""
    import time

    import casadi as ca

    from nmsk_ocp.base.worker_pool import WorkerPool
    from nmsk_ocp.codegen.toolchain import compiles_held
    monkeypatch.setenv("NMSK_COMPILE", "background")
    y = ca.SX.sym("y", 2)
    fns = [ca.Function(f"held_q{k}", [y], [ca.cos(y) * y[1] - k]) for k in range(2)]
    with compiles_held():
        assert codegen.compiled(fns[0], background=True) is fns[0]
        with WorkerPool(2) as pool:        # the second from a worker forked inside the hold
            pool.map(_ask_compile_in_worker, _ask_compile_in_worker, [1], order=[0])
        time.sleep(3.0)
        assert len(list((cache / ".queue").glob("*.json"))) == 2
        assert not list(cache.glob("held_q*-*/*.so"))
    _assert_all_compiled(cache, fns)


def _ask_compile_in_worker(k):
    import casadi as ca
    y = ca.SX.sym("y", 2)
    return codegen.compiled(ca.Function(f"held_q{k}", [y], [ca.cos(y) * y[1] - k]), background=True) is not None


def test_calibration_on_compiled_code_equals_vm(cache):
    from importlib import resources
    demo = resources.files("nmsk_ocp") / "data" / "demo" / "S2"
    model = nm.build_model("consistent", nm.load_subject(str(demo / "S2.yaml")))
    trial = load_calibration_trial(str(demo / "S2_squat.csv.gz"), model)
    vm = Calibration(model, [trial], fast_core=False).solve()
    fast = Calibration(model, [trial], fast_core=True).solve()
    assert any(cache.rglob("*.so"))
    assert fast.iterations == vm.iterations
    for m in nm.MUSCLES:
        assert abs(fast.scale[m] - vm.scale[m]) < 1e-9
    again = Calibration(model, [trial], fast_core=True).solve()     # from the cache
    assert abs(again.cost - vm.cost) < 1e-12 * max(1.0, vm.cost)


def test_ocp_on_compiled_code_equals_vm(cache, monkeypatch, tmp_path):
    import os

    from nmsk_ocp.ocp.build import load_config
    from nmsk_ocp.ocp.strategies import run_config
    cfg_path = os.path.join(os.path.dirname(__file__), "..", "configs", "ocp_hold_posture.yaml")
    results = {}
    for flag in ("0", "1"):
        monkeypatch.setenv("NMSK_FAST_CORE", flag)
        res = run_config(load_config(cfg_path), out_dir=str(tmp_path / flag), plots=False, echo=lambda *a: None)
        results[flag] = next(iter(res.values()))
    assert any(cache.rglob("*.so"))
    assert results["1"].iterations == results["0"].iterations
    assert abs(results["1"].objective - results["0"].objective) < 1e-9 * abs(results["0"].objective)

"""The fast core: calibration and optimal control on generated C give the answers the virtual
machine gives, and a second run takes its library from the cache."""

import pytest

import nmsk_ocp as nm
from nmsk_ocp import codegen
from nmsk_ocp.calibration import Calibration, load_calibration_trial

# Not allowed_skip: the compiled paths must be checked, so under CI a machine without a compiler fails.
pytestmark = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NMSK_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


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

    from nmsk_ocp.ocp.config import load_config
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

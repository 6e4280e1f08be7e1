"""Shared test setup: strict numerics, seeds, the test data folder, and no unexplained skips in CI.

Under CI (the environment variable ``CI`` set to anything but "", "0", "false" or "no") a
skipped test fails the run unless it is marked ``@pytest.mark.allowed_skip(reason="...")``:
a test that silently stops running is a lost check, so only genuinely optional things may skip.
"""

import os
from pathlib import Path

import numpy as np
import pytest

pytest_plugins = ["pytester"]

DATA = Path(__file__).resolve().parent / "data"
os.environ.setdefault("MPLBACKEND", "Agg")
# The suite runs on CasADi's virtual machine (no compile in every test); tests/test_fast_core.py
# runs the compiled paths and checks that they give the same answers.
os.environ.setdefault("NMSK_FAST_CORE", "0")


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _allowed(node) -> bool:
    mark = node.get_closest_marker("allowed_skip")
    return mark is not None and bool(mark.kwargs.get("reason") or mark.args)


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:     # (path, line, "Skipped: ...")
        return f"{longrepr[2]} ({longrepr[0]}:{longrepr[1]})"
    return str(longrepr)


def _fail_unallowed_skip(report, node, fix: str) -> None:
    if not (report.skipped and _in_ci()) or hasattr(report, "wasxfail") or _allowed(node):
        return
    report.outcome = "failed"
    report.longrepr = f"{report.nodeid} was skipped under CI: {_skip_reason(report)}\n{fix}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_unallowed_skip(outcome.get_result(), item,
                         "Make it run, or mark it @pytest.mark.allowed_skip(reason=...) if it is genuinely optional.")


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """Module-level skips (``pytest.skip(allow_module_level=True)``, ``importorskip``): the module's
    marks are never read when its import stops, so these cannot be allowed; skip in the tests instead."""
    outcome = yield
    _fail_unallowed_skip(outcome.get_result(), collector,
                         "Make it run; a module-level skip cannot be allowed: skip in marked tests instead.")


@pytest.fixture
def reference_data():
    """The folder of files the tests compare against (tests/data, see its README)."""
    return DATA


@pytest.fixture
def rng():
    return np.random.default_rng(20161213)


@pytest.fixture(scope="session")
def model():
    import nmsk_ocp as nm
    return nm.build_model("consistent", height=1.75, mass=75.0)


@pytest.fixture(scope="session")
def thesis_model():
    import nmsk_ocp as nm
    return nm.build_model("thesis", height=1.75, mass=75.0)

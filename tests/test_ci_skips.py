"""Under CI a skip fails the run unless the test is marked allowed_skip (the hook in conftest.py)."""

from pathlib import Path

import pytest

CONFTEST = (Path(__file__).parent / "conftest.py").read_text()
# the inner runs leave out the hypothesis plugin: when installed it costs seconds per run
INI = """
[pytest]
addopts = -p no:cacheprovider -p no:hypothesispytest --strict-markers
markers =
    allowed_skip(reason): may skip under CI
"""
TESTS = """
import pytest

def test_skips():
    pytest.skip("no reason to run")

@pytest.mark.skipif(True, reason="condition holds")
def test_skipif():
    pass

@pytest.mark.allowed_skip(reason="an optional extra")
def test_allowed():
    pytest.skip("optional extra missing")

@pytest.mark.allowed_skip(reason="an optional extra")
@pytest.mark.skipif(True, reason="optional extra missing")
def test_allowed_skipif():
    pass

@pytest.mark.allowed_skip
def test_allowed_without_reason():
    pytest.skip("no reason given for allowing it")

@pytest.mark.xfail(reason="known")
def test_xfail():
    assert False

def test_runs():
    pass
"""


@pytest.fixture
def inner(pytester):
    pytester.makeconftest(CONFTEST)
    pytester.makeini(INI)
    pytester.makepyfile(test_inner=TESTS)
    return pytester


def outcomes(reprec):
    """{test name: outcome}, an outcome per test over its setup, call and teardown."""
    seen = {}
    for rep in reprec.getreports("pytest_runtest_logreport"):
        name = rep.nodeid.split("::")[-1]
        outcome = "xfailed" if hasattr(rep, "wasxfail") else rep.outcome
        if seen.get(name) in (None, "passed"):
            seen[name] = outcome
    return seen


@pytest.mark.parametrize("ci", ["1", "true"])
def test_unmarked_skips_fail_under_ci(inner, monkeypatch, ci):
    monkeypatch.setenv("CI", ci)
    reprec = inner.inline_run()
    assert reprec.ret != 0
    assert outcomes(reprec) == {"test_skips": "failed", "test_skipif": "failed", "test_allowed": "skipped",
                                "test_allowed_skipif": "skipped", "test_allowed_without_reason": "failed",
                                "test_xfail": "xfailed", "test_runs": "passed"}
    result = inner.runpytest()
    result.stdout.fnmatch_lines(["*test_skipif was skipped under CI: Skipped: condition holds*",
                                 "*test_skips was skipped under CI: Skipped: no reason to run*",
                                 "*test_allowed_without_reason was skipped under CI*"])


@pytest.mark.parametrize("ci", [None, "0"])
def test_skips_are_only_skips_outside_ci(inner, monkeypatch, ci):
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    reprec = inner.inline_run()
    assert reprec.ret == 0
    assert outcomes(reprec) == {"test_skips": "skipped", "test_skipif": "skipped", "test_allowed": "skipped",
                                "test_allowed_skipif": "skipped", "test_allowed_without_reason": "skipped",
                                "test_xfail": "xfailed", "test_runs": "passed"}


def test_marked_skip_passes_under_ci(pytester, monkeypatch):
    pytester.makeconftest(CONFTEST)
    pytester.makeini(INI)
    pytester.makepyfile(test_inner="""
        import pytest

        @pytest.mark.allowed_skip(reason="an optional extra")
        def test_allowed():
            pytest.skip("optional extra missing")
        """)
    monkeypatch.setenv("CI", "1")
    result = pytester.runpytest()
    result.assert_outcomes(skipped=1)
    assert result.ret == 0


def test_module_level_skip_fails_under_ci(pytester, monkeypatch):
    pytester.makeconftest(CONFTEST)
    pytester.makeini(INI)
    pytester.makepyfile(test_inner="""
        import pytest
        pytest.importorskip("a_module_that_is_not_installed")

        def test_never_collected():
            pass
        """)
    monkeypatch.setenv("CI", "1")
    result = pytester.runpytest()
    assert result.ret != 0
    result.stdout.fnmatch_lines(["*test_inner.py was skipped under CI*a_module_that_is_not_installed*"])


def test_the_marker_is_registered(pytestconfig):
    assert any(line.startswith("allowed_skip(reason)") for line in pytestconfig.getini("markers"))

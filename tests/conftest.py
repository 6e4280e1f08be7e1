"""Shared test setup: strict numerics, seeds, and the path of ../shared (tests may read it)."""

import os

import numpy as np
import pytest

SHARED = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "shared"))
os.environ.setdefault("MPLBACKEND", "Agg")
# The suite runs on CasADi's virtual machine (no compile in every test); tests/test_fast_core.py
# runs the compiled paths and checks that they give the same answers.
os.environ.setdefault("NMSK_FAST_CORE", "0")


@pytest.fixture
def shared():
    if not os.path.isdir(SHARED):
        pytest.skip("../shared is not beside this checkout")
    return SHARED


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

"""Shared test setup: strict numerics, seeds, and the folder of test data (tests/data)."""

import os
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data"
os.environ.setdefault("MPLBACKEND", "Agg")
# The suite runs on CasADi's virtual machine (no compile in every test); tests/test_fast_core.py
# runs the compiled paths and checks that they give the same answers.
os.environ.setdefault("NMSK_FAST_CORE", "0")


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

"""Shared small fixtures for the solver tests (test_kernels, test_solver, test_validation, ...)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_DIR = ROOT.parent / "shared" / "reference" / "validation"


@pytest.fixture(scope="session")
def physics_defaults() -> dict:
    """The ``physics:`` section of config/config.yaml (the methods.md defaults), read-only."""
    with open(ROOT / "config" / "config.yaml") as fh:
        return copy.deepcopy(yaml.safe_load(fh)["physics"])


@pytest.fixture
def physics(physics_defaults) -> dict:
    """A private deep copy of the physics defaults that a test may modify."""
    return copy.deepcopy(physics_defaults)


@pytest.fixture
def single_thread():
    """Run Numba kernels on one thread (the machine is shared: 2 threads on 2 busy cores are ~8x
    slower than 1 for the small test scenes).  Results do not depend on the thread count."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    """/work/shared/reference/validation (Martin & Moyce table, Biesel table)."""
    if not REFERENCE_DIR.is_dir():
        pytest.skip(f"reference data not found at {REFERENCE_DIR}")
    return REFERENCE_DIR


# --------------------------------------------------------------------------- small 2D scenes
# The builders live in the package (surfsph.stability uses them for the stability study).
from surfsph.stability import build_dambreak, build_tank  # noqa: E402


@pytest.fixture
def make_tank():
    return build_tank


@pytest.fixture
def make_dambreak():
    return build_dambreak

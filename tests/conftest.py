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
def build_tank(physics: dict, *, dx: float = 0.02, width_m: float = 1.0, depth_m: float = 0.5,
               wall_height_m: float | None = None, overhang: bool = True, **sim_kwargs):
    """2D hydrostatic tank (methods.md §13): fluid lattice hanging from the SWL, hydrostatic density,
    mass ρ dx², boundary particles at dx/β on the floor and both walls, wall planes for the checks."""
    import numpy as np

    from surfsph.sph import geometry
    from surfsph.sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

    s = SolverSettings.from_config(physics, 2, dx, depth_m=depth_m, fall_height_m=depth_m,
                                   still_water_level_m=depth_m)
    fluid = geometry.fill_fluid(dx, (0.0, width_m), depth_m)
    rho = hydrostatic_density(fluid[:, 1], depth_m, s)
    top = wall_height_m if wall_height_m is not None else depth_m + 0.3
    bnd = geometry.box_walls_2d(dx / s.boundary_spacing_ratio, width_m, top,
                                overhang_m=s.support_radius_m if overhang else 0.0)
    walls = Walls(planes=np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [width_m, 0.0, -1.0, 0.0]]))
    sim = Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**2, bnd, [-0.1, -0.1],
                     [width_m + 0.1, top + 0.2], walls=walls, **sim_kwargs)
    return sim


def build_dambreak(physics: dict, *, a_m: float = 0.05715, a_over_dx: int = 20, length_a: float = 5.0,
                   velocity=(0.0, 0.0), overhang: bool = True, **sim_kwargs):
    """Martin & Moyce (1952) column a × 2a (n² = 2) against the left wall of a tank length_a·a long.

    a = 2.25 in = 0.05715 m as in the experiment; c0 from H_fall = 2a (methods.md §2); K = k_MK g D
    with D = 2a, the column height (the 'still-water' depth of this scene)."""
    import numpy as np

    from surfsph.sph import geometry
    from surfsph.sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

    dx = a_m / a_over_dx
    column = 2.0 * a_m
    length = length_a * a_m
    top = 3.0 * a_m
    s = SolverSettings.from_config(physics, 2, dx, depth_m=column, fall_height_m=column,
                                   still_water_level_m=column)
    fluid = geometry.fill_fluid(dx, (0.0, a_m), column)
    rho = hydrostatic_density(fluid[:, 1], column, s)
    bnd = geometry.box_walls_2d(dx / s.boundary_spacing_ratio, length, top,
                                overhang_m=s.support_radius_m if overhang else 0.0)
    walls = Walls(planes=np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [length, 0.0, -1.0, 0.0]]))
    vel = np.tile(np.asarray(velocity, dtype=float), (fluid.shape[0], 1))
    margin = 4 * dx
    sim = Simulation(s, fluid, vel, rho, rho * dx**2, bnd, [-margin, -margin], [length + margin, top + margin],
                     walls=walls, **sim_kwargs)
    return sim


@pytest.fixture
def make_tank():
    return build_tank


@pytest.fixture
def make_dambreak():
    return build_dambreak

"""How fast this machine is right now: a fixed reference workload timed beside every run and
benchmark (issue 7).

This project's 2-core virtual machines differ in speed by up to 2.8x between days for the same
code (README "Cost"), so a wall time measured on one day does not compare with one measured on
another.  The reference workload is the solver's own fluid pair pass (``Simulation.force_pass``:
the Wendland C2 gradient, the Tait pressure term, Morris' laminar viscosity and the lagged SPS
stress, methods.md §1-5) on a fixed block of particles, one thread, whose settings are written
out here and never follow the configuration.  Its cost per listed pair, in ns, is the day's speed;
a run's or a benchmark's cost divided by it compares across days, to the extent that a slow day
slows every part of a step alike (an assumption: the reference is compute-bound in L2, the study
scenes gather from memory).
"""

from __future__ import annotations

import statistics
import time

import numba
import numpy as np

#: the reference block: N_SIDE^3 particles at spacing DX_M, h = 1.3 dx, hydrostatic, at rest
N_SIDE = 24
DX_M = 0.01
#: timed force passes (the median is reported), after one untimed warm-up pass; on this project's VM
#: the median of 7 scattered by ±17 % within minutes, of 21 by ±4 % (twenty-second session)
PASSES = 21


def reference_simulation():
    """The reference block as a Simulation: a 24 x 24 x 24 lattice (13 824 particles) of water at
    rest in hydrostatic balance, no walls, methods.md's SPS set-up with the stress summed in the
    pair pass (``sps.coupling: lagged``), half neighbour lists."""
    from .sph import geometry
    from .sph.solver import Simulation, SolverSettings, hydrostatic_density

    side = N_SIDE * DX_M
    h = 1.3 * DX_M
    settings = SolverSettings(
        dim=3, particle_spacing_m=DX_M, smoothing_length_m=h, reference_density_kg_m3=1000.0,
        tait_exponent=7.0, reference_sound_speed_m_s=10.0 * np.sqrt(2.0 * 9.81 * side), gravity_m_s2=9.81,
        laminar_viscosity_m2_s=1e-6, sps_enabled=True, smagorinsky_constant=0.12, isotropic_constant=0.0066,
        artificial_viscosity_alpha=0.0, delta_sph_coefficient=0.0, boundary_spacing_ratio=3.0,
        boundary_force_coefficient=1.0, boundary_depth_m=side, still_water_level_m=side,
        shepard_interval_steps=20, integrator="verlet", cfl_factor=0.3, neighbour_rebuild_interval_steps=10,
        neighbour_skin_m=0.1 * 2.0 * h, boundary_model="analytic", sps_coupling="lagged", pair_symmetry=True)
    fluid = geometry.fill_fluid(DX_M, (0.0, side), side, y_range=(0.0, side))
    rho = hydrostatic_density(fluid[:, -1], side, settings)
    margin = 0.05
    return Simulation(settings, fluid, np.zeros_like(fluid), rho, rho * DX_M**3, np.zeros((0, 3)),
                      [-margin] * 3, [side + margin] * 3)


def reference_pair_ns(passes: int = PASSES) -> dict:
    """Time the reference block's force pass on one thread: ``{"pair_ns": median ns per listed
    pair (half list: each pair once), "pass_s": median seconds per pass, "pairs": listed pairs,
    "particles", "passes"}``.  Numba's thread count is restored afterwards; about 1 s."""
    sim = reference_simulation()
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        sim.force_pass(sim.pos, sim.vel, sim.rho)  # warm-up (and compilation on a cold cache)
        times = []
        for _ in range(max(1, int(passes))):
            started = time.perf_counter()
            sim.force_pass(sim.pos, sim.vel, sim.rho)
            times.append(time.perf_counter() - started)
    finally:
        numba.set_num_threads(previous)
    pairs = int(sim.ff_start[-1])
    pass_s = statistics.median(times)
    return {"pair_ns": 1e9 * pass_s / pairs, "pass_s": pass_s, "pairs": pairs, "particles": sim.n_fluid,
            "passes": len(times)}

"""Solver-level properties: the early-rebuild guard never misses a pair (methods.md §8), the
fluid-fluid and fluid-boundary lists cover every pair inside 2h at every force evaluation, mass is
conserved exactly, and results do not depend on the thread count (forces.py docstring)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surfsph.sph import neighbours

pytestmark = pytest.mark.usefixtures("single_thread")


def _missing_pairs(points, others, start, index, radius, same, half=False):
    """Pairs (a, j) with |x_a − x_j| < radius that are absent from the list of a (from the list of
    min(a, j) for a half list, which holds each pair once)."""
    d2 = ((points[:, None, :] - others[None, :, :]) ** 2).sum(-1)
    hit = d2 < radius * radius
    if same:
        np.fill_diagonal(hit, False)
    if half:
        hit = np.triu(hit)
    missing = 0
    for a in np.flatnonzero(hit.any(axis=1)):
        listed = set(index[start[a]:start[a + 1]].tolist())
        missing += len(set(np.flatnonzero(hit[a]).tolist()) - listed)
    return missing


def _check_lists(sim, positions):
    support = sim.settings.support_radius_m
    m_ff = _missing_pairs(positions, positions, sim.ff_start, sim.ff_index, support, True,
                          half=sim.settings.pair_symmetry)
    m_fb = _missing_pairs(positions, sim.fixed_pos, *neighbours.expand_runs(sim.fb_start, sim.fb_index),
                          support, False)
    return m_ff + m_fb


def test_early_rebuild_guard_never_misses_a_pair(physics, make_dambreak):
    """Dam break (a/dx = 10, to T = 2) with a big skin (0.5 · 2h) and a rebuild interval of 10⁶ steps:
    only the skin/2 displacement guard can trigger rebuilds.  At every force evaluation (the state
    at the step's start and the predictor's half-step state) every fluid-fluid and fluid-boundary pair
    inside 2h is in the lists (brute force).  The guard must fire (rebuilds > 1)."""
    physics["neighbour_skin_ratio"] = 0.5
    physics["neighbour_rebuild_interval_steps"] = 10**6
    sim = make_dambreak(physics, a_over_dx=10)
    t_end = 2.0 / math.sqrt(2 * 9.81 / 0.05715)
    missed = 0
    checked = 0
    while sim.time_s < t_end - 1e-12:
        sim.begin_step()
        missed += _check_lists(sim, sim.pos)
        sim.advance(t_end)
        missed += _check_lists(sim, sim._pos_half)  # the corrector's force state, same lists
        checked += 2
    assert checked > 200
    assert sim.n_rebuilds > 3, "the guard never fired: the test does not exercise it"
    assert missed == 0


def test_guard_test_is_sensitive(physics, make_dambreak, monkeypatch):
    """Negative control: with the displacement guard switched off the same check does find missed
    pairs, so the zero above is meaningful."""
    from surfsph.sph.solver import Simulation

    physics["neighbour_skin_ratio"] = 0.05
    physics["neighbour_rebuild_interval_steps"] = 10**6
    monkeypatch.setattr(Simulation, "_needs_rebuild",
                        lambda self, dt: self.steps_since_rebuild >= self.settings.neighbour_rebuild_interval_steps)
    sim = make_dambreak(physics, a_over_dx=10)
    missed = 0
    for _ in range(150):
        sim.begin_step()
        sim.advance(1.0)
        missed += _check_lists(sim, sim.pos)
        if missed:
            break
    assert missed > 0


def test_mass_conserved_and_state_finite(physics, make_dambreak):
    """Mass is a per-particle constant (Σm bitwise unchanged, including through rebuilds and the
    Shepard filter); time lands exactly on t_end."""
    sim = make_dambreak(physics, a_over_dx=10)
    m0 = np.sort(sim.mass.copy())
    from surfsph.sph import runner

    runner.run(sim, 0.03, progress_interval_wall_s=1e9)
    assert sim.time_s == 0.03
    assert np.array_equal(np.sort(sim.mass), m0)
    assert np.isfinite(sim.pos).all() and np.isfinite(sim.vel).all()
    assert sim.step > 20  # the Shepard filter (every 20 steps) ran at least once


def test_results_independent_of_thread_count(physics, make_dambreak):
    """forces.py: every particle gathers its sums in a fixed order, so 1 and 2 threads agree bitwise."""
    import numba

    from surfsph.sph import runner

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread only")
    out = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        sim = make_dambreak(physics, a_over_dx=10)
        runner.run(sim, 0.01, progress_interval_wall_s=1e9)
        out.append((sim.pos.copy(), sim.vel.copy(), sim.rho.copy()))
    numba.set_num_threads(1)
    for a, b in zip(*out):
        assert np.array_equal(a, b)


def _resident_mb(field: str) -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0
    raise KeyError(field)


def test_rebuild_holds_little_memory_beyond_the_steady_arrays(physics, make_dambreak):
    """A rebuild (sort by cell, reorder, Verlet lists; solver.Simulation.rebuild) needs, beyond the
    arrays the run holds anyway, the sort's cell index and order (8 + 8 B per particle), the cell
    starts and the list build's chunk buffer (n/16 points × 96 × 4 B = 24 B per particle below
    131 072 points), which it takes while the old lists are freed: its high-water mark stays within
    48 B per particle of the resident set before it (3D, 48 000 particles, SPS on with the lagged
    coupling, which keeps τ in an array of its own: 48 B per particle, the largest array reordered;
    the pre-pass's τ lives in the record, rewritten after a rebuild).  Measured with the kernel's
    peak-RSS reset (/proc/self/clear_refs, Linux): 24–35 B per particle in five runs.  The reorder once gathered through ``np.take(..., out=)`` in its default mode, which
    buffers ``out`` (a whole copy of τ at once; measured 54 B per particle), and the chunk buffer
    was 3 MB whatever the size (measured 69 B per particle)."""
    import os

    if not os.path.exists("/proc/self/clear_refs"):
        pytest.skip("needs Linux /proc/self/clear_refs")
    physics["boundary_model"] = "analytic"
    physics["sps"]["coupling"] = "lagged"
    sim = make_dambreak(physics, a_over_dx=20, dim=3, width_a=3.0)
    assert sim.settings.sps_enabled and sim.tau.shape == (sim.n_fluid, 6)
    for _ in range(3):  # every work array written (resident) before measuring
        sim.begin_step()
        sim.advance(1e9)
    # relabel the particles in reverse (the same physical state) so that the rebuild must reorder
    # every per-particle array, as one does after particles have crossed cells
    for name in ("pos", "vel", "rho", "mass", "ids", "vel_prev", "rho_prev", "tau", "nu_t"):
        arr = getattr(sim, name)
        if arr is not None and arr.shape[0] == sim.n_fluid:
            setattr(sim, name, np.ascontiguousarray(arr[::-1]))
    before_mb = _resident_mb("VmRSS")
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
    sim.rebuild()
    extra_b = (_resident_mb("VmHWM") - before_mb) * 2**20 / sim.n_fluid
    assert np.array_equal(np.sort(sim.ids), np.arange(sim.n_fluid)) and not np.array_equal(
        sim.ids, np.arange(sim.n_fluid)[::-1])  # it did reorder
    assert extra_b < 48.0, f"a rebuild took {extra_b:.1f} B per particle beyond the steady arrays"


def test_sps_strain_of_linear_shear(physics):
    """SPS pass (methods.md §5): for an interior particle in a uniform shear u = γ̇ z on a lattice the
    SPH velocity gradient is γ̇ within the lattice's second-moment error (measured 3 %), so ν_t ≈ (Cs dx)² γ̇."""
    from surfsph.sph import forces, geometry, kernels
    from surfsph.sph.cells import CellGrid, sort_points
    from surfsph.sph.neighbours import build_list, symmetric_blocks

    dx = 0.02
    h = 1.3 * dx
    pos = geometry.fill_fluid(dx, (0.0, 0.4), 0.4)
    grid = CellGrid.covering([0, 0], [0.4, 0.4], 2 * h)
    order, cs = sort_points(pos, grid)
    pos = np.ascontiguousarray(pos[order])
    start, index = build_list(pos, pos, cs, grid.origin_m, grid.cell_size_m, grid.shape, 2 * h, True, half=True)
    blocks = symmetric_blocks(start, index, 64, True)
    shear = 2.0
    vel = np.column_stack([shear * pos[:, 1], np.zeros(len(pos))])
    rho = np.full(len(pos), 1000.0)
    mass = rho * dx * dx
    tau = np.zeros((len(pos), 6))
    nu_t = np.zeros(len(pos))
    forces.sps_stress(pos, vel, rho, mass, start, index, blocks, True, h, kernels.wendland_normalisation(h, 2),
                      0.12, 0.0066, dx, tau, nu_t)
    centre = np.argmin(np.hypot(pos[:, 0] - 0.2, pos[:, 1] - 0.2))
    expected = (0.12 * dx) ** 2 * shear  # |S| = (2 S_ij S_ij)^½ = γ̇ for simple shear
    assert nu_t[centre] == pytest.approx(expected, rel=0.05)
    # τ_xz/ρ = 2 ν_t S_xz = ν_t γ̇, stored over ρ
    assert tau[centre, forces.XZ] * 1000.0 == pytest.approx(nu_t[centre] * shear, rel=0.05)

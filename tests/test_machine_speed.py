"""The machine-speed reference (surfsph.machine_speed): a fixed workload whose pair count is the
lattice's own, timed without changing the caller's thread count.  No wall time is asserted."""

from __future__ import annotations

import math

import numba
import numpy as np

from surfsph.machine_speed import N_SIDE, reference_pair_ns, reference_simulation


def _pairs_within(points: np.ndarray, radius: float) -> int:
    """Unordered pairs of distinct points closer than ``radius``, by brute force in row chunks."""
    count = 0
    r2 = radius * radius
    for lo in range(0, points.shape[0], 1024):
        chunk = points[lo:lo + 1024]
        d2 = ((chunk[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
        rows = np.arange(lo, lo + chunk.shape[0])[:, None]
        count += int(np.count_nonzero((d2 < r2) & (np.arange(points.shape[0])[None, :] > rows)))
    return count


def test_the_reference_block_is_the_fixed_lattice_and_its_list_is_complete():
    sim = reference_simulation()
    s = sim.settings
    assert sim.n_fluid == N_SIDE**3
    # the half list holds every pair inside 2h + skin once (what the timing divides by)
    radius = s.support_radius_m + s.neighbour_skin_m
    assert int(sim.ff_start[-1]) == _pairs_within(sim.pos, radius * (1 - 1e-12))


def test_reference_timing_reports_positive_figures_and_restores_the_thread_count():
    before = numba.get_num_threads()
    out = reference_pair_ns(passes=2)
    assert numba.get_num_threads() == before
    assert out["particles"] == N_SIDE**3 and out["passes"] == 2
    assert math.isfinite(out["pair_ns"]) and out["pair_ns"] > 0.0
    assert out["pair_ns"] == 1e9 * out["pass_s"] / out["pairs"]

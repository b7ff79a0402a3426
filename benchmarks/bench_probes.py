"""Cost of one probe sample (methods.md §10 gather) per node, for comparison with a solver step.

3D lattice of ~3e5 particles at dx = 0.04 m (h = 1.3 dx, cells of side 2h·1.1 as with the Verlet
skin), 1e5 fixed nodes in 2000 vertical columns (some above the free surface, as in the real
layout).  Prints one JSON object.  Run: python benchmarks/bench_probes.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np

from surfsph.probes import gather_probe_samples, node_cell_coordinates
from surfsph.sph.cells import CellGrid, sort_points


def bench_probe_sample(n_particles_side=(100, 60, 50), n_columns=(50, 40), n_levels=50,
                       dx=0.04, repeats=5, seed=0) -> dict:
    """Median wall time of one gather over all nodes, in ns per node (and totals)."""
    h = 1.3 * dx
    nx, ny, nz = n_particles_side
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    pos = (np.column_stack([i.ravel(), j.ravel(), k.ravel()]) + 0.5) * dx
    rng = np.random.default_rng(seed)
    pos += rng.uniform(-0.1, 0.1, pos.shape) * dx          # slightly disordered, like a real run
    surface = nz * dx
    upper = np.array([nx * dx, ny * dx, surface + 0.5])
    grid = CellGrid.covering(np.full(3, -0.1), upper + 0.1, 2.0 * h * 1.1)
    order, cell_start = sort_points(pos, grid)
    pos = np.ascontiguousarray(pos[order])
    n = pos.shape[0]
    vel = rng.normal(size=(n, 3))
    rho = np.full(n, 1000.0)
    pres = rng.normal(size=n)
    mass = np.full(n, 1000.0 * dx**3)
    cx = np.linspace(2 * h, nx * dx - 2 * h, n_columns[0])
    cy = np.linspace(2 * h, ny * dx - 2 * h, n_columns[1])
    cz = np.linspace(dx, surface + 0.2, n_levels)
    X, Y, Z = np.meshgrid(cx, cy, cz, indexing="ij")
    nodes = np.ascontiguousarray(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]))
    node_cells = node_cell_coordinates(nodes, grid.origin_m, grid.cell_size_m, grid.shape)
    out = np.empty((nodes.shape[0], 6), dtype=np.float32)
    args = (nodes, node_cells, pos, vel, rho, pres, mass, cell_start, grid.shape, h, 0.5, out)
    t = time.perf_counter()
    gather_probe_samples(*args)                              # compile (or load cache) + warm up
    first = time.perf_counter() - t
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        gather_probe_samples(*args)
        times.append(time.perf_counter() - t)
    med = float(np.median(times))
    return {
        "benchmark": "probe_sample_gather",
        "n_particles": int(n), "n_nodes": int(nodes.shape[0]), "particle_spacing_m": dx,
        "smoothing_length_m": h, "cell_size_m": grid.cell_size_m,
        "wet_fraction": float(np.mean(out[:, 5] >= 0.5)),
        "threads": numba.get_num_threads(), "repeats": repeats,
        "first_call_s": first, "sample_s_median": med, "sample_s_min": float(min(times)),
        "ns_per_node_per_sample": med / nodes.shape[0] * 1e9,
        "ns_per_node_per_sample_per_thread": med / nodes.shape[0] * 1e9 * numba.get_num_threads(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(json.dumps(bench_probe_sample(repeats=args.repeats), indent=2))


if __name__ == "__main__":
    main()

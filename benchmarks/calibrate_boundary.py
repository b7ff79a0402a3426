"""Calibrate k_MK (K = k_MK g D, Monaghan & Kajtar 2009 boundary, methods.md §4) on the hydrostatic tank.

At t = 0 (hydrostatic lattice and density) the mean vertical acceleration of the bottom fluid layer
(interior columns) is linear in k_MK: a_z(k) = a_z(0) + k (a_z(1) − a_z(0)).  k* = −a_z(0)/(a_z(1) − a_z(0))
puts that layer in force balance (as /tmp/exp/calib*.py).  Also reported: the wall-column (x = dx/2)
mean a_x and a_z at k*, which measure the side-wall balance and the tangential force of the
"local" depth mode, and the interior a_z (lattice error of the SPH pressure gradient).

Run: PYTHONPATH=src python benchmarks/calibrate_boundary.py [--boundary-force-depth local|uniform]
Prints JSON.  2D: 1.0 m wide tanks; 3D: 0.4 m × 0.4 m boxes; dx 0.02 and 0.04; depths 0.32 and 0.48 m (whole numbers of both spacings).
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numba
import numpy as np
import yaml

from surfsph.sph import geometry
from surfsph.sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

ROOT = Path(__file__).resolve().parents[1]


def accelerations(physics, dim, dx, depth, k, width):
    ph = copy.deepcopy(physics)
    ph[f"boundary_force_coefficient_{dim}d"] = k
    s = SolverSettings.from_config(ph, dim, dx, depth_m=depth, fall_height_m=depth, still_water_level_m=depth)
    beta = s.boundary_spacing_ratio
    if dim == 2:
        fluid = geometry.fill_fluid(dx, (0.0, width), depth)
        bnd = geometry.box_walls_2d(dx / beta, width, depth + 0.2)
        lo, hi = [-0.1, -0.1], [width + 0.1, depth + 0.3]
        planes = [[0, 0, 0, 1.0], [0, 0, 1.0, 0], [width, 0, -1.0, 0]]
    else:
        fluid = geometry.fill_fluid(dx, (0.0, width), depth, y_range=(0.0, width))
        bnd = geometry.box_walls_3d(dx / beta, width, width, depth + 0.2)
        lo, hi = [-0.1] * 3, [width + 0.1, width + 0.1, depth + 0.3]
        planes = [[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 1.0, 0, 0], [width, 0, 0, -1.0, 0, 0],
                  [0, 0, 0, 0, 1.0, 0], [0, width, 0, 0, -1.0, 0]]
    rho = hydrostatic_density(fluid[:, -1], depth, s)
    sim = Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**dim, bnd, lo, hi,
                     walls=Walls(planes=np.array(planes, dtype=float)))
    sim.evaluate(sim.pos, sim.vel, sim.rho)
    return sim.pos.copy(), sim.acc.copy()


def calibrate(physics, dim, dx, depth):
    width = 1.0 if dim == 2 else 0.4
    pos, a0 = accelerations(physics, dim, dx, depth, 0.0, width)
    _, a1 = accelerations(physics, dim, dx, depth, 1.0, width)
    x = pos[:, 0]
    z = pos[:, -1]
    inner = (x > 0.2 * width) & (x < 0.8 * width)
    if dim == 3:
        inner &= (pos[:, 1] > 0.2 * width) & (pos[:, 1] < 0.8 * width)
    bottom = inner & (np.abs(z - z.min()) < 1e-9)
    k_star = float(-a0[bottom, -1].mean() / (a1[bottom, -1].mean() - a0[bottom, -1].mean()))
    a_k = a0 + k_star * (a1 - a0)
    wall = (np.abs(x - 0.5 * dx) < 1e-9) & (z > 3 * dx) & (z < depth - 3 * dx)
    if dim == 3:
        wall &= (pos[:, 1] > 0.2 * width) & (pos[:, 1] < 0.8 * width)
    interior = inner & (z > 0.3 * depth) & (z < 0.7 * depth)
    corner = (x < dx) & (z < dx)
    if dim == 3:
        corner &= pos[:, 1] < dx
    return {
        "dim": dim, "dx_m": dx, "depth_m": depth, "n_fluid": int(pos.shape[0]), "bottom_layer_z_m": float(z.min()), "k_star": k_star,
        "bottom_layer_az_no_boundary_m_s2": float(a0[bottom, -1].mean()),
        "bottom_layer_az_per_unit_k_m_s2": float((a1 - a0)[bottom, -1].mean()),
        "wall_column_ax_at_k_star_m_s2": float(a_k[wall, 0].mean()),
        "wall_column_az_at_k_star_m_s2": float(a_k[wall, -1].mean()),
        "interior_az_m_s2": float(a_k[interior, -1].mean()),
        "corner_particle_acc_at_k_star_m_s2": [float(v) for v in a_k[corner].mean(axis=0)],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boundary-force-depth", choices=["local", "uniform"], default=None)
    ap.add_argument("--boundary-model", choices=["particles", "analytic"], default=None)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    numba.set_num_threads(args.threads)
    physics = yaml.safe_load(open(ROOT / "config" / "config.yaml"))["physics"]
    if args.boundary_force_depth:
        physics["boundary_force_depth"] = args.boundary_force_depth
    if args.boundary_model:
        physics["boundary_model"] = args.boundary_model
    t0 = time.time()
    rows = [calibrate(physics, dim, dx, depth) for dim in (2, 3) for dx in (0.02, 0.04) for depth in (0.32, 0.48)]
    print(json.dumps({"boundary_model": physics.get("boundary_model", "particles"),
                      "wall_stiffening_ratio": physics.get("wall_stiffening_ratio", 0.0),
                      "boundary_force_depth": physics["boundary_force_depth"],
                      "boundary_spacing_ratio": physics["boundary_spacing_ratio"],
                      "smoothing_length_ratio": physics["smoothing_length_ratio"],
                      "configured_k_2d": physics["boundary_force_coefficient_2d"],
                      "configured_k_3d": physics["boundary_force_coefficient_3d"],
                      "results": rows, "wall_time_s": round(time.time() - t0, 1)}, indent=1))


if __name__ == "__main__":
    main()

"""Solver cost benchmark: ns per particle-step for 2D and 3D dam breaks, 2-thread / 1-thread ratio,
per-phase split, peak memory per particle.  Prints JSON.

Each scene runs in its own subprocess (so its peak RSS is its own): build the Simulation, warm up
(Numba compiles on first use; cache=True afterwards), then, for 1 and 2 threads (numba.set_num_threads),
time ``steps`` full steps (begin_step + advance: two force evaluations with the predictor-corrector)
and each phase on its own with the Simulation's methods and kernels:
rebuild (counting sort + reorder + Verlet lists), sps (forces.sps_stress), interactions
(forces.interactions), integration (integrate.predictor + corrector), checks (Simulation.check).

Run: PYTHONPATH=src python benchmarks/bench_solver.py [--quick]   (total < 3 min on 2 cores)
Do not run while others benchmark: the 2-thread figure needs both cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def build_dambreak(dim: int, n_target: int):
    """Column a × (a) × 2a at dx = 0.01 holding ≈ n_target particles, in a tank 3a long."""
    import numpy as np
    import yaml

    from surfsph.sph import geometry
    from surfsph.sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

    physics = yaml.safe_load(open(ROOT / "config" / "config.yaml"))["physics"]
    dx = 0.01
    n_a = round((n_target / 2) ** (1 / dim))
    a = n_a * dx
    column = 2 * a
    s = SolverSettings.from_config(physics, dim, dx, depth_m=column, fall_height_m=column, still_water_level_m=column)
    db = dx / s.boundary_spacing_ratio
    top = 2.5 * a
    if dim == 2:
        fluid = geometry.fill_fluid(dx, (0.0, a), column)
        bnd = geometry.box_walls_2d(db, 3 * a, top)
        lo, hi = [-0.05, -0.05], [3 * a + 0.05, top + 0.05]
        planes = np.array([[0, 0, 0, 1.0], [0, 0, 1.0, 0], [3 * a, 0, -1.0, 0]])
    else:
        fluid = geometry.fill_fluid(dx, (0.0, a), column, y_range=(0.0, a))
        bnd = geometry.box_walls_3d(db, 3 * a, a, top)
        lo, hi = [-0.05] * 3, [3 * a + 0.05, a + 0.05, top + 0.05]
        planes = np.array([[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 1.0, 0, 0], [3 * a, 0, 0, -1.0, 0, 0],
                           [0, 0, 0, 0, 1.0, 0], [0, a, 0, 0, -1.0, 0]])
    rho = hydrostatic_density(fluid[:, -1], column, s)
    sim = Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**dim, bnd, lo, hi, walls=Walls(planes=planes))
    return sim


def _timed(fn, reps):
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps


def worker(dim: int, n_target: int, steps: int) -> dict:
    import numba
    import numpy as np

    from surfsph.sph import forces, integrate, kernels

    numba.set_num_threads(1)
    tiny = build_dambreak(dim, 200)  # load every compiled kernel first: RSS baseline excludes code
    tiny.begin_step()
    tiny.advance(10.0)
    tiny.check()
    del tiny
    rss0 = _rss_mb()
    t_build = time.perf_counter()
    sim = build_dambreak(dim, n_target)
    t_build = time.perf_counter() - t_build
    n = sim.n_fluid
    s = sim.settings
    h = s.smoothing_length_m
    alpha = kernels.wendland_normalisation(h, dim)
    for _ in range(2):  # warm-up (compilation is cached; this also sizes the work arrays)
        sim.begin_step()
        sim.advance(10.0)
    out = {"dim": dim, "n_fluid": n, "n_fixed_boundary": int(sim.fixed_pos.shape[0]),
           "build_s": round(t_build, 3), "threads": {}}
    max_threads = numba.config.NUMBA_NUM_THREADS
    for threads in sorted({1, min(2, max_threads)}):
        numba.set_num_threads(threads)
        sim.begin_step()
        sim.advance(10.0)
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.begin_step()
            sim.advance(10.0)
        per_step = (time.perf_counter() - t0) / steps
        reps = max(1, steps // 2)

        def sps():
            forces.sps_stress(sim.pos, sim.vel, sim.rho, sim.mass, sim.ff_start, sim.ff_index, h, alpha,
                              s.smagorinsky_constant, s.isotropic_constant, s.particle_spacing_m, sim.tau, sim.nu_t)

        def inter():
            forces.interactions(sim.pos, sim.vel, sim.rho, sim.mass, sim.pressure, sim.tau, sim.ff_start,
                                sim.ff_index, sim.fixed_pos, sim.fixed_coef, sim.fb_start, sim.fb_index,
                                sim.moving_pos, sim.moving_coef, sim.mb_start, sim.mb_index, h, alpha,
                                s.reference_density_kg_m3, s.reference_sound_speed_m_s, s.tait_exponent,
                                s.tait_stiffness_pa, s.laminar_viscosity_m2_s, s.sps_enabled,
                                s.artificial_viscosity_alpha, s.delta_sph_coefficient, s.gravity_m_s2,
                                sim.acc, sim.drho, sim.max_mu)

        pos, vel, rho = sim.pos.copy(), sim.vel.copy(), sim.rho.copy()

        def integration():
            integrate.predictor(pos, vel, rho, sim.acc, sim.drho, 0.0, sim._pos_half, sim._vel_half, sim._rho_half)
            integrate.corrector(pos, vel, rho, sim.acc, sim.drho, 0.0)

        phases = {"rebuild": _timed(sim.rebuild, reps), "sps": _timed(sps, reps),
                  "interactions": _timed(inter, reps), "integration": _timed(integration, reps),
                  "checks": _timed(sim.check, reps)}
        out["threads"][str(threads)] = {
            "ns_per_particle_step": per_step / n * 1e9,
            "step_ms": per_step * 1e3,
            "phase_ns_per_particle": {k: v / n * 1e9 for k, v in phases.items()},
            # one step = 2 x (sps + interactions) + integration + checks + rebuild / (interval ≈ 10)
            "phase_share_of_step": {
                "rebuild": phases["rebuild"] / s.neighbour_rebuild_interval_steps / per_step,
                "sps": 2 * phases["sps"] / per_step, "interactions": 2 * phases["interactions"] / per_step,
                "integration": phases["integration"] / per_step, "checks": phases["checks"] / per_step},
        }
    t1 = out["threads"].get("1", {}).get("step_ms")
    t2 = out["threads"].get("2", {}).get("step_ms")
    out["time_ratio_2_over_1_threads"] = (t2 / t1) if (t1 and t2) else None
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out["peak_rss_mb"] = round(peak_mb, 1)
    out["peak_bytes_per_fluid_particle"] = (peak_mb - rss0) * 2**20 / n
    out["neighbours_per_particle"] = float(sim.ff_start[-1] / n)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller scenes only")
    ap.add_argument("--worker", nargs=3, type=int, metavar=("DIM", "N", "STEPS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(*args.worker)))
        return
    scenes = [(2, 5000, 20), (2, 20000, 10), (2, 80000, 4),
              (3, 20000, 6), (3, 50000, 4), (3, 100000, 3), (3, 200000, 2)]
    if args.quick:
        scenes = [(2, 5000, 10), (3, 20000, 4)]
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    t0 = time.time()
    results = []
    for dim, n, steps in scenes:
        proc = subprocess.run([sys.executable, __file__, "--worker", str(dim), str(n), str(steps)],
                              capture_output=True, text=True, env=env)
        if proc.returncode:
            results.append({"dim": dim, "n_target": n, "error": proc.stderr.strip().splitlines()[-1:]})
            continue
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    print(json.dumps({"cpu_count": os.cpu_count(), "load_average": os.getloadavg(),
                      "scenes": results, "wall_time_s": round(time.time() - t0, 1)}, indent=1))


if __name__ == "__main__":
    main()

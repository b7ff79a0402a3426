"""The 2D dam-break surge front against Martin & Moyce (1952) over a ladder of resolutions.

The case of tests/test_validation.py's dam-break tests (stability.build_dambreak: column a × 2a,
a = 0.05715 m, n² = 2, tank 5a long, no overhang): for each a/dx in ``--a-over-dx`` the front
Z = x_front/a is read at T = t √(2g/a) = 0.25, 0.5, …, ``--t-max`` and compared with the table at
T + 0.175 (the gate-opening delay public suites apply; stability.MARTIN_MOYCE_SHIFT).  Three fronts:

* ``z_particle``: the furthest fluid particle (the tests' front);
* ``z_thick_<f>``: the furthest x at which the surge is at least f·a thick, with the thickness of
  the layer read in fixed bins a/20 wide (the highest particle in the bin + dx/2) — a front that a
  single particle ahead of the tongue does not move, in physical units so that it means the same at
  every resolution.

One JSON object per resolution: fronts and their errors by T, max |ΔZ| over T ≤ t_max for each
front, and, from the second resolution on, the change of each front from the previous (coarser)
resolution, max over T (a measured estimate of the numerical error when the ladder converges:
successive changes shrinking by a constant factor).  Then steps, wall time and cost.

    PYTHONPATH=src python benchmarks/dambreak_convergence.py --a-over-dx 20 40 80 \\
        --variant h2 boundary_model=analytic wall_images=mirror ...

Variants take physics overrides as in benchmarks/wave_damping.py.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from wave_damping import _override  # noqa: E402  (same KEY=VALUE overrides as the damping benchmark)

A_M = 0.05715  # Martin & Moyce's a = 2.25 in
G_M_S2 = 9.81
BIN_WIDTH_A = 1.0 / 20.0  # thickness bins a/20 wide: the coarsest dx of the ladder's tests


def thickness_front_m(x_m: np.ndarray, z_m: np.ndarray, dx_m: float, thickness_m: float) -> float:
    """Furthest x [m] at which the layer is at least ``thickness_m`` thick.

    Particles are binned by x in bins a/20 wide; a bin's thickness is its highest particle + dx/2
    (the bed is z = 0).  The front is the furthest particle of the furthest bin that is thick enough
    (NaN if none is)."""
    width = BIN_WIDTH_A * A_M
    bins = np.floor(x_m / width).astype(np.int64)
    n_bins = int(bins.max()) + 1
    top = np.full(n_bins, -np.inf)
    np.maximum.at(top, bins, z_m)
    thick = np.nonzero(top + 0.5 * dx_m >= thickness_m)[0]
    if thick.size == 0:
        return math.nan
    return float(x_m[bins == thick[-1]].max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a-over-dx", type=float, nargs="+", default=[20, 40, 80],
                    help="resolutions a/dx, coarse to fine (tests: 20 and 40)")
    ap.add_argument("--t-max", type=float, default=2.5, help="last T (methods.md §13: 2.5)")
    ap.add_argument("--thickness", type=float, nargs="*", default=[0.05, 0.1],
                    help="surge thicknesses f (in units of a) for the thickness fronts")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"),
                    help="a named set of physics overrides (repeatable)")
    args = ap.parse_args(argv)
    if any(r <= 0 for r in args.a_over_dx) or args.t_max < 0.25 or args.threads < 1:
        ap.error("--a-over-dx values must be > 0, --t-max >= 0.25, --threads >= 1")
    if any(not 0 < f < 2 for f in args.thickness):
        ap.error("--thickness values must lie in (0, 2) (units of a; the column is 2a high)")
    import numba

    sys.path.insert(0, str(ROOT / "src"))
    from surfsph.sph import runner
    from surfsph.stability import MARTIN_MOYCE_SHIFT, MARTIN_MOYCE_T, MARTIN_MOYCE_Z, build_dambreak

    numba.set_num_threads(args.threads)
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["physics"]
    times_T = np.arange(0.25, args.t_max + 1e-9, 0.25)
    z_exp = np.interp(times_T + MARTIN_MOYCE_SHIFT, MARTIN_MOYCE_T, MARTIN_MOYCE_Z)
    scale = math.sqrt(2.0 * G_M_S2 / A_M)
    fronts_keys = ["z_particle"] + [f"z_thick_{f:g}" for f in args.thickness]
    for spec in args.variant or [["defaults"]]:
        physics = copy.deepcopy(base)
        for assignment in spec[1:]:
            _override(physics, assignment)
        previous = None
        for a_over_dx in args.a_over_dx:
            wall0 = time.perf_counter()
            sim = build_dambreak(physics, a_m=A_M, a_over_dx=a_over_dx, overhang=False)
            dx = A_M / a_over_dx
            fronts = {k: [] for k in fronts_keys}
            for T in times_T:
                runner.run(sim, T / scale, progress_interval_wall_s=1e9)
                x, z = sim.pos[:, 0], sim.pos[:, -1]
                fronts["z_particle"].append(float(x.max()) / A_M)
                for f in args.thickness:
                    fronts[f"z_thick_{f:g}"].append(thickness_front_m(x, z, dx, f * A_M) / A_M)
            wall = time.perf_counter() - wall0
            line = {"variant": spec[0], "overrides": spec[1:], "a_over_dx": a_over_dx, "dx_m": dx,
                    "n_fluid": int(sim.n_fluid), "threads": args.threads, "T": times_T.round(3).tolist(),
                    "z_experiment": z_exp.round(4).tolist()}
            for k in fronts_keys:
                z = np.asarray(fronts[k])
                err = z - z_exp
                line[k] = z.round(4).tolist()
                line[f"{k}_error"] = err.round(4).tolist()
                line[f"{k}_max_abs_error"] = round(float(np.nanmax(np.abs(err))), 4)
                if previous is not None:
                    line[f"{k}_max_change_from_coarser"] = round(float(np.nanmax(np.abs(z - previous[k]))), 4)
            previous = {k: np.asarray(fronts[k]) for k in fronts_keys}
            line.update(steps=int(sim.step), wall_s=round(wall, 1),
                        ns_per_particle_step=round(1e9 * wall / max(sim.step * sim.n_fluid, 1), 1))
            print(json.dumps(line), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Does the kernel gradient correction feed still water?  The still tank of tests/test_stability.py
with the wide guarded mirror walls and the correction on, per wall clearance.

2D tank 1 m × 0.5 m, dx = 0.04 m, C = 0.2, 1 s of damped settling, then 6 s of free run; kinetic
energy Σ ½ m |v|² (J per metre of width) every 0.2 s.  One JSON line per clearance: the means over
the first and last quarter of the record and the largest value (tests/test_stability.py's
criteria: the last quarter below the first, no sample above twice the first quarter's largest).

    PYTHONPATH=src python benchmarks/still_tank_kgc.py --clearance 0 0.5 1.0

``--clearance`` values are physics.gradient_correction.wall_clearance_ratio (standard gradient
within r · 2h of a wall or the bed).  One thread.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: tests/test_validation.py's WIDE_GUARDED_MIRROR (2D part) at the still tank's C = 0.2
WIDE_GUARDED = dict(cfl_factor=0.2, boundary_model="analytic", wall_images="mirror", smoothing_length_ratio=1.5,
                    boundary_force_coefficient_2d=1.0, wall_guard_ratio=0.25)


def kinetic_energy_record(physics: dict, duration_s: float = 6.0, sample_s: float = 0.2) -> np.ndarray:
    from surfsph import stability
    from surfsph.sph import runner

    sim = stability.build_tank(physics, dx=0.04, width_m=1.0, depth_m=0.5, settling_duration_s=1.0)
    runner.run(sim, 0.0, progress_interval_wall_s=1e9)
    ke = []
    for i in range(1, int(round(duration_s / sample_s)) + 1):
        runner.run(sim, i * sample_s, progress_interval_wall_s=1e9)
        ke.append(0.5 * float(np.sum(sim.mass * np.sum(sim.vel**2, axis=1))))
    return np.asarray(ke)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clearance", type=float, nargs="+", default=[0.0],
                    help="wall_clearance_ratio values (0 to 2)")
    args = ap.parse_args(argv)
    if any(not 0.0 <= c <= 2.0 for c in args.clearance):
        ap.error(f"--clearance values must lie in 0..2 (got {args.clearance})")
    import numba

    sys.path.insert(0, str(ROOT / "src"))
    numba.set_num_threads(1)
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["physics"]
    for clearance in args.clearance:
        physics = copy.deepcopy(base)
        physics.update(WIDE_GUARDED)
        physics["gradient_correction"] = dict(physics["gradient_correction"], mode="kgc",
                                              wall_clearance_ratio=clearance)
        ke = kinetic_energy_record(physics)
        quarter = ke.size // 4
        print(json.dumps({"wall_clearance_ratio": clearance, "ke_first_quarter_J": round(float(ke[:quarter].mean()), 4),
                          "ke_last_quarter_J": round(float(ke[-quarter:].mean()), 4),
                          "ke_max_J": round(float(ke.max()), 4)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

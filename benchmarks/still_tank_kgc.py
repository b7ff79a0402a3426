"""Does the kernel gradient correction feed still water?  The still tank of tests/test_stability.py
with the wide guarded mirror walls and the correction on, per wall clearance or named variant.

2D tank 1 m × 0.5 m, dx = 0.04 m, C = 0.2, 1 s of damped settling, then 6 s of free run; every
0.2 s the kinetic energy Σ ½ m |v|², and the full budget (J per metre of width): gravitational
Σ m g z and the Tait EOS's elastic energy Σ m e(ρ), e(ρ) = ∫_ρ0^ρ P(ρ')/ρ'² dρ' (the internal
energy whose rate m P/ρ² dρ/dt the pressure term's work balances, pair by pair, for any
antisymmetric pair gradient).  One JSON line per variant: the kinetic energy's means over the
first and last quarter of the record and its largest value (tests/test_stability.py's criteria:
the last quarter below the first, no sample above twice the first quarter's largest), and the
change of the total K + G + E from the first sample to the last.

    PYTHONPATH=src python benchmarks/still_tank_kgc.py --clearance 0 0.5 1.0
    PYTHONPATH=src python benchmarks/still_tank_kgc.py --variant no_shepard shepard_interval_steps=0

``--clearance`` values are physics.gradient_correction.wall_clearance_ratio (standard gradient
within r · 2h of a wall or the bed).  ``--variant NAME KEY=VALUE ...`` (repeatable) applies
physics overrides, as in benchmarks/wave_damping.py, on top of the wide guarded walls with the
correction on (``gradient_correction.mode=none`` switches it off).  One thread.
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
sys.path.insert(0, str(Path(__file__).resolve().parent))

from wave_damping import _override  # noqa: E402  (same KEY=VALUE overrides as the damping benchmark)

#: tests/test_validation.py's WIDE_GUARDED_MIRROR (2D part) at the still tank's C = 0.2
WIDE_GUARDED = dict(cfl_factor=0.2, boundary_model="analytic", wall_images="mirror", smoothing_length_ratio=1.5,
                    boundary_force_coefficient_2d=1.0, wall_guard_ratio=0.25)


def tait_elastic_energy_j(mass_kg, rho_kg_m3, rho0_kg_m3: float, stiffness_pa: float, exponent: float) -> float:
    """Σ m e(ρ), e(ρ) = ∫_ρ0^ρ P/ρ'² dρ' for P = B((ρ/ρ0)^γ − 1) (methods.md §2):
    e = B [ρ^(γ−1)/(ρ0^γ (γ−1)) + 1/ρ − γ/(ρ0 (γ−1))]."""
    rho = np.asarray(rho_kg_m3, dtype=np.float64)
    g = exponent
    e = stiffness_pa * (rho ** (g - 1.0) / (rho0_kg_m3**g * (g - 1.0)) + 1.0 / rho - g / (rho0_kg_m3 * (g - 1.0)))
    return float(np.sum(np.asarray(mass_kg) * e))


def energy_record(physics: dict, duration_s: float = 6.0, sample_s: float = 0.2) -> dict:
    """Kinetic, gravitational and elastic energy [J/m] every ``sample_s`` of the free run."""
    from surfsph import stability
    from surfsph.sph import runner

    sim = stability.build_tank(physics, dx=0.04, width_m=1.0, depth_m=0.5, settling_duration_s=1.0)
    s = sim.settings
    runner.run(sim, 0.0, progress_interval_wall_s=1e9)
    out = {"kinetic": [], "gravitational": [], "elastic": []}
    for i in range(1, int(round(duration_s / sample_s)) + 1):
        runner.run(sim, i * sample_s, progress_interval_wall_s=1e9)
        out["kinetic"].append(0.5 * float(np.sum(sim.mass * np.sum(sim.vel**2, axis=1))))
        out["gravitational"].append(float(np.sum(sim.mass * s.gravity_m_s2 * sim.pos[:, -1])))
        out["elastic"].append(tait_elastic_energy_j(sim.mass, sim.rho, s.reference_density_kg_m3,
                                                    s.tait_stiffness_pa, s.tait_exponent))
    return {k: np.asarray(v) for k, v in out.items()}


def summary(record: dict) -> dict:
    ke = record["kinetic"]
    total = ke + record["gravitational"] + record["elastic"]
    quarter = ke.size // 4
    return {"ke_first_quarter_J": round(float(ke[:quarter].mean()), 4),
            "ke_last_quarter_J": round(float(ke[-quarter:].mean()), 4),
            "ke_max_J": round(float(ke.max()), 4),
            "total_change_J": round(float(total[-1] - total[0]), 4),
            "gravitational_change_J": round(float(record["gravitational"][-1] - record["gravitational"][0]), 4),
            "elastic_change_J": round(float(record["elastic"][-1] - record["elastic"][0]), 4)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clearance", type=float, nargs="+", default=None,
                    help="wall_clearance_ratio values (0 to 2; default 0 when no --variant is given)")
    ap.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"),
                    help="a named set of physics overrides on the corrected wide guarded tank (repeatable)")
    args = ap.parse_args(argv)
    clearances = args.clearance if args.clearance is not None else ([] if args.variant else [0.0])
    if any(not 0.0 <= c <= 2.0 for c in clearances):
        ap.error(f"--clearance values must lie in 0..2 (got {clearances})")
    import numba

    sys.path.insert(0, str(ROOT / "src"))
    numba.set_num_threads(1)
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["physics"]
    base.update(WIDE_GUARDED)
    base["gradient_correction"] = dict(base["gradient_correction"], mode="kgc")
    runs = [({"wall_clearance_ratio": c}, [f"gradient_correction.wall_clearance_ratio={c}"]) for c in clearances]
    runs += [({"variant": spec[0], "overrides": spec[1:]}, spec[1:]) for spec in args.variant or []]
    for label, overrides in runs:
        physics = copy.deepcopy(base)
        for assignment in overrides:
            _override(physics, assignment)
        try:
            line = dict(label, **summary(energy_record(physics)))
        except Exception as exc:  # an unstable variant is a result, not a crash of the benchmark
            line = dict(label, unstable=f"{type(exc).__name__}: {exc}")
        print(json.dumps(line), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Numerical wave damping against cost: the linear standing wave of surfsph.standing_wave.

One JSON object per line per (variant, dx): the share of the mode's velocity amplitude kept in
every period (max |B| per period, 1 = no damping), the mean loss per period (log fit over the whole
periods after the first), and the cost (steps, wall time of the wave periods, ns per particle-step)
measured in the same process - so that variants compare within one run.

A variant is a name and physics overrides (dotted keys into config.yaml's physics section):

    PYTHONPATH=src python benchmarks/wave_damping.py --dx 0.04 0.02 --periods 4 \
        --variant defaults --variant h2 smoothing_length_ratio=2.0 --variant no_sps sps.enabled=false

Without --variant it runs ``defaults``.  Threads: --threads (default 1).  A variant that goes
unstable prints its line with the solver's message under ``unstable`` and the others still run
(exit status 1).  Wall times compare
within one run only; run nothing else beside it when the cost figures matter.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _override(physics: dict, assignment: str) -> None:
    key, sep, text = assignment.partition("=")
    if not sep or not key:
        raise SystemExit(f"wave_damping: override {assignment!r} is not KEY=VALUE (e.g. sps.enabled=false)")
    node = physics
    parts = key.split(".")
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            raise SystemExit(f"wave_damping: {key!r} is not a physics key (no section {part!r})")
        node = node[part]
    if parts[-1] not in node:
        raise SystemExit(f"wave_damping: {key!r} is not a physics key; allowed: {', '.join(sorted(node))}")
    node[parts[-1]] = yaml.safe_load(text)


def add_variant_arguments(ap: argparse.ArgumentParser, records_name: str) -> None:
    """--threads, --save-records DIR (records DIR/<records_name>_<variant>.npz) and --variant, as
    benchmarks/flume_waves.py and benchmarks/beach_setup.py take them."""
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--save-records", type=Path, default=None, metavar="DIR",
                    help=f"write each variant's gauge records to DIR/{records_name}_<variant>.npz (atomic)")
    ap.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"),
                    help="a named set of physics overrides (repeatable)")


def variant_physics(variants, base_physics: dict):
    """(name, overrides, physics) per --variant (the defaults when none is given), each physics a
    deep copy of ``base_physics`` with its KEY=VALUE overrides applied."""
    for spec in variants or [["defaults"]]:
        physics = copy.deepcopy(base_physics)
        for assignment in spec[1:]:
            _override(physics, assignment)
        yield spec[0], spec[1:], physics


def loss_per_period(b_max_per_period) -> float:
    """1 − exp(slope) of a least-squares line through log max|B| over periods 1, 2, … (period 0
    holds the start-up value B(0) = 1 and is left out)."""
    values = np.asarray(b_max_per_period[1:], dtype=float)
    if values.size < 2 or np.any(values <= 0.0):
        return math.nan
    slope = np.polyfit(np.arange(1, values.size + 1), np.log(values), 1)[0]
    return float(1.0 - math.exp(slope))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=float, nargs="+", default=[0.04], help="particle spacings [m]")
    ap.add_argument("--periods", type=float, default=4.0, help="wave periods after the start (>= 2)")
    ap.add_argument("--amplitude", type=float, default=0.05, help="mode amplitude a [m] (H = 2a)")
    ap.add_argument("--wavelengths", type=int, default=1, help="tank length in wavelengths")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"),
                    help="a named set of physics overrides (repeatable)")
    args = ap.parse_args(argv)
    if args.periods < 2:
        ap.error(f"--periods must be at least 2 (got {args.periods:g}): the loss is fitted over periods 1..")
    if any(d <= 0 for d in args.dx) or args.amplitude <= 0 or args.wavelengths < 1 or args.threads < 1:
        ap.error("--dx and --amplitude must be > 0, --wavelengths and --threads >= 1")
    import numba

    sys.path.insert(0, str(ROOT / "src"))
    from surfsph.standing_wave import run_standing_wave

    numba.set_num_threads(args.threads)
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["physics"]
    variants = args.variant or [["defaults"]]
    plans = []
    for spec in variants:
        physics = copy.deepcopy(base)
        for assignment in spec[1:]:
            _override(physics, assignment)
        plans.append((spec[0], spec[1:], physics))
    from surfsph.errors import SimulationUnstable

    failed = 0
    for dx in args.dx:
        for name, overrides, physics in plans:
            try:
                r = run_standing_wave(physics, dx, periods=args.periods, amplitude_m=args.amplitude,
                                      n_wavelengths=args.wavelengths)
            except SimulationUnstable as exc:
                # a variant that goes unstable is a result too: record it and go on with the others
                failed += 1
                print(json.dumps({"variant": name, "overrides": overrides, "dx_m": dx,
                                  "h_over_dx": physics["smoothing_length_ratio"], "amplitude_m": args.amplitude,
                                  "wavelengths": args.wavelengths, "threads": args.threads,
                                  "unstable": str(exc)}), flush=True)
                continue
            print(json.dumps({
                "variant": name, "overrides": overrides, "dx_m": dx,
                "h_over_dx": physics["smoothing_length_ratio"], "amplitude_m": args.amplitude,
                "wavelengths": args.wavelengths, "threads": args.threads, "n_fluid": r["n_fluid"],
                "period_s": round(r["period_s"], 6), "steps": r["steps"],
                "wall_run_s": round(r["wall_run_s"], 2),
                "ns_per_particle_step": round(1e9 * r["wall_run_s"] / (r["steps"] * r["n_fluid"]), 1),
                "b_max_per_period": [round(v, 4) for v in r["b_max_per_period"]],
                "loss_per_period": round(loss_per_period(r["b_max_per_period"]), 4),
            }), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

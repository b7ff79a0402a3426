"""Whole-step cost of solver settings that can change on a live run, measured alternately in one
process on one scene (issue 7): ratios that a noisy machine does not distort.

On a shared VM the same 20 steps can take 0.35 or 0.54 s from one minute to the next, so the cost of
an option is measured by alternating it with the reference: the scene is built once (a named case
of config/config.yaml at 0.04 m, its physics overrides applied), every variant runs a warm-up step
(Numba compiles on first use), then ``--rounds`` rounds each run ``--steps`` whole steps
(begin_step + advance) of every variant in turn, on the same evolving state.  A variant sets
attributes of the live :class:`surfsph.sph.solver.SolverSettings` (``NAME=VALUE``), only those
that every step reads afresh (:data:`LIVE_SETTINGS`); the first variant is the reference.

One JSON object per variant: seconds per step in every round, best and median, and the reference's
best and median over the variant's (> 1 = the variant is faster); and the rate in fluid particle-steps
per second (from the median).  Numbers compare within one run only.

    PYTHONPATH=src python benchmarks/bench_interleaved.py --case test3_mirror \\
        --variant every sps_refresh_interval_steps=1 --variant n5 sps_refresh_interval_steps=5

Threads: --threads (default 2; set before anything runs).  Run nothing else beside it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# settings that every step reads afresh, so that they can change between rounds on a live run
LIVE_SETTINGS = ("sps_refresh_interval_steps", "shepard_interval_steps", "cfl_factor",
                 "verlet_correction_interval_steps")


def _parse_variant(spec: list[str], fields: dict) -> tuple[str, dict]:
    name, assignments = spec[0], {}
    for text in spec[1:]:
        key, sep, value = text.partition("=")
        if not sep or key not in fields:
            raise SystemExit(f"bench_interleaved: {text!r} is not NAME=VALUE with NAME a solver setting "
                             f"(e.g. sps_refresh_interval_steps=5; allowed: {', '.join(sorted(fields))})")
        kind = fields[key]
        try:
            assignments[key] = (value.lower() in ("1", "true", "yes")) if kind is bool else kind(value)
        except ValueError:
            raise SystemExit(f"bench_interleaved: {key} takes a {kind.__name__}, got {value!r}") from None
        if not assignments[key] > 0:
            raise SystemExit(f"bench_interleaved: {key} must be > 0 (got {value})")
    return name, assignments


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="test3_mirror", help="a case of config/config.yaml (its physics applied)")
    ap.add_argument("--dx", type=float, default=0.04, help="particle spacing [m]")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20, help="steps per variant per round")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "SETTING=VALUE"), required=True,
                    help="a named set of solver settings (repeatable; the first is the reference)")
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.steps < 1 or args.threads < 1 or args.dx <= 0:
        ap.error("--rounds, --steps and --threads must be >= 1 and --dx > 0")
    if len(args.variant) < 2:
        ap.error("give at least two --variant (the first is the reference)")
    import numba

    numba.set_num_threads(args.threads)
    sys.path.insert(0, str(ROOT / "src"))
    from surfsph.config import case_config, load_config
    from surfsph.errors import ConfigError
    from surfsph.scene import build_scene
    from surfsph.sph.solver import SolverSettings

    types = {f.name: str(f.type) for f in dataclasses.fields(SolverSettings)}
    fields = {name: {"int": int, "float": float}[types[name]] for name in LIVE_SETTINGS}
    variants = [_parse_variant(spec, fields) for spec in args.variant]
    try:
        case = case_config(load_config([ROOT / "config" / "config.yaml"]), args.case)
    except ConfigError as exc:
        raise SystemExit(f"bench_interleaved: {exc}") from None
    if any(a.get("sps_refresh_interval_steps", 1) > 1 for _, a in variants) and case["physics"]["sps"]["coupling"] != "lagged":
        raise SystemExit(f"bench_interleaved: sps_refresh_interval_steps > 1 needs a case with sps.coupling lagged "
                         f"({args.case} has {case['physics']['sps']['coupling']!r})")
    sim = build_scene(case, args.dx, sample_interval_s=None).simulation
    settings = sim.settings

    def apply(assignments):
        for key, value in assignments.items():
            setattr(settings, key, value)

    def steps(n):
        for _ in range(n):
            sim.begin_step()
            sim.advance(1e9)

    for _, assignments in variants:  # warm-up: every code path compiled before timing
        apply(assignments)
        steps(2)
    times = {name: [] for name, _ in variants}
    for _ in range(args.rounds):
        for name, assignments in variants:
            apply(assignments)
            t0 = time.perf_counter()
            steps(args.steps)
            times[name].append((time.perf_counter() - t0) / args.steps)
    ref = times[variants[0][0]]
    for name, assignments in variants:
        t = times[name]
        print(json.dumps({
            "case": args.case, "dx_m": args.dx, "n_fluid": sim.n_fluid, "threads": args.threads,
            "variant": name, "settings": assignments, "rounds": args.rounds, "steps_per_round": args.steps,
            "step_s": [round(v, 4) for v in t], "best_step_s": round(min(t), 4),
            "median_step_s": round(statistics.median(t), 4),
            "reference_over_variant_best": round(min(ref) / min(t), 3),
            "reference_over_variant_median": round(statistics.median(ref) / statistics.median(t), 3),
            "particle_steps_per_s": round(sim.n_fluid / statistics.median(t)),
            "simulated_time_s": round(sim.time_s, 5),
        }), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

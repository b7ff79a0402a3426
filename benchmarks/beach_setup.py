"""Set-down and set-up of regular waves on a plane beach against radiation-stress theory.

methods.md §13: outside the breakers η̄ = −H² k / (8 sinh 2kh) (Longuet-Higgins & Stewart 1964);
inside the surf zone dη̄/dx = −K dh/dx with K = 1/(1 + 8/(3γ²)) and γ fitted from the computed
H/(h + η̄) (Bowen, Inman & Simmons 1968).  A 2D piston flume (surfsph.beach.run_beach): still-water
depth ``--depth`` over ``--flat`` m of flat bed, then a plane beach of ``--slope``; regular waves
of ``--height`` and ``--period`` from a Biesel paddle with a two-period ramp; gauges every
``--gauge-step`` m from 3 h to where the still water is 2.5 dx deep, read by methods.md §10's
mass-threshold gauge; averages over the whole periods of ``--window``; the inner surf zone's
gauges must be wet for ``--min-wet-fraction`` of it.  The defaults are those of
tests/test_validation.py's plane-beach tests.  One JSON object per
variant: per gauge x, h, set-up, H, the theory's set-down outside the breakers; the break point;
the fitted K against K(γ) for the mean, smallest and largest γ of the inner surf zone; the cost.

    PYTHONPATH=src python benchmarks/beach_setup.py --variant defaults \\
        --variant mirror_h2 boundary_model=analytic wall_images=mirror boundary_force_coefficient_2d=1.0 \\
        wall_guard_ratio=0.25 smoothing_length_ratio=2.0

Variants take physics overrides as in benchmarks/wave_damping.py.  The scene's numbers are
assumptions (README): a laboratory-scale beach whose surf zone holds ≥ 8 particle spacings of
depth at the break point at dx = 0.015 m.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from wave_damping import add_variant_arguments, variant_physics  # noqa: E402  (the damping benchmark's KEY=VALUE overrides)


def _round(values, digits=5):
    return [None if not np.isfinite(v) else round(float(v), digits) for v in np.asarray(values, dtype=float)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=float, default=0.015, help="particle spacing [m]")
    ap.add_argument("--depth", type=float, default=0.25, help="still-water depth over the flat [m]")
    ap.add_argument("--height", type=float, default=0.06, help="target wave height at the paddle [m]")
    ap.add_argument("--period", type=float, default=1.2, help="wave period [s]")
    ap.add_argument("--slope", type=float, default=1.0 / 12.0, help="beach slope (rise over run)")
    ap.add_argument("--flat", type=float, default=2.5, help="flat length from the paddle to the beach toe [m]")
    ap.add_argument("--gauge-step", type=float, default=0.05, help="gauge spacing [m] (test: 0.05)")
    ap.add_argument("--min-wet-fraction", type=float, default=0.95,
                    help="inner-surf gauges must be wet for this fraction of the window (test: 0.95)")
    ap.add_argument("--window", type=float, nargs=2, default=[9.6, 21.6], metavar=("T0", "T1"),
                    help="averaging window [s], whole periods from T0")
    add_variant_arguments(ap, "beach")
    args = ap.parse_args(argv)
    for name in ("dx", "depth", "height", "period", "slope", "flat", "gauge_step"):
        if getattr(args, name) <= 0:
            ap.error(f"--{name.replace('_', '-')} must be > 0 (got {getattr(args, name):g})")
    if not 0.0 <= args.min_wet_fraction <= 1.0:
        ap.error(f"--min-wet-fraction must be in [0, 1] (got {args.min_wet_fraction:g})")
    if args.threads < 1:
        ap.error(f"--threads must be >= 1 (got {args.threads})")
    if not 0 <= args.window[0] < args.window[1] or args.window[1] - args.window[0] < args.period:
        ap.error(f"--window must be 0 <= T0 < T1 spanning at least one period (got {args.window[0]:g} {args.window[1]:g})")
    import numba

    sys.path.insert(0, str(ROOT / "src"))
    from surfsph.atomic import atomic_path
    from surfsph.beach import analyse_setup, run_beach

    numba.set_num_threads(args.threads)
    # the solver's progress lines (every 60 s of wall time) go to stderr; the JSON results to stdout
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S", stream=sys.stderr)
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["physics"]
    shallowest = 2.5 * args.dx
    x_last = args.flat + (args.depth - shallowest) / args.slope
    gauges_x = np.arange(3.0 * args.depth, x_last + 1e-9, args.gauge_step)
    for variant, overrides, physics in variant_physics(args.variant, base):
        wall0 = time.perf_counter()
        try:
            r = run_beach(physics, args.dx, gauges_x, args.window[1], depth_m=args.depth,
                          wave_height_m=args.height, period_s=args.period, beach_slope=args.slope,
                          flat_length_m=args.flat, progress=60.0)
        except Exception as exc:  # an unstable variant is a result, not a crash of the benchmark
            print(json.dumps({"variant": variant, "overrides": overrides, "dx_m": args.dx,
                              "failed": f"{type(exc).__name__}: {exc}",
                              "wall_s": round(time.perf_counter() - wall0, 1)}), flush=True)
            continue
        wall = time.perf_counter() - wall0
        a = analyse_setup(r["times_s"], r["eta_m"], gauges_x, r["still_water_depth_m"], tuple(args.window),
                          args.period, physics["gravity_m_s2"], inner_surf_min_depth_m=shallowest,
                          min_wet_fraction=args.min_wet_fraction)
        if args.save_records is not None:
            with atomic_path(args.save_records / f"beach_{variant}.npz") as tmp:
                with open(tmp, "wb") as fh:
                    np.savez_compressed(fh, times_s=r["times_s"], eta_m=r["eta_m"], gauges_x_m=gauges_x,
                                        still_water_depth_m=r["still_water_depth_m"], window_s=np.asarray(args.window))
        sim = r["sim"]
        out = {"variant": variant, "overrides": overrides, "dx_m": args.dx, "depth_m": args.depth,
               "wave_height_m": args.height, "period_s": args.period, "beach_slope": args.slope,
               "flat_length_m": args.flat, "window_s": list(args.window), "n_periods": a["n_periods"],
               "threads": args.threads, "n_fluid": sim.n_fluid, "steps": sim.step, "wall_s": round(wall, 1),
               "ns_per_particle_step": round(1e9 * wall / (sim.step * sim.n_fluid), 1),
               "gauges_x_m": _round(gauges_x, 3), "still_water_depth_m": _round(a["still_water_depth_m"], 4),
               "setup_m": _round(a["setup_m"]), "wave_height_m_measured": _round(a["wave_height_m"]),
               "theory_set_down_m": _round(a["theory_set_down_m"]), "wet_fraction": _round(a["wet_fraction"], 3),
               "inner_surf_x_m": _round(gauges_x[a["inside"]], 3),
               "breaks": a["breaks"], "break_x_m": a["break_x_m"], "break_height_m": round(a["break_height_m"], 5),
               "break_depth_m": round(a["break_depth_m"], 4)}
        for key in ("K_fit", "intercept_m", "gamma_mean", "gamma_min", "gamma_max", "K_gamma_mean",
                    "K_gamma_min", "K_gamma_max", "shape_factor_mean", "K_shape_mean", "K_shape_min",
                    "K_shape_max"):
            if key in a:
                out[key] = round(a[key], 4)
        print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

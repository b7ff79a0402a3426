"""Progressive waves from a piston against Biesel, per solver option: the slow Biesel flume.

The set-up of tests/test_validation.py::test_piston_flume_biesel (methods.md §13): h = 0.5 m,
H = 0.1 m, T = 1.5 s, Biesel stroke with a one-period ramp, a flat flume ``--length`` m long
closed by a vertical wall, gauges every 0.5 m from 3h = 1.5 m to 5L = 14 m, window 11.5-14.5 s
(the end-wall reflection misses it in a 24 m flume).  One JSON object per variant with the
height at each gauge (max - min of the water level over the window), the mean height against the
target (criterion 5 %), the celerity from the first-harmonic phase against ω/k (criterion 2 %),
the first-harmonic height 2 a1 at each gauge and its mean against the target (reported, not a
criterion; docs/validation.md §3e''), the steps and the cost.  Two gauges read the water level:
the highest particle within dx/2 of the gauge plus dx/2 (keys without prefix, the tests' gauge)
and methods.md §10's mass-threshold gauge, where the kernel completeness crosses 0.5 on a line of
nodes dx/4 apart (keys ``kernel_*``).  ``period_mean_height`` is the mean wave height: crest to
trough in each whole period of the window, averaged over periods and gauges
(stability.wave_statistics).  ``--save-records DIR`` keeps both gauges' records.

    PYTHONPATH=src python benchmarks/flume_waves.py --variant kgc gradient_correction.mode=kgc

Variants take physics overrides as in benchmarks/wave_damping.py; ``--second-order`` adds Madsen's
paddle term (piston.PistonMotion).  At dx = 0.02 one variant is about 30 000 particles and an hour
or more on one thread; run variants in separate processes to use both cores, and compare wall
times only between processes that ran side by side.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from wave_damping import add_variant_arguments, variant_physics  # noqa: E402  (the damping benchmark's KEY=VALUE overrides)

TARGET_HEIGHT_M = 0.1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=float, default=0.02, help="particle spacing [m] (test: 0.02)")
    ap.add_argument("--length", type=float, default=24.0, help="flat flume length [m] (test: 24)")
    ap.add_argument("--gauges", type=float, nargs=3, default=[1.5, 14.0, 0.5], metavar=("FIRST", "LAST", "STEP"),
                    help="gauge positions [m] (test: 1.5 14 0.5)")
    ap.add_argument("--window", type=float, nargs=2, default=[11.5, 14.5], metavar=("T0", "T1"),
                    help="measurement window [s] (test: 11.5 14.5)")
    ap.add_argument("--second-order", action="store_true", help="Madsen's second-order paddle term")
    add_variant_arguments(ap, "flume")
    args = ap.parse_args(argv)
    first, last, step = args.gauges
    if args.dx <= 0 or args.length <= 0 or step <= 0 or last < first or args.threads < 1:
        ap.error("--dx, --length and the gauge step must be > 0, LAST >= FIRST, --threads >= 1")
    if not 0 <= args.window[0] < args.window[1]:
        ap.error(f"--window must be 0 <= T0 < T1 (got {args.window[0]:g} {args.window[1]:g})")
    if last >= args.length:
        ap.error(f"the last gauge ({last:g} m) must lie inside the flume (--length {args.length:g} m)")
    import numba

    sys.path.insert(0, str(ROOT / "src"))
    from surfsph.atomic import atomic_path
    from surfsph.stability import run_flume, wave_statistics

    numba.set_num_threads(args.threads)
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["physics"]
    gauges_x = np.arange(first, last + 1e-9, step)
    for variant, overrides, physics in variant_physics(args.variant, base):
        wall0 = time.perf_counter()
        try:
            r = run_flume(physics, args.dx, gauges_x, tuple(args.window), flat_length_m=args.length,
                          second_order=args.second_order)
        except Exception as exc:  # an unstable variant is a result, not a crash of the benchmark
            print(json.dumps({"variant": variant, "overrides": overrides, "dx_m": args.dx,
                              "second_order": args.second_order, "failed": f"{type(exc).__name__}: {exc}",
                              "wall_s": round(time.perf_counter() - wall0, 1)}), flush=True)
            continue
        wall = time.perf_counter() - wall0
        sim = r["sim"]
        mean_h = float(np.mean(r["heights"]))
        mean_h1 = float(np.nanmean(r["first_harmonic_heights"]))  # 2 a1, what Biesel's transfer function predicts
        omega = r["motion"].omega
        # mean wave height: crest-to-trough in each whole period of the window, averaged over periods and gauges
        period_h, _ = wave_statistics(r["times_s"], r["eta_m"], gauges_x, omega, tuple(args.window))
        kernel_period_h, _ = wave_statistics(r["times_s"], r["kernel_eta_m"], gauges_x, omega, tuple(args.window))
        if args.save_records is not None:
            with atomic_path(args.save_records / f"flume_{variant}.npz") as tmp:
                with open(tmp, "wb") as fh:
                    np.savez_compressed(fh, times_s=r["times_s"], eta_m=r["eta_m"], kernel_eta_m=r["kernel_eta_m"],
                                        gauges_x_m=gauges_x, window_s=np.asarray(args.window))
        print(json.dumps({
            "variant": variant, "overrides": overrides, "dx_m": args.dx, "length_m": args.length,
            "second_order": args.second_order, "window_s": list(args.window), "threads": args.threads,
            "n_fluid": sim.n_fluid, "steps": sim.step, "wall_s": round(wall, 1),
            "ns_per_particle_step": round(1e9 * wall / (sim.step * sim.n_fluid), 1),
            "gauges_x_m": [round(float(x), 3) for x in gauges_x],
            "heights_m": [round(float(h), 4) for h in r["heights"]],
            "mean_height_m": round(mean_h, 5), "height_rel_error": round(mean_h / TARGET_HEIGHT_M - 1.0, 4),
            "first_harmonic_heights_m": [round(float(h), 4) for h in r["first_harmonic_heights"]],
            "mean_first_harmonic_height_m": round(mean_h1, 5),
            "first_harmonic_rel_error": round(mean_h1 / TARGET_HEIGHT_M - 1.0, 4),
            "celerity_m_s": round(float(r["celerity"]), 5),
            "celerity_rel_error": round(float(r["celerity"] / r["celerity_linear"] - 1.0), 4),
            "kernel_heights_m": [round(float(h), 4) for h in r["kernel_heights"]],
            "kernel_height_rel_error": round(float(np.nanmean(r["kernel_heights"])) / TARGET_HEIGHT_M - 1.0, 4),
            "kernel_first_harmonic_heights_m": [round(float(h), 4) for h in r["kernel_first_harmonic_heights"]],
            "kernel_first_harmonic_rel_error":
                round(float(np.nanmean(r["kernel_first_harmonic_heights"])) / TARGET_HEIGHT_M - 1.0, 4),
            "kernel_celerity_rel_error": round(float(r["kernel_celerity"] / r["celerity_linear"] - 1.0), 4),
            "period_mean_height_rel_error": round(period_h / TARGET_HEIGHT_M - 1.0, 4),
            "kernel_period_mean_height_rel_error": round(kernel_period_h / TARGET_HEIGHT_M - 1.0, 4),
        }), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

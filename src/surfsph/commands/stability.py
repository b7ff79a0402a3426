"""``surfsph stability``: the stability study of issue 6 (config ``stability:``), on cheap 2D scenes.

Writes OUTPUT_DIR/stability.csv (one row per run), envelope.json, envelope.png and one heat map per
configured pair (surfsph.stability).  Exit 0 even when runs are unstable: finding where the methods
fail is the purpose; a run's failure is a row of the table, not an error of the command.
"""

from __future__ import annotations

import logging
import sys

from ._common import DEFAULT_CONFIG


def register(subparsers):
    p = subparsers.add_parser(
        "stability", help="stability study: sweep C, beta, H/dx, Shepard, alpha, c0 factor, integrator",
        description="Run the configured stability sweep (config stability:) over the 2D hydrostatic "
                    "tank, the Martin & Moyce dam break and the piston flume over a beach; classify each "
                    "run stable_accurate / stable_inaccurate / unstable and write stability.csv, "
                    "envelope.json, envelope.png and the pair heat maps into OUTPUT_DIR.")
    p.add_argument("--config", metavar="FILE", action="append", default=None,
                   help=f"config file; repeat to overlay files in order, later ones win (default: {DEFAULT_CONFIG})")
    p.add_argument("--output-dir", metavar="DIR", required=True, help="output directory, e.g. results/stability")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="parallel runs, one Numba thread each (default: stability.workers)")
    p.add_argument("--scene", action="append", default=None, choices=["tank", "dambreak", "flume"],
                   help="run only this scene's points (repeatable; default: all)")
    p.add_argument("--replot", action="store_true",
                   help="only rewrite envelope.json and the figures from OUTPUT_DIR/stability.csv")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..config import load_config
    from ..errors import ConfigError
    from ..stability import run_sweep

    config = load_config(list(args.config) if args.config else [DEFAULT_CONFIG])
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {args.workers}")
    root = logging.getLogger("surfsph")
    if not root.handlers:
        h = logging.StreamHandler(sys.stderr)
        h.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S"))
        root.addHandler(h)
    root.setLevel(logging.INFO)
    logging.getLogger("surfsph.solver").setLevel(logging.ERROR)  # per-run Mach warnings: in the table
    if args.replot:
        from pathlib import Path

        from ..errors import DataError
        from ..stability import replot

        if not (Path(args.output_dir) / "stability.csv").is_file():
            raise DataError(f"{Path(args.output_dir) / 'stability.csv'} not found: run the sweep first")
        for f in replot(config, args.output_dir):
            print(f)
        return 0
    result = run_sweep(config, args.output_dir, workers=args.workers, only=args.scene)
    counts = {}
    for r in result["rows"]:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    print(f"{len(result['rows'])} runs: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    for f in result["files"]:
        print(f)
    return 0

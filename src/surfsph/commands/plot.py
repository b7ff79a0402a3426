"""`surfsph plot`: write every figure of one run (seed Figs. 5-10; 2D: cross-shore H and set-up)."""

from __future__ import annotations

from pathlib import Path

from ..errors import DataError
from ._common import add_config_args, resolve


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "plot", help="write results/{case}/dx{dx}/figures/*.png",
        description="Write the figures of one run: speed snapshot at the last probe sample (Fig. 5), "
                    "mean current (6), set-up (7), vorticity per window (8), transect at one third "
                    "of the depth (9), station profiles (10); for 2D cases a cross-shore wave-height "
                    "and set-up figure.  Laboratory points are overlaid when present in --lab-dir.  "
                    "Prints the paths written, one per line.")
    add_config_args(parser, dx=True)
    parser.add_argument("--means", metavar="NC", required=True, help="means.nc of the run")
    parser.add_argument("--probes-dir", metavar="DIR", required=True,
                        help="the run's probes/ directory (grid.nc, gauges.nc)")
    parser.add_argument("--lab-dir", metavar="DIR", default=None,
                        help="laboratory data directory (e.g. data/dronen2002); optional")
    parser.add_argument("--output-dir", metavar="DIR", required=True,
                        help="directory for the PNG files (e.g. results/C/dxD/figures)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from ..plots import plot_all

    _, case_cfg, dx = resolve(args)
    if not Path(args.means).is_file():
        raise DataError(f"means file {args.means} does not exist (run the average stage first)")
    if not Path(args.probes_dir).is_dir():
        raise DataError(f"probes directory {args.probes_dir} does not exist")
    for path in plot_all(case_cfg, dx, args.means, args.probes_dir, args.output_dir, args.lab_dir):
        print(path)
    return 0

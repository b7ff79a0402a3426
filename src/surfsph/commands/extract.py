"""`surfsph extract`: raw probe segments of a run → CF-1.11 probe netCDF files (DESIGN.md)."""

from __future__ import annotations

from ._common import add_config_args, resolve


def register(subparsers):
    parser = subparsers.add_parser(
        "extract", help="convert a run's raw probe segments to CF netCDF (grid, transect, profiles, "
                        "gauges)",
        description="Read RUN_DIR/layout.npz and RUN_DIR/probes/seg_*.npz (checked contiguous from "
                    "sample 0) and write the probe files of DESIGN.md 'Probe netCDF' into "
                    "OUTPUT_DIR: grid.nc, transect_x{x}.nc, profiles.nc, gauges.nc (2D cases: "
                    "grid.nc and gauges.nc), with the water level from the alpha = wet_threshold "
                    "crossing.")
    add_config_args(parser, dx=True)
    parser.add_argument("--run-dir", metavar="DIR", required=True,
                        help="solver run directory, e.g. results/test3/dx0.04/run")
    parser.add_argument("--output-dir", metavar="DIR", required=True,
                        help="directory for the netCDF files, e.g. results/test3/dx0.04/probes")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from ..bathymetry import still_water_level
    from ..config import stage_hash
    from ..probes import extract_probes

    _, case_cfg, dx = resolve(args)
    paths = extract_probes(args.run_dir, case_cfg, dx, still_water_level(case_cfg), args.output_dir,
                           stage_hash(case_cfg, "extract", dx))
    for p in paths:
        print(p)
    return 0

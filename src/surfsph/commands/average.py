"""`surfsph average`: probe netCDF files → wave-averaged fields means.nc (DESIGN.md, Means)."""

from __future__ import annotations

from ._common import add_config_args, resolve


def register(subparsers):
    parser = subparsers.add_parser(
        "average", help="wave-average the probe files into means.nc (set-up, currents, vorticity)",
        description="Average the probe files of PROBES_DIR (grid.nc, transect_x{x}.nc, profiles.nc, "
                    "gauges.nc; 2D cases grid.nc and gauges.nc) over every window of "
                    "averaging.windows (whole wave periods ending at end_s) and write the CF-1.11 "
                    "file of DESIGN.md 'Means': set-up, flux-form depth-averaged current, vorticity, "
                    "low-passed rms, one-third-depth transect velocity, profiles and gauge wave "
                    "heights (methods.md section 11).")
    add_config_args(parser, dx=True)
    parser.add_argument("--probes-dir", metavar="DIR", required=True,
                        help="directory of the probe netCDF files, e.g. results/test3/dx0.04/probes")
    parser.add_argument("--output", metavar="NC", required=True,
                        help="means file to write, e.g. results/test3/dx0.04/means.nc")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from ..averaging import average_probes
    from ..bathymetry import still_water_level
    from ..config import stage_hash

    _, case_cfg, dx = resolve(args)
    average_probes(args.probes_dir, case_cfg, dx, still_water_level(case_cfg), args.output,
                   stage_hash(case_cfg, "average", dx))
    print(args.output)
    return 0

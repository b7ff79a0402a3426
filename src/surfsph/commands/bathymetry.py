"""`surfsph bathymetry`: write a case's bed (CF netCDF) and its plan-view/section figure."""

from __future__ import annotations

from ._common import add_config_args, resolve


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bathymetry", help="write results/{case}/bathymetry.nc and its figure",
        description="Write the case's bed elevation and still-water depth (CF-1.11 netCDF) and a "
                    "figure with a plan view and cross-shore sections through bar and channel.")
    add_config_args(parser)
    parser.add_argument("--output", metavar="NC", required=True, help="netCDF file to write")
    parser.add_argument("--figure", metavar="PNG", required=True, help="PNG figure to write")
    parser.set_defaults(func=run)


def run(args) -> int:
    from ..bathymetry import write_bathymetry
    from ..config import stage_hash

    _, case_cfg, _ = resolve(args)  # any config error is raised here, before anything is written
    write_bathymetry(case_cfg, args.output, args.figure, stage_hash(case_cfg, "bathymetry"))
    return 0

"""`surfsph compare`: score means.nc against the digitised laboratory data → comparison.json."""

from __future__ import annotations

from ._common import add_config_args, resolve


def register(subparsers):
    parser = subparsers.add_parser(
        "compare", help="compare means.nc with the Droenen (2002) laboratory data present",
        description="Interpolate the model means (averaging.primary_window) to the points of every "
                    "laboratory CSV present in DATA_DIR (or DATA_DIR/<case>/; format in "
                    "data/dronen2002/README.md) and write RMSE, bias, Willmott skill d and Pearson r "
                    "per dataset.  Absent datasets are listed as 'not available' with the file they "
                    "need; a malformed file is an error naming its line.")
    add_config_args(parser, dx=True)
    parser.add_argument("--means", metavar="NC", required=True,
                        help="means file, e.g. results/test1a/dx0.02/means.nc")
    parser.add_argument("--data-dir", metavar="DIR", default="data/dronen2002",
                        help="directory of the laboratory CSV files (default: data/dronen2002)")
    parser.add_argument("--output", metavar="JSON", required=True,
                        help="comparison file to write, e.g. results/test1a/dx0.02/comparison.json")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from pathlib import Path

    from ..errors import DataError
    from ..labdata import compare_with_lab

    _, case_cfg, dx = resolve(args)
    if not Path(args.data_dir).is_dir():
        raise DataError(f"laboratory data directory {args.data_dir} does not exist")
    result = compare_with_lab(args.means, args.data_dir, case_cfg, args.output, dx)
    for kind, entry in result["datasets"].items():
        print(f"{kind}: {entry['status']}" + (f" (needs {entry['needs']})" if "needs" in entry else ""))
    return 0

"""`surfsph findings`: the seed's qualitative findings checked on means.nc → findings.json."""

from __future__ import annotations

from ._common import add_config_args, resolve


def register(subparsers):
    parser = subparsers.add_parser(
        "findings", help="check the seed's findings (rip, cells, set-up, profiles, waves) on means.nc",
        description="Evaluate the seed's findings at averaging.primary_window of MEANS and write "
                    "findings.json (DESIGN.md 'Findings'): offshore rip in the channel, rip growing "
                    "toward the side wall, opposite rotation of the bar and near-shore cells "
                    "(bar cell dV/dx - dU/dy > 0), set-up higher behind the bar, rip stronger near "
                    "the bed, offshore wave height within 10 %% of H, set-up shoreward of breaking. "
                    "Checks that do not apply (2D cases, missing data) have passed = null.  The "
                    "exit status is 0 whatever the checks' outcome.")
    add_config_args(parser, dx=True)
    parser.add_argument("--means", metavar="NC", required=True,
                        help="means file, e.g. results/test3/dx0.04/means.nc")
    parser.add_argument("--output", metavar="JSON", required=True,
                        help="findings file to write, e.g. results/test3/dx0.04/findings.json")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from ..findings import write_findings

    _, case_cfg, dx = resolve(args)
    result = write_findings(args.means, case_cfg, args.output, dx)
    for check in result["checks"]:
        state = {True: "pass", False: "FAIL", None: "n/a"}[check["passed"]]
        print(f"{state:4s}  {check['name']}")
    if len(result["by_window"]) > 1:
        print("by window (passed / applicable):")
        for row in result["by_window"]:
            print(f"  {row['window']:>12s}  {row['start_s']:7.2f}-{row['end_s']:7.2f} s  "
                  f"{row['n_passed']} / {row['n_applicable']}")
    return 0

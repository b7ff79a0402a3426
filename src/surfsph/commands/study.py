"""`surfsph study {resolution,speed-accuracy,summary}`: the study across runs (surfsph.study)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ConfigError
from ._common import DEFAULT_CONFIG, add_config_args, config_files


def _add_config_only(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE", action="append", default=None,
                        help=f"config file; repeat to overlay files in order (default: {DEFAULT_CONFIG})")
    parser.add_argument("--case", metavar="NAME", action="append", default=None,
                        help="case to include (repeatable; default: run_cases)")
    parser.add_argument("--results-dir", metavar="DIR", default="results",
                        help="root of results/{case}/dx{dx}/ (default: results)")
    parser.add_argument("--benchmarks-dir", metavar="DIR", default="benchmarks",
                        help="root of benchmarks/results/simulate/{case}_dx{dx}.tsv (default: benchmarks)")
    parser.add_argument("--threads", type=int, default=1,
                        help="simulate threads, for core-hours when a benchmark lacks cpu_time "
                             "(core-hours = s * threads / 3600; default 1)")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "study", help="resolution study, speed-accuracy chart, summary",
        description="Study-level products across runs (results/{case}/resolution_study.*, "
                    "results/study/).")
    sub = parser.add_subparsers(dest="study_command", metavar="STUDY", required=True)

    p = sub.add_parser("resolution", help="transects of every dx and the grid-convergence index",
                       description="Overlay the transect of every particle spacing of a case and, with "
                                   "three spacings, compute the observed order and GCI (Celik et al. "
                                   "2008) of the mean rip speed and maximum set-up.")
    add_config_args(p)
    p.add_argument("--dx", metavar="SPACING", action="append", default=None,
                   help="particle spacing [m] (repeatable; default: the case's particle_spacings_m)")
    p.add_argument("--means", metavar="NC", action="append", default=None,
                   help="means.nc per --dx, same order (default: results/{case}/dx{dx}/means.nc)")
    p.add_argument("--results-dir", metavar="DIR", default="results")
    p.add_argument("--window", default=None, help="averaging window (default: primary_window)")
    p.add_argument("--lab-dir", metavar="DIR", default=None, help="laboratory data directory")
    p.add_argument("--output-png", metavar="PNG", required=True)
    p.add_argument("--output-json", metavar="JSON", required=True)
    p.set_defaults(func=run_resolution)

    p = sub.add_parser("speed-accuracy", help="cost (core-hours) against error, one point per run",
                       description="Chart and CSV of cost against error for every run.")
    _add_config_only(p)
    p.add_argument("--output-png", metavar="PNG", required=True)
    p.add_argument("--output-csv", metavar="CSV", required=True)
    p.set_defaults(func=run_speed_accuracy)

    p = sub.add_parser("summary", help="results/study/summary.md listing every run",
                       description="Markdown summary: every run's cost, findings and figures.")
    _add_config_only(p)
    p.add_argument("--resolution-json", metavar="JSON", action="append", default=[],
                   help="resolution_study.json to list (repeatable)")
    p.add_argument("--speed-accuracy-png", metavar="PNG", default=None)
    p.add_argument("--speed-accuracy-csv", metavar="CSV", default=None)
    p.add_argument("--output", metavar="MD", required=True)
    p.set_defaults(func=run_summary)


def run_resolution(args) -> int:
    from ..config import case_config, format_dx, load_config, particle_spacing
    from ..study import resolution_study

    case_cfg = case_config(load_config(config_files(args)), args.case)
    dxs = [particle_spacing(case_cfg, d) for d in args.dx] if args.dx else list(case_cfg["particle_spacings_m"])
    if args.means:
        if len(args.means) != len(dxs):
            raise ConfigError(f"{len(args.means)} --means files for {len(dxs)} spacings; give one per --dx")
        means = args.means
    else:
        means = [Path(args.results_dir) / args.case / f"dx{format_dx(d)}" / "means.nc" for d in dxs]
    if len(dxs) < 2:
        raise ConfigError(f"case {args.case}: a resolution study needs at least two particle spacings")
    result, _ = resolution_study(case_cfg, dxs, means, args.output_png, args.output_json,
                                 window=args.window, lab_dir=args.lab_dir)
    print(args.output_png)
    print(args.output_json)
    return 0


def _runs(args):
    from ..config import load_config
    from ..study import runs_from_config

    config = load_config(config_files(args))
    return runs_from_config(config, args.case, args.results_dir, args.benchmarks_dir, args.threads)


def run_speed_accuracy(args) -> int:
    from ..study import speed_accuracy

    speed_accuracy(_runs(args), args.output_png, args.output_csv)
    print(args.output_png)
    print(args.output_csv)
    return 0


def run_summary(args) -> int:
    from ..study import summary

    jsons = [Path(p) for p in args.resolution_json]
    summary(_runs(args), args.output, jsons, [p.with_suffix(".png") for p in jsons],
            args.speed_accuracy_png, args.speed_accuracy_csv)
    print(args.output)
    return 0

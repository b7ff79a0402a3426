"""Arguments and config resolution shared by the subcommands (DESIGN.md, CLI conventions)."""

from __future__ import annotations

import argparse

from ..config import case_config, load_config, particle_spacing

DEFAULT_CONFIG = "config/config.yaml"


def add_config_args(parser: argparse.ArgumentParser, dx: bool = False) -> None:
    """Add ``--config FILE`` (repeatable, deep-merged in order like Snakemake), ``--case NAME``
    and, with ``dx=True``, ``--dx SPACING`` (one of the case's particle_spacings_m, in m)."""
    parser.add_argument("--config", metavar="FILE", action="append", default=None,
                        help=f"config file; repeat to overlay files in order, later ones win "
                             f"(default: {DEFAULT_CONFIG})")
    parser.add_argument("--case", metavar="NAME", required=True, help="case name (a key of cases:)")
    if dx:
        parser.add_argument("--dx", metavar="SPACING", required=True,
                            help="particle spacing in m, one of the case's particle_spacings_m (e.g. 0.04)")


def config_files(args: argparse.Namespace) -> list[str]:
    """The config files named on the command line, in merge order (the default if none)."""
    return list(args.config) if getattr(args, "config", None) else [DEFAULT_CONFIG]


def resolve(args: argparse.Namespace) -> tuple[dict, dict, float | None]:
    """Load and validate the config files, then return ``(config, case_cfg, dx)``.

    ``dx`` is the particle spacing in m (None when the command has no ``--dx``).  Raises
    ConfigError (one line) for a bad file, an unknown case or an unconfigured spacing.
    """
    config = load_config(config_files(args))
    case_cfg = case_config(config, args.case)
    dx_value = getattr(args, "dx", None)
    dx = particle_spacing(case_cfg, dx_value) if dx_value is not None else None
    return config, case_cfg, dx

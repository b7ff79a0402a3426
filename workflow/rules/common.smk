# Helpers shared by the rules: the config files to hand to the CLI, cases, resolutions, targets.
import os
import shlex
import shutil
import sys

from snakemake.exceptions import WorkflowError

import surfsph.config as surfsph_config
from surfsph.errors import ConfigError

# Config files in Snakemake's merge order: the Snakefile's configfile first, then every
# --configfile given on the command line (workflow.overwrite_configfiles, absolute Paths).
# Every `surfsph` call gets the same files, so the CLI sees exactly the config Snakemake uses.
CONFIG_FILES = ["config/config.yaml"] + [
    os.path.relpath(p) if not os.path.relpath(p).startswith("..") else str(p)
    for p in workflow.overwrite_configfiles
]
CONFIG_ARGS = " ".join(f"--config {shlex.quote(str(p))}" for p in CONFIG_FILES)

# `--config key=value` would change Snakemake's config but not the files the CLI reads.
if workflow.config_settings.config:
    raise WorkflowError("surfsph: use --configfile FILE (an overlay YAML) instead of --config key=value, "
                        "so that every stage reads the same configuration")

# Cross-key checks Snakemake's validate() cannot express (case overrides, windows vs duration, ...).
try:
    surfsph_config.validate_config(config)
except ConfigError as exc:
    raise WorkflowError(f"surfsph: {exc}")

# The `surfsph` entry point of the Python running Snakemake (works without an activated venv).
_surfsph_next_to_python = os.path.join(os.path.dirname(sys.executable), "surfsph")
SURFSPH = shlex.quote(_surfsph_next_to_python if os.path.exists(_surfsph_next_to_python)
                      else (shutil.which("surfsph") or "surfsph"))

RUN_CASES = list(config["run_cases"])


wildcard_constraints:
    case=r"[A-Za-z0-9_]+",
    dx=r"[0-9]+(\.[0-9]+)?(e-?[0-9]+)?",


def case_cfg(case):
    """The merged settings of one case (global sections with its overrides)."""
    return surfsph_config.case_config(config, case)


def dx_list(case):
    """The case's particle spacings as {dx} wildcard strings, e.g. ['0.02', '0.03']."""
    return [surfsph_config.format_dx(dx) for dx in case_cfg(case)["particle_spacings_m"]]


def all_targets():
    """Per-case targets of `rule all` (the study's figures and summary: study_targets in study.smk)."""
    targets = []
    for case in RUN_CASES:
        targets += [f"results/{case}/bathymetry.nc", f"results/{case}/figures/bathymetry.png"]
        for dx in dx_list(case):
            targets += [f"results/{case}/dx{dx}/means.nc", f"results/{case}/dx{dx}/findings.json",
                        f"results/{case}/dx{dx}/comparison.json"]
    return targets

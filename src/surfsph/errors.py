"""User-facing errors.  The CLI turns each into one line on stderr and a non-zero exit.

Exit codes: 2 bad input (config, data file, argument); 3 simulation went unstable;
4 an output could not be written (disk full, permissions).
"""


class SurfsphError(Exception):
    """Base class: an error whose message is complete enough to show a user as one line."""

    exit_code = 2


class ConfigError(SurfsphError):
    """The configuration is invalid: the message names the key, the value and what is allowed."""

    exit_code = 2


class DataError(SurfsphError):
    """An input data file (laboratory CSV, checkpoint, probe segment) is malformed or inconsistent."""

    exit_code = 2


class SimulationUnstable(SurfsphError):
    """A failure detector tripped (methods.md §12); the last good checkpoint is kept."""

    exit_code = 3


class OutputError(SurfsphError):
    """A result could not be written; earlier results are left intact."""

    exit_code = 4

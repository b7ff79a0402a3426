"""The ``surfsph`` command line: one subcommand per module in :mod:`surfsph.commands`.

Errors: a :class:`~surfsph.errors.SurfsphError` becomes one line
``surfsph <command>: error: <message>`` on stderr and exit code ``exc.exit_code``;
argparse usage errors exit 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__, commands
from .errors import SurfsphError


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand module registered (alphabetical order)."""
    parser = argparse.ArgumentParser(
        prog="surfsph",
        description="surfsph: SPH rip-current study pipeline (Droenen 2002 bar / rip-channel "
                    "experiment). Each subcommand is one stage of the Snakemake workflow.")
    parser.add_argument("--version", action="version", version=f"surfsph {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        try:
            module = importlib.import_module(f"{commands.__name__}.{info.name}")
        except Exception as exc:  # a broken stage must not take the other subcommands down
            _register_broken(subparsers, info.name, exc)
            continue
        register = getattr(module, "register", None)
        if register is not None:
            register(subparsers)
    return parser


def _register_broken(subparsers, name: str, exc: Exception) -> None:
    """A placeholder for a command module that failed to import: running it re-raises the error."""
    sub = subparsers.add_parser(name, help=f"(unavailable: {type(exc).__name__}: {exc})",
                                add_help=False)
    sub.add_argument("rest", nargs=argparse.REMAINDER)

    def run(args):
        raise exc

    sub.set_defaults(func=run)


def main(argv: list[str] | None = None) -> int:
    """Run ``surfsph``; returns the process exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = "?"
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help/--version (0) and usage errors (2)
            return int(exc.code) if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        command = args.command
        result = args.func(args)
        return int(result) if result is not None else 0
    except SurfsphError as exc:
        message = " ".join(str(exc).split()) or type(exc).__name__
        print(f"surfsph {command}: error: {message}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"surfsph {command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

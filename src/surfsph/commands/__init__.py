"""The `surfsph` subcommands: one module per subcommand, discovered by :mod:`surfsph.cli`.

Each public module (name not starting with ``_``) exposes ``register(subparsers)``, which adds its
parser with ``subparsers.add_parser(name, ...)`` and sets ``func=run`` through ``set_defaults``;
``run(args)`` returns an exit code (or None for 0) and raises a SurfsphError for user errors.
"""

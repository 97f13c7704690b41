"""Command-line interface: ``gaitopt <command> ...``, one module per command.

Each command module offers ``register(subparsers)`` (its options) and a run function set as
the parser default ``func``.  This module holds only the table of commands, the dispatch and
the error policy: a user mistake is one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import sys

from gaitopt.cli import compare, connection, inspect, reproduce, simulate, solve, table, track
from gaitopt.cli.common import OneLineParser
from gaitopt.errors import UserError
from gaitopt.physics.swimmer import InvalidShapeError

#: the subcommands, in the order ``gaitopt --help`` lists them
COMMANDS = (connection, simulate, table, solve, inspect, compare, reproduce, track)


def build_parser() -> OneLineParser:
    """The ``gaitopt`` argument parser with every subcommand of :data:`COMMANDS`."""
    parser = OneLineParser(prog="gaitopt", description="Optimal swimming gaits in a perfect planar fluid.")
    sub = parser.add_subparsers(dest="command", parser_class=OneLineParser)
    sub.required = True
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gaitopt`` console script."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except (UserError, InvalidShapeError) as err:
        print(f"gaitopt: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

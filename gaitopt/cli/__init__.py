"""Command-line interface: ``gaitopt <command> ...``, one module per command.

Each command module offers ``register(subparsers)`` (its options) and a run function set as
the parser default ``func``.  This module holds only the table of commands, the dispatch and
the error policy: a user mistake is one line on stderr and exit status 2, an interrupt (Ctrl-C,
also while the commands load) one line and status 130, never a traceback (docs/errors.md).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager


def _interrupted_while_loading(signum, frame) -> None:
    """Ctrl-C while the commands load (numpy, scipy, CasADi: about a second): one line, status 130."""
    sys.stderr.write("gaitopt: interrupted\n")
    raise SystemExit(130)


# the imports below take a while: guard them like the commands, then restore Python's handler
_LOADING = threading.current_thread() is threading.main_thread() and (
    signal.getsignal(signal.SIGINT) is signal.default_int_handler)
if _LOADING:
    signal.signal(signal.SIGINT, _interrupted_while_loading)
try:
    from importlib import import_module

    from gaitopt.cli.common import OneLineParser, build_policy
    from gaitopt.errors import UserError, one_line
    from gaitopt.io.shipped import package_version
    from gaitopt.physics.swimmer import InvalidShapeError
finally:
    if _LOADING:
        signal.signal(signal.SIGINT, signal.default_int_handler)

#: the subcommands, in the order ``gaitopt --help`` lists them: (name, one-line help).  A command's
#: module ``gaitopt.cli.<name>`` is imported only when it runs (or its own ``--help`` is asked for):
#: ``gaitopt solve`` does not load matplotlib or the inspection code (issue 13)
COMMANDS = (
    ("connection", "connection A(theta) and curvature at one shape (direct BEM)"),
    ("simulate", "simulate a gait CSV (t,theta1,theta2) or .mat (sysplotter: alpha1,alpha2,t) with the direct BEM connection"),
    ("table", "build and list connection tables"),
    ("solve", "optimal gait of a problem file (direct collocation + IPOPT, verified with the BEM)"),
    ("sweep", "optimal gaits over a grid of problem-file values (--set KEY=START:STOP:COUNT), warm-started from neighbours"),
    ("inspect", "curvature-inspection gaits (the paper's design by eye, automated), simulated with the direct BEM"),
    ("compare", "optimal gait vs the curvature-inspection gait for the same target (costs, motion, clearance)"),
    ("reproduce", "regenerate the paper's figures and claims (results/REPORT.md)"),
    ("track", "follow a planar path: the paper's adiabatic gaits and an optimal tracker"),
    ("chains", "cost of a pi/4 turn for 2- to 6-link chains of the paper body's length (direct BEM), curvature slices"),
    ("problems", "list the shipped problem files (any command taking a problem file accepts their names)"),
    ("init", "write a commented template problem file NAME.toml"),
)


def build_parser(argv: list[str] | None = None) -> OneLineParser:
    """The ``gaitopt`` argument parser: every subcommand of :data:`COMMANDS` listed, the one that
    ``argv`` names (the first word not starting with ``-``; all when ``argv`` is None) with its options."""
    parser = OneLineParser(prog="gaitopt", description="Optimal swimming gaits in a perfect planar fluid.")
    parser.add_argument("--version", action="version", version=f"gaitopt {package_version()}")
    sub = parser.add_subparsers(dest="command", parser_class=OneLineParser)
    sub.required = True
    words = [a for a in argv if not a.startswith("-")][:1] if argv is not None else None
    for name, text in COMMANDS:
        if words is None or name in words:
            import_module(f"gaitopt.cli.{name}").register(sub)
        else:
            sub.add_parser(name, help=text)
    return parser


@contextmanager
def interrupts() -> Iterator[Callable[[], bool]]:
    """Catch Ctrl-C (SIGINT) for one command; yields ``hit()``, whether one arrived.

    The handler raises :class:`KeyboardInterrupt` like Python's and remembers it, so that an
    interrupt that a library turns into another exception (a solver's status, a broken worker
    pool) or swallows is still reported as one.  Outside the main thread nothing is installed.

    Examples
    --------
    >>> import os
    >>> with interrupts() as hit:
    ...     try:
    ...         os.kill(os.getpid(), signal.SIGINT)  # the handler runs at once
    ...     except KeyboardInterrupt:
    ...         pass
    >>> hit(), signal.getsignal(signal.SIGINT) is signal.default_int_handler
    (True, True)
    """
    hit = [False]

    def on_sigint(signum, frame) -> None:
        hit[0] = True
        raise KeyboardInterrupt

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if main_thread else None
    try:
        yield lambda: hit[0]
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)


def _interrupted() -> int:
    """The one line of an interrupted command; its exit status 130 (128 + SIGINT)."""
    print("gaitopt: interrupted", file=sys.stderr)
    return 130


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gaitopt`` console script; returns the exit status (docs/errors.md).

    0 success; 1, 3 as each command documents; 2 a user mistake (one line ``gaitopt: error: ...``,
    at most :data:`~gaitopt.errors.MAX_MESSAGE` characters); 130 interrupted (one line), never a
    traceback for either.
    """
    with interrupts() as hit:
        try:
            argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
            parser = build_parser(argv)
            args = parser.parse_args(argv)
            with build_policy(args):  # --no-build (cli.common.add_no_build_arg)
                status = int(args.func(args) or 0)
            return _interrupted() if hit() else status
        except KeyboardInterrupt:
            return _interrupted()
        except (UserError, InvalidShapeError) as err:
            if hit():
                return _interrupted()
            print(f"gaitopt: error: {one_line(str(err))}", file=sys.stderr)
            return 2
        except Exception:
            if hit():
                return _interrupted()
            raise


if __name__ == "__main__":
    sys.exit(main())

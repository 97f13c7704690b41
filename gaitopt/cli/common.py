"""What every command shares: the one-line-error parser, the swimmer options and argument types."""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from contextlib import contextmanager

from gaitopt.errors import UserError
from gaitopt.physics.swimmer import Swimmer


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are a one-line :class:`UserError`."""

    def error(self, message: str) -> None:  # one line, exit 2
        raise UserError(f"{self.prog}: {message}")


def add_swimmer_args(p: argparse.ArgumentParser, defaults: bool = True) -> None:
    """The swimmer options shared by the commands.

    With ``defaults=False`` an absent option sets nothing (``argparse.SUPPRESS``), so the same
    options may follow a sub-subcommand and override those given before it.
    """

    def default(value):
        return value if defaults else argparse.SUPPRESS

    p.add_argument("--links", type=int, choices=(2, 3), default=default(3), help="number of links (default 3)")
    p.add_argument("--decoupled", action="store_true", default=default(False), help="hydrodynamically decoupled links")
    p.add_argument("--semi-major", type=float, default=default(20.0), help="semi-major axis a (default 20)")
    p.add_argument("--aspect-ratio", type=float, default=default(10.0), help="a / b (default 10)")
    p.add_argument("--hinge-gap", type=float, default=default(2.0), help="tip-to-hinge gap (default 2)")


def swimmer_from_args(args: argparse.Namespace) -> Swimmer:
    """The :class:`~gaitopt.physics.swimmer.Swimmer` of the options of :func:`add_swimmer_args`."""
    try:
        return Swimmer(
            links=args.links,
            semi_major=args.semi_major,
            aspect_ratio=args.aspect_ratio,
            hinge_gap=args.hinge_gap,
            hydrodynamics="decoupled" if args.decoupled else "coupled",
        )
    except ValueError as err:
        raise UserError(str(err)) from None


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1.

    Examples
    --------
    >>> positive_int("3")
    3
    """
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; a positive integer is allowed") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a positive integer is allowed")
    return v


def finite_float(text: str) -> float:
    """argparse type: a finite number.

    Examples
    --------
    >>> finite_float("1e-3")
    0.001
    """
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r}: a finite number is allowed")
    return v


@contextmanager
def flag_errors(flags: dict[str, str]) -> Iterator[None]:
    """Re-raise a library :class:`UserError` that starts with a parameter name as one naming its option.

    Library errors name the parameter (``beta: 0: ...``); on the command line the option is meant.

    Examples
    --------
    >>> try:
    ...     with flag_errors({"beta": "--beta"}):
    ...         raise UserError("beta: 0: a non-zero net rotation is required")
    ... except UserError as err:
    ...     print(err)
    --beta: 0: a non-zero net rotation is required
    """
    try:
        yield
    except UserError as err:
        msg = str(err)
        for name, flag in flags.items():
            if msg.startswith(name) and msg[len(name) : len(name) + 1] in (":", " "):
                raise UserError(flag + msg[len(name) :]) from None
        raise

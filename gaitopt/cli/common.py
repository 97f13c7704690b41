"""What every command shares: the one-line-error parser, the swimmer options and argument types."""

from __future__ import annotations

import argparse
import math

from gaitopt.errors import UserError
from gaitopt.physics.swimmer import Swimmer


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are a one-line :class:`UserError`."""

    def error(self, message: str) -> None:  # one line, exit 2
        raise UserError(f"{self.prog}: {message}")


def add_swimmer_args(p: argparse.ArgumentParser) -> None:
    """The swimmer options shared by the commands."""
    p.add_argument("--links", type=int, choices=(2, 3), default=3, help="number of links (default 3)")
    p.add_argument("--decoupled", action="store_true", help="hydrodynamically decoupled links")
    p.add_argument("--semi-major", type=float, default=20.0, help="semi-major axis a (default 20)")
    p.add_argument("--aspect-ratio", type=float, default=10.0, help="a / b (default 10)")
    p.add_argument("--hinge-gap", type=float, default=2.0, help="tip-to-hinge gap (default 2)")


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

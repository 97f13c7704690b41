"""What every command shares: the one-line-error parser, the swimmer options, argument types and the output check."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from importlib import import_module
from pathlib import Path

from gaitopt.errors import UserError
from gaitopt.io.atomic import check_output_dir, default_output  # noqa: F401 (default_output: the commands import it from here)
from gaitopt.io.expressions import ExpressionError, evaluate_constant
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


def swimmer_from_args(args: argparse.Namespace, base: Swimmer | None = None) -> Swimmer:
    """The :class:`~gaitopt.physics.swimmer.Swimmer` of the options of :func:`add_swimmer_args`; a bad value
    is a one-line error naming its option.

    With ``base`` (a gait file's body; options absent from ``args`` keep its values) the options
    given override its parameters; its clearance is kept unless it was the default one and a
    (``--semi-major``) or b (``--aspect-ratio``) changes: then it is the new size's default.

    Examples
    --------
    >>> bad = argparse.Namespace(links=3, semi_major=1e-300, aspect_ratio=10.0, hinge_gap=2.0, decoupled=True)
    >>> try:
    ...     swimmer_from_args(bad)
    ... except UserError as err:
    ...     print(err)
    --semi-major = 1e-300: a finite number in [0.001, 1000] is allowed
    """
    given = {k: getattr(args, k) for k in SWIMMER_FLAGS if hasattr(args, k)}
    if base is None or getattr(args, "decoupled", False):
        given["hydrodynamics"] = "decoupled" if getattr(args, "decoupled", False) else "coupled"
    params = {} if base is None else {k: v for k, v in base.as_dict().items() if k != "tol"}
    if base is not None and replace(base, clearance=None).clearance == base.clearance and any(
            k in given and given[k] != params[k] for k in ("semi_major", "aspect_ratio")):
        del params["clearance"]  # the default clearance (0.5 b) follows the new size
    with flag_errors(SWIMMER_FLAGS):
        try:
            return Swimmer(**{**params, **given})
        except ValueError as err:
            raise UserError(str(err)) from None


#: the options of :func:`add_swimmer_args` by the :class:`~gaitopt.physics.swimmer.Swimmer` parameter they set
SWIMMER_FLAGS = {"links": "--links", "semi_major": "--semi-major", "aspect_ratio": "--aspect-ratio", "hinge_gap": "--hinge-gap"}



def output_folder(value: str | None, default: str | Path) -> Path:
    """The output folder of a command: ``--out`` ``value`` or ``default``, checked before anything is computed.

    An existing file, a path below a regular file or a place that cannot be written is a one-line
    :class:`UserError` naming ``--out`` (:func:`gaitopt.io.atomic.check_output_dir`).

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> output_folder(None, d + "/demo") == Path(d) / "demo", output_folder(d + "/x", "unused").name
    (True, 'x')
    """
    return check_output_dir(Path(value) if value is not None else Path(default), "--out" if value is not None else "output folder")


def add_no_build_arg(p: argparse.ArgumentParser) -> None:
    """``--no-build``: refuse with a one-line error (exit 2) where a command would build a missing
    table (:func:`gaitopt.surrogate.store.builds_allowed`; :func:`gaitopt.cli.main` applies it
    through :func:`build_policy`)."""
    p.add_argument("--no-build", action="store_true",
                   help="refuse (one line, exit 2) instead of building a table for a body with no shipped or cached one")


@contextmanager
def build_policy(args: argparse.Namespace) -> Iterator[None]:
    """Run a command with table builds refused if it was given ``--no-build`` (:func:`add_no_build_arg`).

    The table store is loaded only then, so that commands stay quick to start.

    Examples
    --------
    >>> with build_policy(argparse.Namespace()):
    ...     pass
    """
    if not getattr(args, "no_build", False):
        yield
        return
    store = import_module("gaitopt.surrogate.store")
    with store.builds_allowed(False):
        yield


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
    """argparse type: a finite number or constant expression, as in problem files (``pi/3``, ``1e-3``).

    Evaluated by the one bounded evaluator (:func:`gaitopt.io.expressions.evaluate_constant`).

    Examples
    --------
    >>> finite_float("1e-3"), finite_float("pi/2")
    (0.001, 1.5707963267948966)
    """
    try:
        return evaluate_constant(text, "value")
    except ExpressionError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("value = ")) from None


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

"""Generic TOML helpers: read a file with one-line errors, and validate its tables key by key.

:func:`read_toml` parses a file (a missing file or a syntax error is a one-line
:class:`~gaitopt.errors.UserError`); :class:`SectionReader` gives typed, validated access to one
table and rejects the keys nobody asked for, with messages ``FILE: KEY = VALUE: what is allowed``;
:func:`parse_number` reads TOML numbers and constant expressions (``"pi/4"``, ``"-2*pi"``) with the
bounded evaluator of :mod:`gaitopt.io.expressions`.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Any

from gaitopt.errors import UserError, config_error
from gaitopt.io.expressions import ExpressionError, evaluate_constant

#: a problem's ``name``: one folder name below gaitopt-out/ (no separators, not ``.``/``..``, not hidden)
OUTPUT_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}\Z")

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def parse_number(value: Any) -> float | None:
    """A float from a TOML number or a constant expression string; None if it is neither.

    Strings are evaluated by the one bounded evaluator (:func:`gaitopt.io.expressions.evaluate_constant`):
    ``"pi/4"``, ``"-2*pi"``, ``"0.5pi"``, ``"2*pi/3"``, ``"sqrt(2)/2"``; a string that is not a
    finite constant expression gives None (the caller names the key and what is allowed).

    Examples
    --------
    >>> parse_number("pi/4") == math.pi / 4, parse_number("-2*pi") == -2 * math.pi, parse_number(0.5)
    (True, True, 0.5)
    >>> parse_number("9**9**9") is None, parse_number("pie") is None
    (True, True)
    """
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return evaluate_constant(value)
        except ExpressionError:
            return None
    return None


class SectionReader:
    """Typed, validated access to one TOML table; :meth:`done` rejects the keys not read.

    Parameters
    ----------
    table
        The parsed TOML table (a dict).
    file
        File name for the error messages.
    prefix
        Dotted section name (``"gait"``), prefixed to the keys in messages; ``""`` at top level.

    Examples
    --------
    >>> r = SectionReader({"T": 2.0}, "p.toml", "gait")
    >>> r.number("T", 1.0, lo=0.0, lo_open=True)
    2.0
    >>> r.done()
    """

    def __init__(self, table: dict, file: str, prefix: str = "") -> None:
        if not isinstance(table, dict):
            raise config_error(file, prefix or "<file>", table, "a TOML table ([section]) is required")
        self.table, self.file, self.prefix = table, file, prefix
        self._seen: set[str] = set()

    def key(self, name: str) -> str:
        """The dotted key of ``name`` in this section (``gait.period``)."""
        return f"{self.prefix}.{name}" if self.prefix else name

    def error(self, name: str, value: Any, allowed: str) -> UserError:
        """The one-line :class:`UserError` ``FILE: KEY = VALUE: allowed`` of key ``name``."""
        return config_error(self.file, self.key(name), value, allowed)

    def has(self, name: str) -> bool:
        """Whether the table has key ``name``."""
        return name in self.table

    def raw(self, name: str, default: Any = None) -> Any:
        """The unvalidated value of ``name`` (marks it as read)."""
        self._seen.add(name)
        return self.table.get(name, default)

    def section(self, name: str, required: bool = False) -> SectionReader:
        """The reader of a sub-table (empty when absent and not required)."""
        self._seen.add(name)
        if name not in self.table:
            if required:
                raise config_error(self.file, self.key(name), None, "this section is required")
            return SectionReader({}, self.file, self.key(name))
        value = self.table[name]
        if not isinstance(value, dict):
            raise self.error(name, value, "a TOML table ([section]) is required")
        return SectionReader(value, self.file, self.key(name))

    def number(
        self,
        name: str,
        default: float | None,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
        required: bool = False,
    ) -> float | None:
        """A finite float (or ``pi`` expression) in ``[lo, hi]`` (open ends on request)."""
        if name not in self.table:
            if required:
                raise self.error(name, None, "this key is required" + _range(lo, hi, lo_open, hi_open))
            self._seen.add(name)
            return default
        value = self.raw(name)
        x = parse_number(value)
        ok = x is not None and math.isfinite(x)
        if ok and lo is not None:
            ok = x > lo if lo_open else x >= lo
        if ok and hi is not None:
            ok = x < hi if hi_open else x <= hi
        if not ok:
            raise self.error(name, value, "a finite number (or a string like \"pi/4\")" + _range(lo, hi, lo_open, hi_open))
        return x

    def integer(self, name: str, default: int | None, lo: int | None = None, hi: int | None = None) -> int | None:
        """An integer (not a bool) in ``[lo, hi]``."""
        if name not in self.table:
            self._seen.add(name)
            return default
        value = self.raw(name)
        ok = isinstance(value, int) and not isinstance(value, bool)
        ok = ok and (lo is None or value >= lo) and (hi is None or value <= hi)
        if not ok:
            raise self.error(name, value, "an integer" + _range(lo, hi))
        return int(value)

    def boolean(self, name: str, default: bool) -> bool:
        """``true`` or ``false``."""
        if name not in self.table:
            self._seen.add(name)
            return default
        value = self.raw(name)
        if not isinstance(value, bool):
            raise self.error(name, value, "true or false is allowed")
        return value

    def choice(self, name: str, default: str, choices: tuple[str, ...]) -> str:
        """One of the strings ``choices``."""
        if name not in self.table:
            self._seen.add(name)
            return default
        value = self.raw(name)
        if value not in choices:
            raise self.error(name, value, "one of " + ", ".join(f'"{c}"' for c in choices) + " is allowed")
        return value

    def string(self, name: str, default: str | None, pattern: re.Pattern | None = None, allowed: str = "") -> str | None:
        """A string, matching ``pattern`` when given (``allowed`` describes it in the error)."""
        if name not in self.table:
            self._seen.add(name)
            return default
        value = self.raw(name)
        if not isinstance(value, str) or (pattern is not None and not pattern.match(value)):
            raise self.error(name, value, allowed or "a string is allowed")
        return value

    def output_name(self, name: str, default: str) -> str:
        """A name that becomes one folder below ``gaitopt-out/``: :data:`OUTPUT_NAME` (no path separators,
        not ``.`` or ``..``, not hidden, at most 100 characters); ``default`` (the file's stem) is
        checked too.

        Examples
        --------
        >>> SectionReader({"name": "turn_30"}, "p.toml").output_name("name", "p")
        'turn_30'
        >>> SectionReader({"name": ".."}, "p.toml").output_name("name", "p")
        Traceback (most recent call last):
        ...
        gaitopt.errors.UserError: p.toml: name = '..': letters, digits, '_', '-' and '.' (not first), ...
        """
        allowed = ("letters, digits, '_', '-' and '.' (not first), at most 100 characters, are allowed "
                   "(one folder name: the default output folder gaitopt-out/<name>)")
        if name not in self.table and not OUTPUT_NAME.match(default):
            self._seen.add(name)
            raise self.error(name, default, f"the default (the file's name) is not usable: set name; {allowed}")
        return self.string(name, default, OUTPUT_NAME, allowed)

    def pair(self, name: str, lo: float, hi: float) -> tuple[float, float] | None:
        """An optional pair of numbers ``[a, b]`` with entries in ``[lo, hi]``."""
        if name not in self.table:
            self._seen.add(name)
            return None
        value = self.raw(name)
        vals = [parse_number(v) for v in value] if isinstance(value, list) and len(value) == 2 else [None]
        if any(v is None or not (lo <= v <= hi) for v in vals):
            raise self.error(name, value, f"two numbers [theta1, theta2] in [{lo:g}, {hi:g}] are allowed")
        return (vals[0], vals[1])

    def scalars(self) -> dict[str, str | int | float]:
        """Every key of this table, each a string, an integer or a finite float (booleans and tables are rejected).

        For pass-through tables such as ``[solver.ipopt]``, whose keys are not known here.

        Examples
        --------
        >>> SectionReader({"mu_strategy": "adaptive", "max_iter": 50}, "p.toml", "solver.ipopt").scalars()
        {'mu_strategy': 'adaptive', 'max_iter': 50}
        """
        out: dict[str, str | int | float] = {}
        for name, value in self.table.items():
            self._seen.add(name)
            ok = isinstance(value, (str, int, float)) and not isinstance(value, bool)
            if not ok or (isinstance(value, float) and not math.isfinite(value)):
                raise self.error(name, value, "a string, an integer or a finite number is allowed")
            out[name] = value
        return out

    def done(self) -> None:
        """Raise on the first key that no accessor asked for."""
        for name in self.table:
            if name not in self._seen:
                known = sorted(self._seen)
                raise self.error(name, self.table[name], "unknown key; allowed here: " + ", ".join(known))


def _range(lo=None, hi=None, lo_open=False, hi_open=False) -> str:
    if lo is None and hi is None:
        return " is allowed"
    if hi is None:
        return f" {'>' if lo_open else '>='} {lo:g} is allowed"
    if lo is None:
        return f" {'<' if hi_open else '<='} {hi:g} is allowed"
    return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'} is allowed"


#: largest problem file read (bytes)
MAX_FILE_BYTES = 10_000_000


def read_toml(path: str | Path) -> dict:
    """Parse a TOML file; a missing, unreadable, oversized (:data:`MAX_FILE_BYTES`) or too deeply
    nested file, or a syntax error, is a one-line :class:`UserError`.

    Examples
    --------
    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "deep.toml"
    >>> _ = f.write_text("a = " + "[" * 100000 + "]" * 100000)
    >>> read_toml(f)
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: ...deep.toml: arrays or tables nested too deeply to read (a problem file needs a few levels)
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such problem file")
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise UserError(f"{path}: {p.stat().st_size} bytes; a problem file of at most {MAX_FILE_BYTES} bytes is allowed")
        with p.open("rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{path}: not valid TOML: {err}") from None
    except RecursionError:
        raise UserError(f"{path}: arrays or tables nested too deeply to read (a problem file needs a few levels)") from None
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{path}: cannot read: {err}") from None

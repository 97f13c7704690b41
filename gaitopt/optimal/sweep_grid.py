"""The grid of a parameter sweep: swept problem-file keys and their values, and the validated points.

A sweep sets problem-file keys (``target.beta``, ``gait.theta_max``, ``objective``, ...) to
several values (:func:`parse_axis`: ``start:stop:count`` ranges, ``a,b,c`` lists, each value
as a problem file writes it, ``pi/8`` included, read as the key's type, :func:`expected_type`);
several axes give their product grid.  Each point is the problem file's table with those keys
set, validated exactly as the file would be (:meth:`~gaitopt.optimal.problem.Problem.from_dict`:
a bad key or value is a one-line :class:`~gaitopt.errors.UserError` naming it and the
``--set KEY=VALUES`` that set it), all before anything is solved (:func:`sweep_points`).
Solving them: :mod:`gaitopt.optimal.sweep`.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gaitopt.errors import UserError, shown
from gaitopt.io.expressions import ExpressionError, evaluate_constant
from gaitopt.optimal.efficiency import EfficiencySettings
from gaitopt.optimal.problem import GaitSettings, Problem, SolverSettings, Target, VerifySettings

#: most points of one sweep (the product of its axes)
MAX_POINTS = 1000
#: a dotted problem-file key
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*\Z")
_INT = re.compile(r"[+-]?\d+\Z")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*\Z")
_ALLOWED = "a value, a list a,b,c or a range start:stop:count (e.g. target.beta=pi/8:pi/2:4) is allowed"


@dataclass(frozen=True)
class Axis:
    """One swept problem-file key and its values (in sweep order); ``spec`` the values as written.

    Examples
    --------
    >>> parse_axis("target.beta=0.5:1:3")
    Axis(key='target.beta', values=(0.5, 0.75, 1.0))
    """

    key: str
    values: tuple
    spec: str = field(default="", compare=False, repr=False)

    @property
    def option(self) -> str:
        """The axis as the command line writes it: ``--set KEY=VALUES``."""
        return f"--set {self.key}={self.spec or ','.join(map(str, self.values))}"


#: the settings dataclasses of the problem-file sections, whose annotations give each key's type
_SECTIONS = {"gait": GaitSettings, "target": Target, "solver": SolverSettings, "verify": VerifySettings,
             "efficiency": EfficiencySettings, "": Problem}
_TYPES = {"int": int, "float": float, "str": str, "bool": bool}


def expected_type(key: str, data: dict | None = None) -> type | None:
    """The type a problem-file ``key`` holds: from its settings dataclass (``gait.intervals``: int,
    ``name``: str), else that of the value the parsed file ``data`` has there; None when unknown.

    Examples
    --------
    >>> expected_type("gait.intervals"), expected_type("name"), expected_type("swimmer.frame", {"swimmer": {"frame": "centroid"}})
    (<class 'int'>, <class 'str'>, <class 'str'>)
    """
    section, _, name = key.rpartition(".")
    cls = _SECTIONS.get(section)
    for f in dataclasses.fields(cls) if cls is not None else ():
        if f.name == name:
            kind = _TYPES.get(str(f.type).split("|")[0].strip())
            if kind is not None:
                return kind
    value = data
    for part in key.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    return None if value is None or isinstance(value, (dict, list)) else type(value)


def parse_value(text: str, key: str, kind: type | None = None):
    """One value as a problem file would hold it: ``true``/``false``, an integer, a number or
    constant expression (``pi/8``), else a string (``energy``; quotes optional); for a key of
    ``kind`` str (:func:`expected_type`) always the string.

    Examples
    --------
    >>> parse_value("pi/4", "target.beta"), parse_value("40", "gait.intervals"), parse_value("energy", "objective")
    (0.7853981633974483, 40, 'energy')
    >>> parse_value("pi", "name", str)
    'pi'
    """
    t = text.strip()
    if kind is str:
        return t[1:-1] if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'" else t
    if t in ("true", "false"):
        return t == "true"
    if _INT.match(t):
        return int(t)
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'":
        return t[1:-1]
    try:
        return evaluate_constant(t, key)
    except ExpressionError:
        if _WORD.match(t):
            return t  # a string value (objective, scheme, hydrodynamics): the problem's validation judges it
        raise UserError(f"{key} = {shown(t)}: not a number, constant expression or word; {_ALLOWED}") from None


def parse_axis(text: str, data: dict | None = None) -> Axis:
    """An :class:`Axis` from ``KEY=VALUES``: one value, a list ``a,b,c`` or a range ``start:stop:count``
    (``count`` evenly spaced values from ``start`` to ``stop``, integers where both ends are).

    The values are read as the key's type (:func:`expected_type`, from the parsed problem file
    ``data`` where the key's settings do not say): a string key keeps ``pi`` a string; an integer
    key's range must have integer steps.

    Examples
    --------
    >>> parse_axis("gait.intervals=20:40:3").values, parse_axis("objective=path,energy").values
    ((20, 30, 40), ('path', 'energy'))
    >>> parse_axis("name=pi,e").values
    ('pi', 'e')
    """
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not _KEY.match(key):
        raise UserError(f"{shown(text)}: KEY=VALUES with a problem-file key such as target.beta is required; {_ALLOWED}")
    if not spec:
        raise UserError(f"{key} = '': no values; {_ALLOWED}")
    kind = expected_type(key, data)
    if ":" in spec and kind is not str:
        parts = spec.split(":")
        if len(parts) != 3 or "," in spec:
            raise UserError(f"{key} = {shown(spec)}: a range has three parts start:stop:count; {_ALLOWED}")
        a, b, n = (p.strip() for p in parts)
        if not _INT.match(n) or not 2 <= int(n) <= MAX_POINTS:
            raise UserError(f"{key} = {shown(spec)}: the count {shown(n)} of start:stop:count must be an integer in [2, {MAX_POINTS}]")
        lo, hi = (parse_value(v, key) for v in (a, b))
        if any(isinstance(v, (bool, str)) for v in (lo, hi)):
            raise UserError(f"{key} = {shown(spec)}: start and stop of a range must be numbers; {_ALLOWED}")
        values = np.linspace(float(lo), float(hi), int(n))
        integral = isinstance(lo, int) and isinstance(hi, int) and np.all(values == np.round(values))
        if kind is int and not integral:
            step = (float(hi) - float(lo)) / (int(n) - 1)
            raise UserError(f"--set {key}={spec}: the steps of the range are not integers ({step:.6g}); {key} takes "
                            "integers: integer start and stop with (stop - start) / (count - 1) whole are allowed")
        return Axis(key, tuple(int(v) for v in values) if integral else tuple(float(v) for v in values), spec)
    items = [s.strip() for s in spec.split(",")]
    if any(not s for s in items):
        raise UserError(f"{key} = {shown(spec)}: an empty item in the list; {_ALLOWED}")
    return Axis(key, tuple(parse_value(s, key, kind) for s in items), spec)


def set_key(data: dict, key: str, value, source: str = "<dict>") -> None:
    """Set the dotted problem-file ``key`` of the parsed file ``data`` (sections created as needed).

    Examples
    --------
    >>> d = {"target": {"beta": 1.0}}
    >>> set_key(d, "gait.intervals", 20); d
    {'target': {'beta': 1.0}, 'gait': {'intervals': 20}}
    """
    parts = key.split(".")
    table = data
    for i, part in enumerate(parts[:-1]):
        table = table.setdefault(part, {})
        if not isinstance(table, dict):
            raise UserError(f"{source}: {key} = {shown(value)}: {'.'.join(parts[: i + 1])} is a value, not a section, "
                            "so it has no keys; a problem-file key (docs/problem-files.md) is allowed")
    table[parts[-1]] = value


@dataclass
class SweepPoint:
    """One point of the grid: its index, the swept values by key, and its validated problem."""

    index: int
    values: dict
    problem: Problem


def sweep_points(data: dict, axes: Sequence[Axis], source: str = "<dict>") -> list[SweepPoint]:
    """Every point of the product grid of ``axes`` (the first axis varying fastest), each validated.

    ``data`` is the parsed problem file; each point is a copy with the swept keys set, validated by
    :meth:`Problem.from_dict` (a bad key or value: its one-line :class:`UserError`, naming ``source``).

    Examples
    --------
    >>> pts = sweep_points({"target": {"beta": 1.0}}, [parse_axis("target.beta=0.5,1")])
    >>> [p.problem.target.beta for p in pts]
    [0.5, 1.0]
    """
    if not axes:
        raise UserError("no swept key: give at least one KEY=VALUES, e.g. target.beta=0.1:1.2:12")
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise UserError(f"{next(k for k in keys if keys.count(k) > 1)}: swept twice; each key is allowed once")
    total = math.prod(len(a.values) for a in axes)
    if total > MAX_POINTS:
        raise UserError(f"{' x '.join(keys)}: {total} points; at most {MAX_POINTS} points are allowed")
    points = []
    for combo in itertools.product(*[a.values for a in reversed(axes)]):  # the first axis innermost
        values = dict(zip(keys, reversed(combo)))
        d = copy.deepcopy(data)
        try:
            for k, v in values.items():
                set_key(d, k, v, source)
            problem = Problem.from_dict(d, source=source)
        except UserError as err:  # name the option that set the value, beside the file
            named = [a for a in axes if a.key in str(err)] or list(axes)
            raise UserError(f"{' '.join(a.option for a in named)}: {err}") from None
        points.append(SweepPoint(len(points), values, problem))
    return points

"""Bounded arithmetic expressions: the one evaluator behind every number and path field.

An expression string is parsed once into a checked syntax tree and evaluated by walking that
tree with numpy; every resource it may use is bounded before anything is computed:

* size: at most :data:`MAX_LENGTH` characters and :data:`MAX_NODES` tree nodes;
* depth: at most :data:`MAX_DEPTH` nested operations (so ``-(-(-...))`` is an error, not a
  ``RecursionError``);
* exponents: ``a ** p`` with ``|p| <= MAX_EXPONENT``, checked before the power is taken (so
  ``9**9**9`` is an error at once); every number is a float64, so nothing grows like a
  Python integer;
* calls: only the functions of :data:`FUNCTIONS`, with exactly their number of positional
  arguments (numpy's positional ``out``, as in ``sin(t, t)``, is rejected), no keywords;
* names: only the given variables and the constants ``pi`` and ``e``; no attributes,
  subscripts, comparisons or anything else.

Elementwise functions and operators cannot make an array larger than its inputs, so the memory
an expression uses is bounded by the size of the variables it is evaluated at.  Every mistake is
an :class:`ExpressionError` (a :class:`~gaitopt.errors.UserError`) of one line naming where the
expression came from, the (shortened) expression and what is allowed.

:func:`parse_expression` gives a vectorised function of named variables (tracking paths);
:func:`evaluate_constant` the value of an expression without variables (numbers in problem
files, ``pi/4``, and the command-line options).
"""

from __future__ import annotations

import ast
import math
import re
import sys
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError, shown

#: longest accepted expression (characters)
MAX_LENGTH = 1000
#: most syntax-tree nodes in one expression
MAX_NODES = 500
#: deepest nesting of operations and calls
MAX_DEPTH = 50
#: largest exponent magnitude in ``a ** p``
MAX_EXPONENT = 1024.0
#: the functions an expression may call, each with its exact number of arguments
FUNCTIONS: dict[str, tuple[Callable, int]] = {
    **{name: (getattr(np, name), 1) for name in ("sin", "cos", "tan", "arcsin", "arccos", "arctan", "sinh", "cosh",
                                                 "tanh", "exp", "log", "sqrt", "abs", "sign")},
    **{name: (getattr(np, name), 2) for name in ("arctan2", "minimum", "maximum", "hypot")},
}
#: the named constants
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}
_BINARY: dict[type, Callable] = {
    ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide, ast.Mod: np.mod,
    ast.Pow: np.power,
}
_UNARY: dict[type, Callable] = {ast.UAdd: np.positive, ast.USub: np.negative}
#: ``2pi``, ``0.5 pi``: a number written right before ``pi`` multiplies it (as problem files always allowed)
_IMPLICIT_PI = re.compile(r"(\d|\d\.)\s*(?=pi\b)")


class ExpressionError(UserError):
    """An expression that is malformed or asks for more than the bounds allow (one line)."""


def _allowed(variables: tuple[str, ...]) -> str:
    return f"numbers, {', '.join((*variables, *CONSTANTS))}, + - * / % ** and the functions {', '.join(FUNCTIONS)}"


class Expression:
    """A checked expression in ``variables``, evaluated elementwise with numpy (see the module docstring).

    Examples
    --------
    >>> f = Expression("100 * sin(t / 50)", "path.x")
    >>> round(float(f(np.array([25.0 * np.pi]))[0]), 6)
    100.0
    >>> Expression("2*pi/3", "beta", ()).value() == 2 * math.pi / 3
    True
    """

    def __init__(self, text: str, where: str, variables: tuple[str, ...] = ("t",)) -> None:
        self.text, self.where, self.variables = text, where, tuple(variables)
        if not isinstance(text, str) or not text.strip():
            self._fail("a non-empty expression string is required")
        if len(text) > MAX_LENGTH:
            self._fail(f"{len(text)} characters; at most {MAX_LENGTH} are allowed")
        source = _IMPLICIT_PI.sub(r"\1*", text.strip())
        try:
            tree = ast.parse(source, mode="eval")
        except SyntaxError as err:
            self._fail(f"not a valid expression ({err.msg})")
        except ValueError as err:  # e.g. a null byte
            self._fail(f"not a valid expression ({err})")
        except (RecursionError, MemoryError):
            self._fail(f"nested too deeply; at most {MAX_DEPTH} levels are allowed")
        self._nodes = 0
        self.tree = self._check(tree.body, 1)

    def _fail(self, why: str):
        raise ExpressionError(f"{self.where} = {shown(self.text)}: {why}")

    def _check(self, node: ast.AST, depth: int) -> ast.AST:
        """Check one node and its children (at most MAX_DEPTH deep, MAX_NODES in all); numbers become floats."""
        self._nodes += 1
        if depth > MAX_DEPTH:
            self._fail(f"nested too deeply; at most {MAX_DEPTH} levels are allowed")
        if self._nodes > MAX_NODES:
            self._fail(f"too long; at most {MAX_NODES} numbers, names and operations are allowed")
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            try:
                v = float(node.value)
            except OverflowError:
                v = math.inf
            if not math.isfinite(v):
                self._fail(f"a number overflows; finite numbers up to {sys.float_info.max:.4g} are allowed")
            return ast.Constant(v)
        if isinstance(node, ast.Name):
            if node.id in self.variables or node.id in CONSTANTS:
                return node
            self._fail(f"unknown name {node.id!r}; allowed: {_allowed(self.variables)}")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return ast.BinOp(self._check(node.left, depth + 1), node.op, self._check(node.right, depth + 1))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return ast.UnaryOp(node.op, self._check(node.operand, depth + 1))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS:
            name = node.func.id
            arity = FUNCTIONS[name][1]
            if node.keywords or len(node.args) != arity or any(isinstance(a, ast.Starred) for a in node.args):
                self._fail(f"{name}() takes exactly {arity} argument{'s' if arity > 1 else ''} and no keywords")
            return ast.Call(node.func, [self._check(a, depth + 1) for a in node.args], [])
        what = type(node).__name__
        if isinstance(node, ast.Call):
            what = "a call of " + (repr(node.func.id) if isinstance(node.func, ast.Name) else "an expression")
        self._fail(f"{what} is not allowed; allowed: {_allowed(self.variables)}")

    def _eval(self, node: ast.AST, env: dict[str, NDArray]) -> NDArray:
        if isinstance(node, ast.Constant):
            return np.float64(node.value)
        if isinstance(node, ast.Name):
            return env[node.id] if node.id in env else np.float64(CONSTANTS[node.id])
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](self._eval(node.operand, env))
        if isinstance(node, ast.BinOp):
            left, right = self._eval(node.left, env), self._eval(node.right, env)
            if isinstance(node.op, ast.Pow):
                p = np.max(np.abs(right), initial=0.0)
                if not p <= MAX_EXPONENT:
                    self._fail(f"exponent {float(p):.4g} in a power; |exponent| <= {MAX_EXPONENT:g} is allowed")
            return _BINARY[type(node.op)](left, right)
        func = FUNCTIONS[node.func.id][0]
        return func(*(self._eval(a, env) for a in node.args))

    def __call__(self, *values: NDArray) -> NDArray:
        """The values at ``values`` (one array per variable, in order), as float64 of their broadcast shape."""
        if len(values) != len(self.variables):
            raise ValueError(f"{len(self.variables)} variable values are needed, got {len(values)}")
        env = {n: np.asarray(v, dtype=float) for n, v in zip(self.variables, values)}
        with np.errstate(all="ignore"):
            out = self._eval(self.tree, env)
        shape = np.broadcast_shapes(*(v.shape for v in env.values())) if env else ()
        return np.broadcast_to(np.asarray(out, dtype=float), shape).copy()

    def value(self) -> float:
        """The finite value of an expression without variables.

        Examples
        --------
        >>> Expression("1/0", "x", ()).value()
        Traceback (most recent call last):
        ...
        gaitopt.io.expressions.ExpressionError: x = '1/0': the value inf is not finite; a finite number is required
        """
        v = float(self())
        if not math.isfinite(v):
            self._fail(f"the value {v!r} is not finite; a finite number is required")
        return v


def parse_expression(text: str, where: str, variables: tuple[str, ...] = ("t",)) -> Expression:
    """A checked, bounded expression in ``variables`` (an :class:`Expression`, callable on arrays).

    ``where`` names the source in errors (``"file.toml: path.x"``).

    Examples
    --------
    >>> f = parse_expression("hypot(t, 3) + pi", "x")
    >>> round(float(f(np.array(4.0))), 6)
    8.141593
    >>> parse_expression("sin(t, t)", "file.toml: path.y")
    Traceback (most recent call last):
    ...
    gaitopt.io.expressions.ExpressionError: file.toml: path.y = 'sin(t, t)': sin() takes exactly 1 argument and no keywords
    """
    return Expression(text, where, variables)


def evaluate_constant(text: str, where: str = "value") -> float:
    """The finite value of a constant expression such as ``"pi/4"``, ``"-2*pi"``, ``"0.5pi"`` or ``"1e-3"``.

    Examples
    --------
    >>> evaluate_constant("2*pi/3") == 2 * math.pi / 3, evaluate_constant("0.5pi") == math.pi / 2
    (True, True)
    """
    return Expression(text, where, ()).value()

"""The one bounded expression evaluator: size, depth, exponents, call signatures, names (issue 14, item 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gaitopt.cli.common import finite_float
from gaitopt.errors import UserError
from gaitopt.io.expressions import MAX_DEPTH, MAX_EXPONENT, ExpressionError, evaluate_constant, parse_expression
from gaitopt.io.toml import parse_number


def test_evaluates_vectorised_and_broadcasts_constants():
    t = np.linspace(0.0, 1.0, 5)
    assert np.allclose(parse_expression("20*sin(t) + hypot(t, 3)", "x")(t), 20 * np.sin(t) + np.hypot(t, 3))
    assert parse_expression("3", "y")(t).tolist() == [3.0] * 5  # a constant takes the variable's shape
    assert parse_expression("arctan2(t, 1) % 0.5", "x", ("t",))(t) == pytest.approx(np.arctan2(t, 1) % 0.5)


@pytest.mark.parametrize(
    "text, says",
    [
        ("9**9**9", f"|exponent| <= {MAX_EXPONENT:g}"),  # hung before: Python integers grow without bound
        ("-" * 100_000 + "1", "at most 1000"),  # crashed the parser before
        ("-" * (MAX_DEPTH + 5) + "1", f"at most {MAX_DEPTH} levels"),
        ("sin(t, t)", "sin() takes exactly 1 argument"),  # numpy's positional out argument
        ("sin(t, out=t)", "no keywords"),
        ("arctan2(t)", "arctan2() takes exactly 2 arguments"),
        ("t.real", "Attribute is not allowed"),
        ("__import__('os')", "a call of '__import__' is not allowed"),
        ("x + 1", "unknown name 'x'"),
        ("t if t else 1", "IfExp is not allowed"),
        ("1e999 * t", "a number overflows"),
        ("", "non-empty"),
        ("sin(", "not a valid expression"),
    ],
)
def test_rejects_with_one_line_naming_the_source(text, says):
    with pytest.raises(ExpressionError) as err:
        parse_expression(text, "p.toml: path.y")(np.arange(3.0))
    msg = str(err.value)
    assert isinstance(err.value, UserError) and msg.startswith("p.toml: path.y = ") and says in msg
    assert "\n" not in msg and len(msg) < 500


def test_long_expression_is_shown_shortened():
    with pytest.raises(ExpressionError) as err:
        parse_expression("t+" * 5000 + "t", "path.x")
    assert len(str(err.value)) < 200


def test_exponent_bound_applies_to_variables_too():
    f = parse_expression("2 ** t", "path.x")
    assert f(np.array([10.0])).tolist() == [1024.0]
    with pytest.raises(ExpressionError, match="exponent 1e\\+04"):
        f(np.array([1e4]))


def test_constants_and_parse_number_accept_what_they_always_did():
    for text, want in [("pi/4", math.pi / 4), ("-pi/2", -math.pi / 2), ("2*pi", 2 * math.pi), ("0.5pi", 0.5 * math.pi),
                       ("2 pi", 2 * math.pi), (".5pi", 0.5 * math.pi), ("2*pi/3", 2 * math.pi / 3)]:
        assert parse_number(text) == want, text
    assert parse_number("sqrt(2)/2") == pytest.approx(math.sqrt(0.5))  # general constant expressions are new
    for bad in ("pie", "pi/0", "9**9**9", "t", "1e400", "-" * 100_000 + "1"):
        assert parse_number(bad) is None, bad
    with pytest.raises(ExpressionError, match="not finite"):
        evaluate_constant("1/0", "beta")


def test_command_line_numbers_use_the_same_evaluator():
    import argparse

    assert finite_float("pi/3") == math.pi / 3 and finite_float("1e-3") == 1e-3
    for bad in ("inf", "nan", "abc", "9**9**9"):
        with pytest.raises(argparse.ArgumentTypeError):
            finite_float(bad)

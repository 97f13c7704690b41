"""TOML helpers: numbers with pi, typed section readers that reject unread keys, one-line file errors."""

from __future__ import annotations

import math

import pytest

from gaitopt.errors import UserError
from gaitopt.io.toml import SectionReader, parse_number, read_toml


def test_parse_number():
    assert parse_number("pi/4") == math.pi / 4
    assert parse_number("-pi/2") == -math.pi / 2
    assert parse_number("2*pi") == 2 * math.pi
    assert parse_number("0.5pi") == 0.5 * math.pi
    assert parse_number(3) == 3.0
    assert parse_number(True) is None
    assert parse_number("pie") is None
    assert parse_number("pi/0") is None


def test_section_reader_scalars_and_unknown_keys():
    r = SectionReader({"a": "x", "b": 2, "c": 0.5}, "f.toml", "solver.ipopt")
    assert r.scalars() == {"a": "x", "b": 2, "c": 0.5}
    r.done()  # every key was read
    for bad in (True, [1], {"t": 1}, float("inf")):
        with pytest.raises(UserError, match=r"^f.toml: solver.ipopt.a = .*: a string, an integer or a finite number"):
            SectionReader({"a": bad}, "f.toml", "solver.ipopt").scalars()
    r = SectionReader({"n": 3, "extra": 1}, "f.toml", "gait")
    assert r.integer("n", 1, 1, 5) == 3
    with pytest.raises(UserError, match=r"^f.toml: gait.extra = 1: unknown key; allowed here: n$"):
        r.done()


def test_read_toml_errors(tmp_path):
    with pytest.raises(UserError, match="no such problem file"):
        read_toml(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[a\n")
    with pytest.raises(UserError, match="not valid TOML"):
        read_toml(bad)
    good = tmp_path / "good.toml"
    good.write_text('x = "pi/2"\n')
    assert parse_number(read_toml(good)["x"]) == math.pi / 2


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "a/b", "/abs", "a\\b", "", "x" * 101, "a b", "a\nb", 3])
def test_output_name_is_one_folder(name):
    with pytest.raises(UserError, match="one folder name"):
        SectionReader({"name": name}, "p.toml").output_name("name", "p")
    assert SectionReader({}, "p.toml").output_name("name", "rotate_pi4.v2") == "rotate_pi4.v2"
    with pytest.raises(UserError, match="the default .* is not usable"):  # a file called "..toml"
        SectionReader({}, "..toml").output_name("name", ".")


def test_read_toml_deep_nesting_and_size(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text("a = " + "{b = " * 50000 + "1" + "}" * 50000)
    with pytest.raises(UserError, match="nested too deeply"):
        read_toml(f)
    f.write_text("# " + "x" * 10_000_001 + "\n")
    with pytest.raises(UserError, match="at most 10000000 bytes"):
        read_toml(f)

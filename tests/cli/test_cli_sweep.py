"""``gaitopt sweep``: a tiny sweep end to end (files, exit 0), a failing point (exit 3), and bad
``--set`` keys, values and ranges as one-line errors naming the key (exit 2, nothing computed)."""

from __future__ import annotations

import csv

import pytest

import gaitopt.cli.sweep
from gaitopt.cli import main

TINY = """
name = "tiny"
[swimmer]
hydrodynamics = "decoupled"
[gait]
intervals = 12
[target]
beta = 0.5
[solver]
starts = 1
[verify]
samples = 65
"""


@pytest.fixture
def problem(tmp_path, monkeypatch, coarse_surrogate):
    monkeypatch.setattr(gaitopt.cli.sweep, "surrogate_for", lambda swimmer: coarse_surrogate)
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_sweep_writes_every_point(problem, tmp_path, capsys):
    out = tmp_path / "out"
    rc, text, err = run(["sweep", problem, "--set", "target.beta=pi/8:pi/6:2", "--out", out, "--workers", "1"], capsys)
    assert rc == 0, err
    lines = text.splitlines()
    assert lines[0] == "tiny: sweep of 2 points over target.beta"
    assert lines[1].startswith("point 1/2 (target.beta = 0.392699): path J = ") and lines[1].endswith("(cold); PASSED")
    assert lines[2].startswith("point 2/2 (target.beta = 0.523599)") and lines[2].endswith("(warm); PASSED")
    assert lines[3].startswith("2/2 points passed; 1 chains on 1 process")
    assert sorted(p.name for p in out.iterdir()) == ["points", "sweep.csv", "sweep.json", "sweep.png"]
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["passed"] for r in rows] == ["1", "1"] and [r["folder"] for r in rows] == ["points/point_000", "points/point_001"]
    assert (out / "points" / "point_001" / "gait.json").is_file()


def test_a_failing_point_exits_3_with_its_row(problem, tmp_path, capsys):
    out = tmp_path / "out"
    rc, text, err = run(["sweep", problem, "--set", "solver.max_iter=3,1000", "--out", out, "--workers", "1"], capsys)
    assert rc == 3, err
    assert "FAILED: the NLP did not converge: Maximum_Iterations_Exceeded" in text
    last = err.splitlines()[-1]  # after any progress lines
    assert last.startswith("gaitopt: tiny: 1 of 2 points failed (point 1: ") and "Traceback" not in err, err
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["status"], r["passed"]) for r in rows] == [("Maximum_Iterations_Exceeded", "0"), ("Solve_Succeeded", "1")]
    assert sorted(p.name for p in out.iterdir()) == ["points", "sweep.csv", "sweep.json", "sweep.png"]
    assert [p.name for p in (out / "points").iterdir()] == ["point_001"]
    assert rows[0]["cost"] == "" and rows[1]["cost"] != ""  # no optimal cost for the point that did not converge


@pytest.mark.parametrize("setting, words", [
    ("target.beta=0.1:1.2:x", ["target.beta", "count"]),
    ("target.beta=0.1,abc", ["--set target.beta=0.1,abc: ", "tiny.toml: target.beta = 'abc'"]),
    ("target.btea=0.1", ["--set target.btea=0.1: ", "tiny.toml: target.btea = 0.1", "unknown key"]),
    ("gait.intervals=2:3:2", ["--set gait.intervals=2:3:2: ", "tiny.toml: gait.intervals = 2", "[4, 2000]"]),
    ("gait.intervals=20:40:4", ["--set gait.intervals=20:40:4: the steps of the range are not integers"]),
    ("beta", ["'beta'", "KEY=VALUES"]),
])
def test_bad_set_is_one_line_exit_2(problem, tmp_path, monkeypatch, capsys, setting, words):
    monkeypatch.setattr(gaitopt.cli.sweep, "solve_sweep", lambda *a, **k: pytest.fail("solved despite a bad --set"))
    rc, text, err = run(["sweep", problem, "--set", setting, "--out", tmp_path / "out"], capsys)
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("gaitopt: error: ") and all(w in err for w in words), err
    assert not (tmp_path / "out").exists()


def test_set_is_required(problem, capsys):
    rc, _, err = run(["sweep", problem], capsys)
    assert rc == 2 and "--set" in err and err.count("\n") == 1

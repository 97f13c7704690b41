"""Property-based fuzz of the command line (hypothesis): problem files, tracking path expressions,
gait CSVs and command-line options, generated and mutated from the shipped problems.

The property (docs/errors.md): every case ends, within a bounded time, either with status 0 and
sound output, or with a documented non-zero status and a message of at most two lines, never a
traceback.  Commands run in-process through :func:`gaitopt.cli.main`; the expensive step that
follows a valid input (table load, solve, simulation) is replaced by a sentinel, so a case costs
only the validation.  A few fixed hostile inputs also run as subprocesses with a timeout.  The
runs are deterministic (``derandomize``) and small (:data:`EXAMPLES` per property).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gaitopt.cli.compare
import gaitopt.cli.inspect
import gaitopt.cli.simulate
import gaitopt.cli.solve
import gaitopt.cli.track
import gaitopt.optimal.bem_solve
from gaitopt.cli import main
from gaitopt.io.toml import read_toml

ROOT = Path(__file__).resolve().parents[1]
GAIT_PROBLEMS = sorted(p for p in (ROOT / "problems").glob("*.toml") if not p.name.startswith("track_"))
TRACK_PROBLEMS = sorted((ROOT / "problems").glob("track_*.toml"))
#: the exit statuses docs/errors.md lists
DOCUMENTED = {0, 1, 2, 3, 130}
#: seconds one in-process case may take before it counts as a hang
CASE_LIMIT_S = 30
#: examples per property; ``GAITOPT_FUZZ_EXAMPLES=500`` searches longer, with random seeds, by hand
EXAMPLES = int(os.environ.get("GAITOPT_FUZZ_EXAMPLES", "25"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize="GAITOPT_FUZZ_EXAMPLES" not in os.environ, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large])


class Reached(Exception):
    """Raised instead of the computation that follows a valid input."""


def reached(*args, **kwargs):
    raise Reached


class Hang(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`Hang` in the test if the block runs longer than ``seconds`` (SIGALRM)."""

    def on_alarm(signum, frame):
        raise Hang(f"no result within {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def cli(argv: list[str]) -> tuple[int | str, str, str]:
    """``main(argv)`` with captured output: (status or ``"reached"``, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with time_limit(CASE_LIMIT_S), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except Reached:
            rc = "reached"
        except SystemExit as stop:  # --help, --version
            rc = stop.code
    return rc, out.getvalue(), err.getvalue()


def assert_documented(rc, err: str) -> None:
    """A documented outcome: the input was accepted, or a documented status with a short message."""
    if os.environ.get("GAITOPT_FUZZ_LOG"):  # by hand: what the cases end with
        print(f"fuzz outcome {rc}: {err.strip()[:160]}", file=sys.__stderr__)
    assert "Traceback" not in err, err
    if rc in ("reached", 0):
        return
    assert rc in DOCUMENTED, (rc, err)
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 2, err
    assert lines[0].startswith("gaitopt: "), err


@pytest.fixture
def sentinels(monkeypatch):
    """Every command's first expensive step raises :class:`Reached`."""
    for module, name in ((gaitopt.cli.solve, "surrogate_for"), (gaitopt.cli.compare, "compare_problem"),
                         (gaitopt.cli.track, "solve_track"), (gaitopt.cli.track, "problem_surrogate"),
                         (gaitopt.cli.inspect, "surrogate_for"), (gaitopt.cli.simulate, "simulate"),
                         (gaitopt.optimal.bem_solve, "solve")):  # the direct-BEM model needs no table
        monkeypatch.setattr(module, name, reached)


# -- TOML text of generated values ------------------------------------------------------------------


def toml_value(v) -> str:
    """``v`` as a TOML value (inline tables for dicts), for values of :func:`values`."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"


def toml_text(doc: dict) -> str:
    return "".join(f"{json.dumps(str(k))} = {toml_value(v)}\n" for k, v in doc.items())


EXPRESSIONS = ["pi/4", "-2*pi", "0.5pi", "2*pi/3", "9**9**9", "1e308*10", "sqrt(-1)", "sin(t, t)", "t", "",
               "-" * 5000 + "1", "(" * 300 + "1" + ")" * 300, "__import__('os')", "1/0", "1e-320", "nan", "inf"]
strings = st.text(st.characters(blacklist_categories=("Cs",)), max_size=30)  # TOML has no lone surrogates
plausible = st.one_of(st.integers(0, 12), st.floats(-4.0, 4.0), st.sampled_from(["pi/4", "2*pi", "0.5pi", "legendre",
                                                                                  "radau", "decoupled", "energy"]))
scalars = st.one_of(
    plausible, plausible, plausible,  # mostly values near the allowed ones, so that many files pass
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.sampled_from(EXPRESSIONS),
    strings,
)
values = st.one_of(scalars, scalars, st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=6), st.dictionaries(strings, inner, max_size=4)), max_leaves=12))
KEYS = ["name", "description", "objective", "links", "semi_major", "aspect_ratio", "hinge_gap", "hydrodynamics",
        "clearance", "period", "intervals", "degree", "scheme", "theta_max", "closed", "start", "end", "rate_max",
        "clearance_safety", "x", "y", "beta", "starts", "seed", "tol", "max_iter", "print_level", "samples",
        "rotation_tol", "kind", "t_range", "speed", "points", "t", "file", "smoothing", "methods", "amplitude",
        "ipopt", "mu_strategy", "unknown_key"]


@st.composite
def mutated(draw, files: list[Path]) -> dict:
    """A shipped problem with a few keys set to random values, deleted or added."""
    doc = read_toml(draw(st.sampled_from(files)))
    for _ in range(draw(st.integers(1, 2))):
        tables = [doc] + [v for v in doc.values() if isinstance(v, dict)]
        tables += [v for t in tables[1:] for v in t.values() if isinstance(v, dict)]
        table = draw(st.sampled_from(tables))
        action = draw(st.sampled_from(["set", "set", "set", "delete", "add"]))
        existing = sorted(table)
        if action == "delete" and existing:
            del table[draw(st.sampled_from(existing))]
        elif action == "add" or not existing:
            table[draw(st.sampled_from(KEYS))] = draw(values)
        else:
            table[draw(st.sampled_from(existing))] = draw(values)
    return doc


# -- the properties -----------------------------------------------------------------------------------


@FUZZ
@given(doc=mutated(GAIT_PROBLEMS))
def test_fuzz_gait_problem_files(doc, tmp_path, sentinels):
    f = tmp_path / "p.toml"
    f.write_text(toml_text(doc))
    rc, out, err = cli(["solve", str(f), "--out", str(tmp_path / "out")])
    assert_documented(rc, err)
    assert not (tmp_path / "out").exists()  # nothing written before the computation


@FUZZ
@given(doc=mutated(TRACK_PROBLEMS))
def test_fuzz_tracking_problem_files(doc, tmp_path, sentinels):
    f = tmp_path / "p.toml"
    f.write_text(toml_text(doc))
    for csv in (ROOT / "problems").glob("*.csv"):
        (tmp_path / csv.name).write_text(csv.read_text())
    rc, out, err = cli(["track", str(f), "--out", str(tmp_path / "out"), "--quiet"])
    assert_documented(rc, err)


@FUZZ
@given(text=st.one_of(st.sampled_from([p.read_text() for p in GAIT_PROBLEMS]).flatmap(
    lambda t: st.tuples(st.just(t), st.integers(0, len(t)), st.text(max_size=20)).map(lambda a: a[0][: a[1]] + a[2])),
    st.binary(max_size=200).map(lambda b: b.decode("latin-1"))))
def test_fuzz_truncated_or_garbled_toml(text, tmp_path, sentinels):
    f = tmp_path / "p.toml"
    f.write_text(text)
    rc, out, err = cli(["solve", str(f)])
    assert_documented(rc, err)


leaf = st.one_of(st.sampled_from(["t", "pi", "e", "x", "t.real", "None", "[t]", "t[0]", "lambda: t", "'s'"]),
                 st.floats(allow_nan=False, allow_infinity=False).map(repr),
                 st.integers(-(10**30), 10**30).map(str))
FUNCTIONS = ["sin", "cos", "exp", "log", "sqrt", "abs", "arctan2", "hypot", "minimum", "eval", "open"]
expression = st.recursive(leaf, lambda e: st.one_of(
    st.tuples(e, st.sampled_from(["+", "-", "*", "/", "**", "%", "//", "<", "and", "@"]), e).map(lambda a: f"({a[0]}){a[1]}({a[2]})"),
    st.tuples(st.sampled_from(FUNCTIONS), st.lists(e, min_size=0, max_size=3)).map(lambda a: f"{a[0]}({', '.join(a[1])})"),
    e.map(lambda a: f"-{a}"),
), max_leaves=15)


@FUZZ
@given(x=st.one_of(expression, expression, strings), y=expression,
       t_range=st.lists(st.one_of(st.floats(-1e9, 1e9), st.sampled_from(["2*pi", "1e308", "9**9**9"])), min_size=2, max_size=2))
def test_fuzz_path_expressions(x, y, t_range, tmp_path, sentinels):
    doc = {"name": "fuzz", "swimmer": {"hydrodynamics": "decoupled"},
           "path": {"kind": "parametric", "x": x, "y": y, "t_range": t_range}}
    f = tmp_path / "p.toml"
    f.write_text(toml_text(doc))
    rc, out, err = cli(["track", str(f), "--out", str(tmp_path / "out"), "--quiet"])
    assert_documented(rc, err)


number_text = st.one_of(st.floats().map(repr), st.integers().map(str), st.sampled_from(["", "x", "1e999", "-0", " 1 "]))


@FUZZ
@given(header=st.one_of(st.just("t,theta1,theta2"), st.lists(st.sampled_from(["t", "theta1", "theta2", "x", "", " t"]),
                                                               max_size=5).map(",".join)),
       rows=st.lists(st.lists(number_text, min_size=0, max_size=4).map(",".join), max_size=8))
def test_fuzz_gait_csv(header, rows, tmp_path, sentinels):
    f = tmp_path / "g.csv"
    f.write_text("\n".join([header, *rows]) + "\n")
    rc, out, err = cli(["simulate", str(f), "--decoupled"])
    assert_documented(rc, err)


OPTIONS = {
    "connection": ["--theta", "--links", "--semi-major", "--aspect-ratio", "--hinge-gap", "--decoupled", "--json"],
    "solve": ["--out", "--starts", "--workers", "--verbose"],
    "inspect rotate": ["--beta", "--centre", "--period", "--samples", "--margin", "--width", "--from-straight"],
    "track": ["--weight", "--no-animation", "--summary-only", "--quiet"],
    "table info": ["--json"],
}
option_value = st.one_of(st.sampled_from(["0", "-1", "1.5", "-1.5", "nan", "inf", "1e308", "pi/2", "9**9**9", "x", "",
                                          "2", "3", "--json", "--help"]), st.text(max_size=8))


@st.composite
def command_lines(draw) -> list[str]:
    command = draw(st.sampled_from(sorted(OPTIONS)))
    argv = command.split()
    if command in ("solve", "track"):
        argv.append(str(draw(st.sampled_from(GAIT_PROBLEMS if command == "solve" else TRACK_PROBLEMS))))
    for _ in range(draw(st.integers(0, 4))):
        argv.append(draw(st.sampled_from(OPTIONS[command])))
        argv += draw(st.lists(option_value, max_size=2))
    return argv


@FUZZ
@given(argv=command_lines())
def test_fuzz_command_line_options(argv, tmp_path, sentinels, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a default --out stays in the test's folder
    rc, out, err = cli(argv)
    assert_documented(rc, err)
    if rc == 0 and argv[0] == "connection" and "--json" in argv and "--help" not in argv:
        d = json.loads(out)
        assert all(math.isfinite(v) for row in d["A"] for v in row)


@settings(FUZZ, max_examples=min(EXAMPLES, 4))
@given(beta=st.floats(-1.2, 1.2).filter(lambda b: abs(b) > 0.05), objective=st.sampled_from(["path", "energy", "torque"]),
       scheme=st.sampled_from(["legendre", "radau"]), intervals=st.integers(8, 16), closed=st.booleans())
def test_fuzz_real_solves_end_verified_or_documented(beta, objective, scheme, intervals, closed, tmp_path_factory,
                                                     tiny, monkeypatch):
    """Small valid problems solved for real (on the tiny table): status 0 with a complete, verified
    output set, or a documented failure (1, 3) that says so."""
    surrogate = tiny.surrogate()
    monkeypatch.setattr(gaitopt.cli.solve, "surrogate_for", lambda swimmer: surrogate)
    root = tmp_path_factory.mktemp("solve")
    doc = {"name": "fuzz", "objective": objective, "swimmer": {"hydrodynamics": "decoupled"},
           "gait": {"intervals": intervals, "scheme": scheme, "closed": closed, "theta_max": 2.5},
           "target": {"beta": beta}, "solver": {"starts": 1}, "verify": {"samples": 33}}
    (root / "p.toml").write_text(toml_text(doc))
    rc, out, err = cli(["solve", str(root / "p.toml"), "--out", str(root / "out"), "--workers", "1"])
    assert_documented(rc, err)
    assert rc in (0, 1, 3), (rc, err)
    files = sorted(p.name for p in (root / "out").iterdir()) if (root / "out").exists() else []
    if rc == 0:
        assert files == ["gait.csv", "gait.json", "gait.mat", "gait.npz", "gait.png", "ipopt.log"]
        assert json.loads((root / "out" / "gait.json").read_text())["verification"]["passed"] is True
    elif rc == 1:
        assert files == [] and "no start converged" in err
    elif files:  # 3: written, and marked failed
        assert json.loads((root / "out" / "gait.json").read_text())["verification"]["passed"] is False


# -- a few hostile inputs as real processes, each with a time limit -----------------------------------

HOSTILE = {
    "power tower": '[path]\nkind = "parametric"\nx = "9**9**9"\ny = "t"\nt_range = [0, 10]\n',
    "huge t_range": '[path]\nkind = "parametric"\nx = "t"\ny = "t"\nt_range = [0, 1e300]\n',
    "deep minus": '[path]\nkind = "parametric"\nx = "' + "-" * 100000 + 't"\ny = "t"\nt_range = [0, 10]\n',
}


@pytest.mark.parametrize("case", HOSTILE)
def test_hostile_tracking_inputs_end_quickly(case, tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(HOSTILE[case])
    res = subprocess.run([sys.executable, "-m", "gaitopt", "track", str(f), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr[-2000:]

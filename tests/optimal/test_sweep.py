"""Sweeps: the grid and its validation, warm-started chains equal to independent solves with fewer
IPOPT iterations, a failing point as a row, complete output sets, and a Dask run equal to the serial one."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from gaitopt.errors import UserError
from gaitopt.optimal.multistart import solve_problem
from gaitopt.optimal.problem import Problem
from gaitopt.optimal.solution import Solution
from gaitopt.optimal.sweep import (
    Axis,
    SweepResult,
    body_key,
    chains,
    parse_axis,
    solve_chain,
    solve_sweep,
    sweep_points,
)

DATA = {"name": "tiny_sweep", "swimmer": {"hydrodynamics": "decoupled"}, "gait": {"intervals": 12},
        "target": {"beta": 0.5}, "solver": {"starts": 1}, "verify": {"samples": 65}}
AXES = [parse_axis("target.beta=0.4:0.6:3")]


@pytest.fixture(scope="module")
def warm_sweep(coarse_surrogate):
    points = sweep_points(DATA, AXES, "tiny.toml")
    return solve_sweep(points, AXES, surrogate=coarse_surrogate, progress=None)


def test_axes_ranges_lists_and_expressions():
    assert parse_axis("target.beta=pi/8:pi/2:4").values == pytest.approx(np.linspace(np.pi / 8, np.pi / 2, 4))
    assert parse_axis("gait.intervals=20:40:3") == Axis("gait.intervals", (20, 30, 40))
    assert [type(v) for v in parse_axis("target.beta=0:1:3").values] == [float] * 3
    assert parse_axis("target.beta=0:2:3").values == (0, 1, 2)
    assert parse_axis("objective = path, energy").values == ("path", "energy")
    assert parse_axis("gait.closed=true,false").values == (True, False)
    assert parse_axis("target.x=-2*pi").values == pytest.approx((-2 * np.pi,))


@pytest.mark.parametrize("text, words", [
    ("target.beta=0.1:1.2:x", ["target.beta", "'x'", "count"]),
    ("target.beta=0.1:1.2:1", ["target.beta", "count", "[2, 1000]"]),
    ("target.beta=0.1:1.2", ["target.beta", "start:stop:count"]),
    ("target.beta=energy:1:3", ["target.beta", "numbers"]),
    ("target.beta=0.1,,0.3", ["target.beta", "empty item"]),
    ("target.beta=pi/", ["target.beta", "'pi/'"]),
    ("target.beta=", ["target.beta", "no values"]),
    ("target..beta=1", ["'target..beta=1'", "KEY=VALUES"]),
    ("beta", ["'beta'", "KEY=VALUES"]),
])
def test_bad_axis_is_one_line_naming_the_key(text, words):
    with pytest.raises(UserError) as err:
        parse_axis(text)
    msg = str(err.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_an_integer_key_s_range_with_fractional_steps_names_the_range():
    with pytest.raises(UserError) as err:
        parse_axis("gait.intervals=20:40:4")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("--set gait.intervals=20:40:4: the steps of the range are not integers"), msg
    assert parse_axis("gait.intervals=20:40:5").values == (20, 25, 30, 35, 40)


def test_string_keys_stay_strings():
    assert parse_axis("name=pi,e").values == ("pi", "e")  # the key's type: name is a string
    assert parse_axis("swimmer.frame=centroid,link:2", {"swimmer": {"frame": "link:1"}}).values == ("centroid", "link:2")
    assert parse_axis("target.beta=pi").values == (pytest.approx(math.pi),)
    points = sweep_points(DATA, [parse_axis("name=pi,inf")], "tiny.toml")
    assert [p.problem.name for p in points] == ["pi", "inf"]


@pytest.mark.parametrize("text, words", [
    ("target.beta=0.5,abc", ["--set target.beta=0.5,abc: tiny.toml: target.beta = 'abc'", "a finite number"]),
    ("gait.intervalz=20", ["--set gait.intervalz=20: tiny.toml: gait.intervalz = 20", "unknown key"]),
    ("gait.intervals=2:3:2", ["--set gait.intervals=2:3:2: tiny.toml: gait.intervals = 2", "[4, 2000]"]),
    ("objective=path,speed", ["--set objective=path,speed: tiny.toml: objective = 'speed'", '"energy"']),
    ("name.first=1", ["--set name.first=1: tiny.toml: name.first = 1", "name is a value, not a section"]),
])
def test_every_point_is_validated_as_the_file_would_be(text, words):
    with pytest.raises(UserError) as err:
        sweep_points(DATA, [parse_axis(text)], "tiny.toml")
    msg = str(err.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_grid_order_and_chains():
    axes = [parse_axis("target.beta=0.4,0.5"), parse_axis("gait.intervals=12,16,20")]
    points = sweep_points(DATA, axes, "tiny.toml")
    assert [(p.problem.target.beta, p.problem.gait.intervals) for p in points[:3]] == [(0.4, 12), (0.5, 12), (0.4, 16)]
    assert chains(6, 2, 1) == [[0, 1], [2, 3], [4, 5]]  # one chain per line along the first key
    assert chains(6, 6, 2) == [[0, 1, 2], [3, 4, 5]]  # a line cut so that both workers have one
    assert chains(5, 5, 2) == [[0, 1, 2, 3, 4]]  # not into pieces shorter than MIN_CHAIN = 3
    assert chains(4, 4, 16) == [[0, 1, 2, 3]] and chains(2, 2, 8) == [[0, 1]]  # more cores than points: still warm
    assert chains(5, 5, 2, min_length=1) == [[0, 1, 2], [3, 4]]
    with pytest.raises(UserError, match="target.beta: swept twice"):
        sweep_points(DATA, [parse_axis("target.beta=1"), parse_axis("target.beta=2")])


def test_warm_sweep_equals_independent_solves_with_fewer_iterations(warm_sweep, coarse_surrogate):
    assert [r["start"] for r in warm_sweep.records] == ["cold", "warm", "warm"]
    cold_iterations = 0
    for point, sol in zip(warm_sweep.points, warm_sweep.solutions):
        alone = solve_problem(point.problem, coarse_surrogate, starts=1, workers=1, progress=None)
        cold_iterations += sum(s["iterations"] for s in alone.starts)
        assert alone.success and sol.success
        assert sol.objective == pytest.approx(alone.objective, rel=1e-6)
        assert sol.target.beta == point.problem.target.beta and sol.problem is point.problem
        assert sol.achieved_nlp[2] == pytest.approx(point.problem.target.beta, abs=1e-8)
    warm_iterations = sum(r["iterations"] for r in warm_sweep.records)
    assert warm_iterations < cold_iterations, (warm_iterations, cold_iterations)
    assert warm_sweep.passed and all(s.errors["rotation_error"] < 1e-3 for s in warm_sweep.solutions)


def test_export_is_complete(warm_sweep, tmp_path):
    out = warm_sweep.export(tmp_path / "sweep")
    assert sorted(p.name for p in out.iterdir()) == ["points", "sweep.csv", "sweep.json", "sweep.png"]
    assert sorted(p.name for p in (out / "points").iterdir()) == ["point_000", "point_001", "point_002"]
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["target.beta"]) for r in rows] == pytest.approx([0.4, 0.5, 0.6])
    for row, sol in zip(rows, warm_sweep.solutions):
        assert float(row["cost"]) == pytest.approx(sol.objective, rel=1e-9)
        assert float(row["beta"]) == pytest.approx(sol.achieved_bem[2], rel=1e-9) and row["passed"] == "1"
        assert row["status"] == "Solve_Succeeded" and row["displacement_error"] == ""
        folder = out / row["folder"]
        assert {"gait.csv", "gait.json", "gait.npz", "gait.mat", "gait.png"} <= {p.name for p in folder.iterdir()}
        info = json.loads((folder / "gait.json").read_text())
        assert info["target"]["beta"] == pytest.approx(float(row["target.beta"]))
        assert info["problem"]["target"]["beta"] == pytest.approx(float(row["target.beta"]))
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["passed"] and len(summary["points"]) == 3 and summary["axes"][0]["key"] == "target.beta"
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def test_a_rerun_leaves_no_stale_point_folders(warm_sweep, tmp_path):
    out = warm_sweep.export(tmp_path / "sweep")
    (out / "notes.txt").write_text("the user's")  # not the sweep's: kept
    smaller = SweepResult(warm_sweep.axes, warm_sweep.points[:2], warm_sweep.records[:2])
    smaller.export(out)
    assert sorted(p.name for p in (out / "points").iterdir()) == ["point_000", "point_001"]
    assert (out / "notes.txt").read_text() == "the user's"
    assert len(json.loads((out / "sweep.json").read_text())["points"]) == 2


def test_a_failing_point_is_a_row(coarse_surrogate, tmp_path):
    axes = [parse_axis("solver.max_iter=3,1000")]
    result = solve_sweep(sweep_points(DATA, axes, "tiny.toml"), axes, surrogate=coarse_surrogate, progress=None)
    first, second = result.rows()
    assert first["status"] == "Maximum_Iterations_Exceeded" and not first["passed"] and first["folder"] == ""
    assert math.isnan(first["cost"]) and not math.isnan(result.solutions[0].objective)  # no optimal cost
    out = result.export(tmp_path / "failing")
    with open(out / "sweep.csv") as f:
        assert next(csv.DictReader(f))["cost"] == ""  # NaN as write_csv writes it: an empty field
    assert json.loads((out / "sweep.json").read_text())["points"][0]["cost"] == pytest.approx(result.solutions[0].objective)
    assert second["passed"] and second["start"] == "cold"  # no converged neighbour to start from
    assert not result.passed and "did not converge" in result.line(0)


def test_dask_local_cluster_equals_serial(warm_sweep, coarse_surrogate):
    pytest.importorskip("distributed")
    from gaitopt.surrogate.executors import open_executor

    with open_executor(dask_workers=2) as ex:
        dask = solve_sweep(warm_sweep.points, AXES, surrogate=coarse_surrogate, executor=ex, n_chains=1, progress=None)
    assert [r["start"] for r in dask.records] == ["cold", "warm", "warm"]
    assert [r["iterations"] for r in dask.records] == [r["iterations"] for r in warm_sweep.records]
    for a, b in zip(dask.solutions, warm_sweep.solutions):
        assert a.objective == pytest.approx(b.objective, rel=1e-12)
        assert np.allclose(a.achieved_bem, b.achieved_bem, rtol=1e-9, atol=1e-12)


def test_local_workers_cut_the_line_into_chains(warm_sweep, coarse_surrogate):
    lines = []
    par = solve_sweep(warm_sweep.points, AXES, surrogate=coarse_surrogate, workers=2, progress=lines.append, min_chain=1)
    assert [r["start"] for r in par.records] == ["cold", "warm", "cold"]  # chains [0, 1] and [2]
    assert par.timings["where"] == "2 processes" and lines[-1].startswith("3/3 points passed; 2 chains on 2 processes")
    for a, b in zip(par.solutions, warm_sweep.solutions):
        assert a.objective == pytest.approx(b.objective, rel=1e-6) and a.passed
        assert a.surrogate is coarse_surrogate  # stripped for the trip, given back
    assert sorted(line[:11] for line in lines[:3]) == ["point 1/3 (", "point 2/3 (", "point 3/3 ("]


def test_more_workers_than_points_still_warm_starts(warm_sweep, coarse_surrogate):
    par = solve_sweep(warm_sweep.points, AXES, surrogate=coarse_surrogate, workers=8, progress=None)
    assert [r["start"] for r in par.records] == ["cold", "warm", "warm"] and par.timings["chains"] == 1


def test_each_point_is_reported_as_it_is_done(warm_sweep, coarse_surrogate):
    seen = []

    def on_point(k, rec):
        seen.append((k, rec["start"], rec["solution"].success))

    out = solve_chain([p.problem for p in warm_sweep.points[:2]], [coarse_surrogate] * 2, starts=1, on_point=on_point)
    assert seen == [(0, "cold", True), (1, "warm", True)] and len(out) == 2


def test_polish_after_every_warm_solve(warm_sweep, coarse_surrogate, monkeypatch):
    polished = []

    def fake_polish(sol, progress=None):
        polished.append(sol.target.beta)
        return sol

    monkeypatch.setattr("gaitopt.optimal.sweep.polish", fake_polish)
    monkeypatch.setattr("gaitopt.optimal.bem_solve.polish", fake_polish)
    problems = [Problem.from_dict({**DATA, "solver": {"starts": 1, "polish": "bem"}, "target": {"beta": b}}) for b in (0.4, 0.5, 0.6)]
    out = solve_chain(problems, [coarse_surrogate] * 3, starts=1)
    assert [r["start"] for r in out] == ["cold", "warm", "warm"] and polished == pytest.approx([0.4, 0.5, 0.6])


class _FakeBemSolution(Solution):
    """A converged 'BEM solution' without a solve (dispatch tests)."""

    def __init__(self, problem, label):
        self.problem, self.label, self.success, self.status, self.objective = problem, label, True, "Solve_Succeeded", 1.0
        self.starts, self.surrogate, self.passed, self.nlp_vector = [{"iterations": 2}], "bem model", True, None

    def verify(self):
        return self


CHAIN4 = {"name": "chain4", "swimmer": {"links": 4, "hydrodynamics": "decoupled"}, "gait": {"intervals": 12},
          "target": {"beta": 0.3}, "solver": {"starts": 1}}


def test_a_chain_sweep_is_solved_with_the_bem_warm_started(monkeypatch):
    calls = []
    monkeypatch.setattr("gaitopt.optimal.sweep.solve", lambda problem, surrogate, **kw: (
        calls.append(("cold", surrogate)) or _FakeBemSolution(problem, "cold")))
    monkeypatch.setattr("gaitopt.optimal.sweep.solve_bem", lambda problem, starts=None, initial_guesses=None, **kw: (
        calls.append(("warm", initial_guesses[0].label)) or _FakeBemSolution(problem, "warm")))
    axes = [parse_axis("target.beta=0.2:0.4:3")]
    points = sweep_points(CHAIN4, axes, "chain4.toml")
    assert points[0].problem.model == "bem"
    surrogate_of = lambda sw: pytest.fail("a surrogate built for a BEM-model sweep")  # noqa: E731
    result = solve_sweep(points, axes, surrogate_of=surrogate_of, progress=None)
    assert calls == [("cold", None), ("warm", "cold"), ("warm", "warm")]
    assert [r["start"] for r in result.records] == ["cold", "warm", "warm"]
    assert all(s.surrogate == "bem model" for s in result.solutions)  # the BEM model kept, not stripped


def test_a_surrogate_model_for_a_chain_is_refused_before_solving():
    with pytest.raises(UserError) as err:
        sweep_points({**CHAIN4, "solver": {"model": "surrogate"}}, [parse_axis("target.beta=0.2,0.3")], "chain4.toml")
    assert ("chain4.toml: solver.model = 'surrogate': tables (the surrogate) exist for the paper's bodies"
            in str(err.value)), str(err.value)


def test_body_key_of_a_chain_is_its_section():
    a, b = (Problem.from_dict({**CHAIN4, "swimmer": {**CHAIN4["swimmer"], "frame": f}}) for f in ("centroid", "link:2"))
    assert body_key(a) != body_key(b) and json.loads(body_key(a))["frame"] == "centroid"


def test_failed_points_are_not_joined_into_the_line():
    from gaitopt.plotting.sweep import sweep_figure

    fig = sweep_figure([0.1, 0.2, 0.3, 0.4], [1.0, 2.0, float("nan"), 4.0], [True, False, False, True])
    line, filled, open_ = fig.axes[0].get_lines()
    y = np.asarray(line.get_ydata(), dtype=float)
    assert y[0] == 1.0 and y[3] == 4.0 and np.isnan(y[1]) and np.isnan(y[2])  # the line breaks at the failed points
    assert list(filled.get_xdata()) == [0.1, 0.4] and list(open_.get_xdata()) == [0.2, 0.3]

"""Problem files: parsing, defaults, strict validation, one-line CLI errors with exit status 2."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from gaitopt.cli import main
from gaitopt.errors import UserError
from gaitopt.optimal.problem import Problem, load_problem, parse_swimmer

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "problems").glob("*.toml"))
REQUIRED = [
    "rotate_pi4",
    "rotate_pi2_from_straight",
    "sideways",
    "segment",
    "rotate_pi4_2link",
    "rotate_pi2_from_straight_2link",
    "rotate_pi4_energy",
    "rotate_pi4_torque",
]


def test_required_problems_are_shipped_and_load():
    names = {p.stem for p in SHIPPED}
    assert set(REQUIRED) <= names
    for path in (ROOT / "problems" / f"{n}.toml" for n in REQUIRED):
        p = load_problem(path)
        assert p.name == path.stem
        assert p.target.components
    objectives = {load_problem(ROOT / "problems" / f"{n}.toml").objective for n in REQUIRED}
    assert objectives == {"path", "energy", "torque"}


def test_rotate_pi4_values():
    p = load_problem(ROOT / "problems" / "rotate_pi4.toml")
    assert p.target.beta == pytest.approx(math.pi / 4, abs=1e-15)
    assert p.target.components == (2,)
    assert p.gait.closed and p.gait.start is None
    assert p.gait.period == pytest.approx(2 * math.pi)
    assert p.swimmer.links == 3 and p.swimmer.hydrodynamics == "coupled"
    assert p.swimmer.clearance == pytest.approx(1.0)  # default 0.5 b


def test_segment_and_from_straight():
    s = load_problem(ROOT / "problems" / "segment.toml")
    assert not s.gait.closed and s.gait.start == (0.0, 0.0) and s.gait.end == (0.0, 0.0)
    assert s.target.components == (0, 1, 2)
    r = load_problem(ROOT / "problems" / "rotate_pi2_from_straight.toml")
    assert r.gait.closed and r.gait.start == (0.0, 0.0)
    assert r.target.beta == pytest.approx(math.pi / 2)


def test_defaults_from_minimal_dict():
    p = Problem.from_dict({"target": {"y": 1.5}})
    assert p.gait.theta_max == 2.6 and p.gait.degree == 3 and p.gait.scheme == "legendre"
    assert p.solver.starts == 8 and p.verify.rotation_tol == 1e-3 and p.verify.displacement_tol == 1e-3
    assert p.target.vector() == [0.0, 1.5, 0.0] and p.target.components == (1,)
    d = p.as_dict()
    assert d["gait"]["intervals"] == 40 and d["target"] == {"y": 1.5}


def test_parse_swimmer_shared_helper():
    sw = parse_swimmer({"links": 2, "hydrodynamics": "decoupled", "clearance": 0.5}, "t.toml")
    assert (sw.links, sw.hydrodynamics, sw.clearance) == (2, "decoupled", 0.5)
    with pytest.raises(UserError, match=r"^t.toml: swimmer.links = 7: an integer in \[2, 6\] is allowed$"):
        parse_swimmer({"links": 7}, "t.toml")


BAD = [
    ('[target]\nbeta = "pi/4"\n[gait]\nperiods = 3\n', "gait.periods = 3: unknown key; allowed here:"),
    ('[target]\nbeta = "pi/4"\n[gait]\nperiod = -1\n', "gait.period = -1: a finite number"),
    ('[target]\nbeta = "pi/4"\n[gait]\nintervals = 2.5\n', "gait.intervals = 2.5: an integer in [4, 2000] is allowed"),
    ('[target]\nbeta = "pi/4"\n[gait]\ndegree = 2\n', "gait.degree = 2: an integer in [3, 9] is allowed"),
    ('[target]\nbeta = "pi/4"\n[gait]\nscheme = "gauss"\n', "gait.scheme = 'gauss': one of \"legendre\", \"radau\" is allowed"),
    ('[target]\nbeta = "pi/4"\n[gait]\nclosed = "yes"\n', "gait.closed = 'yes': true or false is allowed"),
    ('[target]\nbeta = "pi/4"\n[gait]\nstart = [0.0]\n', "gait.start = [0.0]: two numbers [theta1, theta2]"),
    ('[target]\nbeta = "pi/4"\n[gait]\nstart = [2.7, 0.0]\n', "gait.start = [2.7, 0.0]: shapes inside the box"),
    ('[target]\nbeta = "pi/4"\n[gait]\nend = [0.0, 0.0]\n', "gait.end = [0.0, 0.0]: not allowed for a closed loop"),
    ('[target]\nbeta = "pi/4"\n[gait]\ntheta_max = 4.0\n', "gait.theta_max = 4.0: a finite number"),
    ('[target]\nbeta = "pie/4"\n', "target.beta = 'pie/4': a finite number (or a string like \"pi/4\")"),
    ('[target]\n', "target = {}: at least one of x, y, beta is required"),
    ("objective = \"speed\"\n[target]\nbeta = 1.0\n", "objective = 'speed': one of \"path\", \"energy\", \"torque\""),
    ("name = \"a b\"\n[target]\nbeta = 1.0\n", "name = 'a b': letters, digits"),
    ("[target]\nbeta = 1.0\n[swimmer]\nlinks = 7\n", "swimmer.links = 7: an integer in [2, 6] is allowed"),
    ("[target]\nbeta = 1.0\n[swimmer]\nhydrodynamics = \"wet\"\n", "swimmer.hydrodynamics = 'wet': one of"),
    ("[target]\nbeta = 1.0\n[solver]\nstarts = 0\n", "solver.starts = 0: an integer in [1, 1000] is allowed"),
    ("[target]\nbeta = 1.0\n[solver]\ntol = 0.5\n", "solver.tol = 0.5: a finite number"),
    ("[target]\nbeta = 1.0\n[verify]\nrotation_tol = 0\n", "verify.rotation_tol = 0: a finite number"),
    ("swimmer = 3\n[target]\nbeta = 1.0\n", "swimmer = 3: a TOML table ([section]) is required"),
    ("[target]\nbeta = 1.0\nswimmer = 3\n", "target.swimmer = 3: unknown key; allowed here: beta, x, y"),
    ("[gait]\nperiod = 1.0\n", "target = None: this section is required"),
    ("[target\nbeta = 1.0\n", "not valid TOML"),
    ("[target]\nbeta = 1.0\n[solver.ipopt]\nmu_strategy = true\n",
     "solver.ipopt.mu_strategy = True: a string, an integer or a finite number is allowed"),
    ("[target]\nbeta = 1.0\n[solver.ipopt]\nmax_iter = [1]\n", "solver.ipopt.max_iter = [1]: a string, an integer"),
    ("[target]\nbeta = 1.0\n[solver.ipopt]\nmu_strateg = \"monotone\"\n",
     "solver.ipopt.mu_strateg = 'monotone': IPOPT rejects it (No such IPOPT option: mu_strateg)"),
    ("[target]\nbeta = 1.0\n[solver.ipopt]\nmu_strategy = \"sometimes\"\n", "solver.ipopt.mu_strategy = 'sometimes': IPOPT rejects it"),
    ("[target]\nbeta = 1.0\n[solver.ipopt]\ntol = \"tight\"\n", "solver.ipopt.tol = 'tight': IPOPT rejects it"),
    ("[target]\nbeta = 1.0\n[solver]\nipopt = 3\n", "solver.ipopt = 3: a TOML table ([section]) is required"),
]


@pytest.mark.parametrize("text,message", BAD)
def test_bad_problem_files_one_line_exit_2(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(UserError) as err:
        load_problem(path)
    assert str(err.value).startswith(f"{path}: ")
    assert message in str(err.value)
    out_dir = tmp_path / "out"
    assert main(["solve", str(path), "--out", str(out_dir)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gaitopt: error: ") and message in lines[0]
    assert "Traceback" not in captured.err
    assert not out_dir.exists()


def test_missing_file_and_bad_options(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nope.toml")]) == 2
    assert "no such problem file" in capsys.readouterr().err
    good = tmp_path / "ok.toml"
    good.write_text('[target]\nbeta = "pi/4"\n')
    assert main(["solve", str(good), "--starts", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--starts" in err[0] and "a positive integer is allowed" in err[0]


def test_ipopt_passthrough_table(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text('[target]\nbeta = 1.0\n[solver.ipopt]\nmu_strategy = "monotone"\nmax_iter = 7\nbound_push = 0.02\n')
    p = load_problem(path)
    assert p.solver.ipopt == {"mu_strategy": "monotone", "max_iter": 7, "bound_push": 0.02}
    assert p.as_dict()["solver"]["ipopt"] == p.solver.ipopt
    assert "ipopt" not in Problem.from_dict({"target": {"beta": 1.0}}).as_dict()["solver"]  # gait.json unchanged

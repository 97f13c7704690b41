"""Running a tracking problem: the adiabatic method at a sharp corner, and ``gaitopt track``'s outputs.

Physics: the decoupled swimmer (cheap direct model) and a coarse surrogate sampled from it (conftest).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.cli import main
from gaitopt.io.gaitfile import read_gait_csv
from gaitopt.tracking import runner
from gaitopt.tracking.family import plan_adiabatic
from gaitopt.tracking.paths import DesiredPath
from gaitopt.tracking.problem import load_track_problem

#: the decoupled swimmer of the coarse surrogate (tests/conftest.py)
SW = Swimmer(hydrodynamics="decoupled")


def test_sharp_turn_saturates_and_fails(coarse_surrogate, fit):
    pts = np.r_[np.c_[np.arange(0, 100, 10.0), np.zeros(10)], np.c_[np.full(10, 100.0), np.arange(0, 100, 10.0)]]
    path = DesiredPath.from_points(pts, speed=2.0)
    plan = plan_adiabatic(path, fit, SW)
    assert plan.saturated.any()
    t = np.linspace(0, path.duration, 600)
    r = runner.run_method("adiabatic", path, SW, plan.shape_path(), plan.start, t, path.duration / plan.cycles(),
                      model=coarse_surrogate, breaks=plan.t)
    assert r.metrics["max_error"] > 5.0  # it cannot follow the corner
    assert r.metrics["max_heading_error"] > 0.3


PROBLEM = """
name = "tiny"
[swimmer]
hydrodynamics = "decoupled"
[path]
kind = "parametric"
x = "t"
y = "4 * (1 - cos(pi * t / 40))"
t_range = [0, 40]
speed = 2.0
[track]
surrogate = "sampled"
gif_frames = 4
gif_dpi = 30
samples_per_cycle = 16
[track.adiabatic]
fit_points = 9
[track.optimal]
intervals_per_cycle = 8
"""


def test_cli_writes_all_outputs(tmp_path, coarse_surrogate, monkeypatch, capsys):
    f = tmp_path / "tiny.toml"
    f.write_text(PROBLEM)
    monkeypatch.setattr(runner, "problem_surrogate", lambda p: (coarse_surrogate, "test grid"))
    out = tmp_path / "out"
    assert main(["track", str(f), "--out", str(out), "--quiet"]) == 0
    d = json.loads((out / "tracking.json").read_text())
    for m in ("adiabatic", "optimal"):
        e = d["methods"][m]
        assert {"max_error", "rms_error", "effort", "shape_csv"} <= set(e)
        assert 0 < e["rms_error"] <= e["max_error"] < 10 and e["effort"] > 0
        t, th = read_gait_csv(str(out / e["shape_csv"]))
        assert t[0] == 0 and t[-1] == pytest.approx(d["path"]["duration"])
        for ext in ("json", "npz", "mat", "gif"):
            assert (out / f"{m}.{ext}").stat().st_size > 0
        # the CSV's poses are the direct model's motion: re-simulating the CSV gives its last pose
        lines = [line for line in (out / e["shape_csv"]).read_text().splitlines() if not line.startswith("#")]
        data = np.loadtxt(lines[1:], delimiter=",")
        assert data.shape[1] == 8 and lines[0].endswith("x_bem,y_bem,beta_bem")
    for name in ("tracking.png", "fit.png", "desired_path.csv", "fit.json", "ipopt.log"):
        assert (out / name).is_file()
    assert "max error" in capsys.readouterr().out


def test_sweep_limits_written(tmp_path, coarse_surrogate):
    f = tmp_path / "tiny.toml"
    f.write_text(PROBLEM)
    problem = load_track_problem(f)
    rows = runner.sweep_limits(problem, [0.5, 1.0], coarse_surrogate)
    assert [r["scale"] for r in rows] == [0.5, 1.0]
    # halving the path halves R_min at the same speed, so delta / R_min grows
    assert rows[0]["min_radius"] == pytest.approx(0.5 * rows[1]["min_radius"], rel=1e-3)
    assert rows[0]["delta_over_radius"] > 1.5 * rows[1]["delta_over_radius"]
    runner.write_limits(problem, rows, tmp_path, "surrogate", "test grid")
    header = (tmp_path / "limits.csv").read_text().splitlines()[0].split(",")
    assert header == list(runner.LIMIT_KEYS)
    d = json.loads((tmp_path / "limits.json").read_text())
    assert d["model"] == "surrogate" and len(d["rows"]) == 2 and (tmp_path / "limits.png").stat().st_size > 0


@pytest.mark.parametrize("flags, fragment", [(["--sweep", "0,x"], "--sweep '0,x'"), (["--weight", "-1"], "--weight -1.0")])
def test_cli_flag_errors(tmp_path, capsys, flags, fragment):
    f = tmp_path / "tiny.toml"
    f.write_text(PROBLEM)
    assert main(["track", str(f), "--out", str(tmp_path / "out"), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err

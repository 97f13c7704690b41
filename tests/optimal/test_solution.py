"""``gaitopt solve`` end to end: outputs, round trip through ``gaitopt simulate``, verification."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.io import loadmat

import gaitopt.cli.solve
from gaitopt import Swimmer
from gaitopt.cli import main
from gaitopt.io.gaitfile import read_gait_npz
from gaitopt.io.sysplotter import read_sysplotter
from gaitopt.optimal.multistart import solve_problem
from gaitopt.optimal.problem import load_problem

SWIMMER = Swimmer(hydrodynamics="decoupled")
PROBLEM = """
name = "turn"
[swimmer]
hydrodynamics = "decoupled"
[gait]
intervals = 30
[target]
beta = "pi/4"
[solver]
starts = 2
[verify]
samples = 129
"""


@pytest.fixture(scope="module")
def solved(tmp_path_factory, coarse_surrogate):
    """Run ``gaitopt solve`` once on a small decoupled problem (coarse surrogate patched in)."""
    sur = coarse_surrogate
    root = tmp_path_factory.mktemp("solve")
    path = root / "turn.toml"
    path.write_text(PROBLEM)
    mp = pytest.MonkeyPatch()
    mp.setattr(gaitopt.cli.solve, "surrogate_for", lambda swimmer: sur)
    try:
        code = main(["solve", str(path), "--out", str(root / "out"), "--workers", "1", "--sysplotter"])
    finally:
        mp.undo()
    return code, root / "out", sur, path


def test_solve_writes_all_outputs(solved):
    code, out, _, _ = solved
    assert code == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["gait.csv", "gait.json", "gait.mat", "gait.npz", "gait.png", "gait_sysplotter.mat", "ipopt.log"]
    assert not any(p.name.startswith(".") for p in out.iterdir())  # no temporary files left
    info = json.loads((out / "gait.json").read_text())
    assert info["problem"]["name"] == "turn" and info["target"] == {"beta": pytest.approx(np.pi / 4)}
    assert info["solver"]["success"] and len(info["solver"]["starts"]) == 2
    assert info["verification"]["passed"] is True
    assert info["verification"]["min_clearance"] >= SWIMMER.clearance * 0.99
    assert abs(info["achieved"]["bem"][2] - np.pi / 4) < 1e-3
    assert info["objective"]["name"] == "path" and info["objective"]["value"] > 0
    log = (out / "ipopt.log").read_text()
    assert log.count("===== start") == 2 and "EXIT: Optimal Solution Found" in log
    assert (out / "gait.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_exports_agree_and_mat_has_alpha(solved):
    _, out, _, _ = solved
    lines = (out / "gait.csv").read_text().splitlines()
    meta = [line for line in lines if line.startswith("#")]  # the body, units and poses (read_csv_metadata)
    csv = np.loadtxt(out / "gait.csv", delimiter=",", skiprows=len(meta) + 1)
    assert lines[len(meta)] == ("t,theta1,theta2,dtheta1,dtheta2,x_bem,y_bem,beta_bem,"
                                "x_surrogate,y_surrogate,beta_surrogate")
    g = read_gait_npz(out / "gait.npz")
    assert np.array_equal(csv, g.table()) and g.model == "bem"
    assert g.link_poses.shape == (g.t.size, 3, 3) and np.allclose(g.link_poses[:, 1], g.poses)
    m = loadmat(out / "gait.mat")
    assert np.array_equal(m["alpha1"].ravel(), g.theta[:, 0]) and np.array_equal(m["t"].ravel(), g.t)
    info = json.loads((out / "gait.json").read_text())
    assert np.allclose(info["samples"]["theta"], g.theta)
    assert np.allclose(g.poses[-1], info["achieved"]["bem"])
    assert np.allclose(g.other_poses["surrogate"][-1], info["achieved"]["surrogate"])
    assert info["body"]["hydrodynamics"] == "decoupled" and info["units"]["angle"] == "rad"
    assert np.allclose(g.theta[0], g.theta[-1])  # closed loop, uniform grid
    assert np.allclose(np.diff(g.t), g.t[1] - g.t[0])
    sc = read_sysplotter(out / "gait_sysplotter.mat")  # --sysplotter: the shape change as sysplotter saves it
    assert sc.closed and np.array_equal(sc.theta, g.theta) and np.array_equal(sc.t, g.t)


def test_csv_round_trip_through_gaitopt_simulate(solved, capsys):
    _, out, _, _ = solved
    capsys.readouterr()
    assert main(["simulate", str(out / "gait.csv"), "--decoupled", "--json"]) == 0
    final = np.array(json.loads(capsys.readouterr().out)["final_pose"])
    bem = np.array(json.loads((out / "gait.json").read_text())["achieved"]["bem"])
    assert np.allclose(final, bem, rtol=1e-6, atol=1e-6)


def test_verification_fails_for_another_body(solved):
    _, _, sur, path = solved
    problem = load_problem(path)
    sol = solve_problem(problem, sur, starts=1, workers=1, progress=None)
    sol.verify()
    assert sol.passed
    sol.verify(Swimmer(hydrodynamics="decoupled", semi_major=23.0))  # a different body: different motion
    assert not sol.passed and not sol.errors["target_met"] and sol.errors["rotation_error"] > 1e-3
    assert "FAILED" in sol.summary()
    assert sol.info()["verification"]["passed"] is False


def test_python_api_mirrors_cli(solved, tmp_path):
    _, _, sur, path = solved
    sol = solve_problem(load_problem(path), sur, starts=1, workers=1, progress=None)
    assert sol.gait.t.size == 129 and sol.gait.t[-1] == pytest.approx(2 * np.pi)
    assert set(sol.costs) == {"path", "energy", "torque"}
    sol.verify()
    paths = sol.export(tmp_path / "api")
    assert {p.name for p in paths.values()} == {"gait.csv", "gait.json", "gait.npz", "gait.mat", "gait.png", "ipopt.log"}
    assert Path(paths["json"]).exists()

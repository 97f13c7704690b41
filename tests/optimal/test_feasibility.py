"""The exact clearance between the NLP's points: dips reproduced and refined away, unreachable targets
named (issue 14, items 6 and 7).

The problems are small variants of the shipped ones on the coarse decoupled surrogate, with a
clearance of 2.5 (instead of 1) so that it is active where the coarse distance splines are accurate.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import gaitopt.cli.solve
from gaitopt.cli import main
from gaitopt.optimal.feasibility import (
    clearance_point_times,
    exact_gap,
    limiting_bounds,
    required_gap,
    spline_offsets,
    unreachable_message,
)
from gaitopt.optimal.multistart import solve_once, solve_problem
from gaitopt.optimal.nlp import GaitOCP


def _variant(shipped, name="rotate_pi4", clearance=2.5, **gait):
    """A shipped problem, small: 8 intervals, clearance_safety 0, the swimmer's clearance ``clearance``."""
    p = shipped(name)
    settings = {"intervals": 8, "clearance_safety": 0.0, "theta_max": 2.0, **gait}
    return dataclasses.replace(p, swimmer=dataclasses.replace(p.swimmer, clearance=clearance),
                               gait=dataclasses.replace(p.gait, **settings))


def _fast_turn(shipped):
    """Few, long intervals and a large turn: the NLP's points hold the clearance, the polynomial between them does not."""
    p = _variant(shipped)
    return dataclasses.replace(p, target=dataclasses.replace(p.target, beta=1.5))


def test_clearance_points_add_constraints_between_the_points(coarse_surrogate, shipped):
    p = _fast_turn(shipped)
    plain, dense = GaitOCP(p, coarse_surrogate), GaitOCP(p, coarse_surrogate)
    dense.clearance_points = 3
    plain.build(), dense.build()
    npairs = len(p.swimmer.link_pairs())
    assert dense.lbg.size - plain.lbg.size == 3 * p.gait.intervals * npairs
    t = clearance_point_times(dense)
    assert t.size * npairs == dense.lbg.size - dense.n_core
    assert np.all((t >= 0.0) & (t <= p.gait.period))


def test_dip_between_points_is_refined_away_in_solve_problem(coarse_surrogate, shipped):
    p = _fast_turn(shipped)
    ocp = GaitOCP(p, coarse_surrogate)
    plain = solve_once(ocp)  # the original failure: IPOPT's success, links too close between the points
    nodes = plain.trajectory.Z[:, :, 0:2].reshape(-1, 2)
    assert plain.success and exact_gap(plain)[0] < required_gap(p) - 0.05
    assert p.swimmer.min_distances(nodes).min() >= required_gap(p) - 1e-3
    lines = []
    sol = solve_problem(p, coarse_surrogate, starts=1, workers=1, progress=lines.append)
    assert sol.success and sol.feasibility["held"] and sol.feasibility["rounds"] >= 1
    assert sol.feasibility["clearance_points"] >= 2
    assert exact_gap(sol)[0] >= required_gap(p)
    assert p.swimmer.min_distances(sol.gait.theta).min() >= required_gap(p)  # the verification's own grid
    assert any("clearance points per interval" in line for line in lines)
    assert abs(sol.achieved_nlp[2] - 1.5) < 1e-6  # still meets the target
    assert sol.info()["feasibility"]["held"] is True


def test_spline_offsets_measure_the_splines_overstatement(coarse_surrogate, shipped):
    p = _fast_turn(shipped)
    ocp = GaitOCP(p, coarse_surrogate)
    ocp.clearance_points = 2
    sol = solve_once(GaitOCP(p, coarse_surrogate))
    off = spline_offsets(ocp, sol)
    th = sol.trajectory.theta(clearance_point_times(ocp))
    exact = p.swimmer.link_distances(th).reshape(-1)
    assert off.shape == exact.shape and np.all(off >= 0.0)
    assert np.all(exact + off >= np.asarray(coarse_surrogate.distances(th)).reshape(-1) - 1e-12)


@pytest.mark.parametrize(
    "name, gait",
    [
        ("rotate_pi4", {"scheme": "radau"}),
        ("rotate_pi4", {}),  # clearance_safety = 0
        ("rotate_pi2_from_straight", {"start": None}),
        ("segment", {"end": None}),
    ],
    ids=["radau", "clearance_safety_0", "pi2_without_start", "segment_without_end"],
)
def test_issue_14_item_7_problems_keep_the_exact_gap(name, gait, coarse_surrogate, shipped):
    p = _variant(shipped, name, **gait)
    sol = solve_problem(p, coarse_surrogate, starts=1, workers=1, progress=None)
    assert sol.success and sol.feasibility["held"], sol.feasibility
    assert p.swimmer.min_distances(sol.gait.theta).min() >= required_gap(p)


def test_unreachable_message_names_the_largest_reachable_and_the_bounds(coarse_surrogate, shipped):
    p = _variant(shipped)
    sol = solve_problem(p, coarse_surrogate, starts=1, workers=1, progress=None)
    msg = unreachable_message(sol, 0.5, sol)
    assert msg.startswith("rotate_pi4: target not reachable within the bounds (beta = 0.785398)")
    assert "largest reachable found: beta = 0.392699" in msg and "\n" not in msg
    assert "swimmer.clearance = 2.5" in limiting_bounds(sol)
    assert "nothing reachable found" in unreachable_message(sol, 0.0, None)


FAR = """
name = "far"
[swimmer]
hydrodynamics = "decoupled"
[gait]
intervals = 8
[target]
beta = 20
[solver]
starts = 1
[verify]
samples = 129
"""


def test_unreachable_target_exits_3_with_one_line_and_writes_nothing(coarse_surrogate, tmp_path, monkeypatch, capsys):
    path = tmp_path / "far.toml"
    path.write_text(FAR)
    monkeypatch.setattr(gaitopt.cli.solve, "surrogate_for", lambda swimmer: coarse_surrogate)
    out = tmp_path / "out"
    code = main(["solve", str(path), "--out", str(out), "--workers", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert len(err) == 1 and err[0].startswith("gaitopt: far: target not reachable within the bounds (beta = 20)")
    assert "largest reachable found: beta = " in err[0] or "nothing reachable found" in err[0]
    assert err[0].endswith("nothing written")
    assert not out.exists()


DIP = """
name = "dip"
[swimmer]
hydrodynamics = "decoupled"
clearance = 2.5
[gait]
intervals = 8
theta_max = 2.0
clearance_safety = 0
[target]
beta = 1.5
[solver]
starts = 1
[verify]
samples = 129
"""


def test_dip_left_unrefined_is_written_marked_failed_naming_the_fix(coarse_surrogate, tmp_path, monkeypatch, capsys):
    import gaitopt.optimal.multistart as multistart

    path = tmp_path / "dip.toml"
    path.write_text(DIP)
    monkeypatch.setattr(gaitopt.cli.solve, "surrogate_for", lambda swimmer: coarse_surrogate)
    real = multistart.enforce_clearance
    monkeypatch.setattr(multistart, "enforce_clearance", lambda sol, to, say=None: real(sol, to, rounds=0))
    out = tmp_path / "out"
    code = main(["solve", str(path), "--out", str(out), "--workers", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1
    assert err[0].startswith("gaitopt: dip: verification failed: exact link gap ")
    assert "set gait.intervals = 16 or gait.clearance_safety = " in err[0]
    info = json.loads((out / "gait.json").read_text())
    assert info["verification"]["passed"] is False and info["verification"]["failed_reason"].startswith("exact link gap")
    assert info["feasibility"]["held"] is False and info["feasibility"]["reason"] == "dip"

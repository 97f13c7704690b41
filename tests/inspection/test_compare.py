"""``gaitopt compare``: optimal vs inspection gait on a small problem and a coarse surrogate."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gaitopt.cli import main
from gaitopt.errors import UserError
from gaitopt.inspection import compare
from gaitopt.optimal.problem import Problem


@pytest.fixture(scope="module")
def surrogate(body):
    return body[1]


def _problem(target, gait=None, objective="path"):
    return Problem.from_dict(
        {
            "name": "small",
            "objective": objective,
            "swimmer": {"hydrodynamics": "decoupled"},
            "gait": {"intervals": 12, **(gait or {})},
            "target": target,
            "solver": {"starts": 1},
            "verify": {"samples": 65},
        }
    )


def test_compare_writes_both_gaits(surrogate, tmp_path):
    out = tmp_path / "cmp"
    res = compare.compare_problem(_problem({"beta": "pi/4"}), out, surrogate=surrogate, starts=1, workers=1,
                                  progress=None)
    for name in ("comparison.json", "comparison.md", "comparison.png"):
        assert (out / name).is_file()
    data = json.loads((out / "comparison.json").read_text())
    assert data["target"] == {"beta": pytest.approx(math.pi / 4)}
    for key in ("optimal", "inspection"):
        G = data[key]
        assert set(G) >= {"achieved_bem", "cost", "period", "max_abs_theta", "min_clearance", "gait_csv"}
        assert set(G["cost"]) == {"path", "energy", "torque"} and all(v > 0 for v in G["cost"].values())
        assert G["period"] == pytest.approx(2 * math.pi)
        assert G["achieved_bem"][2] == pytest.approx(math.pi / 4, abs=5e-3)  # both turn the body by pi/4 (BEM)
        assert G["min_clearance"] >= 0.99 * G["clearance_required"]
        lines = [line for line in Path(G["gait_csv"]).read_text().splitlines() if not line.startswith("#")]  # metadata
        csv = np.loadtxt(lines[1:], delimiter=",")
        assert csv.shape == (65, 11) and lines[0].split(",")[5:8] == ["x_bem", "y_bem", "beta_bem"]
        # both gaits export the BEM poses first, then the surrogate's (close to the BEM's)
        assert np.allclose(csv[-1, 5:8], G["achieved_bem"], atol=1e-9)
        assert np.allclose(csv[-1, 8:], G["achieved_bem"], atol=2e-2)
    assert data["inspection"]["kind"] == "circle" and data["inspection"]["params"]["centre"] == [-1.5, 1.5]
    # the two gaits differ, and the optimum is no costlier under its own objective
    assert not np.allclose(data["optimal"]["achieved_bem"][:2], data["inspection"]["achieved_bem"][:2], atol=1e-3)
    assert data["inspection_meets_target"] and data["cost_check"] == "passed"
    assert data["optimal"]["cost"]["path"] <= data["inspection"]["cost"]["path"] * (1 + compare.COST_SLACK)
    assert res["optimal"]["inspection_seed"]["status"] == "Solve_Succeeded"
    md = (out / "comparison.md").read_text()
    assert "| cost: path" in md and "inspection" in md and "optimal" in md


def test_inspection_matches_target_kinds(surrogate):
    g = compare.inspection_for(_problem({"beta": "pi/2"}, {"start": [0, 0]}), surrogate)
    assert g.kind == "from_straight" and np.abs(g.theta(0.0)).max() < 1e-14
    g = compare.inspection_for(_problem({"x": 0, "y": 0.3, "beta": 0}), surrogate)
    assert g.kind == "sideways" and g.period == pytest.approx(2 * math.pi)
    with pytest.raises(UserError, match="compare supports"):
        compare.inspection_for(_problem({"x": 5.0}), surrogate)
    with pytest.raises(UserError, match="closed"):
        compare.inspection_for(_problem({"beta": 0.5}, {"closed": False, "start": [0, 0], "end": [0, 0]}), surrogate)


def test_compare_cli_bad_problem_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[target]\nbeta = "pi/4"\n[gait]\nperiod = -1\n')
    rc = main(["compare", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "gait.period" in err
    assert not (tmp_path / "o").exists()

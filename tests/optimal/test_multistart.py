"""Multistart: reproducible parallel starts, distinct minima, and an infeasible target fails cleanly."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gaitopt.cli.solve
from gaitopt.cli import main
from gaitopt.optimal.multistart import solve_problem


def test_rotate_pi4_multistart_meets_target_with_bem(coarse_surrogate, shipped, swimmer):
    p = shipped("rotate_pi4")
    lines = []
    sol = solve_problem(p, coarse_surrogate, starts=2, workers=2, progress=lines.append)
    assert sol.success, sol.status
    assert len(sol.starts) == 2 and len(lines) == 3  # one line per start + summary
    assert all("it, J =" in line for line in lines[:2])
    assert 1 <= len(sol.local_minima) <= 2 and sol.local_minima[0]["objective"] == pytest.approx(sol.objective)
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    assert sol.achieved_surrogate[2] == pytest.approx(math.pi / 4, abs=1e-4)
    sol.verify()
    assert sol.errors["rotation_error"] < 1e-3 and sol.passed
    # the collocation constraints hold on the surrogate at every point of the NLP
    tr = sol.trajectory
    th = tr.Z[:, :, 0:2].reshape(-1, 2)
    assert np.min(coarse_surrogate.distances(th)) >= swimmer.clearance - 1e-6
    assert np.max(np.abs(th)) <= p.gait.theta_max + 1e-9
    # closed loop and the path objective agrees with the fine-grid evaluation of the same gait
    assert np.allclose(tr.theta(np.array([0.0])), tr.theta(np.array([tr.T])), atol=1e-8)
    assert sol.costs["path"] == pytest.approx(sol.objective, rel=2e-3)


def test_infeasible_target_fails_cleanly(coarse_surrogate, tmp_path, monkeypatch, capsys):
    path = tmp_path / "far.toml"
    path.write_text(
        '[swimmer]\nhydrodynamics = "decoupled"\n[gait]\nintervals = 20\ntheta_max = 0.1\n[target]\nbeta = 1.0\n'
        "[solver]\nstarts = 1\nmax_iter = 150\n"
    )
    monkeypatch.setattr(gaitopt.cli.solve, "surrogate_for", lambda swimmer: coarse_surrogate)
    out = tmp_path / "out"
    code = main(["solve", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and err[0].startswith("gaitopt: far: no start converged: ")
    status = err[0].split(": ")[3]
    assert status in ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded", "Restoration_Failed")
    assert not out.exists()


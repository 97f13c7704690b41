"""Initial guesses: the seeded multistart loops are reproducible and valid, a given guess is used."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gaitopt.optimal.guesses import initial_loops
from gaitopt.optimal.multistart import solve_problem


def test_initial_loops_reproducible_and_valid(coarse_surrogate, shipped, swimmer):
    p = shipped("rotate_pi4")
    t = np.linspace(0, p.gait.period, 50)
    a = [g.theta(t) for g in initial_loops(p, coarse_surrogate, 4)]
    b = [g.theta(t) for g in initial_loops(p, coarse_surrogate, 4)]
    c = [g.theta(t) for g in initial_loops(p, coarse_surrogate, 4, seed=7)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.allclose(a[1], c[1])
    for th in a:
        assert np.max(np.abs(th)) <= p.gait.theta_max
        assert np.min(coarse_surrogate.distances(th)) >= swimmer.clearance
    start = dataclasses.replace(p, gait=dataclasses.replace(p.gait, start=(0.0, 0.0)))
    for g in initial_loops(start, coarse_surrogate, 3):
        assert np.allclose(g.theta(np.array([0.0, start.gait.period])), 0.0, atol=1e-12)


def test_user_initial_guess_is_used(coarse_surrogate, shipped):
    p = shipped("rotate_pi4")
    t = np.linspace(0, 2 * np.pi, 101)
    guess = (t, np.c_[-1.5 + 0.46 * np.cos(t), 1.5 - 0.46 * np.sin(t)])  # the paper's loop (4.6)
    u = np.linspace(0, 1, 40, endpoint=False)  # unclosed samples on another time scale
    guess2 = (u, np.c_[-1.5 + 0.46 * np.cos(2 * np.pi * u), 1.5 - 0.46 * np.sin(2 * np.pi * u)])
    sol = solve_problem(p, coarse_surrogate, starts=0, workers=1, initial_guesses=[guess, guess2], progress=None)
    assert sol.success and len(sol.starts) == 2 and all(s["status"] == "Solve_Succeeded" for s in sol.starts)
    assert sol.starts[0]["objective"] == pytest.approx(sol.starts[1]["objective"], rel=1e-6)
    assert sol.achieved_nlp[2] == pytest.approx(math.pi / 4, abs=1e-8)
    # the loop stays near where it was seeded: theta1 < 0 < theta2
    centre = sol.local_minima[0]["centre"]
    assert centre[0] < 0 < centre[1]


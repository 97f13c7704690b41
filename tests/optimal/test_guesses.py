"""Initial guesses: the seeded multistart loops are reproducible and valid, a given guess is used."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gaitopt.optimal.guesses import curvature_loops, initial_loops, reconstruct
from gaitopt.optimal.multistart import solve_problem


def test_initial_loops_reproducible_and_valid(coarse_surrogate, shipped, swimmer):
    p = shipped("rotate_pi4")
    t = np.linspace(0, p.gait.period, 50)
    n = len(curvature_loops(p, coarse_surrogate, 100))  # then the random loops
    a = [g.theta(t) for g in initial_loops(p, coarse_surrogate, n + 2)]
    b = [g.theta(t) for g in initial_loops(p, coarse_surrogate, n + 2)]
    c = [g.theta(t) for g in initial_loops(p, coarse_surrogate, n + 2, seed=7)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert all(np.array_equal(x, y) for x, y in zip(a[:n], c[:n]))  # the curvature loops do not depend on the seed
    assert not np.allclose(a[n], c[n])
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



def test_curvature_loops_around_the_extrema_and_their_mirror_images(coarse_surrogate, shipped, swimmer):
    p = shipped("rotate_pi4")
    t = np.linspace(0, p.gait.period, 129)
    loops = curvature_loops(p, coarse_surrogate, 100)
    assert len(loops) >= 4
    mirrors = [g for g in loops if g.mirror_of is not None]
    assert mirrors and len(mirrors) == len(loops) // 2  # the paper's body: theta -> -theta is a symmetry
    for g in loops:
        th = g.theta(t)
        assert np.max(np.abs(th)) <= p.gait.theta_max
        assert np.min(coarse_surrogate.distances(th)) >= swimmer.clearance
        if g.mirror_of is not None:  # the same seed around the mirrored extremum
            assert np.allclose(th.mean(axis=0), -loops[g.mirror_of].theta(t).mean(axis=0), atol=0.05)
            assert "mirror of" in g.label
    # each loop's enclosed curvature turns the body by about the target (Stokes, eqs. 4.1-4.3)
    for g in loops[:2]:
        beta = reconstruct(coarse_surrogate, t, g.theta(t), g.dtheta(t))[-1, 2]
        assert 0.3 * p.target.beta < abs(beta) < 3.0 * p.target.beta


def test_no_mirror_seeds_for_an_asymmetric_body(coarse_surrogate, shipped):
    class Lopsided:  # the coarse surrogate with a curvature that breaks both symmetries
        def __getattr__(self, name):
            return getattr(coarse_surrogate, name)

        def curvature(self, th):
            th = np.asarray(th)
            return coarse_surrogate.curvature(th) * (1.0 + 0.3 * np.tanh(th[..., :1] + 2.0 * th[..., 1:]))

    loops = curvature_loops(shipped("rotate_pi4"), Lopsided(), 100)
    assert loops and all(g.mirror_of is None for g in loops)


@pytest.mark.parametrize("target, skipped", [
    ({"x": 1.5, "y": 2.0, "beta": 0.0}, {"swap"}),   # reflection maps it to (1.5, -2, 0) or (-1.5, 2, 0)
    ({"x": 0.0, "y": 2.0, "beta": 0.0}, {"negate", "swap"}),   # the shipped sideways target: both hold
    ({"y": 2.0, "beta": 0.3}, set()),   # neither image nor its inverse reaches it
])
def test_mirror_seeds_skipped_only_for_targets_the_symmetry_leaves_invariant(coarse_surrogate, shipped, target, skipped):
    from dataclasses import replace

    from gaitopt.optimal.guesses import target_invariant
    from gaitopt.optimal.problem import Target

    p = replace(shipped("sideways"), target=Target(**target))
    assert {k for k in ("negate", "swap") if target_invariant(p.target, k)} == skipped
    loops = curvature_loops(p, coarse_surrogate, 100)
    assert {g.symmetry for g in loops if g.mirror_of is not None} <= skipped

"""The chains study: bodies of one length, a small direct-BEM solve verified on the BEM, the slice maps, the command's errors."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from gaitopt.cli.chains import parse_links
from gaitopt.errors import UserError
from gaitopt.physics.chain import Chain
from gaitopt.theory.chains import PAPER_LENGTH, equal_length_body, slice_curvature, solve_chains


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_bodies_have_the_paper_body_s_length(n):
    body = equal_length_body(n)
    assert body.n_links == (3 if n == 2 else n)  # the paper's 2-link body keeps its virtual middle link
    assert body.total_length == pytest.approx(PAPER_LENGTH, rel=1e-12)
    assert len(set(body.a)) == 1


def test_paper_bodies_of_the_study_are_the_presets():
    assert equal_length_body(3) == Chain.paper(3)
    assert equal_length_body(2) == Chain.paper(2)


def test_a_four_link_optimum_turns_by_pi_4_on_the_direct_bem():
    (res,) = solve_chains(links=(4,), intervals=10, starts=1, progress=None, hydrodynamics="decoupled")
    row = res.row()
    assert row["passed"], res.solution.failed_reason()
    assert row["beta_bem"] == pytest.approx(math.pi / 4, abs=res.solution.problem.verify.rotation_tol)
    assert row["min_gap"] >= 0.99 * row["clearance"] and row["joints"] == 3


def test_slice_curvature_transforms_under_the_mirror_of_the_body():
    """Reflecting the body about its axis maps theta to -theta and (u, v, omega) to (u, -v, -omega);
    the curvature is a 2-form (its dtheta_1 ^ dtheta_2 part is unchanged), so on a slice through the
    straight shape gamma_u is even and gamma_v, gamma_omega are odd (computed, not assumed)."""
    body = Chain.equal(4, hydrodynamics="decoupled")
    t, _, g, ok = slice_curvature(body, (0, 1), theta_max=1.0, n=7)
    assert ok.all() and np.abs(g[..., 2]).max() > 0.1
    flipped = g[::-1, ::-1]  # gamma at -theta
    np.testing.assert_allclose(flipped[..., 0], g[..., 0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(flipped[..., 1], -g[..., 1], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(flipped[..., 2], -g[..., 2], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("text", ["1,2", "7", "2,2", "x", ""])
def test_bad_link_lists_are_one_line_errors(text):
    with pytest.raises(UserError, match="--links"):
        parse_links(text)


def test_the_command_refuses_bad_links_with_exit_2():
    res = subprocess.run([sys.executable, "-m", "gaitopt", "chains", "--links", "9"], capture_output=True, text=True)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "--links" in res.stderr

"""Added mass: analytic single bodies, the spectral BEM against the independent Nyström method,
convergence, symmetry, definiteness, rigid-motion invariance and the auto_terms tolerance."""

import numpy as np
import pytest

from gaitopt import Ellipse, Swimmer, added_mass, isolated_added_mass
from gaitopt.physics.bem import OverlapError, auto_terms
from gaitopt.physics.nystrom import added_mass_nystrom, kress_log_weights

SW3, SW2 = Swimmer(links=3), Swimmer(links=2)
#: the largest C-shape |theta| (links 1, 2) and fold angle (links 1 or 2 onto 3) allowed by the
#: default clearance 0.5 b = 1, rounded inwards (test_near_limit_shapes_are_near_the_limit)
C_LIMIT, FOLD_LIMIT = 2.10418, 2.39147
PAPER_SHAPES = {
    "straight": (0.0, 0.0),
    "loop-centre": (-1.5, 1.5),
    "C-near-contact": (C_LIMIT, -C_LIMIT),
    "fold-near-contact": (FOLD_LIMIT, 0.0),
}


def rel(M, R):
    """Error of M scaled by the diagonal of R: max |M_ij - R_ij| / sqrt(R_ii R_jj) (unit-free)."""
    d = np.sqrt(np.outer(np.diag(R), np.diag(R)))
    return float(np.max(np.abs(M - R) / d))


def relmax(M, R):
    return float(np.max(np.abs(M - R)) / np.max(np.abs(R)))


def lamb(a, b, rho=1.0):
    """Lamb, Hydrodynamics sec. 72: isolated ellipse, own frame, about the centroid."""
    return rho * np.pi * np.diag([b * b, a * a, (a * a - b * b) ** 2 / 8.0])


def test_near_limit_shapes_are_near_the_limit():
    for th, pair in (((C_LIMIT, -C_LIMIT), (1, 2)), ((FOLD_LIMIT, 0.0), (1, 3))):
        d = SW3.distances(th)[pair]
        assert SW3.clearance <= d < SW3.clearance + 1e-3
    assert SW2.clearance <= SW2.distances((C_LIMIT, -C_LIMIT))[(1, 2)] < SW2.clearance + 1e-3


# -- single bodies ----------------------------------------------------------------------------

SINGLE = [
    Ellipse(1.0, 1.0),  # circle
    Ellipse(2.0, 1.0),
    Ellipse(20.0, 2.0),  # a paper link
    Ellipse(1.0, 3.0),  # a < b
    Ellipse(20.0, 2.0, center=(7.0, -3.0), angle=0.9),  # translated and rotated
    Ellipse(0.5, 4.0, center=(-2.0, 1.0), angle=-2.3),
]


@pytest.mark.parametrize("e", SINGLE, ids=lambda e: f"a{e.a}-b{e.b}-phi{e.angle}")
def test_single_ellipse_matches_lamb(e):
    ref = lamb(e.a, e.b, rho=1.3)
    np.testing.assert_allclose(isolated_added_mass(e, rho=1.3), ref, rtol=1e-15)
    M = added_mass([e], rho=1.3, symmetrize=False)
    np.testing.assert_allclose(M, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # the Nyström check needs (a + b)/(a - b) resolution: 256 nodes is plenty for a/b <= 10
    N = added_mass_nystrom([e], rho=1.3, n=256)
    np.testing.assert_allclose(N, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_single_ellipse_nystrom_converges_like_the_self_term_estimate():
    # self error ~ ((a - b)/(a + b))^n: for a/b = 10 it must drop by (9/11)^32 ~ 1.6e-3 per 32 nodes
    e = Ellipse(20.0, 2.0)
    ref = lamb(20.0, 2.0)
    errs = [relmax(added_mass_nystrom([e], n=n), ref) for n in (32, 64, 96, 128)]
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:]))
    q = (9.0 / 11.0) ** 32
    for e1, e2 in zip(errs, errs[1:]):
        assert e2 / e1 < 30 * q  # geometric at (about) the predicted rate
    assert errs[-1] < 1e-9


def test_kress_weights_integrate_the_log_kernel_exactly():
    # int_0^2pi log(4 sin^2((t - s)/2)) cos(m s) ds = -2 pi cos(m t) / m   (m >= 1)
    n = 16
    R = kress_log_weights(n)
    t = 2 * np.pi * np.arange(n) / n
    for m in range(1, n // 2):
        np.testing.assert_allclose(R @ np.cos(m * t), -2 * np.pi * np.cos(m * t) / m, atol=1e-13)
    np.testing.assert_allclose(R @ np.ones(n), 0.0, atol=1e-13)


# -- BEM vs Nyström ---------------------------------------------------------------------------


def test_two_circles_bem_vs_nystrom():
    c = [Ellipse(1.0, 1.0), Ellipse(1.0, 1.0, (2.1, 0.3))]  # gap 0.12 radius
    M = added_mass(c, symmetrize=False, tol=1e-12)
    N = added_mass_nystrom(c, n=256)
    assert relmax(M, N) < 1e-12
    # interaction is real (not the isolated result) and rotation of a circle moves no fluid
    iso = np.kron(np.eye(2), lamb(1.0, 1.0))
    assert relmax(M, iso) > 0.1
    np.testing.assert_allclose(M[[2, 5], :], 0.0, atol=1e-12)


def test_unequal_bodies_bem_vs_nystrom():
    bodies = [Ellipse(3.0, 1.0, (0, 0), 0.2), Ellipse(1.0, 2.0, (2.0, 3.2), -0.4), Ellipse(1.5, 1.5, (-4.2, 1.0))]
    M = added_mass(bodies, symmetrize=False, tol=1e-12)
    N = added_mass_nystrom(bodies, n=256)
    assert relmax(M, N) < 1e-11  # (the circle's rotation rows vanish: no diagonal scaling)


@pytest.mark.parametrize("name", PAPER_SHAPES)
def test_three_links_bem_vs_nystrom(name):
    el = SW3.ellipses(PAPER_SHAPES[name])
    M = added_mass(el, symmetrize=False)  # default tol 1e-10
    N = added_mass_nystrom(el, n=256)
    assert rel(M, N) < 1e-10
    iso = np.zeros_like(N)
    for k in range(3):
        iso[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = lamb(20.0, 2.0)
    assert rel(N, iso) > 1e-3  # the coupling being checked is there


def test_convergence_with_resolution_of_both_methods():
    el = SW3.ellipses(PAPER_SHAPES["fold-near-contact"])
    ref_n = added_mass_nystrom(el, n=384)
    ref_b = added_mass(el, terms=150, symmetrize=False)
    assert rel(ref_b, ref_n) < 1e-13  # the two converged references agree
    eb = [rel(added_mass(el, terms=n, symmetrize=False), ref_n) for n in (8, 16, 24, 32, 40, 50)]
    en = [rel(added_mass_nystrom(el, n=n), ref_b) for n in (64, 96, 128, 160, 192)]
    for errs in (eb, en):
        assert all(e2 < 0.5 * e1 for e1, e2 in zip(errs, errs[1:])), errs  # geometric decrease
    assert eb[-1] < 1e-11 and en[-1] < 1e-11


# -- structure of the matrix ------------------------------------------------------------------

CONFIGS = {
    "3 links C": SW3.ellipses((C_LIMIT, -C_LIMIT)),
    "3 links fold": SW3.ellipses((FOLD_LIMIT, 0.5)),
    "2 links": SW2.ellipses((-1.5, 1.5)),
    "mixed": [Ellipse(3.0, 1.0, (0, 0), 0.2), Ellipse(1.0, 2.0, (2.0, 3.2), -0.4), Ellipse(1.5, 1.4, (-4.2, 1.0), 1.0)],
}


@pytest.mark.parametrize("name", CONFIGS)
def test_symmetric_positive_definite(name):
    el = CONFIGS[name]
    M = added_mass(el, symmetrize=False)
    assert np.max(np.abs(M - M.T)) < 1e-10 * np.max(np.abs(M))
    Ms = added_mass(el)
    np.testing.assert_allclose(Ms, Ms.T, rtol=0, atol=0)
    w = np.linalg.eigvalsh(0.5 * (M + M.T))
    assert w.min() > 1e-6 * w.max()
    N = added_mass_nystrom(el, n=192)
    assert np.max(np.abs(N - N.T)) < 1e-9 * np.max(np.abs(N))


def test_circles_are_semidefinite_with_rotation_null_space():
    c = [Ellipse(1.0, 1.0), Ellipse(2.0, 2.0, (4.0, 1.0)), Ellipse(1.0, 0.6, (0.0, 3.0))]
    M = added_mass(c)
    w, V = np.linalg.eigh(M)
    null = np.abs(w) < 1e-12 * w.max()
    assert null.sum() == 2 and w.min() > -1e-12 * w.max()
    # the null space is spanned by the two circles' rotations (modes 2 and 5)
    P = V[:, null]
    np.testing.assert_allclose(np.linalg.norm(P[[2, 5], :], axis=0), 1.0, atol=1e-10)


def moved(el, g):
    x, y, b = g
    r = np.exp(1j * b)
    return [Ellipse(e.a, e.b, ((r * e.zc).real + x, (r * e.zc).imag + y), e.angle + b) for e in el]


@pytest.mark.parametrize("name", ["3 links C", "mixed"])
def test_invariant_under_rigid_motion(name):
    el = CONFIGS[name]
    M = added_mass(el, symmetrize=False)
    N = added_mass_nystrom(el, n=192)
    for g in [(100.0, -30.0, 0.0), (0.0, 0.0, 2.0), (-5.0, 12.0, -0.7)]:
        assert relmax(added_mass(moved(el, g), symmetrize=False), M) < 1e-11
        assert relmax(added_mass_nystrom(moved(el, g), n=192), N) < 1e-11
    # and a body relabelling permutes the blocks
    perm = [2, 0, 1]
    idx = np.concatenate([np.arange(3 * k, 3 * k + 3) for k in perm])
    assert relmax(added_mass([el[k] for k in perm], symmetrize=False), M[np.ix_(idx, idx)]) < 1e-11


def test_rho_scales_linearly():
    el = CONFIGS["2 links"]
    np.testing.assert_allclose(added_mass(el, rho=2.5), 2.5 * added_mass(el), rtol=1e-14, atol=1e-12)


def test_overlap_is_an_error():
    with pytest.raises(OverlapError):
        added_mass([Ellipse(2.0, 1.0), Ellipse(2.0, 1.0, (1.0, 0.5))])


# -- auto_terms meets its tolerance (calibrates bem.RATE) --------------------------------------

TOL_SHAPES = [
    (SW3, (0.0, 0.0)),
    (SW3, (-1.5, 1.5)),
    (SW3, (0.5, -0.5)),
    (SW3, (C_LIMIT, -C_LIMIT)),
    (SW3, (FOLD_LIMIT, 0.0)),
    (SW3, (0.99, FOLD_LIMIT)),
    (SW3, (FOLD_LIMIT, FOLD_LIMIT)),
    (SW2, (C_LIMIT, -C_LIMIT)),
    (SW2, (1.0, 1.2)),
    (SW2, (FOLD_LIMIT, 0.0)),
    (SW2, (-1.2, -0.3)),
    (SW2, (0.04, 1.931)),  # well separated: few terms, where RATE = 2.5 was worst
    (SW2, (1.174, -1.423)),
]


@pytest.fixture(scope="module")
def references():
    return [added_mass_nystrom(sw.ellipses(th), n=384) for sw, th in TOL_SHAPES]


@pytest.mark.parametrize("tol", [1e-6, 1e-8, 1e-10, 1e-12])
def test_auto_terms_meets_tolerance(tol, references):
    worst = []
    for (sw, th), R in zip(TOL_SHAPES, references):
        el = sw.ellipses(th)
        M = added_mass(el, symmetrize=False, terms=auto_terms(el, tol))
        worst.append((rel(M, R), sw.links, th))
    err, links, th = max(worst)
    assert err <= tol, f"tol {tol:g}: error {err:.3g} at {links} links, theta={th}"


def test_added_masses_batch_equals_added_mass_of_each_configuration():
    from gaitopt.physics.bem import added_masses

    theta = np.array([[0.0, 0.0], [1.5, -1.5], [-1.0, 2.0]])
    poses = np.stack([[(e.center[0], e.center[1], e.angle) for e in SW3.ellipses(th)] for th in theta])
    M = added_masses(SW3.a, SW3.b, poses[..., 0] + 1j * poses[..., 1], poses[..., 2], tol=1e-8)
    for th, Mk in zip(theta, M):
        want = added_mass(SW3.ellipses(th), tol=1e-8)
        np.testing.assert_allclose(Mk, want, rtol=0.0, atol=1e-14 * np.abs(want).max())
    assert auto_terms(SW3.ellipses(theta[1]), 1e-8) != auto_terms(SW3.ellipses(theta[0]), 1e-8)  # terms per shape
    centers = np.array([[0.0, 10.0], [0.0, 1.0]])  # second configuration: two unit circles overlap
    with pytest.raises(OverlapError, match="bodies 0 and 1") as err:
        added_masses(1.0, 1.0, centers, np.zeros((2, 2)))
    assert err.value.index == 1


@pytest.mark.parametrize("phi", np.linspace(-np.pi, np.pi, 13))
def test_added_mass_is_invariant_under_a_rotation_of_the_whole_configuration(phi):
    """Two links end to end (gap 4), the pair turned by ``phi``: the blocks are in each link's own
    frame, so the added mass must not change.  Turned by more than ~2.1 rad the exterior map took
    the wrong square-root branch where ``Im z = -0.0`` (points straight behind a link turned by
    pi) and the BEM refused the configuration as overlapping."""
    u = np.array([np.cos(phi), np.sin(phi)])
    pair = [Ellipse(14.5, 1.45, (0.0, 0.0), phi), Ellipse(14.5, 1.45, tuple(-33.0 * u), phi)]
    ref = added_mass([Ellipse(14.5, 1.45, (0.0, 0.0), 0.0), Ellipse(14.5, 1.45, (-33.0, 0.0), 0.0)])
    np.testing.assert_allclose(added_mass(pair), ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())

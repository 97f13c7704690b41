"""Body frames (gaitopt.physics.frames): the frame change, invariants, and the minimum-perturbation frame."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gaitopt.physics import se2
from gaitopt.physics.chain import Chain, Link
from gaitopt.physics.frames import parse_frame
from gaitopt.physics.linkage import SwimmerParameterError, ad_inverse

BODY = dict(hydrodynamics="decoupled", frame_box=2.0, frame_grid=17)


@pytest.fixture(scope="module")
def mp() -> Chain:
    return Chain.paper(3, frame="min-perturbation", **BODY)


def _world(sR, g):
    """The frame's world pose from the reference link's world pose and the frame's pose in it."""
    return se2.compose(sR, g)


@pytest.mark.parametrize("frame", ["centroid", "min-perturbation", "link:1"])
def test_frame_change_matches_finite_differences_of_the_frames_motion(frame, mp):
    """-A_F theta' is the frame's body velocity, from finite differences of g_R(t) g_F(theta(t))."""
    ch = mp if frame == "min-perturbation" else Chain(links=(Link(20, 2, 3), Link(15, 2.5, 2), Link(12, 1.5, 0)),
                                                     frame=frame, **BODY)
    ref = Chain(**(ch.as_init() | {"frame": f"link:{ch.ref + 1}"}))
    th, dth = np.array([0.5, -0.8]), np.array([0.7, -1.3])

    def pose_in_ref(t):  # the frame's pose in the reference link from the link poses alone
        P = ref.link_poses(t)
        return se2.compose(P[ch.ref], se2.inverse(ch.link_poses(t)[ch.ref]))

    xiR = -ref.connection(th) @ dth
    h = 1e-5
    gp = _world(se2.exp(h * xiR), pose_in_ref(th + h * dth))
    gm = _world(se2.exp(-h * xiR), pose_in_ref(th - h * dth))
    xiF = (se2.log(se2.compose(se2.inverse(gm), gp))) / (2 * h)
    np.testing.assert_allclose(-ch.connection(th) @ dth, xiF, atol=1e-7 * np.abs(xiF).max())


@pytest.mark.parametrize("frame", ["centroid", "min-perturbation"])
def test_curvature_is_covariant_and_derivatives_exact(frame, mp):
    ch = mp if frame == "min-perturbation" else Chain.paper(3, frame=frame, **BODY)
    ref = Chain.paper(3, **BODY)
    th = np.array([0.6, -1.1])
    g = se2.compose(ref.link_poses(th)[1], se2.inverse(ch.link_poses(th)[1]))  # frame pose in link 2
    np.testing.assert_allclose(ch.curvature(th), ad_inverse(g) @ ref.curvature(th), atol=1e-10)
    A, dA = ch.connection_and_derivatives(th)
    h = 1e-6
    for k in range(2):
        e = np.eye(2)[k] * h
        np.testing.assert_allclose(dA[k], (ch.connection(th + e) - ch.connection(th - e)) / (2 * h),
                                   atol=1e-6 * np.abs(A).max())


def test_net_rotation_of_a_closed_gait_is_the_same_in_every_frame(mp):
    def path(t):
        return np.array([-0.9 + 0.6 * np.cos(t), 0.8 + 0.6 * np.sin(t)]), 0.6 * np.array([-np.sin(t), np.cos(t)])

    out = []
    for ch in [Chain.paper(3, frame=f, **BODY) for f in ("link:1", "link:2", "link:3", "centroid")] + [mp]:
        def rhs(t, s, ch=ch):
            th, dth = path(t)
            return se2.pose_rate(s, -ch.connection(th, check=False) @ dth)

        out.append(solve_ivp(rhs, (0, 2 * np.pi), np.zeros(3), rtol=1e-11, atol=1e-12, method="DOP853").y[:, -1])
    out = np.array(out)
    assert abs(out[0, 2]) > 5e-3
    np.testing.assert_allclose(out[:, 2], out[0, 2], atol=1e-8)
    assert np.ptp(out[:, 0]) > 1e-3  # the displacements do depend on the frame


def test_min_perturbation_reduces_the_translational_connection(mp):
    ref = Chain.paper(3, **BODY)
    t = np.linspace(-2.0, 2.0, 9)
    G = np.stack(np.meshgrid(t, t, indexing="ij"), axis=-1).reshape(-1, 2)
    G = G[ref.min_distances(G) > ref.clearance]
    rms = [np.sqrt(np.mean(np.sum(c.connection(G)[:, :2] ** 2, axis=(1, 2)))) for c in (ref, mp)]
    assert rms[1] < 0.5 * rms[0]
    w = [np.sqrt(np.mean(c.connection(G)[:, 2] ** 2)) for c in (ref, mp)]
    assert w[1] < w[0]
    with pytest.raises(ValueError, match="outside the min-perturbation frame's box"):
        mp.connection([2.1, 0.0])  # the spline's values stop at its box, its derivatives do not


def test_frame_names_are_checked():
    assert parse_frame("link:3", 3, 2) == "link:3"
    for bad, n in (("link:0", 3), ("link:x", 3), ("middle", 3), (3, 3), ("min-perturbation", 4)):
        with pytest.raises(SwimmerParameterError, match="frame"):
            parse_frame(bad, n, n - 1)
    assert Chain.equal(4, hydrodynamics="decoupled").frame == "centroid"
    assert Chain.equal(5, hydrodynamics="decoupled").frame == "link:3"

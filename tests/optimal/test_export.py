"""What an exported gait carries: every link's world pose (against the drawn ellipses, an independent
route), the body's metadata and its round trip, BEM and surrogate poses side by side."""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt.optimal.export import (
    PAPER_ANGLES,
    body_from_metadata,
    body_link_poses,
    body_metadata,
    exported_gait,
    world_link_poses,
)
from gaitopt.optimal.problem import Problem
from gaitopt.physics.chain import ANGLE_CONVENTION, Chain
from gaitopt.physics.swimmer import Swimmer

RNG = np.random.default_rng(3)


@pytest.mark.parametrize("links", [3, 2])
def test_world_link_poses_are_the_drawn_ellipses(links):
    sw = Swimmer(links=links, hydrodynamics="decoupled")
    theta = np.c_[RNG.uniform(-1.2, 1.2, 6), RNG.uniform(-1.2, 1.2, 6)]
    poses = np.c_[RNG.normal(size=6) * 10, RNG.normal(size=6) * 10, RNG.uniform(-3, 3, 6)]
    got = world_link_poses(sw, theta, poses)
    assert got.shape == (6, 3, 3)
    physical = [0, 2] if links == 2 else [0, 2, 1]  # Swimmer.ellipses: head, tail[, middle]
    for k in range(6):
        for row, e in zip(physical, sw.ellipses(theta[k], frame=poses[k])):
            np.testing.assert_allclose(got[k, row, :2], e.center, atol=1e-12)
            assert np.isclose(np.angle(np.exp(1j * (got[k, row, 2] - e.angle))), 0.0, atol=1e-12)
    # the middle link carries the frame: its pose is the body frame's (virtual for 2 links)
    np.testing.assert_allclose(got[:, 1], poses, atol=1e-12)


def test_head_is_ahead_and_links_are_numbered_head_to_tail():
    sw = Swimmer(hydrodynamics="decoupled")
    rel = body_link_poses(sw, [0.3, -0.4])
    assert rel[0, 0] > 0 > rel[2, 0]
    # the paper's angles are clockwise: the head link's angle is -theta1, the tail's -theta2
    np.testing.assert_allclose(rel[:, 2], [-0.3, 0.0, 0.4])


@pytest.mark.parametrize("sw", [Swimmer(), Swimmer(links=2, hydrodynamics="decoupled", semi_major=15.0, hinge_gap=3.0),
                                Swimmer(aspect_ratio=7.0, clearance=0.5, rho=2.0)])
def test_body_metadata_round_trips(sw):
    d = body_metadata(sw)
    assert d["angle_convention"] == PAPER_ANGLES and d["frame"] == "link:2"
    assert len(d["links"]) == 3 and [lk["virtual"] for lk in d["links"]] == [False, sw.links == 2, False]
    back = body_from_metadata({"body": d}, "gait.json")
    assert back.links == sw.links and back.hydrodynamics == sw.hydrodynamics
    assert np.isclose(back.aspect_ratio, sw.aspect_ratio, rtol=1e-15) and back.clearance == sw.clearance and back.rho == sw.rho


def test_exported_gait_orders_bem_first_and_drops_failed_bem_poses():
    sw = Swimmer(hydrodynamics="decoupled")
    t = np.linspace(0.0, 1.0, 4)
    th = np.zeros((4, 2))
    bem, sur = np.ones((4, 3)), np.zeros((4, 3))
    g, meta = exported_gait(sw, t, th, th, bem=bem, surrogate=sur)
    assert g.columns()[5:] == ("x_bem", "y_bem", "beta_bem", "x_surrogate", "y_surrogate", "beta_surrogate")
    assert meta["poses"]["primary"] == "bem" and set(meta["poses"]["models"]) == {"bem", "surrogate"}
    np.testing.assert_allclose(g.link_poses[:, 1], bem)
    g, meta = exported_gait(sw, t, th, th, bem=np.full((4, 3), np.nan), surrogate=sur)  # the BEM run failed
    assert g.model == "surrogate" and g.other_poses == {} and g.link_poses is None
    assert meta["poses"]["primary"] == "surrogate"


@pytest.mark.parametrize("frame", ["centroid", "link:3"])
def test_a_chain_s_world_link_poses_are_its_drawn_ellipses(frame):
    ch = Chain.equal(4, hydrodynamics="decoupled", frame=frame)
    theta = np.c_[RNG.uniform(-0.8, 0.8, 4), RNG.uniform(-0.8, 0.8, 4), RNG.uniform(-0.8, 0.8, 4)]
    poses = np.c_[RNG.normal(size=4) * 10, RNG.normal(size=4) * 10, RNG.uniform(-3, 3, 4)]
    got = world_link_poses(ch, theta, poses)
    assert got.shape == (4, 4, 3)
    for k in range(4):
        for j, e in zip(ch.physical, ch.ellipses(theta[k], frame=poses[k])):
            np.testing.assert_allclose(got[k, j - 1, :2], e.center, atol=1e-10)
            assert np.isclose(np.angle(np.exp(1j * (got[k, j - 1, 2] - e.angle))), 0.0, atol=1e-12)


def test_an_n_link_chain_exports_and_comes_back():
    ch = Chain.equal(4, hydrodynamics="decoupled")
    d = body_metadata(ch)
    assert len(d["links"]) == 4 and d["angle_convention"] == ANGLE_CONVENTION
    assert body_from_metadata({"body": d}, "gait.json") == ch
    # the paper's 3-link body as a chain (chain angles) does not come back as a Swimmer (paper angles)
    assert isinstance(body_from_metadata({"body": body_metadata(Chain.paper(3))}, "g"), Chain)


def test_a_chain_s_frame_settings_survive_the_export():
    ch = Chain.equal(3, hydrodynamics="decoupled", frame="min-perturbation", frame_box=2.0, frame_grid=15, tol=1e-9)
    d = body_metadata(ch)
    assert (d["frame_box"], d["frame_grid"], d["tol"]) == (2.0, 15, 1e-9)
    back = body_from_metadata({"body": d}, "gait.json")
    assert back == ch and (back.frame_box, back.frame_grid) == (2.0, 15)


def test_a_chain_problem_s_settings_are_a_problem_file_again():
    data = {"swimmer": {"links": 4, "semi_major": [20, 20, 15, 10], "aspect_ratio": 8, "frame": "link:2",
                        "frame_box": 2.2, "hydrodynamics": "decoupled"}, "target": {"beta": 0.3}}
    p = Problem.from_dict(data)
    section = p.as_dict()["swimmer"]  # gait.json's problem section
    assert section["semi_major"] == [20.0, 20.0, 15.0, 10.0] and section["frame_box"] == 2.2
    assert Problem.from_dict({"swimmer": section, "target": {"beta": 0.3}}).swimmer == p.swimmer

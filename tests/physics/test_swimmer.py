"""The Swimmer's shared helpers agree with the independent ways of computing the same thing:
centroid, as_dict, min_gap; and the ConnectionModel protocol.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.physics.model import ConnectionModel
from gaitopt.surrogate.store import surrogate_for


def test_centroid_is_mean_of_link_centres(swimmer_variant):
    sw = swimmer_variant
    rng = np.random.default_rng(4)
    thetas = rng.uniform(-1.5, 1.5, size=(5, 2))
    poses = rng.normal(size=(5, 3)) * [30.0, 30.0, 2.0]
    body = sw.centroid(thetas)
    plane = sw.centroid(thetas, poses)
    assert body.shape == plane.shape == (5, 2)
    for th, pose, cb, cp in zip(thetas, poses, body, plane):
        np.testing.assert_allclose(cb, np.mean([e.center for e in sw.ellipses(th)], axis=0), atol=1e-12)
        np.testing.assert_allclose(cp, np.mean([e.center for e in sw.ellipses(th, frame=pose)], axis=0), atol=1e-12)


def test_as_dict_round_trip(swimmer_variant):
    sw = swimmer_variant
    d = sw.as_dict()
    assert Swimmer(**d) == sw
    assert Swimmer(**json.loads(json.dumps(d))) == sw
    assert d["links"] == sw.links and d["hydrodynamics"] == sw.hydrodynamics


def test_min_gap_is_min_of_min_distance():
    sw = Swimmer(hydrodynamics="decoupled")
    rng = np.random.default_rng(5)
    thetas = rng.uniform(-2.2, 2.2, size=(25, 2))
    d, where = sw.min_gap(thetas)
    dists = [sw.min_distance(t) for t in thetas]
    assert d == min(dists)
    np.testing.assert_array_equal(where, thetas[int(np.argmin(dists))])
    d1, w1 = sw.min_gap(thetas[3])  # one shape
    assert d1 == sw.min_distance(thetas[3]) and w1.tolist() == thetas[3].tolist()


def test_connection_model_protocol():
    models = [Swimmer(), Swimmer(hydrodynamics="decoupled"), surrogate_for(Swimmer()), surrogate_for(Swimmer(links=2))]
    th = np.array([[0.3, -0.4], [-0.2, 0.5]])
    for m in models:
        assert isinstance(m, ConnectionModel), type(m)
        assert np.asarray(m.connection(th)).shape == (2, 3, 2)
        assert np.asarray(m.curvature(th)).shape == (2, 3)
        assert np.asarray(m.metric(th)).shape == (2, 2, 2)
    assert not isinstance(object(), ConnectionModel)
    # the shipped table's surrogate is a model of the same body as the direct BEM
    sw, sur = models[0], models[2]
    np.testing.assert_allclose(sur.connection(th), sw.connection(th), rtol=1e-3, atol=1e-4)


# -- degenerate bodies are rejected up front (issue 14, item 5) ------------------------------
@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(semi_major=1e-300), "semi_major"),  # "Singular matrix" deep inside before
        (dict(aspect_ratio=1e12), "aspect_ratio"),
        (dict(hinge_gap=float("nan")), "hinge_gap"),
        (dict(hinge_gap=1e6), "hinge_gap"),
        (dict(hinge_gap=1e-300), "clearance"),  # no shape keeps the default clearance 0.5 b
        (dict(clearance=4.0), "clearance"),  # the largest gap is 2 hinge_gap = 4 (straight)
        (dict(clearance=float("inf")), "clearance"),
    ],
)
def test_degenerate_bodies_name_the_parameter(kw, name):
    from gaitopt.physics.swimmer import SwimmerParameterError

    with pytest.raises(SwimmerParameterError) as err:
        Swimmer(hydrodynamics="decoupled", **kw)
    assert err.value.name == name and str(err.value).startswith(f"{name} = ") and "allowed" in str(err.value)


def test_max_clearance_is_the_straight_shape_gap_and_bounds_every_shape():
    sw = Swimmer(hydrodynamics="decoupled")
    assert sw.max_clearance == pytest.approx(2 * sw.hinge_gap)
    rng = np.random.default_rng(0)
    assert np.all(sw.min_distances(rng.uniform(-2.9, 2.9, (2000, 2))) <= sw.max_clearance + 1e-9)
    assert Swimmer(hydrodynamics="decoupled", clearance=3.9).clearance == 3.9


def test_problem_file_names_the_key_of_a_degenerate_body():
    from gaitopt.errors import UserError
    from gaitopt.optimal.problem import Problem

    cases = [({"swimmer": {"semi_major": 1e-300}}, "swimmer.semi_major"), ({"swimmer": {"clearance": 5}}, "swimmer.clearance"),
             ({"swimmer": {"clearance": 3.99}}, "gait.clearance_safety"), ({"gait": {"start": [2.6, -2.6]}}, "gait.start")]
    for d, key in cases:
        with pytest.raises(UserError, match=f"^p.toml: {key} = "):
            Problem.from_dict({**d, "target": {"beta": 1.0}}, "p.toml")


# -- batched connection ------------------------------------------------------------------------
BATCH_SHAPES = np.array([[0.0, 0.0], [0.3, -0.2], [-1.5, 1.5], [2.0, -2.0], [1.2, 1.1], [-2.3, 0.4]])


@pytest.mark.parametrize("sw", [Swimmer(tol=1e-7), Swimmer(links=2, tol=1e-7), Swimmer(hydrodynamics="decoupled")],
                         ids=["coupled3", "coupled2", "decoupled"])
def test_batched_connection_equals_the_per_shape_route(sw):
    # the batch (vectorised geometry, checks and BEM term counts) against A = I_loc^-1 B^T I Z
    # assembled one shape at a time from total_inertia (the independent per-shape route)
    batch = sw.connection(BATCH_SHAPES.reshape(2, 3, 2)).reshape(-1, 3, 2)
    for th, A in zip(BATCH_SHAPES, batch):
        one = sw.connection_from_inertia(th, sw.total_inertia(th))
        np.testing.assert_allclose(A, one, rtol=0.0, atol=1e-14 * np.abs(one).max())
        assert np.array_equal(sw.connection(th), A)
    assert np.abs(batch[1] - batch[2]).max() > 0.1  # the shapes give different connections


def test_batched_connection_checks_every_shape_and_names_the_first_invalid():
    from gaitopt.physics.swimmer import InvalidShapeError

    sw = Swimmer(tol=1e-7)
    bad = np.array([[0.0, 0.0], [2.6, -2.6], [3.0, -3.0]])  # C-shapes past contact: links 1 and 2 meet
    with pytest.raises(InvalidShapeError, match=r"theta=\(2\.6, -2\.6\): links 1 and 2"):
        sw.connection(bad)
    with pytest.raises(InvalidShapeError, match=r"theta=\(3, -3\)"):  # unchecked: the BEM finds the overlap
        sw.connection(bad[[0, 2]], check=False)
    with pytest.raises(InvalidShapeError, match="two finite angles"):
        sw.connection(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        sw.connection(np.zeros((4, 3)))

"""The Swimmer's shared helpers agree with the independent ways of computing the same thing:
centroid, as_dict, min_gap; and the ConnectionModel protocol.
"""

from __future__ import annotations

import json

import numpy as np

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

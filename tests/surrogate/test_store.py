"""Where tables come from: the cache (miss, hit, corrupt, mismatch) and the shipped tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.surrogate import store
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.sampling import sample_physics
from gaitopt.surrogate.store import DATA_DIR, SHIPPED, get_table, surrogate_for
from gaitopt.surrogate.table import Table

DEC = Swimmer(hydrodynamics="decoupled")


def test_cache_miss_hit_corrupt_and_mismatch(cache, monkeypatch):
    kw = dict(theta_range=(-2.9, 2.9), step=0.4, workers=1, progress=False)
    assert not cache.exists()
    tab = get_table(DEC, **kw)  # miss: builds and caches
    files = list(cache.glob("table-*.npz"))
    assert len(files) == 1 and Path(tab.meta["path"]) == files[0]

    def no_build(*a, **k):
        raise AssertionError("should not build")

    with monkeypatch.context() as m:
        m.setattr(store, "build_table", no_build)
        hit = get_table(DEC, **kw)  # hit
    np.testing.assert_array_equal(hit.A, tab.A)
    # corrupt: warning, rebuild, good file again
    files[0].write_bytes(b"not a zip file")
    with pytest.warns(UserWarning, match="rebuilt"):
        again = get_table(DEC, **kw)
    np.testing.assert_array_equal(again.A, tab.A)
    Table.load(files[0], tab.meta["key"])
    # mismatch: a valid table of another swimmer under this key's name is not used
    other = build_table(DEC.with_(hinge_gap=2.5), **kw)
    other.save(files[0])
    with pytest.warns(UserWarning, match="does not match"):
        fixed = get_table(DEC, **kw)
    np.testing.assert_array_equal(fixed.A, tab.A)
    assert Table.load(files[0]).swimmer == DEC


@pytest.mark.parametrize("name,links", [("three_link_coupled.npz", 3), ("two_link_coupled.npz", 2)])
def test_shipped_table_is_found_and_matches_bem(name, links, monkeypatch, cache):
    path = DATA_DIR / name
    if not path.is_file():
        pytest.skip(f"{name} not built")
    assert SHIPPED[name]["links"] == links
    monkeypatch.setattr(store, "build_table", lambda *a, **k: (_ for _ in ()).throw(AssertionError("built")))
    sw = Swimmer(links=links)
    tab = get_table(sw)  # the shipped file, no build, nothing cached
    assert Path(tab.meta["path"]) == path and not cache.exists()
    assert path.stat().st_size < 6 * 2**20
    # recompute a few entries with the direct BEM: base nodes (valid ones) and patch nodes
    rng = np.random.default_rng(links)
    base = np.argwhere(tab.valid)[rng.choice(int(tab.valid.sum()), 3, replace=False)]
    pts = [(tab.theta1[i], tab.theta2[j]) for i, j in base]
    vals = [(tab.A[i, j], tab.gamma[i, j], tab.metric[i, j]) for i, j in base]
    for pt in tab.patches[:1]:
        TH = pt.theta()
        sel = np.argwhere(pt.valid)[rng.choice(int(pt.valid.sum()), 2, replace=False)]
        pts += [tuple(TH[i, j]) for i, j in sel]
        vals += [(pt.A[i, j], pt.gamma[i, j], pt.metric[i, j]) for i, j in sel]
    A, G, M = sample_physics(sw, np.array(pts), workers=1, progress=False)
    for k, (a, g, m) in enumerate(vals):
        np.testing.assert_allclose(a, A[k], rtol=1e-9, atol=1e-9 * np.abs(a).max())
        np.testing.assert_allclose(g, G[k], rtol=1e-8, atol=1e-8 * np.abs(g).max())
        np.testing.assert_allclose(m, M[k], rtol=1e-9)
    assert "accuracy" in tab.meta and tab.meta["accuracy"]["A"]["max"] < 1e-5
    assert tab.meta["build_seconds"] > 0


def test_surrogate_for_is_the_table_surrogate(cache):
    kw = dict(theta_range=(-2.9, 2.9), step=0.4, workers=1, progress=False)
    th = np.array([[0.3, -0.2], [1.1, 0.9]])
    np.testing.assert_array_equal(surrogate_for(DEC, **kw).connection(th), get_table(DEC, **kw).surrogate().connection(th))

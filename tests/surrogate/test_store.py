"""Where tables come from: the cache (miss, hit, corrupt, mismatch) and the shipped tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.errors import UserError
from gaitopt.surrogate import store
from gaitopt.surrogate.build import build_table, estimate_build_seconds
from gaitopt.surrogate.sampling import sample_physics
from gaitopt.surrogate.store import DATA_DIR, SHIPPED, builds_allowed, get_table, surrogate_for
from gaitopt.surrogate.table import Table, bem_swimmer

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
    # computed nodes: the first of each node's symmetry orbit (the others are its exact images)
    n = tab.theta1.size
    base = [min((i, j), (j, i), (n - 1 - i, n - 1 - j), (n - 1 - j, n - 1 - i))
            for i, j in np.argwhere(tab.valid)[rng.choice(int(tab.valid.sum()), 3, replace=False)]]
    pts = [(tab.theta1[i], tab.theta2[j]) for i, j in base]
    vals = [(tab.A[i, j], tab.gamma[i, j], tab.metric[i, j]) for i, j in base]
    for pt in tab.patches[:1]:
        TH = pt.theta()
        nq = pt.q.size
        sel = [(i, min(j, nq - 1 - j)) for i, j in np.argwhere(pt.valid)[rng.choice(int(pt.valid.sum()), 2, replace=False)]]
        pts += [tuple(TH[i, j]) for i, j in sel]
        vals += [(pt.A[i, j], pt.gamma[i, j], pt.metric[i, j]) for i, j in sel]
    A, G, M = sample_physics(bem_swimmer(sw), np.array(pts), workers=1, progress=False)  # the table's BEM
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


def _no_build(*a, **k):
    raise AssertionError("should not build")


@pytest.mark.parametrize("where", ["file", "below_file", "unwritable"])
def test_bad_cache_folder_is_one_line_before_any_build(where, tmp_path, monkeypatch):
    f = tmp_path / "a_file"
    f.write_text("x")
    bad = {"file": f, "below_file": f / "cache", "unwritable": Path("/proc/gaitopt-cache")}[where]
    monkeypatch.setenv("GAITOPT_CACHE", str(bad))
    monkeypatch.setattr(store, "build_table", _no_build)
    with pytest.raises(UserError, match="GAITOPT_CACHE") as err:
        get_table(DEC, theta_range=(-2.9, 2.9), step=0.4, workers=1, progress=False)
    assert "\n" not in str(err.value) and str(bad) in str(err.value)


def test_build_is_announced_with_its_time_and_no_build_refuses(cache, capsys, monkeypatch):
    kw = dict(theta_range=(-2.9, 2.9), step=0.4, workers=1, progress=False)
    with builds_allowed(False), pytest.raises(UserError, match="no shipped or cached table .* about \\d+ s; refused"):
        get_table(DEC, **kw)
    assert not cache.exists() and "building" not in capsys.readouterr().err  # refused before anything
    get_table(DEC, **kw)
    err = capsys.readouterr().err
    assert "gaitopt: no shipped or cached table for this swimmer (3 links, decoupled" in err and "building one takes about" in err
    with builds_allowed(False):
        get_table(DEC, **kw)  # cached now: no build needed, none refused
    assert estimate_build_seconds(Swimmer(), workers=1) > estimate_build_seconds(Swimmer(), workers=2) > estimate_build_seconds(DEC, workers=2)


@pytest.mark.parametrize("damage", ["truncated", "corrupt"])
def test_broken_shipped_table_warns_either_way(damage, tmp_path, monkeypatch, cache):
    """A truncated shipped file (unreadable, so its key is unknown) warns like a corrupt one (checksum)."""
    src = DATA_DIR / "two_link_coupled.npz"
    if not src.is_file():
        pytest.skip("two_link_coupled.npz not built")
    data = bytearray(src.read_bytes())
    if damage == "truncated":
        data = data[: len(data) // 2]
    else:
        mid = len(data) // 2
        data[mid : mid + 64] = bytes(64)
    (tmp_path / "two_link_coupled.npz").write_bytes(bytes(data))
    monkeypatch.setattr(store, "DATA_DIR", tmp_path)
    with pytest.warns(UserWarning, match="shipped table not usable"), builds_allowed(False), pytest.raises(UserError, match="refused"):
        get_table(Swimmer(links=2))

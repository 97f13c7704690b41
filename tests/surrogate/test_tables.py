"""Connection tables: building, physics at the nodes, symmetry, fill, cache, files, executors, CLI."""

from __future__ import annotations

import concurrent.futures as cf
import io
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.cli import main
from gaitopt.physics import bem
from gaitopt.surrogate import tables
from gaitopt.surrogate.tables import (
    DATA_DIR,
    DEFAULT_RANGE,
    DEFAULT_STEP,
    SHIPPED,
    Progress,
    Table,
    TableFileError,
    get_table,
    min_distance_grid,
    physics_gap,
    sample_physics,
    smooth_fill,
    table_key,
)

DEC = Swimmer(hydrodynamics="decoupled")
TINY = dict(theta_range=(-2.9, 2.9), step=0.4, workers=1, progress=False)


@pytest.fixture(scope="module")
def tiny():
    return Table.build(DEC, **TINY)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


# -- grid, validity, fill ------------------------------------------------------------------------


def test_valid_and_computed_flags(tiny):
    d = min_distance_grid(DEC, tiny.theta1, tiny.theta2)
    np.testing.assert_array_equal(tiny.valid, d >= DEC.clearance)
    np.testing.assert_array_equal(tiny.computed, d >= physics_gap(DEC))
    # the vectorised distances against the scalar exact ones, at nodes near the clearance
    rng = np.random.default_rng(0)
    sel = np.argwhere(np.abs(d - DEC.clearance) < 2.0)
    for i, j in sel[rng.choice(len(sel), 15, replace=False)]:
        exact = DEC.min_distance((tiny.theta1[i], tiny.theta2[j]))
        assert d[i, j] == pytest.approx(exact, abs=1e-9)
        assert tiny.valid[i, j] == DEC.is_valid((tiny.theta1[i], tiny.theta2[j]))
    assert 0 < tiny.valid.sum() < tiny.valid.size  # the corners of the grid are invalid
    assert not np.any(tiny.valid & ~tiny.computed)
    for v in (tiny.A, tiny.gamma, tiny.metric):
        assert np.all(np.isfinite(v))


def test_nodes_hold_direct_bem_values(tiny):
    idx = np.argwhere(tiny.computed)[::7][:8]
    for i, j in idx:
        th = (tiny.theta1[i], tiny.theta2[j])
        np.testing.assert_allclose(tiny.A[i, j], DEC.connection(th, check=False), atol=1e-12)
        np.testing.assert_allclose(tiny.gamma[i, j], DEC.curvature(th, check=False), atol=1e-11)
        np.testing.assert_allclose(tiny.metric[i, j], DEC.metric(th, check=False), rtol=1e-12)


def test_coupled_tiny_table_and_symmetry():
    """A small coupled table: nodes equal the direct BEM (connection, curvature, metric), and the
    mirror symmetry used to halve the work holds for the BEM itself."""
    sw = Swimmer()
    tab = Table.build(sw, theta_range=(-2.0, 2.0), step=0.8, workers=1, progress=False, patches=False)
    assert tab.meta["symmetry"]
    for i, j in [(1, 2), (4, 3), (0, 5)]:  # (4, 3) and (0, 5) are mirror images of computed ones
        th = (tab.theta1[i], tab.theta2[j])
        np.testing.assert_allclose(tab.A[i, j], sw.connection(th), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tab.gamma[i, j], sw.curvature(th), rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(tab.metric[i, j], sw.metric(th), rtol=1e-9)
    th = np.array([-1.1, 0.6])
    np.testing.assert_allclose(sw.connection(-th), np.diag([-1.0, 1.0, 1.0]) @ sw.connection(th), atol=1e-9)
    np.testing.assert_allclose(sw.curvature(-th), np.array([1.0, -1.0, -1.0]) * sw.curvature(th), atol=1e-8)


def test_symmetry_gives_same_table(tiny):
    plain = Table.build(DEC, symmetry=False, **TINY)
    assert tiny.meta["symmetry"] and not plain.meta["symmetry"]
    for name in ("A", "gamma", "metric", "valid", "computed"):
        np.testing.assert_allclose(getattr(tiny, name), getattr(plain, name), atol=1e-12)


def test_smooth_fill_reproduces_quadratics_and_stays_bounded():
    x = np.linspace(0, 1, 15)
    X, Y = np.meshgrid(x, x, indexing="ij")
    v = np.stack([1 + X - 2 * Y + X * Y + 3 * X**2, np.cos(X + Y)], axis=-1)
    known = np.ones(X.shape, bool)
    known[4:9, 5:11] = False
    out = smooth_fill(v, known, (x[1], x[1]))
    np.testing.assert_allclose(out[..., 0], v[..., 0], atol=1e-8)  # a quadratic is its own fill
    np.testing.assert_array_equal(out[known], v[known])
    # a large hole far from the data: harmonic beyond the band, so within the data's range
    known = (X + Y < 0.3)
    out = smooth_fill(v, known, (x[1], x[1]), band=2)
    assert np.all(np.isfinite(out))
    assert np.abs(out[..., 1]).max() <= 1.5 * np.abs(v[known][:, 1]).max()


# -- surrogate from a table ------------------------------------------------------------------------


def test_surrogate_interpolates_the_nodes(tiny):
    s = tiny.surrogate()
    T = np.stack(np.meshgrid(tiny.theta1, tiny.theta2, indexing="ij"), -1)
    np.testing.assert_allclose(s.connection(T), tiny.A, atol=1e-11)
    np.testing.assert_allclose(s.curvature(T), tiny.gamma, atol=1e-11)


def test_decoupled_tables_need_no_patches(tiny):
    assert tiny.patches == [] and tiny.meta["patches"] == []


# -- keys, files, cache ----------------------------------------------------------------------------


def test_key_changes_with_every_input(monkeypatch):
    k0 = table_key(DEC, DEFAULT_RANGE, DEFAULT_STEP)
    changed = [
        table_key(DEC.with_(links=2)),
        table_key(DEC.with_(semi_major=21.0)),
        table_key(DEC.with_(aspect_ratio=8.0)),
        table_key(DEC.with_(hinge_gap=2.5)),
        table_key(DEC.with_(hydrodynamics="coupled")),
        table_key(DEC.with_(clearance=1.5)),
        table_key(DEC.with_(rho=2.0)),
        table_key(DEC.with_(tol=1e-8)),
        table_key(DEC, (-2.8, 2.8)),
        table_key(DEC, DEFAULT_RANGE, 0.05),
    ]
    for mod, name, value in (
        (tables, "FORMAT_VERSION", tables.FORMAT_VERSION + 1),
        (bem, "BEM_VERSION", "test-version"),
        (bem, "RATE", bem.RATE + 0.5),
        (tables, "PATCH_STEP", (0.005, 0.02)),
        (tables, "PHYSICS_GAP", 0.3),
    ):
        with monkeypatch.context() as m:
            m.setattr(mod, name, value, raising=False)
            changed.append(table_key(DEC))
    assert table_key(DEC, DEFAULT_RANGE, DEFAULT_STEP) == k0
    assert len(set(changed)) == len(changed) and k0 not in changed


def test_save_load_roundtrip(tiny, tmp_path):
    path = tiny.save(tmp_path / "t.npz")
    tab = Table.load(path, tiny.meta["key"])
    for name in ("theta1", "theta2", "A", "gamma", "metric", "valid", "computed"):
        np.testing.assert_array_equal(getattr(tab, name), getattr(tiny, name))
    assert tab.swimmer == DEC
    th = np.array([[0.3, -0.2], [1.1, 0.9]])
    np.testing.assert_array_equal(tab.surrogate().connection(th), tiny.surrogate().connection(th))
    np.testing.assert_array_equal(tab.surrogate().distances(th), tiny.surrogate().distances(th))
    with pytest.raises(TableFileError, match="does not match"):
        Table.load(path, "0" * 64)


def test_corrupt_files_are_detected(tiny, tmp_path):
    path = tiny.save(tmp_path / "t.npz")
    raw = bytearray(path.read_bytes())
    (tmp_path / "trunc.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(TableFileError, match="unreadable"):
        Table.load(tmp_path / "trunc.npz")
    # a value changed but the file still well formed: the checksum catches it
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["A"] = arrays["A"].copy()
    arrays["A"][3, 3, 0, 0] += 1e-9
    np.savez_compressed(tmp_path / "edited.npz", **arrays)
    with pytest.raises(TableFileError, match="checksum"):
        Table.load(tmp_path / "edited.npz")


def test_atomic_write_leaves_old_file(tiny, tmp_path, monkeypatch):
    path = tiny.save(tmp_path / "t.npz")
    before = path.read_bytes()

    def broken(file, **arrays):
        Path(file).write_bytes(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(OSError):
        tiny.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.npz"]  # no temporary left behind


def test_cache_miss_hit_corrupt_and_mismatch(cache, monkeypatch):
    kw = dict(theta_range=(-2.9, 2.9), step=0.4, workers=1, progress=False)
    assert not cache.exists()
    tab = get_table(DEC, **kw)  # miss: builds and caches
    files = list(cache.glob("table-*.npz"))
    assert len(files) == 1 and Path(tab.meta["path"]) == files[0]

    def no_build(*a, **k):
        raise AssertionError("should not build")

    with monkeypatch.context() as m:
        m.setattr(Table, "build", classmethod(no_build))
        hit = get_table(DEC, **kw)  # hit
    np.testing.assert_array_equal(hit.A, tab.A)
    # corrupt: warning, rebuild, good file again
    files[0].write_bytes(b"not a zip file")
    with pytest.warns(UserWarning, match="rebuilt"):
        again = get_table(DEC, **kw)
    np.testing.assert_array_equal(again.A, tab.A)
    Table.load(files[0], tab.meta["key"])
    # mismatch: a valid table of another swimmer under this key's name is not used
    other = Table.build(DEC.with_(hinge_gap=2.5), **kw)
    other.save(files[0])
    with pytest.warns(UserWarning, match="does not match"):
        fixed = get_table(DEC, **kw)
    np.testing.assert_array_equal(fixed.A, tab.A)
    assert Table.load(files[0]).swimmer == DEC


def test_bad_grid_options():
    from gaitopt.errors import UserError

    for kw in (dict(theta_range=(1.0, -1.0)), dict(step=-0.1), dict(step=float("nan")), dict(step=3.0), dict(theta_range=(-4.0, 4.0))):
        with pytest.raises(UserError):
            Table.build(DEC, **{"workers": 1, "progress": False, **kw})


# -- parallel sampling and progress ----------------------------------------------------------------


def test_executor_equals_serial():
    th = np.random.default_rng(0).uniform(-1.5, 1.5, (60, 2))
    ser = sample_physics(DEC, th, workers=1, progress=False)
    with cf.ProcessPoolExecutor(max_workers=2) as ex:
        par = sample_physics(DEC, th, executor=ex, progress=False)
    for a, b in zip(ser, par):
        np.testing.assert_array_equal(a, b)
    # a whole (tiny) table through an executor equals the serial build
    with cf.ProcessPoolExecutor(max_workers=2) as ex:
        tab = Table.build(DEC, theta_range=(-2.9, 2.9), step=0.4, executor=ex, progress=False)
    ref = Table.build(DEC, **TINY)
    np.testing.assert_array_equal(tab.A, ref.A)
    np.testing.assert_array_equal(tab.gamma, ref.gamma)
    assert tab.meta["executor"] == "ProcessPoolExecutor"


def test_workers_pool_equals_serial():
    th = np.random.default_rng(1).uniform(-1.5, 1.5, (50, 2))
    ser = sample_physics(DEC, th, workers=1, progress=False)
    par = sample_physics(DEC, th, workers=2, progress=False)
    for a, b in zip(ser, par):
        np.testing.assert_array_equal(a, b)


def test_progress_bar(monkeypatch):
    clock = iter(np.arange(0.0, 100.0, 0.7))
    monkeypatch.setattr(tables.time, "perf_counter", lambda: float(next(clock)))
    out = io.StringIO()
    bar = Progress(10, "demo", stream=out)
    for _ in range(10):
        bar.update()
    bar.close()
    text = out.getvalue()
    assert "demo: " in text and "100%" in text and "done" in text
    out2 = io.StringIO()
    quiet = Progress(10, "demo", enabled=False, stream=out2)
    quiet.update(10)
    quiet.close()
    assert out2.getvalue() == ""


# -- shipped tables --------------------------------------------------------------------------------


@pytest.mark.parametrize("name,links", [("three_link_coupled.npz", 3), ("two_link_coupled.npz", 2)])
def test_shipped_table_is_found_and_matches_bem(name, links, monkeypatch, cache):
    path = DATA_DIR / name
    if not path.is_file():
        pytest.skip(f"{name} not built")
    assert SHIPPED[name]["links"] == links
    monkeypatch.setattr(Table, "build", classmethod(lambda *a, **k: (_ for _ in ()).throw(AssertionError("built"))))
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


# -- command line ------------------------------------------------------------------------------------


def test_cli_build_and_info(cache, tmp_path, capsys):
    out = tmp_path / "t.npz"
    rc = main(["table", "build", "--links", "3", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--workers", "1", "--quiet", "--out", str(out)])
    assert rc == 0 and out.is_file()
    assert "table written" in capsys.readouterr().out
    rc = main(["table", "build", "--links", "2", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--workers", "1", "--quiet", "--check", "6"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "surrogate vs BEM at 6 shapes" in text
    rc = main(["table", "build", "--links", "2", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--quiet"])
    assert rc == 0 and "up to date" in capsys.readouterr().out
    assert main(["table", "info"]) == 0
    text = capsys.readouterr().out
    assert "cached:" in text and "2 links, decoupled" in text and "accuracy (6 valid shapes" in text
    assert main(["table", "info", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert any(r["kind"] == "cached" and r["status"] == "ok" for r in rows)
    # a corrupt cached file is listed as unusable, not a crash
    next(cache.glob("table-*.npz")).write_bytes(b"junk")
    assert main(["table", "info"]) == 0
    assert "unusable" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--step", "-0.1"], "step"),
        (["--step", "nan"], "finite"),
        (["--range", "1", "-1"], "theta_range"),
        (["--range", "-4", "4"], "theta_range"),
        (["--workers", "0"], "--workers"),
        (["--workers", "two"], "--workers"),
        (["--out", "table.txt"], ".npz"),
    ],
)
def test_cli_bad_options_one_line(argv, needle, capsys, cache):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = main(["table", "build", "--decoupled", "--quiet", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("gaitopt: error:") and needle in err
    assert "Traceback" not in err
    assert not cache.exists() or not any(cache.iterdir())

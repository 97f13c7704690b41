"""The table container: keys, files (round trip, corruption, atomic writes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.physics import bem
from gaitopt.surrogate import table
from gaitopt.surrogate.table import DEFAULT_RANGE, DEFAULT_STEP, Table, TableFileError, table_key

DEC = Swimmer(hydrodynamics="decoupled")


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
        (table, "FORMAT_VERSION", table.FORMAT_VERSION + 1),
        (bem, "BEM_VERSION", "test-version"),
        (bem, "RATE", bem.RATE + 0.5),
        (table, "PATCH_STEP", (0.005, 0.02)),
        (table, "PHYSICS_GAP", 0.3),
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

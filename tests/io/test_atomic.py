"""Atomic writes: the target appears complete or not at all, and no temporary file stays behind."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from gaitopt.io.atomic import atomic_path, write_json, write_text, write_with


def test_atomic_path_renames_onto_target(tmp_path):
    f = tmp_path / "sub" / "a.npy"  # the folder is created
    with atomic_path(f) as tmp:
        assert tmp.parent == f.parent and tmp.suffix == ".npy" and tmp != f
        np.save(tmp, np.arange(3))
        assert not f.exists()  # nothing visible before the end
    np.testing.assert_array_equal(np.load(f), np.arange(3))
    assert os.listdir(f.parent) == ["a.npy"]
    umask = os.umask(0)
    os.umask(umask)
    assert (f.stat().st_mode & 0o777) == (0o666 & ~umask)  # like a plain open(), not mkstemp's 0600


def test_atomic_path_suffix(tmp_path):
    with atomic_path(tmp_path / "a.dat", suffix=".png") as tmp:
        assert tmp.suffix == ".png"
        tmp.write_bytes(b"x")
    assert (tmp_path / "a.dat").read_bytes() == b"x"


def test_error_leaves_old_file_and_no_temporary(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("old")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_path(f) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert f.read_text() == "old"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_failing_writer_leaves_nothing(tmp_path):
    def writer(tmp):
        tmp.write_text("partial")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_with(tmp_path / "b.bin", writer)
    assert os.listdir(tmp_path) == []


def test_interrupt_leaves_no_temporary(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(tmp_path / "c.txt"):
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == []


def test_write_text_and_json(tmp_path):
    write_text(tmp_path / "t" / "a.txt", "hello\n")
    assert (tmp_path / "t" / "a.txt").read_text() == "hello\n"
    obj = {
        "nan": float("nan"),
        "inf": [1.0, float("-inf")],
        "array": np.array([[1, 2], [3, 4]]),
        "scalar": np.float64(0.5),
        "int": np.int64(3),
        "tuple": (1, 2),
        5: "key",
    }
    write_json(tmp_path / "a.json", obj)
    text = (tmp_path / "a.json").read_text()
    assert text.endswith("\n") and "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {
        "nan": None,
        "inf": [1.0, None],
        "array": [[1, 2], [3, 4]],
        "scalar": 0.5,
        "int": 3,
        "tuple": [1, 2],
        "5": "key",
    }
    assert sorted(os.listdir(tmp_path)) == ["a.json", "t"]

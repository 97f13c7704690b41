"""Atomic writes: a file or a whole output set appears complete or not at all, and no temporary stays behind."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitopt.errors import UserError
from gaitopt.io.atomic import (
    MANIFEST,
    atomic_path,
    check_output_dir,
    check_output_file,
    check_set_member,
    output_set,
    write_json,
    write_text,
    write_with,
)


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


# ---------------------------------------------------------------------------- output sets

def write_set(out, **files):
    with output_set(out) as stage:
        for name, text in files.items():
            (stage / name).write_text(text)


def listing(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): p.read_text() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_output_set_swaps_the_whole_set(tmp_path):
    out = tmp_path / "run"
    write_set(out, **{"gait.csv": "old", "gait.json": "old"})
    write_set(out, **{"gait.csv": "new", "gait.json": "new", "gait.png": "new"})
    assert listing(out) == {"gait.csv": "new", "gait.json": "new", "gait.png": "new"}
    assert os.listdir(tmp_path) == ["run"]  # no staging or replaced set left beside it


def test_output_set_failure_leaves_previous_set(tmp_path):
    out = tmp_path / "run"
    write_set(out, **{"gait.csv": "old", "gait.json": "old"})
    for exc in (RuntimeError, KeyboardInterrupt):
        with pytest.raises(exc):
            with output_set(out) as stage:
                (stage / "gait.csv").write_text("new")  # half of the new set
                raise exc
        assert listing(out) == {"gait.csv": "old", "gait.json": "old"}
        assert os.listdir(tmp_path) == ["run"]


def test_full_disk_is_one_line_and_leaves_previous_set(tmp_path):
    out = tmp_path / "run"
    write_set(out, **{"gait.csv": "old"})
    with pytest.raises(UserError, match=r"--out .*: cannot write the output set \(No space left on device\); the previous"):
        with output_set(out, "--out"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert listing(out) == {"gait.csv": "old"} and os.listdir(tmp_path) == ["run"]
    with pytest.raises(FileNotFoundError):  # other errors are not the user's: left as they are
        with output_set(out):
            raise FileNotFoundError("a bug")


def test_output_set_keeps_other_files_and_writes_a_manifest(tmp_path):
    out = tmp_path / "shared"
    out.mkdir()
    (out / "notes.txt").write_text("the user's")
    write_set(out, **{"gait.csv": "new"})
    assert sorted(os.listdir(out)) == ["gait.csv", MANIFEST, "notes.txt"]
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["complete"] is True and manifest["entries"] == ["gait.csv"]
    assert manifest["files"]["gait.csv"]["size"] == 3
    check_set_member(out / "gait.csv")  # matches
    check_set_member(out / "notes.txt")  # not in the set: not checked
    (out / "gait.csv").write_text("tampered")
    with pytest.raises(UserError, match="differs from the output set"):
        check_set_member(out / "gait.csv")
    manifest["complete"] = False
    (out / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(UserError, match="incomplete"):
        check_set_member(out / "gait.csv")


def test_output_set_merges_folders_of_a_set(tmp_path):
    out = tmp_path / "shared"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    for text in ("old", "new"):
        with output_set(out) as stage:
            (stage / "optimal").mkdir()
            (stage / "optimal" / "gait.csv").write_text(text)
    assert listing(out)["optimal/gait.csv"] == "new" and listing(out)["keep.txt"] == "x"
    check_set_member(out / "optimal" / "gait.csv")


KILLED = """
import os, signal, sys
from pathlib import Path
import gaitopt.io.atomic as atomic
out, where = Path(sys.argv[1]), sys.argv[2]
if where == "between-renames":  # the fallback without an atomic exchange, killed half-way
    atomic._exchange = lambda a, b: False
    rename, calls = os.rename, []
    def kill_second(a, b):
        calls.append(a)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGKILL)
        rename(a, b)
    os.rename = kill_second
with atomic.output_set(out) as stage:
    (stage / "gait.csv").write_text("new")
    if where == "writing":
        os.kill(os.getpid(), signal.SIGKILL)
    (stage / "gait.json").write_text("new")
"""


@pytest.mark.parametrize("where", ["writing", "between-renames"])
def test_killed_writer_leaves_previous_set(tmp_path, where):
    out = tmp_path / "run"
    write_set(out, **{"gait.csv": "old", "gait.json": "old"})
    res = subprocess.run([sys.executable, "-c", KILLED, str(out), where], capture_output=True, text=True, timeout=120)
    assert res.returncode == -9, res.stderr
    if where == "writing":
        assert listing(out) == {"gait.csv": "old", "gait.json": "old"}
    # the next write of the folder tidies up (and puts a set moved aside back first)
    check_output_dir(out)
    with output_set(out) as stage:
        assert listing(out) == {"gait.csv": "old", "gait.json": "old"}
        (stage / "gait.csv").write_text("newest")
        (stage / "gait.json").write_text("newest")
    assert listing(out) == {"gait.csv": "newest", "gait.json": "newest"} and os.listdir(tmp_path) == ["run"]


def test_leftovers_of_a_dead_writer_are_tidied(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()  # a process id that no longer runs
    out = tmp_path / "shared"
    (out / f".report.gaitopt-old-{dead.pid}-ab12").mkdir(parents=True)  # killed mid-merge: report/ moved aside
    (out / f".report.gaitopt-old-{dead.pid}-ab12" / "fig.png").write_text("old")
    (out / f".gaitopt-new-{dead.pid}-xyz").mkdir()  # a dead merge's staging
    (tmp_path / f".shared.gaitopt-new-{dead.pid}-xyz").mkdir()  # a dead swap's staging
    (out / ".user.gaitopt-notes").write_text("not ours")
    with output_set(out) as stage:
        assert listing(out) == {"report/fig.png": "old", ".user.gaitopt-notes": "not ours"}
        (stage / "REPORT.md").write_text("new")
    assert sorted(os.listdir(tmp_path)) == ["shared"]


@pytest.mark.parametrize("make, fragment", [
    (lambda d: d / "file.txt", "an existing file"),
    (lambda d: d / "file.txt" / "sub", "is a file, so no folder"),
    (lambda d: Path("/proc/gaitopt_test"), "cannot write in '/proc'"),
    (lambda d: "", "an empty path"),
])
def test_check_output_dir_rejects(tmp_path, make, fragment):
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(UserError, match=fragment) as err:
        check_output_dir(make(tmp_path), "--out")
    assert str(err.value).startswith("--out ") and "\n" not in str(err.value)
    assert sorted(os.listdir(tmp_path)) == ["file.txt"]  # the check leaves nothing behind


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_check_output_dir_unwritable(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    with pytest.raises(UserError, match="cannot write in"):
        check_output_dir(ro / "out")


def test_check_output_file(tmp_path):
    assert check_output_file(tmp_path / "t.npz") == tmp_path / "t.npz"
    with pytest.raises(UserError, match="an existing folder"):
        check_output_file(tmp_path)
    (tmp_path / "f").write_text("x")
    with pytest.raises(UserError, match="an existing file, not a folder"):
        check_output_file(tmp_path / "f" / "t.npz")


def test_output_set_into_the_working_directory_keeps_it(tmp_path, monkeypatch):
    run = tmp_path / "run"
    run.mkdir()
    monkeypatch.chdir(run)
    for text in ("old", "new"):  # the second set replaces the first without removing the folder
        with output_set(".") as stage:
            (stage / "gait.csv").write_text(text)
        assert os.path.samefile(os.getcwd(), run) and (run / "gait.csv").read_text() == text


def test_errors_of_the_block_are_its_own(tmp_path):
    with pytest.raises(PermissionError):  # reading an input, not writing the set
        with output_set(tmp_path / "run"):
            raise PermissionError(errno.EACCES, "denied", str(tmp_path / "input.toml"))
    assert os.listdir(tmp_path) == []

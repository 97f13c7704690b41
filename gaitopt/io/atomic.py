"""Atomic output: single files (write a temporary beside the target, then rename) and whole output sets.

A command's outputs (``gaitopt solve``: gait.csv/json/npz/mat/png and ipopt.log) form one *set*:
:func:`output_set` stages them in a temporary folder and swaps the folder in at the end, so a
reader finds the previous complete set or the new complete set, never a mix.  Where the target
folder also holds other files (``--out .``), the set is moved in entry by entry between two
writes of a manifest (:data:`MANIFEST`): the first marks the set incomplete, the last lists its
files with their checksums; :func:`check_set_member` is what readers call.  :func:`check_output_dir`
checks an output location before anything is computed.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import math
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path

from gaitopt.errors import UserError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched, so a reader
    never sees a half-written file.  ``suffix`` (default: that of ``path``) keeps writers that
    look at the extension (numpy, matplotlib) happy.

    Examples
    --------
    >>> import os, tempfile
    >>> f = Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(f) as tmp:
    ...     _ = tmp.write_text("done")
    >>> f.read_text(), os.listdir(f.parent)
    ('done', ['a.txt'])
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix if suffix is not None else path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        # mkstemp creates 0600 files: give the result the permissions a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    """Atomically write a text file (parent folders are created)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: str | os.PathLike, obj, indent: int = 2) -> None:
    """Atomically write JSON: numpy arrays and scalars as lists and numbers, non-finite floats as null.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> f = Path(tempfile.mkdtemp()) / "a.json"
    >>> write_json(f, {"x": float("nan"), "a": np.arange(2)}, indent=None); f.read_text()
    '{"x": null, "a": [0, 1]}\\n'
    """

    def clean(o):
        if isinstance(o, float) and not (o == o and abs(o) != float("inf")):
            return None
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if hasattr(o, "tolist"):
            return clean(o.tolist())
        if hasattr(o, "item"):
            return clean(o.item())
        return o

    write_text(path, json.dumps(clean(obj), indent=indent) + "\n")


def write_with(path: str | os.PathLike, writer: Callable[[Path], None]) -> None:
    """Atomically write ``path`` by calling ``writer(tmp_path)`` (for writers that want a file name)."""
    with atomic_path(path) as tmp:
        writer(tmp)


def csv_field(value, fmt: str = ".10g") -> str:
    """One CSV field: numbers with ``fmt`` (integers and booleans as integers), ``None`` and
    non-finite numbers empty, anything else as ``str``.

    Examples
    --------
    >>> [csv_field(v) for v in (1, True, 0.1 + 0.2, None, float("nan"), "a")]
    ['1', '1', '0.3', '', '', 'a']
    """
    if value is None:
        return ""
    if isinstance(value, (bool, int)) or (hasattr(value, "dtype") and value.dtype.kind in "biu"):
        return str(int(value))
    if isinstance(value, float) or (hasattr(value, "dtype") and value.dtype.kind == "f"):
        v = float(value)
        return format(v, fmt) if math.isfinite(v) else ""
    return str(value)


def write_csv(
    path: str | os.PathLike, rows: Iterable, columns: Sequence[str] | None = None, fmt: str = ".10g"
) -> None:
    """Atomic CSV with one header line: ``rows`` are dicts (``columns`` default: the first row's
    keys) or sequences in the order of ``columns``; fields as :func:`csv_field` with ``fmt``.
    No rows and no columns: an empty file.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "a.csv"
    >>> write_csv(p, [{"x": 1, "y": 0.5}, {"x": 2, "y": None}])
    >>> p.read_text()
    'x,y\\n1,0.5\\n2,\\n'
    >>> write_csv(p, [[0.1, 2.0]], columns=["t", "x"], fmt=".3g"); p.read_text()
    't,x\\n0.1,2\\n'
    """
    rows = list(rows)
    if columns is None:
        columns = list(rows[0].keys()) if rows else []
    if not columns:
        write_text(path, "")
        return
    lines = [",".join(columns)]
    for r in rows:
        values = [r.get(k) for k in columns] if isinstance(r, Mapping) else r
        lines.append(",".join(csv_field(v, fmt) for v in values))
    write_text(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------- output sets

#: the manifest of a set merged into a folder that holds other files too (written last)
MANIFEST = "gaitopt-manifest.json"
#: the names of staging, probe and moved-aside entries: ``.NAME.gaitopt-KIND-PID-RANDOM``
_STAGED = re.compile(r"\.gaitopt-(new|old|probe)-(\d+)-[A-Za-z0-9_]*\Z")
#: the errors of a file system that refuses a write (full, read-only, no permission, quota): one line
_WRITE_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EFBIG, errno.EIO)
#: the tag in the names of staging folders (``.<name>.gaitopt-new-<pid>-...``) and of replaced sets
_TAG = ".gaitopt-"


#: where the commands (and the Python API's runs) write when not given an output folder: a folder of
#: the working directory that git ignores (.gitignore), so a run never overwrites the repository's
#: committed results/ (results/regenerate.sh writes those with ``--out results/...``)
DEFAULT_OUT = Path("gaitopt-out")


def default_output(name: str) -> Path:
    """The default output folder of a run called ``name``: ``gaitopt-out/<name>``.

    Examples
    --------
    >>> default_output("rotate_pi4").as_posix()
    'gaitopt-out/rotate_pi4'
    """
    return DEFAULT_OUT / name


def check_output_dir(path: str | os.PathLike, name: str = "out_dir") -> Path:
    """Check, before anything is computed, that ``path`` is (or can be created as) a writable folder.

    Raises a one-line :class:`~gaitopt.errors.UserError` naming ``name`` (the parameter or
    option) when ``path`` is an existing file, lies below a regular file, or its deepest existing
    folder cannot be written (``/proc``, a read-only file system, no permission); nothing is
    left behind.  Returns ``path`` as a :class:`~pathlib.Path`.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp()); (d / "f").write_text("x") and None
    >>> check_output_dir(d / "new" / "folder") == d / "new" / "folder"
    True
    >>> check_output_dir(d / "f" / "sub", "--out")
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: --out ...: ... is a file, so no folder can be made below it; a folder ... is required
    """
    p = Path(path)
    allowed = "a folder that exists or can be created, and can be written, is required"
    if str(path) == "":
        raise UserError(f"{name} '': an empty path; {allowed}")
    probe = p
    while not os.path.lexists(probe) and probe != probe.parent:
        probe = probe.parent
    if probe == p and not p.is_dir():
        raise UserError(f"{name} {str(p)!r}: an existing file, not a folder; {allowed}")
    if not probe.is_dir():
        raise UserError(f"{name} {str(p)!r}: {str(probe)!r} is a file, so no folder can be made below it; {allowed}")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=f"{_TAG}probe-{os.getpid()}-", dir=probe))
    except OSError as err:
        raise UserError(f"{name} {str(p)!r}: cannot write in {str(probe)!r} ({err.strerror}); {allowed}") from None
    return p


def check_output_file(path: str | os.PathLike, name: str = "path") -> Path:
    """Check, before anything is computed, that the file ``path`` can be written: not a folder, and
    its folder passes :func:`check_output_dir`.  Errors name ``name``; returns ``path`` as a Path.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> check_output_file(d + "/t.npz").name
    't.npz'
    >>> check_output_file(d, "--out")
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: --out ...: an existing folder; a file name in a folder that can be written is required
    """
    p = Path(path)
    if p.is_dir():
        raise UserError(f"{name} {str(p)!r}: an existing folder; a file name in a folder that can be written is required")
    check_output_dir(p.parent, name)
    return p


def _owner_alive(pid: int) -> bool:
    """Whether the process ``pid`` (that made a staging entry) still runs."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _recover(out: Path) -> None:
    """Tidy what killed writers of ``out`` left (beside it, and inside it for merged sets): a folder
    moved aside (``.NAME.gaitopt-old-...``) whose place is empty goes back, stagings are removed."""
    places = [(out.parent, f".{out.name}{_TAG}")] + ([(out, ".")] if out.is_dir() else [])
    for folder, prefix in places:
        with contextlib.suppress(OSError):
            for entry in os.listdir(folder):
                m = _STAGED.search(entry)
                if not entry.startswith(prefix) or m is None or _owner_alive(int(m.group(2))):
                    continue
                path = folder / entry
                original = folder / entry[1 : m.start()]
                if m.group(1) == "old" and m.start() > 1 and not os.path.lexists(original):
                    os.rename(path, original)  # killed between the two renames of a swap: the old one comes back
                else:
                    shutil.rmtree(path, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two existing paths (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    return renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0


def _replace_tree(src: Path, dst: Path) -> None:
    """Put ``src`` (a staged file or folder) at ``dst``: atomically where ``dst`` is absent, a file
    replaced by a file, or a folder exchanged with a folder; what was at ``dst`` is removed."""
    dst_dir = dst.is_dir() and not dst.is_symlink()
    if dst_dir and src.is_dir():
        if _exchange(src, dst):
            shutil.rmtree(src)  # src now holds the previous folder
            return
        old = dst.parent / f".{dst.name}{_TAG}old-{os.getpid()}-{os.urandom(4).hex()}"
        os.rename(dst, old)  # a kill here leaves the previous set at ``old``: _recover puts it back
        try:
            os.rename(src, dst)
        except BaseException:
            os.rename(old, dst)
            raise
        shutil.rmtree(old, ignore_errors=True)
        return
    if dst_dir:
        shutil.rmtree(dst)
    elif src.is_dir() and os.path.lexists(dst):
        os.unlink(dst)
    os.replace(src, dst)


def _set_files(root: Path) -> dict[str, dict]:
    """Every file below ``root`` (relative POSIX path) with its size and SHA-256."""
    files = {}
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        files[path.relative_to(root).as_posix()] = {"size": path.stat().st_size, "sha256": _sha256(path)}
    return files


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _merge(stage: Path, out: Path) -> None:
    """Move the staged set into ``out`` (which holds other files) between two manifest writes."""
    names = sorted(os.listdir(stage))
    files = _set_files(stage)
    write_json(out / MANIFEST, {"complete": False, "entries": names})
    for name in names:
        _replace_tree(stage / name, out / name)
    write_json(out / MANIFEST, {"complete": True, "entries": names, "files": files})
    os.rmdir(stage)


@contextlib.contextmanager
def output_set(out_dir: str | os.PathLike, name: str = "out_dir") -> Iterator[Path]:
    """Yield an empty staging folder for one output set; on success swap it in as ``out_dir``.

    Write every file of the set into the yielded folder (subfolders allowed).  When the block
    ends normally the staged folder replaces ``out_dir`` in one atomic exchange (the previous
    set is removed) where ``out_dir`` is missing or holds only entries the new set replaces;
    where it also holds others (they may be the user's, or another command's set) or is a mount
    point, those are kept and the set's entries are moved in one by one between two writes of
    :data:`MANIFEST` (incomplete, then the complete list with checksums).  On an exception
    (interrupt included) the staging folder is removed and ``out_dir`` is left as it was; a
    process killed outright leaves the previous set in place and a hidden staging folder that the
    next write of ``out_dir`` removes.  ``out_dir`` is checked first (:func:`check_output_dir`,
    errors naming ``name``).  Report paths as ``out_dir / relative``, not the staging paths.

    Examples
    --------
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp()) / "run"
    >>> with output_set(out) as stage:
    ...     _ = (stage / "a.txt").write_text("new")
    >>> sorted(os.listdir(out)), (out / "a.txt").read_text()
    (['a.txt'], 'new')
    >>> with output_set(out) as stage:
    ...     _ = (stage / "a.txt").write_text("newer")
    >>> sorted(os.listdir(out)), (out / "a.txt").read_text()
    (['a.txt'], 'newer')
    >>> with output_set(out) as stage:  # a.txt is not this set's: kept, the set gets a manifest
    ...     _ = (stage / "b.txt").write_text("other")
    >>> sorted(os.listdir(out))
    ['a.txt', 'b.txt', 'gaitopt-manifest.json']
    """
    out = Path(os.path.realpath(check_output_dir(out_dir, name)))
    _recover(out)
    # a mount point cannot be swapped, nor a folder holding the working directory (the process
    # and the user's shell would be left in a removed folder): merge into it instead
    inside = os.path.ismount(out) or _holds_cwd(out)
    if not inside:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            stage = Path(tempfile.mkdtemp(prefix=f".{out.name}{_TAG}new-{os.getpid()}-", dir=out.parent))
        except OSError:
            inside = True  # the parent is not writable: stage inside the target
    if inside:
        stage = Path(tempfile.mkdtemp(prefix=f"{_TAG}new-{os.getpid()}-", dir=out))
    try:
        yield stage
    except BaseException as err:
        shutil.rmtree(stage, ignore_errors=True)
        # a write into the staging folder failing (a full disk) is the output set's error; the
        # block's other errors (reading an input, say) are its own
        if isinstance(err, OSError) and err.errno in _WRITE_ERRORS and (err.filename is None or str(err.filename).startswith(str(stage))):
            raise UserError(f"{name} {str(out_dir)!r}: cannot write the output set ({err.strerror}); "
                            "the previous outputs are unchanged") from None
        raise
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(stage, (out.stat().st_mode & 0o7777) if out.is_dir() else 0o777 & ~umask)
        present = {e for e in os.listdir(out) if not _STAGED.search(e)} if out.is_dir() else set()
        foreign = present - set(os.listdir(stage)) - {MANIFEST}  # what the new set would not overwrite
        if inside or foreign:
            _merge(stage, out)
        elif os.path.lexists(out):
            _replace_tree(stage, out)
        else:
            os.rename(stage, out)
    except OSError as err:
        shutil.rmtree(stage, ignore_errors=True)
        if err.errno not in _WRITE_ERRORS:
            raise
        raise UserError(f"{name} {str(out_dir)!r}: cannot write the output set ({err.strerror}); "
                        "the previous outputs are unchanged") from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _holds_cwd(out: Path) -> bool:
    """Whether ``out`` is the working directory or one of its parents."""
    try:
        cwd = os.path.realpath(os.getcwd())
    except OSError:
        return False
    return os.path.commonpath([str(out), cwd]) == str(out)


def check_set_member(path: str | os.PathLike) -> None:
    """Raise a one-line :class:`~gaitopt.errors.UserError` if ``path`` belongs to an output set whose
    manifest (:data:`MANIFEST`, in its folder or up to two folders above) marks it incomplete or
    records other contents; files outside any manifest pass.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp()); (d / "other.txt").write_text("user's") and None
    >>> with output_set(d) as stage:
    ...     _ = (stage / "gait.csv").write_text("t\\n")
    >>> check_set_member(d / "gait.csv")
    >>> _ = (d / "gait.csv").write_text("changed")
    >>> check_set_member(d / "gait.csv")
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: ...gait.csv: differs from the output set recorded in ...; rerun the command that wrote it
    """
    p = Path(path).absolute()
    for root in list(p.parents)[:3]:
        try:
            manifest = json.loads((root / MANIFEST).read_text())
        except (OSError, ValueError):
            continue
        rel = p.relative_to(root).as_posix()
        if not isinstance(manifest, dict) or rel.split("/")[0] not in manifest.get("entries", []):
            return
        where = f"{root / MANIFEST}"
        if not manifest.get("complete"):
            raise UserError(f"{path}: its output set in {root} is incomplete (a write was interrupted, see {where}); "
                            "rerun the command that wrote it")
        rec = manifest.get("files", {}).get(rel)
        if rec is None or not p.is_file() or p.stat().st_size != rec.get("size") or _sha256(p) != rec.get("sha256"):
            raise UserError(f"{path}: differs from the output set recorded in {where}; rerun the command that wrote it")
        return

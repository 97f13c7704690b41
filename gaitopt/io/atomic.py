"""Atomic file output: write to a temporary file in the target folder, then rename."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path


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

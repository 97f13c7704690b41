"""Atomic file output: write to a temporary file in the target folder, then rename."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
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

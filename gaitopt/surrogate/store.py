"""Where tables come from: the shipped files, the on-disk cache or a build; their list; the surrogate of a swimmer.

:func:`get_table` returns a shipped table (``gaitopt/data``) when the swimmer and grid match one
exactly, else the on-disk cache (``$GAITOPT_CACHE`` or ``~/.cache/gaitopt``), else it builds
(:func:`gaitopt.surrogate.build.build_table`) and caches.  Files are keyed by a hash of everything
the values depend on (:func:`gaitopt.surrogate.table.table_key`); a file whose stored key or
checksum does not match, or that cannot be read at all (a truncated download), is reported with
a warning and rebuilt, never used.  A build is announced on stderr with its estimated time
before it starts, and refused (a one-line :class:`~gaitopt.errors.UserError`) inside
:func:`builds_allowed` ``(False)`` (the commands' ``--no-build``); the cache folder is checked
before a build, not after it.
:func:`surrogate_for` is the surrogate the optimiser, the inspection gaits and the tracker use.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from gaitopt.errors import UserError
from gaitopt.io.atomic import check_output_dir
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.build import build_table, estimate_build_seconds
from gaitopt.surrogate.splines import Surrogate
from gaitopt.surrogate.table import DEFAULT_RANGE, DEFAULT_STEP, Table, TableFileError, table_key

#: where the shipped tables live and which swimmers they are for
DATA_DIR = Path(__file__).resolve().parents[1] / "data"
SHIPPED = {"three_link_coupled.npz": dict(links=3), "two_link_coupled.npz": dict(links=2)}


#: whether :func:`get_table` may build a table (:func:`builds_allowed`)
_BUILDS = {"allowed": True}


def cache_dir(writable: bool = False) -> Path:
    """Folder of cached tables: ``$GAITOPT_CACHE`` or ``~/.cache/gaitopt``.

    With ``writable``, checked first (a one-line :class:`~gaitopt.errors.UserError` naming
    ``GAITOPT_CACHE`` if it is a file, lies below one or cannot be written), as before a build.

    Examples
    --------
    >>> cache_dir().name in ("gaitopt", os.path.basename(os.environ.get("GAITOPT_CACHE", "")))
    True
    """
    env = os.environ.get("GAITOPT_CACHE")
    path = Path(env).expanduser() if env else Path.home() / ".cache" / "gaitopt"
    if writable:
        check_output_dir(path, "GAITOPT_CACHE" if env else "the table cache folder")
    return path


@contextmanager
def builds_allowed(allowed: bool = True) -> Iterator[None]:
    """Within the block, :func:`get_table` builds a missing table only if ``allowed`` (else a
    one-line :class:`~gaitopt.errors.UserError`: the commands' ``--no-build``).

    Examples
    --------
    >>> with builds_allowed(False):
    ...     get_table(Swimmer(hinge_gap=2.345))
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: no shipped or cached table for this swimmer ...
    """
    before = _BUILDS["allowed"]
    _BUILDS["allowed"] = bool(allowed)
    try:
        yield
    finally:
        _BUILDS["allowed"] = before


def cache_path(key: str) -> Path:
    """The cache file of the table with key ``key`` (:func:`gaitopt.surrogate.table.table_key`)."""
    return cache_dir() / f"table-{key[:20]}.npz"


def _file_key(path: Path) -> str | None:
    """The key stored in a table file, None if unreadable."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return str(z["key"])
    except Exception:
        return None


def shipped_table_path(swimmer: Swimmer, theta_range=DEFAULT_RANGE, step: float = DEFAULT_STEP) -> Path | None:
    """The shipped table file for this swimmer and grid, if one exists: the file whose stored key
    matches, or the one shipped for this swimmer (:data:`SHIPPED`) even if it cannot be read, so
    that loading it reports why (a truncated file is reported like a corrupt one)."""
    key = table_key(swimmer, theta_range, step)
    for name, spec in SHIPPED.items():
        path = DATA_DIR / name
        if path.is_file() and (_file_key(path) == key or table_key(Swimmer(**spec)) == key):
            return path
    return None


def _build_line(swimmer: Swimmer, theta_range, step: float, workers: int | None, executor) -> str:
    """What a build of this table is and about how long it takes (the announcement and the refusal)."""
    sec = estimate_build_seconds(swimmer, theta_range, step, workers if executor is None else None)
    sw = swimmer
    return (f"no shipped or cached table for this swimmer ({sw.links} links, {sw.hydrodynamics}, a={sw.a:g}, "
            f"a/b={sw.aspect_ratio:g}, hinge gap={sw.hinge_gap:g}, clearance={sw.clearance:g}): "
            f"building one takes about {sec:.0f} s")


def get_table(
    swimmer: Swimmer,
    theta_range=None,
    step: float | None = None,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    progress: bool = True,
) -> Table:
    """The table of ``swimmer``: shipped, else cached, else built (with progress) and cached.

    Parameters
    ----------
    swimmer
        The body.
    theta_range, step
        Grid (defaults :data:`DEFAULT_RANGE`, :data:`DEFAULT_STEP`).
    workers, executor, progress
        For a build, see :func:`gaitopt.surrogate.sampling.sample_physics`.

    A shipped or cached file that is unreadable, fails its checksum or has another key is
    reported with a warning and rebuilt.  A build is announced on stderr with its estimated time;
    inside :func:`builds_allowed` ``(False)`` it is refused with a one-line
    :class:`~gaitopt.errors.UserError`; the cache folder is checked before the build.

    Examples
    --------
    >>> tab = get_table(Swimmer())  # the shipped three-link table
    >>> tab.surrogate().connection([0.3, -0.4]).shape
    (3, 2)
    """
    theta_range = DEFAULT_RANGE if theta_range is None else theta_range
    step = DEFAULT_STEP if step is None else step
    key = table_key(swimmer, theta_range, step)
    shipped = shipped_table_path(swimmer, theta_range, step)
    if shipped is not None:
        try:
            return Table.load(shipped, key)
        except TableFileError as err:
            warnings.warn(f"shipped table not usable, building instead: {err}", stacklevel=2)
    path = cache_path(key)
    if path.is_file():
        try:
            return Table.load(path, key)
        except TableFileError as err:
            warnings.warn(f"cached table rebuilt: {err}", stacklevel=2)
    line = _build_line(swimmer, theta_range, step, workers, executor)
    if not _BUILDS["allowed"]:
        raise UserError(f"{line}; refused: table builds are switched off here (no-build); build it first (gaitopt table build)")
    cache_dir(writable=True)
    print(f"gaitopt: {line} (cached for next time in {cache_dir()})", file=sys.stderr, flush=True)
    tab = build_table(swimmer, theta_range, step, workers=workers, executor=executor, progress=progress)
    tab.save(path)
    tab.meta["path"] = str(path)
    return tab


def list_tables() -> list[dict]:
    """Shipped and cached table files with a summary of each (or the reason it is unusable)."""
    rows = []
    files = [("shipped", DATA_DIR / n) for n in SHIPPED if (DATA_DIR / n).is_file()]
    d = cache_dir()
    if d.is_dir():
        files += [("cached", p) for p in sorted(d.glob("table-*.npz"))]
    for kind, path in files:
        row = {"kind": kind, "path": str(path), "size_mb": round(path.stat().st_size / 2**20, 2)}
        try:
            tab = Table.load(path)
        except TableFileError as err:
            row["status"] = f"unusable: {err}"
            rows.append(row)
            continue
        m = tab.meta
        sw = tab.swimmer
        row.update(
            status="ok",
            swimmer=f"{sw.links} links, {sw.hydrodynamics}, a={sw.a:g}, a/b={sw.aspect_ratio:g}, hinge gap={sw.hinge_gap:g}, clearance={sw.clearance:g}, tol={sw.tol:g}",
            grid=f"[{m['grid']['range'][0]:g}, {m['grid']['range'][1]:g}]^2 step {m['grid']['actual_step']:.4g} ({m['grid']['shape'][0]}x{m['grid']['shape'][1]})"
            + "".join(f" + patch {p['shape'][0]}x{p['shape'][1]}" for p in m.get("patches", [])),
            valid_fraction=round(m["valid_fraction"], 4),
            build_seconds=round(m.get("build_seconds", float("nan")), 1),
            accuracy=m.get("accuracy"),
            up_to_date=m["key"] == table_key(sw, m["grid"]["range"], m["grid"]["step"]),
        )
        rows.append(row)
    return rows



def surrogate_for(swimmer: Swimmer, **get_table_kwargs) -> Surrogate:
    """The table surrogate of ``swimmer``: ``get_table(swimmer, **get_table_kwargs).surrogate()``.

    Examples
    --------
    >>> surrogate_for(Swimmer()).connection([0.3, -0.4]).shape  # the shipped three-link table
    (3, 2)
    """
    return get_table(swimmer, **get_table_kwargs).surrogate()

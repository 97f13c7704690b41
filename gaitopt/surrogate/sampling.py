"""Direct-BEM samples of A, gamma, M_r and exact pair distances at many shapes, in chunks, here or on any executor, with progress.

:func:`run_tasks` runs a *task* on each of fixed chunks of shapes (:data:`CHUNK` shapes; the
same chunks whatever runs them, so a build on a cluster equals the serial build bit for bit):
here, on the worker processes of :func:`gaitopt.surrogate.executors.open_executor`
or on any :class:`concurrent.futures.Executor` (a Dask cluster's ``client.get_executor()``), with
a progress bar on stderr for anything over a second.  The tasks: :func:`physics_task` (the
connection, its exact shape derivatives for the curvature (eq. 4.2) and the reduced metric, from
one BEM solve per shape, BLAS threads 1) behind :func:`sample_physics`, and
:func:`distance_task` (exact signed distances of one link pair) behind :func:`sample_distances`
and :func:`sample_pair_distances` (several pairs and point sets as one batch: no barrier between them).
"""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.io.progress import Progress
from gaitopt.physics import se2
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.executors import open_executor

#: shapes per BEM task
CHUNK = 48
#: shapes per distance task (a multiple of the distance solver's block,
#: ``gaitopt.physics.distance.CHUNK``, so that chunking does not change its blocks)
DISTANCE_CHUNK = 2048

#: a task: ``task(swimmer, points (k, 2)) -> (A (k, 3, 2), gamma (k, 3), M_r (k, 2, 2))``
Task = Callable[[Swimmer, NDArray], tuple[NDArray, NDArray, NDArray]]


def physics_task(swimmer: Swimmer, points: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """BEM connection, curvature (eq. 4.2) and reduced metric at each shape (the default task, BLAS threads 1).

    One BEM solve per shape serves all three
    (:meth:`~gaitopt.physics.swimmer.Swimmer.connection_and_derivatives` with ``metric=True``).

    Examples
    --------
    >>> A, G, M = physics_task(Swimmer(hydrodynamics="decoupled"), np.array([[0.1, 0.2]]))
    >>> A.shape, G.shape, M.shape
    ((1, 3, 2), (1, 3), (1, 2, 2))
    """
    from threadpoolctl import threadpool_limits

    n = len(points)
    A = np.empty((n, 3, 2))
    G = np.empty((n, 3))
    M = np.empty((n, 2, 2))
    with threadpool_limits(limits=1):
        for k, th in enumerate(points):
            a, d1, d2, M[k] = swimmer.connection_and_derivatives(th, check=False, metric=True)
            A[k] = a
            G[k] = se2.curvature(a, d1, d2)  # eq. (4.2)-(4.3), as Swimmer.curvature
    return A, G, M


def distance_task(swimmer: Swimmer, points: NDArray, pair: tuple[int, int]) -> NDArray:
    """Exact signed distance of links ``pair`` at shapes ``points`` (k, 2) (:meth:`Swimmer.link_distances`).

    Examples
    --------
    >>> distance_task(Swimmer(hydrodynamics="decoupled"), np.zeros((1, 2)), (1, 3)).round(9).tolist()
    [4.0]
    """
    return swimmer.link_distances(points, [tuple(pair)])[:, 0]


def run_tasks(calls: list[tuple[Callable, tuple, Callable, int]], executor: cf.Executor | None, bar: Progress) -> None:
    """Run each ``(fn, args, store, size)`` of ``calls`` as ``store(fn(*args))``, here or all
    submitted at once to ``executor`` (no barrier between them); ``bar`` counts the sizes.
    On an error the tasks not yet started are cancelled."""
    if executor is None:
        for fn, args, store, size in calls:
            store(fn(*args))
            bar.update(size)
        return
    futures = {executor.submit(fn, *args): (store, size) for fn, args, store, size in calls}
    try:
        for fut in cf.as_completed(futures):
            store, size = futures[fut]
            store(fut.result())
            bar.update(size)
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise


def _chunk_calls(task: Callable, swimmer: Swimmer, points: NDArray, outputs: tuple[NDArray, ...], chunk: int, *extra) -> list:
    """The calls of :func:`run_tasks` for ``task(swimmer, points[chunk], *extra)`` on fixed chunks of
    ``points``, storing the results (arrays or a tuple of them) into ``outputs`` (first axis: the shapes)."""
    calls = []
    for i in range(0, len(points), chunk):
        idx = np.arange(i, min(i + chunk, len(points)))

        def store(res, idx=idx) -> None:
            for out, r in zip(outputs, res if isinstance(res, tuple) else (res,)):
                out[idx] = r

        calls.append((task, (swimmer, points[idx], *extra), store, idx.size))
    return calls


def sample_physics(
    swimmer: Swimmer,
    points: ArrayLike,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    progress: bool = True,
    label: str = "BEM samples",
    task: Task = physics_task,
) -> tuple[NDArray, NDArray, NDArray]:
    """Direct-BEM ``A``, ``gamma``, ``M_r`` at shapes (K, 2), in parallel.

    Parameters
    ----------
    workers
        Worker processes when no ``executor`` is given (default: all cores; 1 runs here), a pool
        for this call (:func:`gaitopt.surrogate.executors.open_executor`).
    executor
        Any :class:`concurrent.futures.Executor` (e.g. ``dask.distributed.Client.get_executor()``);
        tasks are chunks of :data:`CHUNK` shapes sent with the swimmer, results come back as arrays.
    progress
        Progress bar on stderr (shown after one second).
    label
        The progress bar's label.
    task
        What runs on each chunk (default :func:`physics_task`); a module-level function, so that
        worker processes can unpickle it.

    Examples
    --------
    >>> A, G, M = sample_physics(Swimmer(hydrodynamics="decoupled"), [[0.1, 0.2]], workers=1, progress=False)
    >>> A.shape, G.shape, M.shape
    ((1, 3, 2), (1, 3), (1, 2, 2))
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    K = len(pts)
    out = (np.empty((K, 3, 2)), np.empty((K, 3)), np.empty((K, 2, 2)))
    if K == 0:
        return out
    bar = Progress(K, label, progress)
    try:
        calls = _chunk_calls(task, swimmer, pts, out, CHUNK)
        if executor is not None:
            run_tasks(calls, executor, bar)
        else:
            with open_executor(workers=workers if K > CHUNK else 1) as ex:
                run_tasks(calls, ex, bar)
    finally:
        bar.close()
    return out


def sample_distances(
    swimmer: Swimmer,
    points: ArrayLike,
    pair: tuple[int, int],
    executor: cf.Executor | None = None,
    progress: bool = True,
    label: str = "pair distances",
) -> NDArray:
    """Exact signed distances of links ``pair`` at shapes (..., 2), in chunks of
    :data:`DISTANCE_CHUNK` here or on ``executor``; shape (...).

    Examples
    --------
    >>> sample_distances(Swimmer(hydrodynamics="decoupled"), [[0.0, 0.0]], (1, 3), progress=False).round(9).tolist()
    [4.0]
    """
    return sample_pair_distances(swimmer, [(points, pair)], executor, progress, label)[0]


def sample_pair_distances(
    swimmer: Swimmer,
    jobs: list[tuple[ArrayLike, tuple[int, int]]],
    executor: cf.Executor | None = None,
    progress: bool = True,
    label: str = "pair distances",
) -> list[NDArray]:
    """:func:`sample_distances` of several ``(points, pair)`` jobs as one batch of tasks (no
    worker waits for another job to finish); one array per job, shaped like its points (..., 2).

    Examples
    --------
    >>> d = sample_pair_distances(Swimmer(hydrodynamics="decoupled"), [(np.zeros((2, 2)), (1, 3)), ([0.0, 0.0], (1, 2))], progress=False)
    >>> [v.shape for v in d]
    [(2,), ()]
    """
    outs, calls = [], []
    for points, pair in jobs:
        pts = np.asarray(points, dtype=float)
        d = np.empty(pts[..., 0].size)
        calls += _chunk_calls(distance_task, swimmer, pts.reshape(-1, 2), (d,), DISTANCE_CHUNK, tuple(pair))
        outs.append((d, pts.shape[:-1]))
    bar = Progress(sum(c[3] for c in calls), label, progress)
    try:
        run_tasks(calls, executor, bar)
    finally:
        bar.close()
    return [d.reshape(shape) for d, shape in outs]

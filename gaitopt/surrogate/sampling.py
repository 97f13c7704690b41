"""Direct-BEM samples of A, gamma, M_r at many shapes, in parallel worker processes or on any executor, with progress.

:func:`sample_physics` cuts the shapes into chunks of :data:`CHUNK` and runs a *task* on each:
by default :func:`physics_task` (connection, its exact shape derivatives for the curvature
(eq. 4.2) and the reduced metric, BLAS threads 1 per worker via threadpoolctl), in worker
processes (``workers``, default all cores) or on any :class:`concurrent.futures.Executor`, e.g. a
Dask cluster's ``client.get_executor()``; a progress bar on stderr for anything over a second.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.errors import UserError
from gaitopt.io.progress import Progress
from gaitopt.physics import se2
from gaitopt.physics.swimmer import Swimmer

#: shapes per worker task
CHUNK = 24

#: a task: ``task(swimmer, points (k, 2)) -> (A (k, 3, 2), gamma (k, 3), M_r (k, 2, 2))``
Task = Callable[[Swimmer, NDArray], tuple[NDArray, NDArray, NDArray]]


def physics_task(swimmer: Swimmer, points: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """BEM connection, curvature (eq. 4.2) and reduced metric at each shape (the default task, BLAS threads 1).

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
            a, d1, d2 = swimmer.connection_and_derivatives(th, check=False)
            A[k] = a
            G[k] = se2.curvature(a, d1, d2)  # eq. (4.2)-(4.3), as Swimmer.curvature
            M[k] = swimmer.metric(th, check=False)
    return A, G, M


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
        Worker processes when no ``executor`` is given (default: all cores; 1 runs here).
    executor
        Any :class:`concurrent.futures.Executor` (e.g. ``dask.distributed.Client.get_executor()``);
        tasks are chunks of shapes sent with the swimmer, results come back as arrays.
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
    A = np.empty((K, 3, 2))
    G = np.empty((K, 3))
    M = np.empty((K, 2, 2))
    if K == 0:
        return A, G, M
    chunks = [np.arange(i, min(i + CHUNK, K)) for i in range(0, K, CHUNK)]
    bar = Progress(K, label, progress)
    own = None
    if executor is None:
        workers = (os.cpu_count() or 1) if workers is None else int(workers)
        if workers < 1:
            raise UserError(f"workers = {workers!r}: a positive number of processes is allowed")
        if workers > 1 and len(chunks) > 1:
            import multiprocessing as mp

            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
            own = executor = cf.ProcessPoolExecutor(max_workers=min(workers, len(chunks)), mp_context=ctx)
    try:
        if executor is None:
            for idx in chunks:
                A[idx], G[idx], M[idx] = task(swimmer, pts[idx])
                bar.update(idx.size)
        else:
            futures = {executor.submit(task, swimmer, pts[idx]): idx for idx in chunks}
            for fut in cf.as_completed(futures):
                idx = futures[fut]
                A[idx], G[idx], M[idx] = fut.result()
                bar.update(idx.size)
    finally:
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)
        bar.close()
    return A, G, M

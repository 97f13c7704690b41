"""Where a table build's tasks run: here, on local worker processes or on a Dask cluster, behind one :class:`concurrent.futures.Executor`.

:func:`open_executor` is the one place that starts (and stops) the workers of a build; the
build and its samplers (:mod:`gaitopt.surrogate.sampling`) only ever see an executor (or None:
run here), so anything that cuts its work into tasks (table builds now, sweeps and multistart
later) can run on any of them:

* ``workers=1``: no executor, the tasks run in this process;
* ``workers=N``: a :class:`~concurrent.futures.ProcessPoolExecutor` of N processes, started
  once for the whole build (fork where available), BLAS threads limited to 1 in each;
* ``dask_workers=N``: a ``distributed.LocalCluster`` of N single-threaded worker processes,
  started and closed here;
* ``scheduler="tcp://HOST:8786"``: an existing Dask cluster (``dask-scheduler`` and
  ``dask-worker`` processes, or dask-jobqueue on SLURM/PBS: docs/tables-and-surrogate.md); the
  connection attempt is bounded by :data:`CONNECT_TIMEOUT`, a scheduler that does not answer is
  a one-line :class:`~gaitopt.errors.UserError`.

On Dask, tasks are submitted with ``retries=`` :data:`RETRIES`, and the scheduler re-runs the
tasks of a worker that dies, so a build survives a lost worker (tests/surrogate/test_executors.py).
Dask is optional: ``pip install "gaitopt[dask]"``.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing as mp
import os
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager

from gaitopt.errors import UserError

#: seconds to wait for a Dask scheduler to answer before giving up
CONNECT_TIMEOUT = 10.0
#: times a Dask task is re-run after an error in it
RETRIES = 2


def limit_blas_threads() -> None:
    """Worker initialiser: one BLAS thread per process (the tasks are many small dense solves).

    Examples
    --------
    >>> limit_blas_threads()
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)


def _distributed():
    """The ``distributed`` package, or a one-line error naming the extra to install."""
    try:
        import distributed
    except ImportError:
        raise UserError('Dask is not installed: pip install "gaitopt[dask]" (dask and distributed)') from None
    return distributed


def describe(executor: cf.Executor | None, workers: int | None = None) -> str:
    """A short description of where tasks run, for progress lines and table metadata.

    Examples
    --------
    >>> describe(None), describe(None, 1), describe(None, 4)
    ('1 process', '1 process', '4 processes')
    """
    if executor is None:
        n = 1 if workers is None else workers
        return f"{n} process" + ("es" if n != 1 else "")
    return type(executor).__name__


@contextmanager
def open_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    dask_workers: int | None = None,
) -> Iterator[cf.Executor | None]:
    """The executor of a build (module docstring); None means: run the tasks in this process.

    Parameters
    ----------
    workers
        Local worker processes (default: all cores); 1 runs here.  Ignored with Dask.
    scheduler
        Address of a running Dask scheduler, e.g. ``"tcp://10.0.0.5:8786"``.
    dask_workers
        Start a local Dask cluster of this many worker processes (closed on exit).

    Examples
    --------
    >>> with open_executor(workers=1) as ex:
    ...     print(ex)
    None
    """
    if scheduler is not None and dask_workers is not None:
        raise UserError("scheduler and dask_workers: give one of them (an existing cluster or a local one), not both")
    if scheduler is not None or dask_workers is not None:
        with _dask_executor(scheduler, dask_workers) as ex:
            yield ex
        return
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n < 1:
        raise UserError(f"workers = {workers!r}: a positive number of processes is allowed")
    if n == 1:
        yield None
        return
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=limit_blas_threads)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def _dask_executor(scheduler: str | None, dask_workers: int | None) -> Iterator[cf.Executor]:
    """A Dask client's executor: on the cluster at ``scheduler`` or on a new local one."""
    distributed = _distributed()
    with ExitStack() as stack:
        if scheduler is not None:
            try:
                client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
            except Exception as err:  # OSError/TimeoutError (no answer), ValueError (malformed address)
                detail = " ".join(str(err).split())[:160]
                raise UserError(
                    f"scheduler = {scheduler!r}: no Dask scheduler answered within {CONNECT_TIMEOUT:g} s "
                    f"({type(err).__name__}: {detail}); allowed: the address of a running scheduler, e.g. tcp://HOST:8786"
                ) from None
        else:
            if int(dask_workers) < 1:
                raise UserError(f"dask_workers = {dask_workers!r}: a positive number of worker processes is allowed")
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=int(dask_workers), threads_per_worker=1, processes=True,
                    dashboard_address=":0", silence_logs=logging.ERROR,
                )
            )
            client = distributed.Client(cluster, set_as_default=False)
        stack.callback(client.close)
        yield client.get_executor(pure=False, retries=RETRIES)

"""Local worker pools that behave on Ctrl-C: workers ignore it, die with their parent and are terminated at once.

:func:`worker_pool` is the one process pool of the package (the multistart's starts,
:mod:`gaitopt.optimal.multistart`, and a sweep's chains, :mod:`gaitopt.optimal.sweep`):
its workers ignore SIGINT (the parent handles it), exit when the parent dies, even by
``kill -9`` (:func:`die_with_parent`), and on an interrupt or any error the pool is terminated,
not waited for (a solve runs for minutes), and the exception propagates.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: Linux prctl option: the signal a process receives when its parent dies
PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int, poll_s: float = 1.0) -> None:
    """Make this (worker) process exit when the process ``parent`` dies, even by ``kill -9``.

    On Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` has the kernel kill it; everywhere a daemon
    thread also polls ``os.getppid()`` every ``poll_s`` seconds and exits when the parent changed.

    Examples
    --------
    >>> die_with_parent(os.getppid())  # doctest: +SKIP
    """
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    if os.getppid() != parent:  # the parent died before the prctl
        os._exit(1)
    threading.Thread(target=watch, name="gaitopt-parent-watch", daemon=True).start()


def pool_context():
    """The multiprocessing context of the pools: ``fork`` where available (workers inherit built objects), else ``spawn``."""
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


def _init(parent: int, initializer: Callable | None, initargs: tuple) -> None:
    """Worker start: ignore Ctrl-C (the parent handles it), die with the parent, then ``initializer(*initargs)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)
    if initializer is not None:
        initializer(*initargs)


@contextmanager
def worker_pool(workers: int, initializer: Callable | None = None, initargs: tuple = ()) -> Iterator:
    """A process pool of ``workers`` (:func:`pool_context`) whose workers ignore Ctrl-C and die with this process.

    Use its ``imap_unordered``/``apply_async`` inside the block; when the block ends normally the
    pool is closed and joined; on Ctrl-C (or any error) it is terminated at once and the
    exception propagates.

    Examples
    --------
    >>> with worker_pool(2) as pool:  # doctest: +SKIP
    ...     sorted(pool.imap_unordered(abs, [-1, -2]))
    [1, 2]
    """
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None  # workers start ignoring Ctrl-C
    try:
        pool = pool_context().Pool(workers, _init, (os.getpid(), initializer, initargs))
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    try:
        yield pool
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()

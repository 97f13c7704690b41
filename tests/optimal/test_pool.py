"""The one worker pool: results come back, the initializer runs in each worker, workers ignore Ctrl-C,
and a task's error propagates with the pool terminated."""

from __future__ import annotations

import os
import signal
from multiprocessing.pool import TERMINATE

import pytest

from gaitopt.optimal.pool import worker_pool

_STATE: dict = {}


def _remember(value) -> None:
    _STATE["value"] = value


def _report(_) -> tuple:
    return _STATE.get("value"), signal.getsignal(signal.SIGINT) == signal.SIG_IGN, os.getpid()


def _fail(x):
    raise RuntimeError(f"task {x} failed")


def test_initializer_runs_and_workers_ignore_ctrl_c():
    with worker_pool(2, _remember, ("given",)) as pool:
        out = list(pool.imap_unordered(_report, range(4)))
    assert {(v, ignored) for v, ignored, _ in out} == {("given", True)}
    assert all(pid != os.getpid() for *_, pid in out)
    assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN  # this process handles Ctrl-C again


def test_a_task_error_propagates_and_the_pool_is_terminated():
    with pytest.raises(RuntimeError, match="task 1 failed"):
        with worker_pool(2) as pool:
            list(pool.imap_unordered(_fail, [1]))
    assert pool._state == TERMINATE  # terminated (not closed and waited for)

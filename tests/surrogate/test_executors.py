"""Where a build's tasks run: local processes and a real Dask LocalCluster (bit-for-bit equal to the
serial build, surviving a killed worker), and the one-line errors of a wrong scheduler."""

from __future__ import annotations

import logging
import os
import signal

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.cli import main
from gaitopt.errors import UserError
from gaitopt.surrogate import executors
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.executors import RETRIES, open_executor
from gaitopt.surrogate.sampling import physics_task, sample_physics
from gaitopt.surrogate.table import Table

distributed = pytest.importorskip("distributed")

DEC = Swimmer(hydrodynamics="decoupled")
#: a small table: coupled (so the BEM runs on the workers) and quick
SMALL = dict(theta_range=(-2.0, 2.0), step=0.5, patches=False, progress=False)


@pytest.fixture(scope="module")
def dask_executor():
    """A real two-process Dask cluster (one thread each) and its executor, as open_executor makes."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=logging.ERROR) as cluster, distributed.Client(cluster, set_as_default=False) as client:
        yield client.get_executor(pure=False, retries=RETRIES)


@pytest.fixture(scope="module")
def serial_small():
    return build_table(Swimmer(), workers=1, **SMALL)


def _same(a: Table, b: Table) -> None:
    for name in ("A", "gamma", "metric", "valid", "computed"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.distance_samples.keys() == b.distance_samples.keys()
    for k in a.distance_samples:
        np.testing.assert_array_equal(a.distance_samples[k], b.distance_samples[k])


def test_dask_build_equals_serial_bit_for_bit(dask_executor, serial_small):
    tab = build_table(Swimmer(), executor=dask_executor, **SMALL)
    _same(tab, serial_small)
    assert tab.meta["executor"] == "ClientExecutor" and tab.meta["key"] == serial_small.meta["key"]


def test_local_process_pool_equals_serial(serial_small):
    _same(build_table(Swimmer(), workers=2, **SMALL), serial_small)


def _killer(marker: str):
    """A task that kills its worker process the first time it runs in one (``marker`` records it)."""
    parent = os.getpid()

    def task(swimmer, points):
        if os.getpid() == parent:  # never the test process itself
            raise RuntimeError("the task ran in the test process")
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return physics_task(swimmer, points)
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)

    return task


def test_killed_worker_is_retried_and_the_table_is_complete(dask_executor, serial_small, tmp_path):
    marker = str(tmp_path / "killed")
    task = _killer(marker)

    def sampler(swimmer, points, workers, executor, progress, label):
        return sample_physics(swimmer, points, workers, executor, progress, label, task=task)

    tab = build_table(Swimmer(), executor=dask_executor, sampler=sampler, **SMALL)
    assert os.path.exists(marker)  # a worker was killed mid-build ...
    _same(tab, serial_small)  # ... and its task re-run: every node is there, equal to the serial build
    assert np.isfinite(tab.A).all()


def test_wrong_scheduler_is_one_line_exit_2(monkeypatch, capsys, cache, tmp_path):
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 2.0)
    rc = main(["table", "build", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--quiet",
               "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "t.npz")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("gaitopt: error: scheduler = 'tcp://127.0.0.1:9'")
    assert "Traceback" not in err and not (tmp_path / "t.npz").exists()
    rc = main(["table", "build", "--decoupled", "--quiet", "--scheduler", "not an address", "--out", str(tmp_path / "t.npz")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "scheduler" in err


def test_cli_dask_workers_builds_the_same_table(tmp_path, capsys, cache):
    opts = ["table", "build", "--decoupled", "--range", "-2.9", "2.9", "--step", "0.4", "--quiet", "--out"]
    assert main([*opts, str(tmp_path / "serial.npz"), "--workers", "1"]) == 0
    assert main([*opts, str(tmp_path / "dask.npz"), "--dask-workers", "2"]) == 0
    assert "table written" in capsys.readouterr().out
    _same(Table.load(tmp_path / "dask.npz"), Table.load(tmp_path / "serial.npz"))


def test_open_executor_options():
    with open_executor(workers=1) as ex:
        assert ex is None
    with pytest.raises(UserError, match="not both"), open_executor(scheduler="tcp://127.0.0.1:9", dask_workers=2):
        pass
    with pytest.raises(UserError, match="workers = 0"), open_executor(workers=0):
        pass

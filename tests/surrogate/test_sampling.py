"""Parallel BEM sampling (serial, worker pool, any executor) and its progress bar."""

from __future__ import annotations

import concurrent.futures as cf
import io

import numpy as np

from gaitopt import Swimmer
from gaitopt.io import progress
from gaitopt.io.progress import Progress
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.sampling import CHUNK, physics_task, sample_physics

DEC = Swimmer(hydrodynamics="decoupled")


def test_executor_equals_serial(tiny_options):
    th = np.random.default_rng(0).uniform(-1.5, 1.5, (60, 2))
    ser = sample_physics(DEC, th, workers=1, progress=False)
    with cf.ProcessPoolExecutor(max_workers=2) as ex:
        par = sample_physics(DEC, th, executor=ex, progress=False)
    for a, b in zip(ser, par):
        np.testing.assert_array_equal(a, b)
    # a whole (tiny) table through an executor equals the serial build
    with cf.ProcessPoolExecutor(max_workers=2) as ex:
        tab = build_table(DEC, theta_range=(-2.9, 2.9), step=0.4, executor=ex, progress=False)
    ref = build_table(DEC, **tiny_options)
    np.testing.assert_array_equal(tab.A, ref.A)
    np.testing.assert_array_equal(tab.gamma, ref.gamma)
    assert tab.meta["executor"] == "ProcessPoolExecutor"


def test_workers_pool_equals_serial():
    th = np.random.default_rng(1).uniform(-1.5, 1.5, (50, 2))
    ser = sample_physics(DEC, th, workers=1, progress=False)
    par = sample_physics(DEC, th, workers=2, progress=False)
    for a, b in zip(ser, par):
        np.testing.assert_array_equal(a, b)


def test_task_hook_and_default_task():
    n = CHUNK + 6
    th = np.random.default_rng(2).uniform(-1.5, 1.5, (n, 2))
    calls = []

    def task(swimmer, points):
        calls.append(len(points))
        return physics_task(swimmer, points)

    for a, b in zip(sample_physics(DEC, th, workers=1, progress=False, task=task), physics_task(DEC, th)):
        np.testing.assert_array_equal(a, b)
    assert sum(calls) == n and len(calls) == 2


def test_progress_bar(monkeypatch):
    clock = iter(np.arange(0.0, 100.0, 0.7))
    monkeypatch.setattr(progress.time, "perf_counter", lambda: float(next(clock)))
    out = io.StringIO()
    bar = Progress(10, "demo", stream=out)
    for _ in range(10):
        bar.update()
    bar.close()
    text = out.getvalue()
    assert "demo: " in text and "100%" in text and "done" in text
    out2 = io.StringIO()
    quiet = Progress(10, "demo", enabled=False, stream=out2)
    quiet.update(10)
    quiet.close()
    assert out2.getvalue() == ""

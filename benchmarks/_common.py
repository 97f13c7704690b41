"""Shared benchmark helpers: timing (medians of repeats), machine description, the reference connection."""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from anywhere: use this checkout's gaitopt
    sys.path.insert(0, str(ROOT))

from gaitopt.physics.swimmer import Swimmer  # noqa: E402
from gaitopt.surrogate import store  # noqa: E402


def median_time(fn: Callable[[], object], repeats: int = 5, warmup: int = 1, min_time: float = 0.0) -> dict:
    """Median wall time of ``fn()`` over ``repeats`` runs after ``warmup`` untimed ones.

    When ``min_time`` > 0 each timed run calls ``fn`` as often as needed to last at least
    ``min_time`` seconds (the per-call time is reported), which steadies sub-millisecond timings.

    Returns ``{"median_s", "min_s", "max_s", "cpu_median_s", "runs", "calls_per_run"}``; ``cpu_median_s``
    is the median process CPU time (``time.process_time``), which other jobs on a shared machine
    inflate much less than the wall time (this process only: not for worker pools).

    Examples
    --------
    >>> median_time(lambda: sum(range(100)), repeats=3)["runs"]
    3
    """
    for _ in range(warmup):
        fn()
    calls = 1
    if min_time > 0:
        t0 = time.perf_counter()
        fn()
        one = max(time.perf_counter() - t0, 1e-7)
        calls = max(1, int(np.ceil(min_time / one)))
    samples, cpu = [], []
    for _ in range(max(1, repeats)):
        c0 = time.process_time()
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / calls)
        cpu.append((time.process_time() - c0) / calls)
    return {
        "median_s": statistics.median(samples),
        "cpu_median_s": statistics.median(cpu),
        "min_s": min(samples),
        "max_s": max(samples),
        "runs": len(samples),
        "calls_per_run": calls,
    }


def shipped_table(swimmer: Swimmer):
    """The shipped table of ``swimmer``; raises instead of building one (a build takes many minutes)."""
    if store.shipped_table_path(swimmer) is None:
        raise RuntimeError(
            "no shipped table in gaitopt/data matches this swimmer and the current table/BEM code "
            "(rebuild it: gaitopt table build --links 3 ...); the benchmarks do not build tables"
        )
    return store.get_table(swimmer, progress=False)


def rel_error(A: NDArray, A_ref: NDArray) -> float:
    """``max |A - A_ref| / max |A_ref|`` (the convention of the table accuracy report, issue 3)."""
    return float(np.max(np.abs(np.asarray(A) - A_ref)) / np.max(np.abs(A_ref)))


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict:
    """CPU, cores, load, BLAS libraries and threading, and library versions."""
    import casadi
    import scipy
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS so threadpoolctl sees it)
    from threadpoolctl import threadpool_info

    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count()
    blas = [
        {k: d.get(k) for k in ("internal_api", "version", "threading_layer", "architecture", "num_threads", "prefix")}
        for d in threadpool_info()
    ]
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "cores_available": affinity,
        "load_average_1_5_15": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "casadi": casadi.__version__,
        "blas": blas,
        "env_threads": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")},
    }

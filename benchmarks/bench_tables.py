"""Part 2: wall time to build the shipped three-link table, serial and with all cores, and the LU floor.

A full build samples the BEM at tens of thousands of shapes, too long to repeat inside a
benchmark run on a shared machine.  So the build is **timed on a representative subset and
extrapolated**, with everything except the BEM samples measured for real:

1. :func:`gaitopt.surrogate.build.build_table` runs for real on the shipped table's grid (masks, smooth
   fill, error estimate, refinement patches, pair distances: all of it), except that its sampler (all
   of its BEM work, :func:`gaitopt.surrogate.sampling.sample_physics` by default) is replaced through
   its ``sampler`` argument by an interceptor.  Each intercepted call returns the
   values of the shipped table's base spline at the requested shapes (exact at the base nodes,
   so the build finds the same refinement patches), and times the real BEM sampling, with the
   requested ``workers``, on two random subsets of the requested shapes (``m/2`` and ``m``).
2. The BEM time of each call is extrapolated linearly from the two subset timings
   (``intercept + slope * n``: the intercept is the worker-pool start-up, the slope the cost per
   shape), and added to the measured time of everything else.

The subsets are timed with ``workers=1`` and with all cores, interleaved within each call.  ``--quick`` does the same on a
coarser grid without refinement patches (so its totals are not the shipped table's).

The floor: at each subset shape, one dense LU factorisation and solve of the BEM's collocation
matrix size (``scipy.linalg.lu_factor`` + ``lu_solve`` with ``3 K`` right-hand sides, random
matrix of the same size), against the measured cost of one table entry (``A``, its exact shape
derivatives for ``gamma``, and ``M_r``) and of one connection alone.
"""

from __future__ import annotations

import os
import time

import numpy as np
import scipy.linalg as sla
from _common import median_time, shipped_table

from gaitopt.physics.bem import auto_terms
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.sampling import physics_task, sample_physics
from gaitopt.surrogate.splines import Surrogate

QUICK_STEP = 0.16
SUBSET_FULL = 400
SUBSET_QUICK = 96  # at least 2 chunks of sampling.CHUNK per timed subset, so the pool is used
FLOOR_SHAPES_FULL = 60
FLOOR_SHAPES_QUICK = 6


class _Interceptor:
    """The ``sampler`` of a build (in place of ``sample_physics``): model values + timed BEM subsets.

    Each call times the real BEM sampling on two random subsets of the requested shapes, once
    per worker count, interleaved (serial and parallel see the same shapes and the same load).
    """

    def __init__(self, real, model: Surrogate, subset: int, worker_counts, rng: np.random.Generator) -> None:
        self.real, self.model, self.subset, self.rng = real, model, subset, rng
        self.worker_counts = list(worker_counts)
        self.calls: list[dict] = []
        self.inside_s = 0.0

    def __call__(self, swimmer, points, workers=None, executor=None, progress=True, label=""):
        t0 = time.perf_counter()
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(pts)
        m2 = min(self.subset, n)
        m1 = max(1, m2 // 2)
        pick = self.rng.permutation(n)
        sizes = ((m1, pick[:m1]), (m2, pick[m1 : m1 + m2] if n >= m1 + m2 else pick[:m2]))
        timings = {w: [] for w in self.worker_counts}
        for m, sel in sizes:
            for w in self.worker_counts:
                t = time.perf_counter()
                self.real(swimmer, pts[sel], workers=w, progress=False)
                timings[w].append((m, time.perf_counter() - t))
        call = {"label": label, "shapes": n, "subset_sizes": [m1, m2], "sample": pts[pick[:m2]], "by_workers": {}}
        for w, ((a, ta), (b, tb)) in timings.items():
            slope = (tb - ta) / (b - a) if b > a else tb / b
            intercept = max(ta - slope * a, 0.0)
            if slope <= 0:  # noise: fall back to the plain mean cost
                slope, intercept = tb / b, 0.0
            call["by_workers"][w] = {"subset_s": [ta, tb], "per_shape_ms": 1e3 * slope, "startup_s": intercept,
                                     "estimated_s": intercept + slope * n}
        self.calls.append(call)
        out = (self.model.connection(pts), self.model.curvature(pts), self.model.metric(pts))
        self.inside_s += time.perf_counter() - t0
        return out


def _stubbed_build(sw: Swimmer, shipped, theta_range, step, worker_counts, subset: int, seed: int,
                   patches: bool = True) -> dict:
    """One real build with intercepted BEM sampling; estimates for every worker count."""
    model = Surrogate(shipped.theta1, shipped.theta2, shipped.A, shipped.gamma, shipped.metric)
    stub = _Interceptor(sample_physics, model, subset, worker_counts, np.random.default_rng(seed))
    t0 = time.perf_counter()
    tab = build_table(sw, theta_range, step, workers=1, progress=False, patches=patches, sampler=stub)
    wall = time.perf_counter() - t0
    if not stub.calls:
        raise RuntimeError("build_table no longer samples through its sampler: update bench_tables.py")
    other = wall - stub.inside_s  # masks, fill, error estimate, patches' geometry, pair distances
    n = sum(c["shapes"] for c in stub.calls)
    runs = {}
    for w in worker_counts:
        bem = sum(c["by_workers"][w]["estimated_s"] for c in stub.calls)
        runs[w] = {
            "workers": w,
            "other_phases_s": other,
            "bem_estimated_s": bem,
            "bem_shapes": n,
            "full_table_s": other + bem,
            "ms_per_valid_shape": 1e3 * bem / max(n, 1),
            "calls": [{"label": c["label"], "shapes": c["shapes"], "subset_sizes": c["subset_sizes"],
                       **c["by_workers"][w]} for c in stub.calls],
        }
    return {"runs": runs, "wall_s": wall, "samples": np.concatenate([c["sample"] for c in stub.calls]), "table": tab}


def floor(sw: Swimmer, shapes, repeats: int) -> dict:
    """Median LU floor, table-entry and connection cost at ``shapes`` (serial)."""
    rng = np.random.default_rng(1)
    lu_ms, entry_ms, conn_ms, sizes = [], [], [], []
    task = physics_task  # the table's own per-shape work (A, dA, M_r)
    for th in shapes:
        nk = auto_terms(sw.ellipses(th), sw.tol)
        n = sum(2 * k + 1 for k in nk)
        sizes.append(n)
        M = rng.standard_normal((n, n)) + n * np.eye(n)
        R = rng.standard_normal((n, 3 * sw.links))
        lu_ms.append(1e3 * median_time(lambda M=M, R=R: sla.lu_solve(sla.lu_factor(M, check_finite=False), R,
                                                                     check_finite=False),
                                       repeats=repeats, min_time=0.01)["median_s"])
        entry_ms.append(1e3 * median_time(lambda th=th: task(sw, np.array([th])), repeats=repeats, min_time=0.01)["median_s"])
        conn_ms.append(1e3 * median_time(lambda th=th: sw.connection(th, check=False), repeats=repeats,
                                         min_time=0.01)["median_s"])
    lu, entry, conn = (float(np.mean(v)) for v in (lu_ms, entry_ms, conn_ms))
    return {
        "shapes": len(shapes),
        "median_unknowns": float(np.median(sizes)),
        "rhs": 3 * sw.links,
        "lu_ms": lu,
        "entry_ms": entry,
        "connection_ms": conn,
        "ratio": entry / lu,
        "connection_ratio": conn / lu,
    }


def run(quick: bool = False, log=print, swimmer: Swimmer | None = None, shipped=None) -> dict:
    """Time the build of the shipped table of ``swimmer`` (default: the paper's three-link body)."""
    sw = Swimmer() if swimmer is None else swimmer
    if shipped is None:
        shipped = shipped_table(sw)
    lo, hi = float(shipped.theta1[0]), float(shipped.theta1[-1])
    step = float(shipped.meta["grid"]["step"])
    build_step = QUICK_STEP if quick else step
    subset = SUBSET_QUICK if quick else SUBSET_FULL
    cores = os.cpu_count() or 1
    log(f"  shipped grid [{lo:g}, {hi:g}] step {step:g}; timing a build at step {build_step:g}")
    # quick: a coarse grid without refinement patches (a patch for so coarse a grid exceeds its size limit)
    res = _stubbed_build(sw, shipped, (lo, hi), build_step, [1, cores], subset, seed=0, patches=not quick)
    serial, par = res["runs"][1], res["runs"][cores]
    tab, samples = res["table"], res["samples"]
    log(f"  serial: {serial['full_table_s']:.1f} s (BEM {serial['bem_estimated_s']:.1f} s for {serial['bem_shapes']} "
        f"shapes, other {serial['other_phases_s']:.1f} s)")
    log(f"  {cores} workers: {par['full_table_s']:.1f} s")
    nfl = FLOOR_SHAPES_QUICK if quick else FLOOR_SHAPES_FULL
    fl = floor(sw, samples[np.random.default_rng(2).permutation(len(samples))[:nfl]], 3 if quick else 5)
    log(f"  floor: LU {fl['lu_ms']:.3f} ms (n~{fl['median_unknowns']:g}); entry {fl['entry_ms']:.3f} ms = {fl['ratio']:.1f}x")
    par["speedup"] = serial["full_table_s"] / par["full_table_s"]
    g = tab.meta["grid"]
    return {
        "grid": {"lo": lo, "hi": hi, "step": build_step, "shipped_step": step, "shape": g["shape"],
                 "points": int(np.prod(g["shape"])), "valid": int(tab.valid.sum()),
                 "patches": len(tab.patches), "computed_nodes": tab.meta["computed_nodes"]},
        "subset": {
            "per_call": subset,
            "how": (f"`build_table` ran for real on the {'coarse quick' if quick else 'shipped'} grid "
                    f"(step {build_step:g}) except the BEM, which was timed on random subsets of {subset // 2} and "
                    f"{subset} of the shapes each sampling call asked for ({serial['bem_shapes']} shapes in all), serial "
                    f"and with {cores} workers interleaved on the same shapes, and extrapolated linearly (pool start-up "
                    "+ cost per shape); everything else is measured (once: those phases run in one process)."),
        },
        "shipped_meta": {k: shipped.meta.get(k) for k in ("build_seconds", "workers", "computed_nodes", "built")},
        "build_wall_s": res["wall_s"],
        "serial": serial,
        "parallel": par,
        "floor": fl,
    }

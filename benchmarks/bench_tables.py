"""Part 2: wall time to build the shipped three-link table from scratch, serial and with all cores, its accuracy, and the LU floor.

Both builds run for real (:func:`gaitopt.surrogate.build.build_table`, the recipe of the shipped
table, ``workers=1`` and then all cores, in the same run, so their ratio is the parallel
speed-up under the same load), and the first one's surrogate is checked against the direct BEM
(:func:`gaitopt.surrogate.accuracy.check_accuracy`).  A third build with the BEM replaced by the
shipped table's spline (through ``build_table``'s ``sampler`` argument) measures everything else
(pair distances, masks, smooth fill, error estimate, patch geometry) and counts the BEM shapes of
each stage: the profile in docs/benchmarks.md.  ``--quick`` does the same on a coarser grid
without refinement patches (so its totals are not the shipped table's).

The floor: at each of a few sampled shapes, one dense LU factorisation and solve of the BEM's collocation
matrix size (``scipy.linalg.lu_factor`` + ``lu_solve`` with ``3 K`` right-hand sides, random
matrix of the same size), against the measured cost of one table entry (``A``, its exact shape
derivatives for ``gamma``, and ``M_r``: one BEM solve) and of one connection alone.
"""

from __future__ import annotations

import os
import time

import numpy as np
import scipy.linalg as sla
from _common import median_time, shipped_table

from gaitopt.physics.bem import auto_terms
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.accuracy import check_accuracy
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.sampling import physics_task
from gaitopt.surrogate.table import bem_swimmer

QUICK_STEP = 0.16
ACCURACY_SAMPLES_FULL = 600
ACCURACY_SAMPLES_QUICK = 12
FLOOR_SHAPES_FULL = 60
FLOOR_SHAPES_QUICK = 6


def _children_cpu() -> float:
    """CPU seconds of the terminated child processes (worker pools) so far."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _profile(sw: Swimmer, shipped, grid: tuple, step: float, patches: bool) -> dict:
    """A build whose BEM is the shipped spline: the time of everything else, and the BEM shapes per stage."""
    model = shipped.surrogate()
    shapes: dict[str, int] = {}
    sample: list = []

    def sampler(swimmer, points, workers=None, executor=None, progress=True, label=""):
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        shapes[label] = shapes.get(label, 0) + len(pts)
        sample.append(pts[:: max(1, len(pts) // 40)])
        return model.connection(pts), model.curvature(pts), model.metric(pts)

    t0 = time.perf_counter()
    build_table(sw, grid, step, workers=1, progress=False, patches=patches, sampler=sampler)
    if not shapes:
        raise RuntimeError("build_table no longer samples through its sampler: update bench_tables.py")
    return {"other_phases_s": time.perf_counter() - t0, "bem_shapes_by_stage": shapes,
            "bem_shapes": sum(shapes.values()), "sample": np.concatenate(sample)}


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
    """Build the shipped table of ``swimmer`` (default: the paper's three-link body) serially and on all cores."""
    sw = Swimmer() if swimmer is None else swimmer
    if shipped is None:
        shipped = shipped_table(sw)
    lo, hi = float(shipped.theta1[0]), float(shipped.theta1[-1])
    step = float(shipped.meta["grid"]["step"])
    build_step = QUICK_STEP if quick else step
    cores = os.cpu_count() or 1
    patches = not quick  # quick: a patch for so coarse a grid exceeds its size limit
    log(f"  shipped grid [{lo:g}, {hi:g}] step {step:g}; building at step {build_step:g}")
    prof = _profile(sw, shipped, (lo, hi), build_step, patches)
    runs, tab = {}, None
    for w in (1, cores):
        t0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu()
        built = build_table(sw, (lo, hi), build_step, workers=w, progress=False, patches=patches)
        wall = time.perf_counter() - t0
        own, workers_cpu = time.process_time() - c0, _children_cpu() - k0
        tab = tab or built
        runs[w] = {"workers": w, "full_table_s": wall, "cpu_this_process_s": own, "cpu_workers_s": workers_cpu,
                   # the wall time on an otherwise idle machine if the workers' CPU time divides evenly
                   "unloaded_estimate_s": own + workers_cpu / w,
                   "other_phases_s": prof["other_phases_s"],
                   "bem_shapes": prof["bem_shapes"], "bem_estimated_s": max(wall - prof["other_phases_s"] / (1 if w == 1 else w), 0.0)}
        runs[w]["ms_per_valid_shape"] = 1e3 * runs[w]["bem_estimated_s"] / max(prof["bem_shapes"], 1)
        log(f"  workers={w}: {wall:.1f} s (CPU: this process {own:.1f} s, workers {workers_cpu:.1f} s)")
    serial, par = runs[1], runs[cores]
    par["speedup"] = serial["full_table_s"] / par["full_table_s"]
    par["unloaded_speedup_estimate"] = serial["unloaded_estimate_s"] / par["unloaded_estimate_s"]
    acc = check_accuracy(tab, samples=ACCURACY_SAMPLES_QUICK if quick else ACCURACY_SAMPLES_FULL, workers=cores, progress=False)
    log(f"  speed-up {par['speedup']:.2f}x; max |dA| / max |A| = {acc['A']['max']:.2e}")
    nfl = FLOOR_SHAPES_QUICK if quick else FLOOR_SHAPES_FULL
    samples = prof["sample"]
    fl = floor(bem_swimmer(sw), samples[np.random.default_rng(2).permutation(len(samples))[:nfl]], 3 if quick else 5)
    log(f"  floor: LU {fl['lu_ms']:.3f} ms (n~{fl['median_unknowns']:g}); entry {fl['entry_ms']:.3f} ms = {fl['ratio']:.1f}x")
    g = tab.meta["grid"]
    return {
        "grid": {"lo": lo, "hi": hi, "step": build_step, "shipped_step": step, "shape": g["shape"],
                 "points": int(np.prod(g["shape"])), "valid": int(tab.valid.sum()),
                 "patches": len(tab.patches), "computed_nodes": tab.meta["computed_nodes"]},
        "subset": {
            "how": (f"both builds ran for real (`build_table`, workers=1 then {cores}, the same run); the non-BEM phases "
                    "were measured once more in a build whose BEM was replaced by the shipped spline (serial), and "
                    "the BEM time is the rest (with all cores: the rest after those phases divided over the workers)."),
        },
        "profile": {k: v for k, v in prof.items() if k != "sample"},
        "accuracy": acc,
        "shipped_meta": {k: shipped.meta.get(k) for k in ("build_seconds", "workers", "computed_nodes", "built")},
        "build_wall_s": serial["full_table_s"] + par["full_table_s"] + prof["other_phases_s"],
        "serial": serial,
        "parallel": par,
        "floor": fl,
    }


def tolerance_study(shapes_per_kind: int = 30, seed: int = 1) -> list[dict]:
    """Error and time per table entry of the BEM at several tolerances, against tol 1e-12, at random
    computed base and patch nodes of the shipped three-link table (how ``TABLE_BEM_TOL`` was chosen)."""
    sw = Swimmer()
    tab = shipped_table(sw)
    T = np.stack(np.meshgrid(tab.theta1, tab.theta2, indexing="ij"), -1)
    rng = np.random.default_rng(seed)
    base, patch = T[tab.computed], tab.patches[0].theta()[tab.patches[0].computed]
    sel = np.concatenate([patch[rng.choice(len(patch), shapes_per_kind, replace=False)],
                          base[rng.choice(len(base), shapes_per_kind, replace=False)]])
    ref = physics_task(sw.with_(tol=1e-12), sel)
    scales = [float(np.abs(v[tab.computed]).max()) for v in (tab.A, tab.gamma, tab.metric)]
    rows = []
    for tol in (1e-10, 1e-8, 1e-6):
        s2 = sw.with_(tol=tol)
        t = median_time(lambda s2=s2: physics_task(s2, sel), repeats=3, min_time=0.0)["median_s"]
        out = physics_task(s2, sel)
        err = [float(np.abs(o - r).max() / sc) for o, r, sc in zip(out, ref, scales)]
        terms = float(np.mean([sum(auto_terms(s2.ellipses(th), tol)) for th in sel]))
        rows.append({"tol": tol, "ms_per_entry": 1e3 * t / len(sel), "mean_terms": terms,
                     "A_error": err[0], "gamma_error": err[1], "metric_error": err[2]})
    return rows


def main() -> None:
    """``python benchmarks/bench_tables.py [--quick] [--profile]``: run (or only profile) and print the results."""
    import argparse
    import cProfile
    import json
    import pstats

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a coarse grid without patches (the smoke test)")
    ap.add_argument("--profile", action="store_true", help="only the build with the BEM replaced, under cProfile")
    ap.add_argument("--tolerance", action="store_true", help="only the BEM tolerance study (error and time per entry)")
    args = ap.parse_args()
    if args.tolerance:
        print(json.dumps(tolerance_study(), indent=1))
        return
    if args.profile:
        sw = Swimmer()
        shipped = shipped_table(sw)
        grid = (float(shipped.theta1[0]), float(shipped.theta1[-1]))
        prof = cProfile.Profile()
        prof.enable()
        res = _profile(sw, shipped, grid, QUICK_STEP if args.quick else float(shipped.meta["grid"]["step"]), not args.quick)
        prof.disable()
        print(json.dumps({k: v for k, v in res.items() if k != "sample"}, indent=1))
        pstats.Stats(prof).sort_stats("cumulative").print_stats(12)
        return
    res = run(args.quick)
    print(json.dumps({k: res[k] for k in ("grid", "profile", "serial", "parallel", "floor")}, indent=1, default=float))
    print("accuracy max |dA| / max |A|:", res["accuracy"]["A"]["max"])


if __name__ == "__main__":
    main()

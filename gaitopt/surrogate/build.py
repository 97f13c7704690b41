"""Building a connection table with the direct BEM: masks, parallel sampling, smooth fill, refinement patches.

How a table is made (docs/tables-and-surrogate.md; every number below is a constant of
:mod:`gaitopt.surrogate.table`, and part of the cache key):

* **Physics where the links are apart.**  The BEM is evaluated at every node whose smallest link
  gap is at least ``PHYSICS_GAP * clearance``, so the spline is accurate up to the clearance
  boundary.  ``valid`` marks nodes that meet the clearance itself.  Nodes where the links
  (nearly) overlap hold no physics: they are filled with a smooth extension of the computed
  samples (:func:`gaitopt.surrogate.fill.smooth_fill`), only so that the spline stays smooth.
  ``computed`` marks which nodes hold physics.
* **Refinement patches.**  Where links 1 and 2 approach tip to tip (C-shapes) the connection
  varies on a scale of ~0.03 rad and the base grid cannot resolve it.  The build estimates the
  base grid's own interpolation error (spline of every other node against the rest), and where
  it exceeds ``HOT_ERROR`` at valid shapes with links 1 and 2 closer than
  ``PATCH_PAIR_DISTANCE_B`` semi-minor axes, in a connected group where it exceeds the goal
  ``PATCH_TRIGGER`` somewhere, it adds a patch: a grid in the rotated coordinates
  ``p = theta2 - theta1`` (across the contact arc: step ``PATCH_STEP[0]`` where links 1 and 2
  are within ``PATCH_FINE_DISTANCE_B`` semi-minor axes of each other and beyond, twice that
  farther out) and ``q = theta1 + theta2`` (along it, ``PATCH_STEP[1]``), blended in by a C2 weight
  (:class:`gaitopt.surrogate.splines.PatchedSpline`).
* **Symmetries** (:mod:`gaitopt.surrogate.table`): the mirror ``theta -> -theta`` (on a grid
  symmetric about 0) and the swap ``(theta1, theta2) -> (theta2, theta1)``: a quarter of the base
  nodes and half of each self-symmetric patch (``q -> -q``) are computed, for the BEM samples and
  the pair distances alike; the rest are their images (exact for the mirror and the distances,
  to the BEM's accuracy for the swap of the BEM samples: its collocation nodes turn with the
  middle link).
* **The BEM at the spline's tolerance**: samples from :func:`~gaitopt.surrogate.table.bem_swimmer`
  (``TABLE_BEM_TOL``), one BEM solve per shape for ``A``, its derivatives and ``M_r``.
* **Parallel sampling**: one executor for the whole build
  (:func:`gaitopt.surrogate.executors.open_executor`: worker processes, or any
  :class:`concurrent.futures.Executor` such as a Dask cluster's), fed fixed chunks of shapes, so
  that every executor gives the same table bit for bit; the BEM through a *sampler* (default
  :func:`gaitopt.surrogate.sampling.sample_physics`), the distances through
  :func:`~gaitopt.surrogate.sampling.sample_pair_distances` (all pairs of a stage as one batch),
  each stage with a progress bar.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
from collections.abc import Callable
from contextlib import nullcontext

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from gaitopt.errors import UserError
from gaitopt.physics import bem
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.distances import pair_variables
from gaitopt.surrogate.executors import describe, open_executor
from gaitopt.surrogate.fill import smooth_fill
from gaitopt.surrogate.sampling import sample_pair_distances, sample_physics
from gaitopt.surrogate.splines import GridSpline, rotated, unrotated
from gaitopt.surrogate.table import (
    DEFAULT_RANGE,
    DEFAULT_STEP,
    DIST_REFINE_1D,
    DIST_REFINE_2D,
    FORMAT_VERSION,
    HOT_ERROR,
    MAX_PATCH_NODES,
    PATCH_FINE_DISTANCE_B,
    PATCH_MARGIN,
    PATCH_P_COARSE,
    PATCH_PAIR_DISTANCE_B,
    PATCH_RAMP,
    PATCH_STEP,
    PATCH_TRIGGER,
    Table,
    TablePatch,
    bem_swimmer,
    grid_axis,
    grid_params,
    mirror_distance_patch,
    orbits,
    physics_gap,
    symmetry_image,
    table_key,
)

#: a sampler: ``sampler(swimmer, points, workers, executor, progress, label) -> (A, gamma, M_r)``, as
#: :func:`gaitopt.surrogate.sampling.sample_physics`
Sampler = Callable[..., tuple[NDArray, NDArray, NDArray]]


def build_table(
    swimmer: Swimmer,
    theta_range=DEFAULT_RANGE,
    step: float = DEFAULT_STEP,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    progress: bool = True,
    patches: bool = True,
    symmetry: bool = True,
    sampler: Sampler = sample_physics,
) -> Table:
    """Sample a table with the direct BEM (module docstring).

    Parameters
    ----------
    swimmer
        The body.
    theta_range, step
        Grid of both angles: ``theta_range[0] .. theta_range[1]`` with spacing at most ``step``.
    workers
        Worker processes started once for the build when no ``executor`` is given (default: all
        cores; 1: everything runs here), see :func:`gaitopt.surrogate.executors.open_executor`.
    executor
        Any :class:`concurrent.futures.Executor` to run the tasks on (e.g. a Dask cluster's,
        ``open_executor(scheduler=...)``); the caller owns it.
    progress
        Progress bars on stderr.
    patches
        Add refinement patches where the base grid's estimated error is too large
        (module docstring); False gives the plain grid (for tests and studies).
    symmetry
        Use the mirror and swap symmetries (module docstring).
    sampler
        Evaluates the physics at the nodes (all BEM work of the build goes through it), called as
        ``sampler(swimmer, points, workers, executor, progress, label)``; default
        :func:`~gaitopt.surrogate.sampling.sample_physics`.  A benchmark can pass a wrapper.

    Examples
    --------
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> tab = build_table(sw, theta_range=(-1.0, 1.0), step=0.25, workers=1, progress=False)
    >>> tab.A.shape, bool(tab.valid.all())
    ((9, 9, 3, 2), True)
    """
    t_start = time.perf_counter()
    lo, hi, step = grid_params(theta_range, step)
    own = open_executor(workers=workers) if executor is None else nullcontext(executor)
    with own as ex:
        run = dict(workers=workers, executor=ex, progress=progress, sampler=sampler)
        tab = _build(swimmer, lo, hi, step, patches, symmetry, run)
    tab.meta["build_seconds"] = time.perf_counter() - t_start
    tab.meta["workers"] = None if executor is not None else (workers or os.cpu_count())
    tab.meta["executor"] = None if executor is None else describe(executor)
    tab.meta["built"] = time.strftime("%Y-%m-%d %H:%M:%S")
    return tab



#: CPU seconds per base-grid node of a whole build (its share of the patches and distances too),
#: measured on the paper bodies (docs/benchmarks.md, benchmarks/bench_tables.py): for estimates only
SECONDS_PER_NODE = {"coupled": 2.4e-3, "decoupled": 4e-4}


def estimate_build_seconds(swimmer: Swimmer, theta_range=DEFAULT_RANGE, step: float = DEFAULT_STEP, workers: int | None = None) -> float:
    """Rough wall time of :func:`build_table` on ``workers`` local processes (default: all cores),
    from the grid size and :data:`SECONDS_PER_NODE`.

    Examples
    --------
    >>> 5 < estimate_build_seconds(Swimmer(), workers=2) < 60
    True
    """
    lo, hi, step = grid_params(theta_range, step)
    n = grid_axis(lo, hi, step).size
    w = max(1, min(os.cpu_count() or 1, workers or os.cpu_count() or 1))
    return n * n * SECONDS_PER_NODE[swimmer.hydrodynamics] / w


def _build(swimmer: Swimmer, lo: float, hi: float, step: float, patches: bool, symmetry: bool, run: dict) -> Table:
    """The table (without its timing entries) with the tasks on ``run["executor"]``."""
    t1 = grid_axis(lo, hi, step)
    t2 = t1.copy()
    T = np.stack(np.meshgrid(t1, t2, indexing="ij"), axis=-1)
    sym = bool(symmetry and lo == -hi)
    maps = _grid_maps(t1.size, sym, bool(symmetry))
    dist = _base_distance_samples(swimmer, t1, sym, bool(symmetry), run)
    dmin = _base_min_distance(swimmer, dist)
    valid = _symmetrised(dmin >= swimmer.clearance, maps)  # exact symmetry (distances agree to rounding)
    computed = _symmetrised(dmin >= physics_gap(swimmer), maps)
    if not computed.any():
        raise UserError(f"theta_range = ({lo}, {hi}): no shape in the grid has the links apart")
    A, G, M = _sample_grid(swimmer, T, computed, maps, label="table: base grid", **run)
    spacing = (t1[1] - t1[0], t2[1] - t2[0])
    A, G, M = (smooth_fill(v, computed, spacing) for v in (A, G, M))
    scale = float(np.abs(A[computed]).max())
    tab = Table(t1, t2, A, G, M, valid, computed, swimmer, {})
    refined = {"hot_base_nodes": 0, "base_error_estimate": None}
    if patches and swimmer.hydrodynamics == "coupled":
        tab.patches, refined = _refine(tab, scale, step, (lo, hi), sym, dist, run)
    tab.distance_samples = dist
    tab.meta = _build_meta(tab, (lo, hi), step, scale, sym, refined)
    return tab


def _refine(tab: Table, scale: float, step: float, box: tuple, sym: bool, dist: dict, run: dict) -> tuple[list, dict]:
    """The refinement patches of a base table (added to ``dist``: their pair (1, 2) distance
    samples), and the counts for its ``meta``."""
    sw, t1, t2 = tab.swimmer, tab.theta1, tab.theta2
    T = np.stack(np.meshgrid(t1, t2, indexing="ij"), axis=-1)
    est = _base_error_estimate(t1, t2, tab.A, scale)
    if sym:  # both mirror symmetries: theta -> -theta and (theta1, theta2) -> (-theta2, -theta1)
        est = np.maximum(est, est[::-1, ::-1])
        est = np.maximum(est, est[::-1, ::-1].T)
    d12 = dist["d12"][::DIST_REFINE_2D, ::DIST_REFINE_2D]
    hot = tab.valid & (est > HOT_ERROR) & (d12 < PATCH_PAIR_DISTANCE_B * sw.b)
    plist: list[TablePatch] = []
    for core, mirror in _patch_regions(hot, rotated(T), step, sym, est):
        k = len(plist)
        if mirror >= 0:
            plist.append(plist[mirror].mirrored(mirror))
            mirror_distance_patch(dist, mirror, k)
            continue
        patch, dpatch = _build_patch(sw, core, box, dist, **run)
        plist.append(patch)
        dist.update({f"d12_patch{k}{n}": v for n, v in dpatch.items()})
    covered = np.zeros_like(hot)
    pq = rotated(T)
    for pt in plist:  # base nodes where some patch has full weight
        covered |= (pt.p_ramp[1] <= pq[..., 0]) & (pq[..., 0] <= pt.p_ramp[2]) & (pt.q_ramp[1] <= pq[..., 1]) & (pq[..., 1] <= pt.q_ramp[2])
    outside = tab.valid & ~covered
    est_outside = float(est[outside].max()) if np.any(outside) else 0.0
    return plist, {"hot_base_nodes": int(hot.sum()), "base_error_estimate": est_outside}


def _build_meta(tab: Table, grid: tuple, step: float, scale: float, sym: bool, refined: dict) -> dict:
    """The build information of a new table (the timing entries are added by :func:`build_table`)."""
    sw, t1, t2, plist = tab.swimmer, tab.theta1, tab.theta2, tab.patches
    lo, hi = grid
    return {
        "format": FORMAT_VERSION,
        "key": table_key(sw, (lo, hi), step),
        "swimmer": sw.as_dict(),
        "grid": {"range": [lo, hi], "step": step, "actual_step": float(t1[1] - t1[0]), "shape": [int(t1.size), int(t2.size)]},
        "patches": [
            {"p": [float(pt.p[0]), float(pt.p[-1])], "q": [float(pt.q[0]), float(pt.q[-1])], "shape": list(pt.valid.shape),
             "p_ramp": list(pt.p_ramp), "q_ramp": list(pt.q_ramp), "computed": int(pt.computed.sum())}
            for pt in plist
        ],
        "patch_step": {"p_fine": PATCH_STEP[0], "p_coarse": PATCH_P_COARSE * PATCH_STEP[0], "q": PATCH_STEP[1]},
        "hot_base_nodes": refined["hot_base_nodes"],
        "base_error_estimate": refined["base_error_estimate"],
        "valid_fraction": float(tab.valid.mean()),
        "computed_nodes": int(tab.computed.sum() + sum(int(pt.computed.sum()) for pt in plist)),
        "max_abs_A": scale,
        "symmetry": sym,
        "physics_gap": physics_gap(sw),
        "bem_version": bem.BEM_VERSION,
    }


def _grid_maps(n: int, mirror: bool, swap: bool) -> list[tuple[tuple[bool, bool], NDArray]]:
    """The symmetry maps of an ``n x n`` grid with equal axes: ``((mirror, swap), flat image)``
    of every node under each group element used (closed under composition)."""
    I, J = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    out = []
    if mirror:
        out.append(((True, False), ((n - 1 - I) * n + (n - 1 - J)).ravel()))
    if swap:
        out.append(((False, True), (J * n + I).ravel()))
    if mirror and swap:
        out.append(((True, True), ((n - 1 - J) * n + (n - 1 - I)).ravel()))
    return out


def _q_maps(n_p: int, n_q: int) -> list[tuple[tuple[bool, bool], NDArray]]:
    """The map ``q -> -q`` (mirror and swap together) of a patch grid whose q axis is symmetric."""
    I, J = np.meshgrid(np.arange(n_p), np.arange(n_q), indexing="ij")
    return [((True, True), (I * n_q + (n_q - 1 - J)).ravel())]


def _symmetrised(mask: NDArray, maps: list) -> NDArray:
    """``mask`` and all its images (an exactly symmetric mask)."""
    flat = mask.ravel()
    out = flat.copy()
    for _, img in maps:
        out &= flat[img]
    return out.reshape(mask.shape)


def _sample_grid(swimmer, T, computed, maps, workers, executor, progress, label, sampler):
    """BEM physics at the computed nodes of a grid (one per orbit of the symmetry ``maps``, the
    others their images, :func:`~gaitopt.surrogate.table.symmetry_image`); NaN elsewhere."""
    shape = computed.shape
    N = computed.size
    rep, via = orbits(N, [img for _, img in maps])
    todo = computed.ravel() & (via < 0)
    idx = np.nonzero(todo)[0]
    A = np.full((N, 3, 2), np.nan)
    G = np.full((N, 3), np.nan)
    M = np.full((N, 2, 2), np.nan)
    A[idx], G[idx], M[idx] = sampler(bem_swimmer(swimmer), T.reshape(-1, 2)[idx], workers, executor, progress, label)
    for e, ((mirror, swap), _) in enumerate(maps):
        k = np.nonzero(computed.ravel() & (via == e))[0]
        A[k], G[k], M[k] = symmetry_image(A[rep[k]], G[rep[k]], M[rep[k]], mirror, swap)
    return A.reshape(shape + (3, 2)), G.reshape(shape + (3,)), M.reshape(shape + (2, 2))


def _orbit_jobs(TH: NDArray, maps: list) -> tuple[NDArray, NDArray, NDArray]:
    """The shapes to compute of a grid ``TH`` (n1, n2, 2) whose values are invariant under
    ``maps``: ``(points, idx, rep)``; the values are ``v[rep]`` with ``v[idx]`` those at ``points``."""
    n = TH[..., 0].size
    rep, via = orbits(n, [img for _, img in maps])
    idx = np.nonzero(via < 0)[0]
    return TH.reshape(-1, 2)[idx], idx, rep


def _orbit_values(values: NDArray, idx: NDArray, rep: NDArray, shape: tuple) -> NDArray:
    """The grid of :func:`_orbit_jobs` from the values at its points."""
    d = np.empty(rep.size)
    d[idx] = values
    return d[rep].reshape(shape)

def _base_error_estimate(t1: NDArray, t2: NDArray, A: NDArray, scale: float) -> NDArray:
    """Estimated interpolation error of the base grid (relative to ``scale``) at its nodes.

    The spline through every other node is compared with the samples at the others; bicubic
    interpolation error scales as h^4, so the base grid's error is taken as that difference / 16
    and spread over the neighbouring nodes.  The three nodes nearest the grid's edges, where the
    coarse spline's end conditions dominate, are left out.
    """
    Asub = A[::2, ::2]
    sub = GridSpline(t1[::2], t2[::2], Asub.reshape(Asub.shape[:2] + (6,)))
    T = np.stack(np.meshgrid(t1, t2, indexing="ij"), axis=-1)
    diff = np.abs(sub(T) - A.reshape(A.shape[:2] + (6,))).max(axis=-1) / scale / 16.0
    edge = np.zeros_like(diff, dtype=bool)
    e = 3
    edge[:e] = edge[-e:] = True
    edge[:, :e] = edge[:, -e:] = True
    # nodes past the last even node (odd-sized grids) lie outside the coarse spline
    edge[t1 > t1[::2][-1] - 1e-12] = True
    edge[:, t2 > t2[::2][-1] - 1e-12] = True
    diff[edge] = 0.0
    return ndimage.maximum_filter(diff, size=5)


def _patch_axis(lo: float, hi: float, h: float, ramp: float, margin: float, split=None, coarse: int = 1) -> tuple[NDArray, tuple]:
    """Axis covering the core [lo, hi] plus ramps and margins, and the weight's ramp points.

    Spacing at most ``h``; with ``split``, at most ``coarse * h`` below ``split``.
    """
    a, b = lo - ramp - margin, hi + ramp + margin

    def seg(x0, x1, hh):
        x = np.linspace(x0, x1, int(np.ceil((x1 - x0) / hh - 1e-9)) + 1)
        return 0.5 * (x - x[::-1]) if x0 == -x1 else x  # exactly symmetric about 0 when the ends are

    if split is None or split <= a + coarse * h:
        x = seg(a, b, h)
    elif split >= b - h:
        x = seg(a, b, coarse * h)
    else:
        x = np.concatenate([seg(a, split, coarse * h)[:-1], seg(split, b, h)])
    return x, (lo - ramp, lo, hi, hi + ramp)


def _refined(x: NDArray, factor: int) -> NDArray:
    """Axis through every node of ``x`` with ``factor - 1`` equispaced nodes between neighbours
    (exactly symmetric about 0 when ``x`` is)."""
    x = np.asarray(x, dtype=float)
    inner = x[:-1, None] + (x[1:] - x[:-1])[:, None] * (np.arange(factor) / factor)
    out = np.append(inner.ravel(), x[-1])
    return 0.5 * (out - out[::-1]) if np.array_equal(x, -x[::-1]) else out


def _base_distance_samples(swimmer: Swimmer, t: NDArray, mirror: bool, swap: bool, run: dict) -> dict:
    """Exact signed pair distances on axes/grids refining the base axis ``t`` (module docstring),
    once per orbit of the symmetries, all pairs as one batch of tasks; with ``swap``, pair
    (2, 3) is pair (1, 3)."""
    out, jobs, fill = {}, [], []
    for pair in swimmer.link_pairs():
        i, j = pair
        name = f"d{i}{j}"
        var = pair_variables(swimmer.links, pair)
        if len(var) == 1:
            x = _refined(t, DIST_REFINE_1D)
            out[f"{name}_x"] = x
            if swap and pair == (2, 3) and swimmer.links == 3:
                continue  # d23(theta2 = x) = d13(theta1 = x), below
            TH = np.zeros((x.size, 1, 2))
            TH[:, 0, var[0]] = x
            maps = [((True, False), np.arange(x.size)[::-1].copy())] if mirror else []
        else:
            x = _refined(t, DIST_REFINE_2D)
            out[f"{name}_theta1"], out[f"{name}_theta2"] = x, x.copy()
            TH = np.stack(np.meshgrid(x, x, indexing="ij"), axis=-1)
            maps = _grid_maps(x.size, mirror, swap)
        pts, idx, rep = _orbit_jobs(TH, maps)
        jobs.append((pts, pair))
        fill.append((name, idx, rep, TH.shape[:-1] if len(var) == 2 else (x.size,)))
    values = sample_pair_distances(swimmer, jobs, run["executor"], run["progress"], "table: pair distances")
    for (name, idx, rep, shape), v in zip(fill, values):
        out[name] = _orbit_values(v, idx, rep, shape)
    if "d23_x" in out and "d23" not in out:
        out["d23"] = out["d13"].copy()
    return out

def _base_min_distance(swimmer: Swimmer, dist: dict) -> NDArray:
    """Smallest pair distance at the base nodes, from the (nested) distance samples."""
    out = None
    for i, j in swimmer.link_pairs():
        var = pair_variables(swimmer.links, (i, j))
        name = f"d{i}{j}"
        if var == (0,):
            d = dist[name][::DIST_REFINE_1D][:, None]
        elif var == (1,):
            d = dist[name][::DIST_REFINE_1D][None, :]
        else:
            d = dist[name][::DIST_REFINE_2D, ::DIST_REFINE_2D]
        out = d if out is None else np.minimum(out, d)
    return out


def _patch_regions(hot: NDArray, P: NDArray, step: float, sym: bool, est: NDArray) -> list[tuple[tuple, int]]:
    """Cores ``(p0, p1, q0, q1)`` of the patches covering the hot base nodes, with the index of
    the patch each one mirrors (-1: compute it).

    One rectangle in (p, q) per connected group of hot nodes in which the error estimate ``est``
    somewhere exceeds ``PATCH_TRIGGER`` (groups that stay below it are left to the base grid),
    widened by two base steps (a base
    cell spans 2 steps in p and q); rectangles whose patches (with ramps and margins) would
    overlap are merged, since the blend needs disjoint weights.  With ``sym``, only one of each
    mirror pair ``(p, q) -> (-p, -q)`` is computed, and the set is symmetric under ``q -> -q`` too.
    """
    lab, n = ndimage.label(hot, structure=np.ones((3, 3)))
    rects = []
    for k in range(1, n + 1):
        if est[lab == k].max() <= PATCH_TRIGGER:
            continue
        pts = P[lab == k]
        rects.append([pts[:, 0].min() - 2 * step, pts[:, 0].max() + 2 * step, pts[:, 1].min() - 2 * step, pts[:, 1].max() + 2 * step])
    pad_p = PATCH_RAMP[0] + PATCH_MARGIN[0] + step
    pad_q = PATCH_RAMP[1] + PATCH_MARGIN[1] + step

    def overlap(a, b):
        return a[0] - pad_p < b[1] + pad_p and b[0] - pad_p < a[1] + pad_p and a[2] - pad_q < b[3] + pad_q and b[2] - pad_q < a[3] + pad_q

    if sym:  # make the set exactly symmetric: mirror (p, q) -> (-p, -q) and q -> -q (mirror and swap)
        rects += [[-r[1], -r[0], -r[3], -r[2]] for r in rects]
        rects += [[r[0], r[1], -r[3], -r[2]] for r in rects]
    merged = True
    while merged:
        merged = False
        for i in range(len(rects)):
            for j in range(i + 1, len(rects)):
                if overlap(rects[i], rects[j]):
                    a, b = rects[i], rects.pop(j)
                    rects[i] = [min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])]
                    merged = True
                    break
            if merged:
                break
    rects = sorted((tuple(float(v) for v in r) for r in rects), key=lambda r: (-(r[0] + r[1]), -(r[2] + r[3])))
    out: list[tuple[tuple, int]] = []
    for r in rects:
        mirror = -1
        if sym:
            m = (-r[1], -r[0], -r[3], -r[2])
            for k, (c, src) in enumerate(out):
                if src < 0 and np.allclose(c, m, atol=1e-9) and not np.allclose(c, r, atol=1e-9):
                    mirror = k
        out.append((r, mirror))
    return out


def _build_patch(swimmer, core: tuple, box: tuple, dist: dict, workers, executor, progress, sampler) -> tuple[TablePatch, dict]:
    """A refinement patch with weight 1 on the rectangle ``core = (p0, p1, q0, q1)``, and the pair
    (1, 2) distance samples on its refined grid.  ``dist``: the base distance samples, which
    place the fine part of the p axis (links 1-2 gap below ``PATCH_FINE_DISTANCE_B * b``).  A
    core symmetric in q (and a box symmetric about 0) is computed on its half ``q >= 0``."""
    run = dict(workers=workers, executor=executor, progress=progress, sampler=sampler)
    p, p_ramp, q, q_ramp = _patch_axes(swimmer, core, dist)
    if p.size * q.size > MAX_PATCH_NODES:
        raise RuntimeError(
            f"a refinement patch of {p.size}x{q.size} nodes would be needed (limit {MAX_PATCH_NODES}); "
            "use a smaller base step"
        )
    qsym = core[2] == -core[3] and box[0] == -box[1]
    pf, qf = _refined(p, DIST_REFINE_2D), _refined(q, DIST_REFINE_2D)
    fine = unrotated(np.stack(np.meshgrid(pf, qf, indexing="ij"), axis=-1))
    TH = unrotated(np.stack(np.meshgrid(p, q, indexing="ij"), axis=-1))
    maps = _q_maps(p.size, q.size) if qsym else []
    fine_job = _orbit_jobs(fine, _q_maps(pf.size, qf.size) if qsym else [])
    node_job = _orbit_jobs(TH, maps)  # pairs (1, 3) and (2, 3) trade places under q -> -q: their minimum is invariant
    others = [pair for pair in swimmer.link_pairs() if pair != (1, 2)]
    jobs = [(fine_job[0], (1, 2))] + [(node_job[0], pair) for pair in others]
    d = sample_pair_distances(swimmer, jobs, executor, progress, "table: patch distances")  # one batch
    d12 = _orbit_values(d[0], *fine_job[1:], fine.shape[:-1])
    dmin = d12[::DIST_REFINE_2D, ::DIST_REFINE_2D].copy()
    if others:
        dmin = np.minimum(dmin, _orbit_values(np.min(d[1:], axis=0), *node_job[1:], dmin.shape))
    inside = np.all((TH >= box[0]) & (TH <= box[1]), axis=-1)
    valid = _symmetrised(dmin >= swimmer.clearance, maps)
    computed = _symmetrised(inside & (dmin >= physics_gap(swimmer)), maps)
    A, G, M = _sample_grid(swimmer, TH, computed, maps, label="table: refinement patch", **run)
    spacing = (float(np.diff(p).min()), q[1] - q[0])  # index-space energies on the graded p axis
    A, G, M = (smooth_fill(v, computed, spacing) for v in (A, G, M))
    return TablePatch(p, q, A, G, M, valid, computed, p_ramp, q_ramp), {"_p": pf, "_q": qf, "": d12}


def _patch_axes(swimmer: Swimmer, core: tuple, dist: dict) -> tuple[NDArray, tuple, NDArray, tuple]:
    """The p and q axes of a patch on ``core`` and their weight ramps (:func:`_build_patch`)."""
    hp, hq = PATCH_STEP
    pc, qc = core[:2], core[2:]
    x = dist["d12_theta1"]
    pqb = rotated(np.stack(np.meshgrid(x, x, indexing="ij"), axis=-1))
    inc = (pqb[..., 0] >= pc[0]) & (pqb[..., 0] <= pc[1]) & (pqb[..., 1] >= qc[0]) & (pqb[..., 1] <= qc[1])
    close = inc & (dist["d12"] < PATCH_FINE_DISTANCE_B * swimmer.b)
    # fine from the first close shape (less a few coarse cells) on towards the contact, which
    # lies at larger |p|; a patch straddling p = 0 is fine throughout
    if close.any() and pc[0] > 0:
        split = float(pqb[..., 0][close].min()) - 3 * PATCH_P_COARSE * hp
        p, p_ramp = _patch_axis(*pc, hp, PATCH_RAMP[0], PATCH_MARGIN[0], split, PATCH_P_COARSE)
    elif close.any() and pc[1] < 0:
        split = -float(pqb[..., 0][close].max()) - 3 * PATCH_P_COARSE * hp
        pm, pr = _patch_axis(-pc[1], -pc[0], hp, PATCH_RAMP[0], PATCH_MARGIN[0], split, PATCH_P_COARSE)
        p, p_ramp = -pm[::-1], tuple(-v for v in pr[::-1])
    else:
        p, p_ramp = _patch_axis(*pc, hp, PATCH_RAMP[0], PATCH_MARGIN[0])
    q, q_ramp = _patch_axis(*qc, hq, PATCH_RAMP[1], PATCH_MARGIN[1])
    return p, p_ramp, q, q_ramp

"""Connection tables: A(theta), gamma(theta), M_r(theta) sampled on a grid, cached, shipped, splined.

A :class:`Table` holds, for one :class:`~gaitopt.physics.swimmer.Swimmer`, samples on a regular grid
``theta1 x theta2`` of the local connection ``A`` (eq. 2.9), its curvature ``gamma``
(eqs. 4.2-4.3) and the reduced metric ``M_r`` (README, "The swimmer"), all from the direct BEM,
plus the exact signed distances of every constrained link pair on finer grids.  Its
:meth:`Table.surrogate` is the bicubic spline model of :mod:`gaitopt.surrogate.splines` that the
optimiser evaluates (numpy and CasADi faces).

How a table is made (README, "Tables"; every number below is a module constant, and part of the
cache key):

* **Physics where the links are apart.**  The BEM is evaluated at every node whose smallest link
  gap is at least ``PHYSICS_GAP * clearance``, so the spline is accurate up to the clearance
  boundary.  ``valid`` marks nodes that meet the clearance itself.  Nodes where the links
  (nearly) overlap hold no physics: they are filled with a smooth extension of the computed
  samples (:func:`smooth_fill`: minimum third-difference energy within ``FILL_BAND`` cells of
  the computed region, discrete harmonic beyond), only so that the spline stays smooth.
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
* **Mirror symmetry.**  Reflecting the body in its x axis maps ``theta`` to ``-theta`` with
  ``A(-theta) = diag(-1, 1, 1) A(theta)``, ``gamma(-theta) = diag(1, -1, -1) gamma(theta)``,
  ``M_r(-theta) = M_r(theta)`` (tests/test_tables.py checks this against the BEM); on a grid
  symmetric about 0 only half the nodes are computed.
* **Parallel sampling** in worker processes (``workers``, default all cores, BLAS threads 1
  per worker via threadpoolctl) or on any :class:`concurrent.futures.Executor`, e.g. a Dask
  cluster's ``client.get_executor()``; a progress bar on stderr for anything over a second.

Caching: :func:`get_table` returns a shipped table (``gaitopt/data``) when the swimmer and grid
match one exactly, else the on-disk cache (``$GAITOPT_CACHE`` or ``~/.cache/gaitopt``), else it
builds and caches.  Files are ``.npz`` written atomically, keyed by a hash of everything the
values depend on (:func:`table_key`); a file whose stored key or checksum does not match is
reported with a warning and rebuilt, never used.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import os
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.errors import UserError
from gaitopt.io.atomic import write_with
from gaitopt.io.progress import Progress
from gaitopt.physics import bem, se2
from gaitopt.physics import swimmer as _connection
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.distances import PairDistances, Spline1D, pair_distances, pair_variables
from gaitopt.surrogate.splines import GridSpline, Patch, PatchedSpline, Surrogate, rotated, unrotated

#: version of the table file format and of the table-building algorithm
FORMAT_VERSION = 1
#: default grid: both angles over this range (the optimiser's box is |theta| <= 2.6) ...
DEFAULT_RANGE = (-2.9, 2.9)
#: ... with this step (radians); chosen by measurement, results/surrogate_accuracy.md
DEFAULT_STEP = 0.04
#: refinement patch steps in (p, q) = (theta2 - theta1, theta1 + theta2); the p step is this
#: from PATCH_FINE_DISTANCE_B semi-minor axes of links 1-2 gap on (and PATCH_P_COARSE x it before)
PATCH_STEP = (0.004, 0.02)
PATCH_P_COARSE = 2
PATCH_FINE_DISTANCE_B = 2.0
#: BEM physics is computed where the smallest link gap is >= PHYSICS_GAP * clearance
PHYSICS_GAP = 0.5
#: ... and never closer than this many semi-minor axes (used when the clearance is ~0)
PHYSICS_GAP_MIN_B = 0.1
#: estimated base-grid error (relative to max |A|) above which a valid shape gets a patch ...
HOT_ERROR = 4e-6
#: ... in a connected group of such shapes where the estimate somewhere exceeds the goal ...
PATCH_TRIGGER = 1e-5
#: ... if links 1 and 2 are closer than this many semi-minor axes there (the patches refine
#: their tip-to-tip approach; elsewhere the base grid must suffice, see meta["base_error_estimate"])
PATCH_PAIR_DISTANCE_B = 12.0
#: widths (p, q) of a patch's weight ramps, and of the margins beyond them (radians)
PATCH_RAMP = (0.06, 0.16)
PATCH_MARGIN = (0.032, 0.08)
#: largest patch (nodes) before the build asks for a finer base grid instead
MAX_PATCH_NODES = 250_000
#: largest base grid (nodes)
MAX_NODES = 1_000_000
#: distance sampling: 1-D pairs at step / DIST_REFINE_1D, pair (1, 2) at step / DIST_REFINE_2D
DIST_REFINE_1D = 16
DIST_REFINE_2D = 2
#: smooth fill of nodes without physics: third-difference energy within this many cells
FILL_BAND = 6
#: where the shipped tables live and which swimmers they are for
DATA_DIR = Path(__file__).resolve().parents[1] / "data"
SHIPPED = {"three_link_coupled.npz": dict(links=3), "two_link_coupled.npz": dict(links=2)}
#: mirror maps (theta -> -theta) of the rows of A and gamma
_MIRROR_A = np.array([-1.0, 1.0, 1.0])
_MIRROR_GAMMA = np.array([1.0, -1.0, -1.0])
#: shapes per worker task
CHUNK = 24


class TableFileError(ValueError):
    """A table file that is corrupt, of another format, or for another swimmer or grid."""


# ---------------------------------------------------------------------------------------------
# keys, grids
# ---------------------------------------------------------------------------------------------


def swimmer_dict(swimmer: Swimmer) -> dict:
    """The swimmer's parameters as a JSON-able dict (``Swimmer(**d)`` rebuilds it)."""
    return {k: (float(v) if isinstance(v, float) else v) for k, v in asdict(swimmer).items()}


def _grid_params(theta_range, step) -> tuple[float, float, float]:
    try:
        lo, hi = (float(v) for v in theta_range)
    except (TypeError, ValueError):
        raise UserError(f"theta_range = {theta_range!r}: two numbers (lo, hi) are allowed") from None
    try:
        step = float(step)
    except (TypeError, ValueError):
        raise UserError(f"step = {step!r}: a positive number of radians is allowed") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise UserError(f"theta_range = ({lo!r}, {hi!r}): finite lo < hi are allowed")
    if max(abs(lo), abs(hi)) > np.pi:
        raise UserError(f"theta_range = ({lo!r}, {hi!r}): angles within [-pi, pi] are allowed")
    if not (np.isfinite(step) and step > 0):
        raise UserError(f"step = {step!r}: a positive finite number of radians is allowed")
    n = int(np.ceil((hi - lo) / step - 1e-9)) + 1
    if n < 6:
        raise UserError(f"step = {step!r}: at least 6 grid points per angle are needed; allowed: step <= {(hi - lo) / 5:.4g}")
    if n * n > MAX_NODES:
        raise UserError(f"step = {step!r}: {n}x{n} grid points exceed the limit {MAX_NODES}; allowed: step >= {(hi - lo) / (np.sqrt(MAX_NODES) - 1):.4g}")
    return lo, hi, step


def grid_axis(lo: float, hi: float, step: float) -> NDArray:
    """Uniform axis from ``lo`` to ``hi`` with spacing at most ``step`` (exactly symmetric if ``lo = -hi``)."""
    n = int(np.ceil((hi - lo) / step - 1e-9)) + 1
    x = np.linspace(lo, hi, n)
    if lo == -hi:
        x = 0.5 * (x - x[::-1])
    return x


def table_key(swimmer: Swimmer, theta_range=DEFAULT_RANGE, step: float = DEFAULT_STEP) -> str:
    """Hash of everything a table's values depend on.

    Swimmer geometry, hydrodynamics, clearance and BEM tolerance; the grid; this module's
    format/algorithm constants; the BEM's version (``gaitopt.physics.bem.BEM_VERSION``) and its
    term-selection constants.

    Examples
    --------
    >>> table_key(Swimmer()) == table_key(Swimmer(clearance=1.0))  # the default clearance is 0.5 b = 1
    True
    >>> table_key(Swimmer()) == table_key(Swimmer(hinge_gap=2.5))
    False
    """
    lo, hi, step = _grid_params(theta_range, step)
    payload = {
        "format": FORMAT_VERSION,
        "bem_version": getattr(bem, "BEM_VERSION", None),
        "bem": [bem.RATE, bem.MIN_TERMS, bem.MAX_TERMS, getattr(_connection, "FD_STEP", None)],
        "swimmer": swimmer_dict(swimmer),
        "grid": [lo, hi, step],
        "algorithm": [
            PATCH_STEP,
            PATCH_P_COARSE,
            PATCH_FINE_DISTANCE_B,
            PHYSICS_GAP,
            PHYSICS_GAP_MIN_B,
            HOT_ERROR,
            PATCH_TRIGGER,
            PATCH_PAIR_DISTANCE_B,
            PATCH_RAMP,
            PATCH_MARGIN,
            DIST_REFINE_1D,
            DIST_REFINE_2D,
            FILL_BAND,
        ],
    }
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def physics_gap(swimmer: Swimmer) -> float:
    """Smallest link gap at which the table evaluates the BEM."""
    return max(PHYSICS_GAP * swimmer.clearance, PHYSICS_GAP_MIN_B * swimmer.b)


def min_distance_grid(swimmer: Swimmer, theta1: NDArray, theta2: NDArray) -> NDArray:
    """Smallest exact pair distance on the grid ``theta1 x theta2`` (pairs with the middle link
    depend on one angle only and are computed on the axes)."""
    T = np.stack(np.meshgrid(theta1, theta2, indexing="ij"), axis=-1)
    out = np.full(T.shape[:2], np.inf)
    for pair in swimmer.link_pairs():
        var = pair_variables(swimmer.links, pair)
        if var == (0,):
            d = pair_distances(swimmer, np.c_[theta1, np.zeros_like(theta1)], pair)[:, None]
        elif var == (1,):
            d = pair_distances(swimmer, np.c_[np.zeros_like(theta2), theta2], pair)[None, :]
        else:
            d = pair_distances(swimmer, T, pair)
        out = np.minimum(out, d)
    return out


def min_distance(swimmer: Swimmer, theta: ArrayLike) -> NDArray:
    """Smallest exact pair distance at shapes (..., 2), vectorised."""
    th = np.asarray(theta, dtype=float)
    return np.min(np.stack([pair_distances(swimmer, th, p) for p in swimmer.link_pairs()]), axis=0)


# ---------------------------------------------------------------------------------------------
# parallel sampling with progress
# ---------------------------------------------------------------------------------------------


def _physics_task(swimmer: Swimmer, points: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """BEM connection, curvature and reduced metric at each shape (worker task, BLAS threads 1)."""
    from threadpoolctl import threadpool_limits

    n = len(points)
    A = np.empty((n, 3, 2))
    G = np.empty((n, 3))
    M = np.empty((n, 2, 2))
    with threadpool_limits(limits=1):
        for k, th in enumerate(points):
            a, d1, d2 = swimmer.connection_and_derivatives(th, check=False)
            A[k] = a
            # eq. (4.2)-(4.3), as Swimmer.curvature
            G[k] = d1[:, 1] - d2[:, 0] - se2.bracket(a[:, 0], a[:, 1])
            M[k] = swimmer.metric(th, check=False)
    return A, G, M


def sample_physics(
    swimmer: Swimmer,
    points: ArrayLike,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    progress: bool = True,
    label: str = "BEM samples",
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
                A[idx], G[idx], M[idx] = _physics_task(swimmer, pts[idx])
                bar.update(idx.size)
        else:
            futures = {executor.submit(_physics_task, swimmer, pts[idx]): idx for idx in chunks}
            for fut in cf.as_completed(futures):
                idx = futures[fut]
                A[idx], G[idx], M[idx] = fut.result()
                bar.update(idx.size)
    finally:
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)
        bar.close()
    return A, G, M


# ---------------------------------------------------------------------------------------------
# smooth fill of the nodes without physics
# ---------------------------------------------------------------------------------------------


def _diff(n: int, k: int):
    import scipy.sparse as sp

    D = sp.identity(n, format="csr")
    for _ in range(k):
        m = D.shape[0]
        D = (sp.eye(m - 1, m, 1) - sp.eye(m - 1, m, 0)) @ D
    return D


def _energy_rows(shape: tuple[int, int], spacing: tuple[float, float], order: int):
    """Sparse rows whose squares sum to the discrete energy sum_{|a| = order} C(order, a) |d^a u|^2."""
    from math import comb

    import scipy.sparse as sp

    n1, n2 = shape
    h1, h2 = spacing
    hmin = min(h1, h2)
    r1, r2 = h1 / hmin, h2 / hmin
    rows = []
    for a in range(order + 1):
        b = order - a
        if a > n1 - 1 or b > n2 - 1:
            continue
        D = sp.kron(_diff(n1, a), _diff(n2, b)) * (np.sqrt(comb(order, a)) / (r1**a * r2**b))
        rows.append(D)
    return sp.vstack(rows).tocsr()


def _solve_fill(values: NDArray, fixed: NDArray, free: NDArray, rows) -> NDArray:
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    m = values.shape[-1]
    flat = values.reshape(-1, m)
    fi = np.nonzero(free.ravel())[0]
    ki = np.nonzero(fixed.ravel())[0]
    R = rows.tocsc()
    Rf, Rk = R[:, fi], R[:, ki]
    N = (Rf.T @ Rf).tocsc()
    ridge = 1e-12 * max(float(N.diagonal().max()), 1.0)
    N = N + ridge * sp.identity(N.shape[0], format="csc")
    rhs = -(Rf.T @ (Rk @ flat[ki]))
    out = flat.copy()
    out[fi] = splu(N).solve(np.asarray(rhs))
    return out.reshape(values.shape)


def smooth_fill(values: ArrayLike, known: ArrayLike, spacing: tuple[float, float] = (1.0, 1.0), band: int = FILL_BAND) -> NDArray:
    """Fill the unknown nodes of a grid with a smooth extension of the known ones.

    Unknown nodes within ``band`` cells of a known one minimise the discrete third-order energy
    ``sum |u_xxx|^2 + 3 |u_xxy|^2 + 3 |u_xyy|^2 + |u_yyy|^2`` (natural ends; a quadratic
    continuation, so the spline across the edge of the computed region stays smooth); the rest
    minimise the Dirichlet energy ``sum |grad u|^2`` (a discrete harmonic fill, bounded by its
    boundary values).  Known values are unchanged.

    Parameters
    ----------
    values
        Shape (n1, n2, ...); the unknown entries are ignored.
    known
        Shape (n1, n2) bool.
    spacing
        Grid spacings, so that the energies are isotropic in physical units.

    Examples
    --------
    >>> x = np.linspace(0, 1, 9)
    >>> v = np.add.outer(x, 2 * x)[..., None] ** 2
    >>> known = np.ones((9, 9), bool); known[3:6, 3:6] = False
    >>> float(np.abs(smooth_fill(v, known) - v).max()) < 1e-8   # quadratics are reproduced
    True
    """
    from scipy.ndimage import distance_transform_edt

    v = np.asarray(values, dtype=float)
    known = np.asarray(known, dtype=bool)
    shape = known.shape
    extra = v.shape[2:]
    v = v.reshape(shape + (-1,)).copy()
    unknown = ~known
    if not unknown.any():
        return v.reshape(shape + extra)
    if not known.any():
        raise ValueError("smooth_fill needs at least one known node")
    v[unknown] = 0.0
    r = distance_transform_edt(unknown)
    near = unknown & (r <= band)
    far = unknown & ~near
    if near.any():
        rows = _energy_rows(shape, spacing, 3)
        touches_far = np.asarray(abs(rows) @ far.ravel().astype(float)).ravel() > 0
        v = _solve_fill(v, known, near, rows[~touches_far])
    if far.any():
        v = _solve_fill(v, known | near, far, _energy_rows(shape, spacing, 1))
    return v.reshape(shape + extra)


# ---------------------------------------------------------------------------------------------
# the table
# ---------------------------------------------------------------------------------------------


@dataclass
class TablePatch:
    """A refinement patch: samples on a grid of ``(p, q) = (theta2 - theta1, theta1 + theta2)``.

    ``p_ramp``/``q_ramp`` are the ``(x0, x1, x2, x3)`` of its blending weight (1 on the core
    ``[x1, x2]``, 0 outside ``[x0, x3]``), see :class:`gaitopt.surrogate.splines.PatchedSpline`.
    """

    p: NDArray
    q: NDArray
    A: NDArray
    gamma: NDArray
    metric: NDArray
    valid: NDArray
    computed: NDArray
    p_ramp: tuple
    q_ramp: tuple
    #: index of the patch this one mirrors (theta -> -theta), -1 if computed; mirrors are not stored
    mirror_of: int = -1

    def theta(self) -> NDArray:
        """Shapes of the patch nodes, (np, nq, 2)."""
        return unrotated(np.stack(np.meshgrid(self.p, self.q, indexing="ij"), axis=-1))

    def mirrored(self, index: int = 0) -> TablePatch:
        """The patch of the mirror image (theta -> -theta, so (p, q) -> (-p, -q)) of patch ``index``."""
        return TablePatch(
            -self.p[::-1],
            -self.q[::-1],
            self.A[::-1, ::-1] * _MIRROR_A[:, None],
            self.gamma[::-1, ::-1] * _MIRROR_GAMMA,
            self.metric[::-1, ::-1].copy(),
            self.valid[::-1, ::-1].copy(),
            self.computed[::-1, ::-1].copy(),
            tuple(-x for x in self.p_ramp[::-1]),
            tuple(-x for x in self.q_ramp[::-1]),
            index,
        )


@dataclass
class Table:
    """Samples of ``A``, ``gamma``, ``M_r`` on a grid for one swimmer (see the module docstring).

    Attributes
    ----------
    theta1, theta2 : ndarray
        Grid axes.
    A : ndarray (n1, n2, 3, 2)
        Connection, rows (u, v, omega), columns (theta1, theta2).
    gamma : ndarray (n1, n2, 3)
        Curvature (eq. 4.2-4.3).
    metric : ndarray (n1, n2, 2, 2)
        Reduced metric ``M_r``.
    valid : ndarray (n1, n2) bool
        Every link pair at least ``swimmer.clearance`` apart.
    computed : ndarray (n1, n2) bool
        The node holds BEM physics (otherwise a smooth fill, :func:`smooth_fill`).
    swimmer : Swimmer
    meta : dict
        Build information: key, grid, counts, build time, accuracy (when measured).
    patches : list of TablePatch
    distance_samples : dict of ndarray
        Exact signed pair distances on finer grids (see :meth:`pair_distances`).
    """

    theta1: NDArray
    theta2: NDArray
    A: NDArray
    gamma: NDArray
    metric: NDArray
    valid: NDArray
    computed: NDArray
    swimmer: Swimmer
    meta: dict
    patches: list = field(default_factory=list)
    distance_samples: dict = field(default_factory=dict)

    # -- building -------------------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        swimmer: Swimmer,
        theta_range=DEFAULT_RANGE,
        step: float = DEFAULT_STEP,
        workers: int | None = None,
        executor: cf.Executor | None = None,
        progress: bool = True,
        patches: bool = True,
        symmetry: bool = True,
    ) -> Table:
        """Sample a table with the direct BEM.

        Parameters
        ----------
        swimmer
            The body.
        theta_range, step
            Grid of both angles: ``theta_range[0] .. theta_range[1]`` with spacing at most ``step``.
        workers, executor, progress
            See :func:`sample_physics`.
        patches
            Add refinement patches where the base grid's estimated error is too large
            (module docstring); False gives the plain grid (for tests and studies).
        symmetry
            Use the mirror symmetry ``theta -> -theta`` on a grid symmetric about 0.

        Examples
        --------
        >>> sw = Swimmer(hydrodynamics="decoupled")
        >>> tab = Table.build(sw, theta_range=(-1.0, 1.0), step=0.25, workers=1, progress=False)
        >>> tab.A.shape, bool(tab.valid.all())
        ((9, 9, 3, 2), True)
        """
        t_start = time.perf_counter()
        lo, hi, step = _grid_params(theta_range, step)
        t1 = grid_axis(lo, hi, step)
        t2 = t1.copy()
        T = np.stack(np.meshgrid(t1, t2, indexing="ij"), axis=-1)
        sym = bool(symmetry and lo == -hi)
        dist = _base_distance_samples(swimmer, t1, progress)
        dmin = _base_min_distance(swimmer, dist)
        valid = dmin >= swimmer.clearance
        computed = dmin >= physics_gap(swimmer)
        if sym:  # exact symmetry of the masks (distances agree to rounding)
            valid &= valid[::-1, ::-1]
            computed &= computed[::-1, ::-1]
        if not computed.any():
            raise UserError(f"theta_range = ({lo}, {hi}): no shape in the grid has the links apart")
        A, G, M = _sample_grid(swimmer, T, computed, sym, workers, executor, progress, "table: base grid")
        spacing = (t1[1] - t1[0], t2[1] - t2[0])
        A, G, M = (smooth_fill(v, computed, spacing) for v in (A, G, M))
        scale = float(np.abs(A[computed]).max())
        tab = cls(t1, t2, A, G, M, valid, computed, swimmer, {})
        plist: list[TablePatch] = []
        hot_count = 0
        est_outside = None
        if patches and swimmer.hydrodynamics == "coupled":
            est = _base_error_estimate(t1, t2, A, scale)
            if sym:  # both mirror symmetries: theta -> -theta and (theta1, theta2) -> (-theta2, -theta1)
                est = np.maximum(est, est[::-1, ::-1])
                est = np.maximum(est, est[::-1, ::-1].T)
            d12 = dist["d12"][::DIST_REFINE_2D, ::DIST_REFINE_2D]
            hot = valid & (est > HOT_ERROR) & (d12 < PATCH_PAIR_DISTANCE_B * swimmer.b)
            hot_count = int(hot.sum())
            covered = np.zeros_like(hot)
            for core, mirror in _patch_regions(hot, rotated(T), step, sym, est):
                k = len(plist)
                if mirror >= 0:
                    plist.append(plist[mirror].mirrored(mirror))
                    _mirror_distance_patch(dist, mirror, k)
                    continue
                patch, dpatch = _build_patch(swimmer, core, (lo, hi), workers, executor, progress, dist)
                plist.append(patch)
                dist.update({f"d12_patch{k}{n}": v for n, v in dpatch.items()})
            for pt in plist:  # base nodes where some patch has full weight
                pq = rotated(T)
                covered |= (pt.p_ramp[1] <= pq[..., 0]) & (pq[..., 0] <= pt.p_ramp[2]) & (pt.q_ramp[1] <= pq[..., 1]) & (pq[..., 1] <= pt.q_ramp[2])
            est_outside = float(est[valid & ~covered].max()) if np.any(valid & ~covered) else 0.0
        tab.patches = plist
        tab.distance_samples = dist
        tab.meta = {
            "format": FORMAT_VERSION,
            "key": table_key(swimmer, (lo, hi), step),
            "swimmer": swimmer_dict(swimmer),
            "grid": {"range": [lo, hi], "step": step, "actual_step": float(t1[1] - t1[0]), "shape": [int(t1.size), int(t2.size)]},
            "patches": [
                {"p": [float(pt.p[0]), float(pt.p[-1])], "q": [float(pt.q[0]), float(pt.q[-1])], "shape": list(pt.valid.shape),
                 "p_ramp": list(pt.p_ramp), "q_ramp": list(pt.q_ramp), "computed": int(pt.computed.sum())}
                for pt in plist
            ],
            "patch_step": {"p_fine": PATCH_STEP[0], "p_coarse": PATCH_P_COARSE * PATCH_STEP[0], "q": PATCH_STEP[1]},
            "hot_base_nodes": hot_count,
            "base_error_estimate": est_outside,
            "valid_fraction": float(valid.mean()),
            "computed_nodes": int(computed.sum() + sum(int(pt.computed.sum()) for pt in plist)),
            "max_abs_A": scale,
            "symmetry": sym,
            "physics_gap": physics_gap(swimmer),
            "bem_version": getattr(bem, "BEM_VERSION", None),
            "build_seconds": time.perf_counter() - t_start,
            "workers": None if executor is not None else (workers or os.cpu_count()),
            "executor": None if executor is None else type(executor).__name__,
            "built": time.strftime("%Y-%m-%d %H:%M:%S"),
        }
        return tab

    # -- models ---------------------------------------------------------------------------------
    def pair_distances(self) -> PairDistances:
        """The smooth signed pair-distance functions (numpy and CasADi), see :mod:`gaitopt.surrogate.distances`."""
        ds = self.distance_samples
        splines, variables = [], []
        for i, j in self.swimmer.link_pairs():
            var = pair_variables(self.swimmer.links, (i, j))
            name = f"d{i}{j}"
            if len(var) == 1:
                splines.append(Spline1D(ds[f"{name}_x"], ds[name]))
            else:
                base = GridSpline(ds[f"{name}_theta1"], ds[f"{name}_theta2"], ds[name])
                pts = [
                    Patch(ds[f"{name}_patch{k}_p"], ds[f"{name}_patch{k}_q"], ds[f"{name}_patch{k}"], pt.p_ramp, pt.q_ramp)
                    for k, pt in enumerate(self.patches)
                ]
                splines.append(PatchedSpline(base, pts))
            variables.append(var)
        return PairDistances(self.swimmer.link_pairs(), splines, variables)

    def surrogate(self) -> Surrogate:
        """The spline surrogate (:class:`gaitopt.surrogate.splines.Surrogate`) with the pair distances.

        Examples
        --------
        >>> sw = Swimmer(hydrodynamics="decoupled")
        >>> s = Table.build(sw, theta_range=(-1.0, 1.0), step=0.25, workers=1, progress=False).surrogate()
        >>> sorted(s.casadi())
        ['A', 'distance', 'gamma', 'metric']
        """
        dist = self.pair_distances()
        return Surrogate(
            self.theta1,
            self.theta2,
            self.A,
            self.gamma,
            self.metric,
            distance=dist,
            distance_casadi=dist.casadi(),
            clearance=self.swimmer.clearance,
            patches=self.patches,
        )

    # -- files ----------------------------------------------------------------------------------
    def _arrays(self) -> dict[str, NDArray]:
        out = {
            "theta1": self.theta1,
            "theta2": self.theta2,
            "A": self.A,
            "gamma": self.gamma,
            "metric": _metric_pack(self.metric),
            "valid": self.valid,
            "computed": self.computed,
        }
        mirrors = set()
        for k, pt in enumerate(self.patches):
            if pt.mirror_of >= 0:  # regenerated on load (half the file)
                out[f"patch{k}_mirror_of"] = np.array(pt.mirror_of)
                mirrors.add(f"d12_patch{k}")
                continue
            for name in ("p", "q", "A", "gamma", "metric", "valid", "computed"):
                out[f"patch{k}_{name}"] = _metric_pack(pt.metric) if name == "metric" else getattr(pt, name)
            out[f"patch{k}_p_ramp"] = np.asarray(pt.p_ramp, dtype=float)
            out[f"patch{k}_q_ramp"] = np.asarray(pt.q_ramp, dtype=float)
        for name, v in self.distance_samples.items():
            if not any(name == m or name.startswith(m + "_") for m in mirrors):
                out[f"dist_{name}"] = v
        out["meta"] = np.array(json.dumps(self.meta, sort_keys=True))
        out["key"] = np.array(self.meta.get("key", ""))
        return {k: np.asarray(v) for k, v in out.items()}

    def save(self, path: str | os.PathLike) -> Path:
        """Write the table atomically as a compressed ``.npz`` with its key and a checksum."""
        path = Path(path)
        if path.suffix != ".npz":
            raise UserError(f"{path}: table files must end in .npz")
        arrays = self._arrays()
        arrays["checksum"] = np.array(_checksum(arrays))
        write_with(path, lambda tmp: np.savez_compressed(tmp, **arrays))
        return path

    @classmethod
    def load(cls, path: str | os.PathLike, key: str | None = None) -> Table:
        """Read a table file; raise :class:`TableFileError` if it is corrupt or (with ``key``)
        not the table asked for."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except Exception as err:  # zip, npy or OS errors: all mean an unusable file
            raise TableFileError(f"{path}: unreadable table file ({type(err).__name__}: {err})") from None
        stored = str(arrays.pop("checksum", ""))
        if not stored or stored != _checksum(arrays):
            raise TableFileError(f"{path}: checksum mismatch (corrupt or edited table file)")
        try:
            meta = json.loads(str(arrays["meta"]))
            if meta.get("format") != FORMAT_VERSION:
                raise TableFileError(f"{path}: table format {meta.get('format')!r}, this gaitopt reads {FORMAT_VERSION}")
            if key is not None and str(arrays["key"]) != key:
                raise TableFileError(f"{path}: table key {str(arrays['key'])[:12]}... does not match the requested {key[:12]}...")
            sw = Swimmer(**meta["swimmer"])
            patches = []
            dist = {k[5:]: v for k, v in arrays.items() if k.startswith("dist_")}
            k = 0
            while f"patch{k}_p" in arrays or f"patch{k}_mirror_of" in arrays:
                if f"patch{k}_mirror_of" in arrays:
                    src = int(arrays[f"patch{k}_mirror_of"])
                    patches.append(patches[src].mirrored(src))
                    if f"d12_patch{src}" in dist:
                        _mirror_distance_patch(dist, src, k)
                else:
                    g = {n: arrays[f"patch{k}_{n}"] for n in ("p", "q", "A", "gamma", "metric", "valid", "computed", "p_ramp", "q_ramp")}
                    g["p_ramp"], g["q_ramp"] = tuple(float(x) for x in g["p_ramp"]), tuple(float(x) for x in g["q_ramp"])
                    g["valid"], g["computed"] = g["valid"].astype(bool), g["computed"].astype(bool)
                    g["metric"] = _metric_unpack(g["metric"])
                    patches.append(TablePatch(**g))
                k += 1
            tab = cls(
                arrays["theta1"], arrays["theta2"], arrays["A"], arrays["gamma"], _metric_unpack(arrays["metric"]),
                arrays["valid"].astype(bool), arrays["computed"].astype(bool), sw, meta, patches, dist,
            )
        except TableFileError:
            raise
        except Exception as err:  # missing entries, wrong shapes: a file of another layout
            raise TableFileError(f"{path}: not a table of this format ({type(err).__name__}: {err})") from None
        tab.meta["path"] = str(path)
        return tab

    # -- accuracy -------------------------------------------------------------------------------
    def check_accuracy(
        self, samples: int = 200, seed: int = 0, box: float = 2.6, workers=None, executor=None, progress: bool = True
    ) -> dict:
        """Surrogate against the direct BEM at random off-grid valid shapes; stored in ``meta``.

        Shapes from :func:`accuracy_shapes` (uniform, near the links 1-2 contact, near any
        contact); the near-boundary statistics use "smallest gap < clearance + b/2" and "gap of
        links 1-2 < clearance + b".  Errors of ``A`` are relative to ``max |A|`` over the table's
        computed nodes, of ``gamma`` to ``max |gamma|`` likewise, of ``M_r`` to ``max |M_r|``.
        """
        th = accuracy_shapes(self, samples, seed, box)
        A, G, M = sample_physics(self.swimmer, th, workers, executor, progress, "accuracy check: BEM")
        s = self.surrogate()
        dA, dG, dM = s.connection(th) - A, s.curvature(th) - G, s.metric(th) - M
        scA = float(np.abs(self.A[self.computed]).max())
        scG = float(np.abs(self.gamma[self.computed]).max())
        scM = float(np.abs(self.metric[self.computed]).max())
        sw = self.swimmer
        dmin = min_distance(sw, th)
        near = dmin < sw.clearance + 0.5 * sw.b
        near12 = pair_distances(sw, th, (1, 2)) < sw.clearance + sw.b

        def stats(d, sc, mask):
            d = d[mask].reshape(int(mask.sum()), -1)
            return {"max": float(np.abs(d).max() / sc), "rms": float(np.sqrt(np.mean(d**2)) / sc)} if d.size else None

        every = np.ones(len(th), bool)
        worst = int(np.argmax(np.abs(dA).reshape(len(th), -1).max(axis=1)))
        acc = {
            "samples": int(len(th)),
            "near_boundary": int(near.sum()),
            "near_12": int(near12.sum()),
            "seed": seed,
            "box": box,
            "A": stats(dA, scA, every),
            "A_near_boundary": stats(dA, scA, near),
            "A_near_12": stats(dA, scA, near12),
            "gamma": stats(dG, scG, every),
            "gamma_near_boundary": stats(dG, scG, near),
            "gamma_near_12": stats(dG, scG, near12),
            "metric": stats(dM, scM, every),
            "scales": {"max_abs_A": scA, "max_abs_gamma": scG, "max_abs_metric": scM},
            "worst_A_shape": th[worst].tolist(),
        }
        self.meta["accuracy"] = acc
        return acc


def accuracy_shapes(table: Table, samples: int, seed: int = 0, box: float = 2.6) -> NDArray:
    """Seeded random valid shapes for accuracy checks, inside the grid and ``|theta_i| <= box``.

    A third uniform over the valid shapes, a third near the clearance boundary of links 1 and 2
    (their gap within ``b`` of the clearance: the tip-to-tip contact where the connection is
    steepest), a third near the clearance boundary of any pair (smallest gap within ``b/2`` of
    the clearance).  Returned in that order.
    """
    sw = table.swimmer
    rng = np.random.default_rng(seed)
    lo = max(-box, table.theta1[0], table.theta2[0])
    hi = min(box, table.theta1[-1], table.theta2[-1])
    n = [samples - 2 * (samples // 3), samples // 3, samples // 3]
    got: list[list] = [[], [], []]
    for _ in range(500):
        cand = rng.uniform(lo, hi, (4000, 2))
        d12 = pair_distances(sw, cand, (1, 2))
        d = np.minimum(d12, min_distance(sw, cand)) if sw.links == 3 else d12
        ok = d >= sw.clearance
        masks = (ok, ok & (d12 < sw.clearance + sw.b), ok & (d < sw.clearance + 0.5 * sw.b))
        for k, m in enumerate(masks):
            got[k].extend(cand[m][: n[k] - len(got[k])])
        if all(len(g) >= m for g, m in zip(got, n)):
            break
    return np.array(got[0] + got[1] + got[2]).reshape(-1, 2)


def _metric_pack(M: NDArray) -> NDArray:
    """The three independent entries (M11, M21, M22) of symmetric 2x2 matrices (..., 2, 2)."""
    return np.stack([M[..., 0, 0], M[..., 1, 0], M[..., 1, 1]], axis=-1)


def _metric_unpack(v: NDArray) -> NDArray:
    out = np.empty(v.shape[:-1] + (2, 2))
    out[..., 0, 0], out[..., 1, 0], out[..., 0, 1], out[..., 1, 1] = v[..., 0], v[..., 1], v[..., 1], v[..., 2]
    return out


def _checksum(arrays: dict[str, NDArray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        v = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(v.dtype).encode())
        h.update(str(v.shape).encode())
        h.update(v.tobytes())
    return h.hexdigest()


def _sample_grid(swimmer, T, computed, sym, workers, executor, progress, label):
    """BEM physics at the computed nodes of a grid (half of them when ``sym``); NaN elsewhere."""
    shape = computed.shape
    N = computed.size
    flat = np.arange(N)
    todo = computed.ravel() & ((flat <= N - 1 - flat) if sym else True)
    idx = np.nonzero(todo)[0]
    A = np.full((N, 3, 2), np.nan)
    G = np.full((N, 3), np.nan)
    M = np.full((N, 2, 2), np.nan)
    A[idx], G[idx], M[idx] = sample_physics(swimmer, T.reshape(-1, 2)[idx], workers, executor, progress, label)
    if sym:
        mir = N - 1 - idx
        A[mir] = A[idx] * _MIRROR_A[:, None]
        G[mir] = G[idx] * _MIRROR_GAMMA
        M[mir] = M[idx]
    return A.reshape(shape + (3, 2)), G.reshape(shape + (3,)), M.reshape(shape + (2, 2))


def _base_error_estimate(t1: NDArray, t2: NDArray, A: NDArray, scale: float) -> NDArray:
    """Estimated interpolation error of the base grid (relative to ``scale``) at its nodes.

    The spline through every other node is compared with the samples at the others; bicubic
    interpolation error scales as h^4, so the base grid's error is taken as that difference / 16
    and spread over the neighbouring nodes.  The three nodes nearest the grid's edges, where the
    coarse spline's end conditions dominate, are left out.
    """
    from scipy.ndimage import maximum_filter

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
    return maximum_filter(diff, size=5)


def _patch_axis(lo: float, hi: float, h: float, ramp: float, margin: float, split=None, coarse: int = 1) -> tuple[NDArray, tuple]:
    """Axis covering the core [lo, hi] plus ramps and margins, and the weight's ramp points.

    Spacing at most ``h``; with ``split``, at most ``coarse * h`` below ``split``.
    """
    a, b = lo - ramp - margin, hi + ramp + margin

    def seg(x0, x1, hh):
        return np.linspace(x0, x1, int(np.ceil((x1 - x0) / hh - 1e-9)) + 1)

    if split is None or split <= a + coarse * h:
        x = seg(a, b, h)
    elif split >= b - h:
        x = seg(a, b, coarse * h)
    else:
        x = np.concatenate([seg(a, split, coarse * h)[:-1], seg(split, b, h)])
    return x, (lo - ramp, lo, hi, hi + ramp)


def _mirror_distance_patch(dist: dict, src: int, dst: int) -> None:
    """Pair (1, 2) distance samples of the mirror patch: d(-theta) = d(theta)."""
    dist[f"d12_patch{dst}_p"] = -dist[f"d12_patch{src}_p"][::-1]
    dist[f"d12_patch{dst}_q"] = -dist[f"d12_patch{src}_q"][::-1]
    dist[f"d12_patch{dst}"] = dist[f"d12_patch{src}"][::-1, ::-1].copy()


def _refined(x: NDArray, factor: int) -> NDArray:
    """Axis through every node of ``x`` with ``factor - 1`` equispaced nodes between neighbours."""
    x = np.asarray(x, dtype=float)
    inner = x[:-1, None] + (x[1:] - x[:-1])[:, None] * (np.arange(factor) / factor)
    return np.append(inner.ravel(), x[-1])


def _base_distance_samples(swimmer: Swimmer, t: NDArray, progress: bool) -> dict:
    """Exact signed pair distances on axes/grids refining the base axis ``t`` (module docstring)."""
    out = {}
    bar = Progress(len(swimmer.link_pairs()), "table: pair distances", progress)
    for pair in swimmer.link_pairs():
        i, j = pair
        name = f"d{i}{j}"
        var = pair_variables(swimmer.links, pair)
        if len(var) == 1:
            x = _refined(t, DIST_REFINE_1D)
            th = np.zeros((x.size, 2))
            th[:, var[0]] = x
            out[f"{name}_x"], out[name] = x, pair_distances(swimmer, th, pair)
        else:
            x = _refined(t, DIST_REFINE_2D)
            out[f"{name}_theta1"], out[f"{name}_theta2"] = x, x.copy()
            out[name] = pair_distances(swimmer, np.stack(np.meshgrid(x, x, indexing="ij"), axis=-1), pair)
        bar.update()
    bar.close()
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
    mirror pair ``(p, q) -> (-p, -q)`` is computed.
    """
    from scipy.ndimage import label

    lab, n = label(hot, structure=np.ones((3, 3)))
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

    if sym:  # make the set exactly mirror symmetric
        rects += [[-r[1], -r[0], -r[3], -r[2]] for r in rects]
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


def _build_patch(swimmer, core: tuple, box: tuple, workers, executor, progress, dist: dict) -> tuple[TablePatch, dict]:
    """A refinement patch with weight 1 on the rectangle ``core = (p0, p1, q0, q1)``, and the pair
    (1, 2) distance samples on its refined grid.  ``dist``: the base distance samples, which
    place the fine part of the p axis (links 1-2 gap below ``PATCH_FINE_DISTANCE_B * b``)."""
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
    if p.size * q.size > MAX_PATCH_NODES:
        raise RuntimeError(
            f"a refinement patch of {p.size}x{q.size} nodes would be needed (limit {MAX_PATCH_NODES}); "
            "use a smaller base step"
        )
    pf, qf = _refined(p, DIST_REFINE_2D), _refined(q, DIST_REFINE_2D)
    d12 = pair_distances(swimmer, unrotated(np.stack(np.meshgrid(pf, qf, indexing="ij"), axis=-1)), (1, 2))
    TH = unrotated(np.stack(np.meshgrid(p, q, indexing="ij"), axis=-1))
    dmin = d12[::DIST_REFINE_2D, ::DIST_REFINE_2D].copy()
    for pair in swimmer.link_pairs():
        if pair != (1, 2):
            dmin = np.minimum(dmin, pair_distances(swimmer, TH, pair))
    inside = np.all((TH >= box[0]) & (TH <= box[1]), axis=-1)
    valid = dmin >= swimmer.clearance
    computed = inside & (dmin >= physics_gap(swimmer))
    A, G, M = _sample_grid(swimmer, TH, computed, False, workers, executor, progress, "table: refinement patch")
    spacing = (float(np.diff(p).min()), q[1] - q[0])  # index-space energies on the graded p axis
    A, G, M = (smooth_fill(v, computed, spacing) for v in (A, G, M))
    return TablePatch(p, q, A, G, M, valid, computed, p_ramp, q_ramp), {"_p": pf, "_q": qf, "": d12}


# ---------------------------------------------------------------------------------------------
# shipped tables and the cache
# ---------------------------------------------------------------------------------------------


def cache_dir() -> Path:
    """Folder of cached tables: ``$GAITOPT_CACHE`` or ``~/.cache/gaitopt``."""
    env = os.environ.get("GAITOPT_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "gaitopt"


def cache_path(key: str) -> Path:
    return cache_dir() / f"table-{key[:20]}.npz"


def _file_key(path: Path) -> str | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            return str(z["key"])
    except Exception:
        return None


def shipped_table_path(swimmer: Swimmer, theta_range=DEFAULT_RANGE, step: float = DEFAULT_STEP) -> Path | None:
    """The shipped table file for this swimmer and grid, if one exists."""
    key = table_key(swimmer, theta_range, step)
    for name in SHIPPED:
        path = DATA_DIR / name
        if path.is_file() and _file_key(path) == key:
            return path
    return None


def get_table(
    swimmer: Swimmer,
    theta_range=None,
    step: float | None = None,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    progress: bool = True,
) -> Table:
    """The table of ``swimmer``: shipped, else cached, else built (with progress) and cached.

    Parameters
    ----------
    swimmer
        The body.
    theta_range, step
        Grid (defaults :data:`DEFAULT_RANGE`, :data:`DEFAULT_STEP`).
    workers, executor, progress
        For a build, see :func:`sample_physics`.

    A cached file that is unreadable, fails its checksum or has another key is reported with a
    warning and rebuilt.

    Examples
    --------
    >>> tab = get_table(Swimmer())  # the shipped three-link table
    >>> tab.surrogate().connection([0.3, -0.4]).shape
    (3, 2)
    """
    theta_range = DEFAULT_RANGE if theta_range is None else theta_range
    step = DEFAULT_STEP if step is None else step
    key = table_key(swimmer, theta_range, step)
    shipped = shipped_table_path(swimmer, theta_range, step)
    if shipped is not None:
        try:
            return Table.load(shipped, key)
        except TableFileError as err:
            warnings.warn(f"shipped table not usable, building instead: {err}", stacklevel=2)
    path = cache_path(key)
    if path.exists():
        try:
            return Table.load(path, key)
        except TableFileError as err:
            warnings.warn(f"cached table rebuilt: {err}", stacklevel=2)
    tab = Table.build(swimmer, theta_range, step, workers=workers, executor=executor, progress=progress)
    tab.save(path)
    tab.meta["path"] = str(path)
    return tab


def list_tables() -> list[dict]:
    """Shipped and cached table files with a summary of each (or the reason it is unusable)."""
    rows = []
    files = [("shipped", DATA_DIR / n) for n in SHIPPED if (DATA_DIR / n).is_file()]
    d = cache_dir()
    if d.is_dir():
        files += [("cached", p) for p in sorted(d.glob("table-*.npz"))]
    for kind, path in files:
        row = {"kind": kind, "path": str(path), "size_mb": round(path.stat().st_size / 2**20, 2)}
        try:
            tab = Table.load(path)
        except TableFileError as err:
            row["status"] = f"unusable: {err}"
            rows.append(row)
            continue
        m = tab.meta
        sw = tab.swimmer
        row.update(
            status="ok",
            swimmer=f"{sw.links} links, {sw.hydrodynamics}, a={sw.a:g}, a/b={sw.aspect_ratio:g}, hinge gap={sw.hinge_gap:g}, clearance={sw.clearance:g}, tol={sw.tol:g}",
            grid=f"[{m['grid']['range'][0]:g}, {m['grid']['range'][1]:g}]^2 step {m['grid']['actual_step']:.4g} ({m['grid']['shape'][0]}x{m['grid']['shape'][1]})"
            + "".join(f" + patch {p['shape'][0]}x{p['shape'][1]}" for p in m.get("patches", [])),
            valid_fraction=round(m["valid_fraction"], 4),
            build_seconds=round(m.get("build_seconds", float("nan")), 1),
            accuracy=m.get("accuracy"),
            up_to_date=m["key"] == table_key(sw, m["grid"]["range"], m["grid"]["step"]),
        )
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------
# accuracy report: gaitopt table check
# ---------------------------------------------------------------------------------------------

#: loop (4.6) of the paper: theta1 = -1.5 + 0.46 cos t, theta2 = 1.5 - 0.46 sin t, t in [0, 2 pi]
LOOP_46 = (-1.5, 0.46, 1.5, 0.46)


def loop46(n: int = 129) -> tuple[NDArray, NDArray]:
    """Times and shapes of loop (4.6), ``n`` samples over one period."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    c1, r1, c2, r2 = LOOP_46
    return t, np.c_[c1 + r1 * np.cos(t), c2 - r2 * np.sin(t)]


def accuracy_report(table: Table, samples: int = 400, seed: int = 0, workers=None, progress: bool = True) -> dict:
    """Surrogate against the direct BEM: ``A``, ``gamma``, ``M_r`` at random valid off-grid shapes
    (:meth:`Table.check_accuracy`), the exact pair distances near contact, and the net motion of
    loop (4.6) simulated with both models."""
    from gaitopt.physics.motion import simulate

    sw = table.swimmer
    t0 = time.perf_counter()
    acc = table.check_accuracy(samples=samples, seed=seed, workers=workers, progress=progress)
    # distances: each pair near its constraint, on the feasible side (gap in [c, c + b]) and on
    # the infeasible side with the links still apart (gap in [0, c))
    rng = np.random.default_rng(seed + 1)
    cand = rng.uniform(-2.6, 2.6, (40 * samples, 2))
    d = np.stack([pair_distances(sw, cand, p) for p in sw.link_pairs()], axis=-1)
    dist = table.pair_distances()
    dd = {}
    for k, (i, j) in enumerate(sw.link_pairs()):
        row = {}
        for side, lo_, hi_ in (("feasible", sw.clearance, sw.clearance + sw.b), ("infeasible", 0.0, sw.clearance)):
            sel = (d[:, k] >= lo_) & (d[:, k] < hi_)
            th = cand[sel][:samples]
            err = np.abs(dist(th)[:, k] - d[sel][:samples, k])
            row[side] = {"shapes": int(len(th)), "max": float(err.max()), "rms": float(np.sqrt(np.mean(err**2)))}
        dd[f"{i}{j}"] = row
    # loop (4.6): surrogate against direct BEM simulation of the same shape path
    t, loop = loop46()
    s = table.surrogate()
    t1 = time.perf_counter()
    ps = simulate(s, t, loop)[-1]
    t2 = time.perf_counter()
    pb = simulate(sw, t, loop)[-1]
    t3 = time.perf_counter()
    return {
        "swimmer": swimmer_dict(sw),
        "table": table.meta.get("path"),
        "grid": table.meta["grid"],
        "patches": table.meta["patches"],
        "build_seconds": table.meta.get("build_seconds"),
        "valid_fraction": table.meta["valid_fraction"],
        "accuracy": acc,
        "distances_near_clearance": dd,
        "loop46": {
            "final_pose_surrogate": ps.tolist(),
            "final_pose_bem": pb.tolist(),
            "difference": (ps - pb).tolist(),
            "seconds_surrogate": t2 - t1,
            "seconds_bem": t3 - t2,
        },
        "seconds": time.perf_counter() - t0,
    }


def accuracy_markdown(reports: list[dict], command: str) -> str:
    """Markdown summary of :func:`accuracy_report` results."""
    out = [
        "# Surrogate accuracy (shipped tables against the direct BEM)",
        "",
        f"Command: `{command}`",
        "",
        "Errors of the spline surrogate at seeded random valid off-grid shapes with |theta_i| <= 2.6 "
        "(`Table.check_accuracy`): a third uniform over the valid region, a third near the tip-to-tip "
        "contact of links 1 and 2 (their gap within b of the clearance), a third near any clearance "
        "boundary (smallest gap within b/2 of it), against the direct BEM at the same shapes; "
        "\"near\" columns: smallest gap within b/2 of the clearance, resp. links 1-2 within b.  `A` "
        "errors are relative to max |A| over the table, `gamma` to max |gamma|, `M_r` to max |M_r|.  "
        "Distances: spline minus exact signed distance, in length units (clearance = 1, b = 2), at "
        "random shapes (|theta_i| <= 2.6) where that pair's gap is within b above the clearance "
        "(feasible side) or between contact and the clearance (infeasible side).",
        "",
        "| table | grid | build | shapes (near / near 1-2) | max dA | RMS dA | max dA near | max dA near 1-2 | max dgamma | RMS dgamma | max dM |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in reports:
        a = r["accuracy"]
        g = r["grid"]
        grid = f"{g['shape'][0]}x{g['shape'][1]}, step {g['actual_step']:.4g}" + "".join(f" + {p['shape'][0]}x{p['shape'][1]} patch" for p in r["patches"])
        out.append(
            f"| {r['swimmer']['links']}-link {r['swimmer']['hydrodynamics']} | {grid} | {r['build_seconds']:.0f} s | "
            f"{a['samples']} ({a['near_boundary']} / {a['near_12']}) | {a['A']['max']:.2e} | {a['A']['rms']:.2e} | {a['A_near_boundary']['max']:.2e} | "
            f"{a['A_near_12']['max']:.2e} | "
            f"{a['gamma']['max']:.2e} | {a['gamma']['rms']:.2e} | {a['metric']['max']:.2e} |"
        )
    out += ["", "| table | pair | side | shapes | max error | RMS error |", "|---|---|---|---:|---:|---:|"]
    for r in reports:
        for pair, sides in r["distances_near_clearance"].items():
            for side, v in sides.items():
                out.append(f"| {r['swimmer']['links']}-link | ({pair[0]}, {pair[1]}) | {side} | {v['shapes']} | {v['max']:.2e} | {v['rms']:.2e} |")
    out += [
        "",
        "Loop (4.6), theta1 = -1.5 + 0.46 cos t, theta2 = 1.5 - 0.46 sin t, one period, the same "
        "shape path simulated with the surrogate and with the direct BEM (`gaitopt.physics.motion`, rtol 1e-10):",
        "",
        "| table | net (x, y, beta), surrogate | net (x, y, beta), direct BEM | difference | time surrogate / BEM |",
        "|---|---|---|---|---:|",
    ]
    for r in reports:
        lp = r["loop46"]
        fmt = ", ".join
        out.append(
            f"| {r['swimmer']['links']}-link | ({fmt(f'{v:.8f}' for v in lp['final_pose_surrogate'])}) | "
            f"({fmt(f'{v:.8f}' for v in lp['final_pose_bem'])}) | ({fmt(f'{v:.1e}' for v in lp['difference'])}) | "
            f"{lp['seconds_surrogate']:.2f} s / {lp['seconds_bem']:.1f} s |"
        )
    out.append("")
    return "\n".join(out)


def _cmd_check(args: argparse.Namespace) -> int:
    from gaitopt.io.atomic import write_json, write_text

    links = [args.links] if args.links else [3, 2]
    reports = []
    for n in links:
        sw = Swimmer(links=n)
        tab = get_table(sw, workers=args.workers, progress=not args.quiet)
        r = accuracy_report(tab, samples=args.samples, seed=args.seed, workers=args.workers, progress=not args.quiet)
        reports.append(r)
    command = "gaitopt table check" + (f" --links {args.links}" if args.links else "") + (
        f" --samples {args.samples}" if args.samples != 400 else "") + (f" --seed {args.seed}" if args.seed else "")
    text = accuracy_markdown(reports, command + (f" --out {args.out}" if args.out else ""))
    if args.out:
        out = Path(args.out)
        write_json(out / "surrogate_accuracy.json", {"command": command, "reports": reports})
        write_text(out / "surrogate_accuracy.md", text)
    print(text)
    return 0


# ---------------------------------------------------------------------------------------------
# command line: gaitopt table build | info
# ---------------------------------------------------------------------------------------------


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; a positive integer is allowed") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a positive integer is allowed")
    return v


def _finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not np.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r}: a finite number is allowed")
    return v


def _cmd_build(args: argparse.Namespace) -> int:
    from gaitopt.cli.common import swimmer_from_args

    sw = swimmer_from_args(args)
    rng = tuple(args.range) if args.range else DEFAULT_RANGE
    step = DEFAULT_STEP if args.step is None else args.step
    key = table_key(sw, rng, step)  # validates the grid options
    out = Path(args.out) if args.out else None
    if out is not None and out.suffix != ".npz":
        raise UserError(f"--out {args.out}: table files must end in .npz")
    if out is None and not args.force:
        existing = shipped_table_path(sw, rng, step)
        if existing is None and cache_path(key).exists():
            try:
                Table.load(cache_path(key), key)
                existing = cache_path(key)
            except TableFileError as err:
                print(f"gaitopt: warning: rebuilding: {err}", file=sys.stderr)
        if existing is not None:
            print(f"table up to date: {existing} (use --force to rebuild)")
            return 0
    tab = Table.build(sw, rng, step, workers=args.workers, progress=not args.quiet)
    tab.meta["command"] = "gaitopt " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["table"] else None
    if args.check:
        tab.check_accuracy(samples=args.check, workers=args.workers, progress=not args.quiet)
    path = tab.save(out if out is not None else cache_path(key))
    m = tab.meta
    print(f"table written: {path}")
    print(f"  grid {m['grid']['shape'][0]}x{m['grid']['shape'][1]}, {len(tab.patches)} patch(es), valid fraction {m['valid_fraction']:.3f}, "
          f"{m['computed_nodes']} nodes with BEM physics, built in {m['build_seconds']:.0f} s")
    if "accuracy" in m:
        a = m["accuracy"]
        print(f"  surrogate vs BEM at {a['samples']} shapes: max |dA| / max|A| = {a['A']['max']:.2e} (RMS {a['A']['rms']:.2e}), "
              f"max |dgamma| / max|gamma| = {a['gamma']['max']:.2e}")
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    rows = list_tables()
    if args.json:
        print(json.dumps(rows, indent=2, default=str))
        return 0
    print(f"cache folder: {cache_dir()}")
    if not rows:
        print("no tables (build one with: gaitopt table build --links 3)")
    for r in rows:
        print(f"{r['kind']}: {r['path']} ({r['size_mb']} MB)")
        if r["status"] != "ok":
            print(f"  {r['status']}")
            continue
        print(f"  swimmer: {r['swimmer']}")
        print(f"  grid: {r['grid']}; valid fraction {r['valid_fraction']}; built in {r['build_seconds']} s"
              + ("" if r["up_to_date"] else "; OUT OF DATE (key differs from this gaitopt's)"))
        a = r.get("accuracy")
        if a:
            print(f"  accuracy ({a['samples']} valid shapes, {a['near_boundary']} near the clearance): max |dA|/max|A| = {a['A']['max']:.2e}, "
                  f"RMS {a['A']['rms']:.2e}; max |dgamma|/max|gamma| = {a['gamma']['max']:.2e}")
        else:
            print("  accuracy: not recorded")
    return 0


def register_cli(subparsers) -> None:
    """Add ``gaitopt table build``, ``gaitopt table check`` and ``gaitopt table info``."""
    from gaitopt.cli.common import add_swimmer_args

    p = subparsers.add_parser("table", help="build and list connection tables")
    sub = p.add_subparsers(dest="table_command", parser_class=type(p))
    sub.required = True
    b = sub.add_parser("build", help="build (or confirm) the table of a swimmer")
    add_swimmer_args(b)
    b.add_argument("--range", nargs=2, type=_finite_float, metavar=("LO", "HI"), help=f"angle range (default {DEFAULT_RANGE[0]} {DEFAULT_RANGE[1]})")
    b.add_argument("--step", type=_finite_float, help=f"base grid step in radians (default {DEFAULT_STEP})")
    b.add_argument("--workers", type=_positive_int, help="worker processes (default: all cores)")
    b.add_argument("--check", type=int, default=0, metavar="N", help="measure accuracy at N random valid shapes and record it")
    b.add_argument("--out", help="write here instead of the cache (.npz)")
    b.add_argument("--force", action="store_true", help="rebuild even if a shipped or cached table exists")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=_cmd_build)
    c = sub.add_parser("check", help="surrogate of the shipped tables against the direct BEM (accuracy report)")
    c.add_argument("--links", type=int, choices=(2, 3), help="only this swimmer (default: both shipped tables)")
    c.add_argument("--samples", type=_positive_int, default=400, help="random valid shapes (default 400)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--workers", type=_positive_int, help="worker processes (default: all cores)")
    c.add_argument("--out", help="folder for surrogate_accuracy.md and .json")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=_cmd_check)
    i = sub.add_parser("info", help="list shipped and cached tables")
    i.add_argument("--json", action="store_true", help="print JSON")
    i.set_defaults(func=_cmd_info)

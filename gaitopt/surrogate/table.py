"""The connection table: samples of A, gamma, M_r of one swimmer on a grid, its key, its file, its surrogate.

A :class:`Table` holds, for one :class:`~gaitopt.physics.swimmer.Swimmer`, samples on a regular grid
``theta1 x theta2`` of the local connection ``A`` (eq. 2.9), its curvature ``gamma``
(eqs. 4.2-4.3) and the reduced metric ``M_r`` (docs/theory.md), all from the direct BEM,
plus the exact signed distances of every constrained link pair on finer grids, and the
refinement patches (:class:`TablePatch`) near the links' tip-to-tip contact.  Its
:meth:`Table.surrogate` is the bicubic spline model of :mod:`gaitopt.surrogate.splines` that the
optimiser evaluates (numpy and CasADi faces).

How a table is made is :mod:`gaitopt.surrogate.build`; every constant of that algorithm is
defined here, because it is part of the cache key (:func:`table_key`).  Files are ``.npz``
written atomically with their key and a checksum (:meth:`Table.save`); :meth:`Table.load`
raises :class:`TableFileError` for a file that is corrupt, of another format or for another
table.  Where tables are found: :mod:`gaitopt.surrogate.store`.

Symmetries (:func:`symmetry_image`; tests/surrogate checks them against the BEM).  Mirror:
reflecting the body in its x axis maps ``theta`` to ``-theta`` with
``A(-theta) = diag(-1, 1, 1) A(theta)``, ``gamma(-theta) = diag(1, -1, -1) gamma(theta)``,
``M_r(-theta) = M_r(theta)`` (:data:`MIRROR_A`, :data:`MIRROR_GAMMA`).  Swap: turning the body
front to back (links 1 and 2 trade places) maps ``(theta1, theta2)`` to ``(theta2, theta1)``
with ``A(swap theta) = (diag(-1, -1, 1) A(theta)) P``, ``gamma -> diag(1, 1, -1) gamma``,
``M_r -> P M_r P`` (``P`` swaps the two columns; :data:`SWAP_A`, :data:`SWAP_GAMMA`); the link
pair distances are invariant (with pairs (1, 3) and (2, 3) trading places).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.io.atomic import write_with
from gaitopt.physics import bem
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.distances import PairDistances, Spline1D, pair_variables
from gaitopt.surrogate.splines import GridSpline, Patch, PatchedSpline, Surrogate, metric_pack, metric_unpack, unrotated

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
#: BEM tolerance of the table samples (``Swimmer.tol`` where that is looser): its error in A is
#: ~1e-9 of max |A| (docs/tables-and-surrogate.md), far below the spline's 2e-6 goal
TABLE_BEM_TOL = 1e-6
#: version of the build recipe beyond the constants here (2: swap symmetry, one BEM solve per shape)
RECIPE = 2
#: mirror maps (theta -> -theta) of the rows of A and gamma
MIRROR_A = np.array([-1.0, 1.0, 1.0])
MIRROR_GAMMA = np.array([1.0, -1.0, -1.0])
#: swap maps ((theta1, theta2) -> (theta2, theta1): the body turned front to back) of the rows of
#: A (whose columns swap too) and gamma; M_r's rows and columns swap
SWAP_A = np.array([-1.0, -1.0, 1.0])
SWAP_GAMMA = np.array([1.0, 1.0, -1.0])


class TableFileError(ValueError):
    """A table file that is corrupt, of another format, or for another swimmer or grid."""


# ---------------------------------------------------------------------------------------------
# keys, grids
# ---------------------------------------------------------------------------------------------


def grid_params(theta_range, step) -> tuple[float, float, float]:
    """Validated ``(lo, hi, step)`` of a table grid (``theta_range = (lo, hi)``); :class:`UserError` names the parameter."""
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
    lo, hi, step = grid_params(theta_range, step)
    payload = {
        "format": FORMAT_VERSION,
        "bem_version": bem.BEM_VERSION,
        # the last slot held a finite-difference step, no longer used: kept so the shipped keys still match
        "bem": [bem.RATE, bem.MIN_TERMS, bem.MAX_TERMS, None],
        "table_bem_tol": TABLE_BEM_TOL,
        "recipe": RECIPE,
        "swimmer": swimmer.as_dict(),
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


def bem_swimmer(swimmer: Swimmer) -> Swimmer:
    """The swimmer whose BEM fills a table: ``swimmer`` with ``tol = max(swimmer.tol, TABLE_BEM_TOL)``.

    Examples
    --------
    >>> bem_swimmer(Swimmer()).tol
    1e-06
    """
    return swimmer.with_(tol=max(float(swimmer.tol), TABLE_BEM_TOL))


def symmetry_image(A: NDArray, G: NDArray, M: NDArray, mirror: bool, swap: bool) -> tuple[NDArray, NDArray, NDArray]:
    """``A``, ``gamma``, ``M_r`` (stacked: (k, 3, 2), (k, 3), (k, 2, 2)) at the image shapes under
    the mirror and/or the swap (module docstring).

    Examples
    --------
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> th = np.array([0.4, -1.1])
    >>> A, G, M = (v[None] for v in (sw.connection(th), sw.curvature(th), sw.metric(th)))
    >>> bool(np.allclose(symmetry_image(A, G, M, True, True)[0][0], sw.connection(-th[::-1])))
    True
    """
    if swap:
        A, G, M = (SWAP_A[:, None] * A)[..., ::-1], SWAP_GAMMA * G, M[..., ::-1, ::-1]
    if mirror:
        A, G = MIRROR_A[:, None] * A, MIRROR_GAMMA * G
    return A, G, M


def orbits(n: int, images: list[NDArray]) -> tuple[NDArray, NDArray]:
    """Representatives of the orbits of ``n`` nodes under a group of involutions given by their flat
    index ``images`` (each maps node k to ``images[e][k]``; the list closed under composition).

    Returns ``rep`` (the smallest index in each node's orbit) and ``via`` (the element taking the
    representative to the node, -1 for the representatives themselves).

    Examples
    --------
    >>> rep, via = orbits(4, [np.array([3, 2, 1, 0])])
    >>> rep.tolist(), via.tolist()
    ([0, 1, 1, 0], [-1, -1, 0, 0])
    """
    rep = np.arange(n)
    via = np.full(n, -1)
    for e, img in enumerate(images):
        better = img < rep
        rep = np.where(better, img, rep)
        via = np.where(better, e, via)
    return rep, via


def physics_gap(swimmer: Swimmer) -> float:
    """Smallest link gap at which the table evaluates the BEM."""
    return max(PHYSICS_GAP * swimmer.clearance, PHYSICS_GAP_MIN_B * swimmer.b)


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
            self.A[::-1, ::-1] * MIRROR_A[:, None],
            self.gamma[::-1, ::-1] * MIRROR_GAMMA,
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
        The node holds BEM physics (otherwise a smooth fill, :func:`gaitopt.surrogate.fill.smooth_fill`).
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
        >>> from gaitopt.surrogate.build import build_table
        >>> sw = Swimmer(hydrodynamics="decoupled")
        >>> s = build_table(sw, theta_range=(-1.0, 1.0), step=0.25, workers=1, progress=False).surrogate()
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
            "metric": metric_pack(self.metric),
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
                out[f"patch{k}_{name}"] = metric_pack(pt.metric) if name == "metric" else getattr(pt, name)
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
                        mirror_distance_patch(dist, src, k)
                else:
                    g = {n: arrays[f"patch{k}_{n}"] for n in ("p", "q", "A", "gamma", "metric", "valid", "computed", "p_ramp", "q_ramp")}
                    g["p_ramp"], g["q_ramp"] = tuple(float(x) for x in g["p_ramp"]), tuple(float(x) for x in g["q_ramp"])
                    g["valid"], g["computed"] = g["valid"].astype(bool), g["computed"].astype(bool)
                    g["metric"] = metric_unpack(g["metric"])
                    patches.append(TablePatch(**g))
                k += 1
            tab = cls(
                arrays["theta1"], arrays["theta2"], arrays["A"], arrays["gamma"], metric_unpack(arrays["metric"]),
                arrays["valid"].astype(bool), arrays["computed"].astype(bool), sw, meta, patches, dist,
            )
        except TableFileError:
            raise
        except Exception as err:  # missing entries, wrong shapes: a file of another layout
            raise TableFileError(f"{path}: not a table of this format ({type(err).__name__}: {err})") from None
        tab.meta["path"] = str(path)
        return tab


def _checksum(arrays: dict[str, NDArray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        v = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(v.dtype).encode())
        h.update(str(v.shape).encode())
        h.update(v.tobytes())
    return h.hexdigest()


def mirror_distance_patch(dist: dict, src: int, dst: int) -> None:
    """Pair (1, 2) distance samples of the mirror patch: d(-theta) = d(theta)."""
    dist[f"d12_patch{dst}_p"] = -dist[f"d12_patch{src}_p"][::-1]
    dist[f"d12_patch{dst}_q"] = -dist[f"d12_patch{src}_q"][::-1]
    dist[f"d12_patch{dst}"] = dist[f"d12_patch{src}"][::-1, ::-1].copy()

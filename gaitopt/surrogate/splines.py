"""Bicubic spline surrogate of the connection, curvature and reduced metric, with numpy and CasADi faces.

Both faces evaluate the *same* tensor-product B-spline: the coefficients are computed once by
scipy (FITPACK interpolation, ``s = 0``) and handed to ``casadi.Function.bspline`` with the same
knots, so the two agree to rounding (tests/surrogate/test_splines.py).  CasADi's spline is zero outside
its knots, which is why tables cover the optimiser's box with a margin.  CasADi's B-spline node
evaluates in ``MX`` graphs only (it has no ``SX`` expansion): call the Functions on ``MX``
symbols, e.g. map them over all collocation points and feed their values to an ``SX`` function
(gaitopt/optimal/nlp.py does this); first and second derivatives are exact (B-spline derivatives).

Refinement patches.  Where links 1 and 2 approach tip to tip (C-shapes, ``|theta2 - theta1|``
near 4.2 for the paper's body) the connection changes on a scale of a few hundredths of a
radian, far finer than the rest of shape space needs.  A table then adds *patches*: bicubic
splines on rectangles of the rotated coordinates

    p = theta2 - theta1,   q = theta1 + theta2,

sampled finely across the contact arc (p) and more coarsely along it (q), blended in as

    f(theta) = f_base(theta) + sum_k w_k(theta) (f_k(p, q) - f_base(theta)),
    w_k = bump(p) bump(q),

with C2 piecewise-cubic bumps (B-splines, 0 outside the patch, 1 on its core), so that ``f`` is
C2 and both faces still evaluate identical splines (:class:`PatchedSpline`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import RectBivariateSpline

from gaitopt.surrogate.jets import Basis, curve_jet, leibniz, multi_indices, rotate_jet, tensor_jet


def metric_pack(M: ArrayLike) -> NDArray:
    """The three independent entries ``(M11, M21, M22)`` of symmetric 2x2 matrices ``(..., 2, 2)``.

    Examples
    --------
    >>> metric_pack([[1.0, 2.0], [2.0, 3.0]]).tolist()
    [1.0, 2.0, 3.0]
    """
    M = np.asarray(M, dtype=float)
    return np.stack([M[..., 0, 0], M[..., 1, 0], M[..., 1, 1]], axis=-1)


def metric_unpack(v: ArrayLike) -> NDArray:
    """Symmetric 2x2 matrices ``(..., 2, 2)`` from their entries ``(M11, M21, M22)`` (inverse of :func:`metric_pack`).

    Examples
    --------
    >>> metric_unpack([1.0, 2.0, 3.0]).tolist()
    [[1.0, 2.0], [2.0, 3.0]]
    """
    v = np.asarray(v, dtype=float)
    out = np.empty(v.shape[:-1] + (2, 2))
    out[..., 0, 0] = v[..., 0]
    out[..., 1, 0] = out[..., 0, 1] = v[..., 1]
    out[..., 1, 1] = v[..., 2]
    return out


@dataclass
class GridSpline:
    """A bicubic interpolating spline of ``m`` scalar fields sampled on a regular grid.

    Parameters
    ----------
    x, y
        Grid coordinates (increasing), lengths ``nx``, ``ny`` (at least 4 each).
    values
        Samples, shape (nx, ny, m).
    """

    x: NDArray
    y: NDArray
    values: NDArray
    tx: NDArray = field(init=False)
    ty: NDArray = field(init=False)
    coeffs: NDArray = field(init=False)  # (ncx, ncy, m)

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=float)
        self.y = np.asarray(self.y, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if v.ndim == 2:
            v = v[:, :, None]
        if v.shape[:2] != (self.x.size, self.y.size):
            raise ValueError(f"values shape {v.shape} does not match grid ({self.x.size}, {self.y.size})")
        if not np.all(np.isfinite(v)):
            raise ValueError("spline samples must be finite (fill invalid cells first)")
        self.values = v
        self._splines = [RectBivariateSpline(self.x, self.y, v[:, :, k], kx=3, ky=3, s=0) for k in range(v.shape[2])]
        tx, ty, _ = self._splines[0].tck
        self.tx, self.ty = np.asarray(tx), np.asarray(ty)
        self.coeffs = np.stack([np.asarray(sp.tck[2]).reshape(tx.size - 4, ty.size - 4) for sp in self._splines], -1)

    @property
    def m(self) -> int:
        return int(self.values.shape[2])

    def __call__(self, p: ArrayLike, dx: int = 0, dy: int = 0) -> NDArray:
        """Values (or partial derivatives) at points ``p`` of shape (..., 2) -> (..., m)."""
        p = np.asarray(p, dtype=float)
        flat = p.reshape(-1, 2)
        out = np.stack([sp.ev(flat[:, 0], flat[:, 1], dx=dx, dy=dy) for sp in self._splines], axis=-1)
        return out.reshape(p.shape[:-1] + (self.m,))

    def casadi(self, name: str):
        """A CasADi Function ``p (2x1) -> (m x 1)`` evaluating the same B-spline."""
        import casadi as ca

        flat = self.coeffs.transpose(1, 0, 2).ravel()  # value fastest, then x, then y
        return ca.Function.bspline(name, [self.tx.tolist(), self.ty.tolist()], flat.tolist(), [3, 3], self.m, {})

    def jet(self, p: ArrayLike, order: int) -> NDArray:
        """All partial derivatives up to ``order`` at points (P, 2): (n, P, m) (:mod:`gaitopt.surrogate.jets`)."""
        if getattr(self, "_basis", None) is None:
            self._basis = (Basis(self.tx), Basis(self.ty))
        return tensor_jet(*self._basis, self.coeffs, p, order)


def rotated(theta: ArrayLike) -> NDArray:
    """Patch coordinates ``(p, q) = (theta2 - theta1, theta1 + theta2)`` of shapes (..., 2)."""
    th = np.asarray(theta, dtype=float)
    return np.stack([th[..., 1] - th[..., 0], th[..., 0] + th[..., 1]], axis=-1)


def unrotated(pq: ArrayLike) -> NDArray:
    """Shapes ``theta`` of patch coordinates ``(p, q)`` (inverse of :func:`rotated`)."""
    pq = np.asarray(pq, dtype=float)
    return np.stack([0.5 * (pq[..., 1] - pq[..., 0]), 0.5 * (pq[..., 1] + pq[..., 0])], axis=-1)


class Bump:
    """C2 piecewise-cubic bump: 0 below ``x0``, rising to 1 at ``x1``, 1 up to ``x2``, 0 from ``x3``.

    A cubic B-spline with clamped ends and coefficients ``(0, 0, 0, 1, 1, 1, 1, 0, 0, 0)``: the
    three zero coefficients at each end make value, slope and curvature vanish there, so the
    extension by zero is C2.  CasADi evaluates the same B-spline (zero outside its knots).

    Examples
    --------
    >>> w = Bump(0.0, 1.0, 2.0, 3.0)
    >>> [round(float(w(x)), 12) for x in (-1.0, 0.0, 1.5, 3.0)]
    [0.0, 0.0, 1.0, 0.0]
    """

    def __init__(self, x0: float, x1: float, x2: float, x3: float) -> None:
        from scipy.interpolate import BSpline

        x0, x1, x2, x3 = (float(v) for v in (x0, x1, x2, x3))
        if not (x0 < x1 <= x2 < x3):
            raise ValueError(f"bump needs x0 < x1 <= x2 < x3, got {(x0, x1, x2, x3)}")
        self.ramp = (x0, x1, x2, x3)
        r, f = (x1 - x0) / 3.0, (x3 - x2) / 3.0
        inner = [x0 + r, x0 + 2 * r, x1] + ([x2] if x2 > x1 else []) + [x2 + f, x2 + 2 * f]
        self.t = np.array([x0] * 4 + inner + [x3] * 4)
        self.c = np.zeros(self.t.size - 4)
        self.c[3:-3] = 1.0
        self._sp = BSpline(self.t, self.c, 3, extrapolate=False)

    def __call__(self, x: ArrayLike, nu: int = 0) -> NDArray:
        v = self._sp(np.asarray(x, dtype=float), nu=nu)
        return np.nan_to_num(v, nan=0.0)

    def casadi(self, name: str):
        import casadi as ca

        return ca.Function.bspline(name, [self.t.tolist()], self.c.tolist(), [3], 1, {})

    def jet(self, x: ArrayLike, order: int) -> NDArray:
        """Derivatives ``0..order`` at ``x``: (order + 1, P), zero outside ``(x0, x3)``."""
        x = np.asarray(x, dtype=float)
        if getattr(self, "_basis", None) is None:
            self._basis = Basis(self.t)
        return curve_jet(self._basis, self.c, x, order) * ((x > self.ramp[0]) & (x < self.ramp[3]))


class Patch:
    """A bicubic spline on a rectangle of ``(p, q)`` (:func:`rotated`) with its blending weight.

    Parameters
    ----------
    p, q
        Patch axes (increasing).
    values
        Samples, shape (np, nq, m).
    p_ramp, q_ramp
        ``(x0, x1, x2, x3)`` of the weight's bumps in ``p`` and ``q`` (inside the axes' span).
    """

    def __init__(self, p, q, values, p_ramp, q_ramp) -> None:
        self.spline = GridSpline(p, q, values)
        self.bp = Bump(*p_ramp)
        self.bq = Bump(*q_ramp)
        for name, ax, ramp in (("p", self.spline.x, p_ramp), ("q", self.spline.y, q_ramp)):
            if ramp[0] < ax[0] - 1e-12 or ramp[3] > ax[-1] + 1e-12:
                raise ValueError(f"patch weight support {ramp} leaves the {name} axis [{ax[0]}, {ax[-1]}]")

    def weight(self, pq: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """``w``, ``dw/dp``, ``dw/dq`` at patch coordinates (..., 2)."""
        bp, bq = self.bp(pq[..., 0]), self.bq(pq[..., 1])
        return bp * bq, self.bp(pq[..., 0], 1) * bq, bp * self.bq(pq[..., 1], 1)


class PatchedSpline:
    """A base :class:`GridSpline` over ``theta`` blended with refinement :class:`Patch` es.

    ``f = f_base + sum_k w_k (f_k - f_base)``; with no patches it is the base spline.  Values
    and first derivatives in numpy; :meth:`casadi` builds the same function in CasADi.
    """

    def __init__(self, base: GridSpline, patches=()) -> None:
        self.base = base
        self.patches = list(patches)
        for pt in self.patches:
            if pt.spline.m != base.m:
                raise ValueError("patch and base splines must have the same number of fields")

    @property
    def m(self) -> int:
        return self.base.m

    def __call__(self, p: ArrayLike, dx: int = 0, dy: int = 0) -> NDArray:
        """Values (``dx = dy = 0``) or a first partial derivative at shapes (..., 2) -> (..., m)."""
        if dx + dy > 1:
            raise ValueError("patched splines give values and first derivatives only")
        th = np.asarray(p, dtype=float)
        out = self.base(th, dx, dy)
        if not self.patches:
            return out
        flat = th.reshape(-1, 2)
        res = out.reshape(-1, self.m)
        f0 = self.base(flat) if dx + dy else res.copy()
        pq = rotated(flat)
        for pt in self.patches:
            w, wp, wq = pt.weight(pq)
            k = np.nonzero(w != 0.0)[0] if dx + dy == 0 else np.nonzero((w != 0.0) | (wp != 0.0) | (wq != 0.0))[0]
            if k.size == 0:
                continue
            fk = pt.spline(pq[k])
            if dx + dy == 0:
                res[k] += w[k, None] * (fk - f0[k])
                continue
            # d/dtheta1 = -d/dp + d/dq, d/dtheta2 = d/dp + d/dq
            sgn = -1.0 if dx else 1.0
            dfk = sgn * pt.spline(pq[k], dx=1) + pt.spline(pq[k], dy=1)
            dw = sgn * wp[k] + wq[k]
            res[k] += dw[:, None] * (fk - f0[k]) + w[k, None] * (dfk - self.base(flat[k], dx, dy))
        return res.reshape(out.shape)

    def jet(self, theta: ArrayLike, order: int) -> NDArray:
        """All partial derivatives up to ``order`` in ``theta`` at shapes (P, 2): (n, P, m).

        The blend ``f0 + sum_k w_k (f_k - f0)`` by the product rule, each patch's part computed
        in its ``(p, q)`` and rotated to ``theta`` (:func:`gaitopt.surrogate.jets.rotate_jet`);
        only the shapes inside a patch's support evaluate it.
        """
        th = np.asarray(theta, dtype=float).reshape(-1, 2)
        out = self.base.jet(th, order)
        if not self.patches:
            return out
        f0 = out.copy()
        pq = rotated(th)
        mi = multi_indices(order)
        for pt in self.patches:
            (p0, *_, p3), (q0, *_, q3) = pt.bp.ramp, pt.bq.ramp
            k = np.nonzero((pq[:, 0] > p0) & (pq[:, 0] < p3) & (pq[:, 1] > q0) & (pq[:, 1] < q3))[0]
            if k.size == 0:
                continue
            wp, wq = pt.bp.jet(pq[k, 0], order), pt.bq.jet(pq[k, 1], order)
            W = np.repeat(np.stack([wp[a] * wq[b] for a, b in mi])[..., None], out.shape[2], axis=2)
            blend = rotate_jet(leibniz(W, pt.spline.jet(pq[k], order), order), order)
            out[:, k] += blend - leibniz(rotate_jet(W, order), f0[:, k], order)
        return out

    def casadi(self, name: str):
        """A CasADi Function ``theta (2x1) -> (m x 1)``."""
        import casadi as ca

        fb = self.base.casadi(f"{name}_base")
        if not self.patches:
            return fb
        th = ca.MX.sym("theta", 2)
        p, q = th[1] - th[0], th[0] + th[1]
        f0 = fb(th)
        out = f0
        for k, pt in enumerate(self.patches):
            fk = pt.spline.casadi(f"{name}_patch{k}")
            w = pt.bp.casadi(f"{name}_wp{k}")(p) * pt.bq.casadi(f"{name}_wq{k}")(q)
            out = out + w * (fk(ca.vertcat(p, q)) - f0)
        return ca.Function(name, [th], [out], ["theta"], [name])


#: order of the connection's components in the spline: column-major (CasADi's reshape order)
_A_INDEX = [(0, 0), (1, 0), (2, 0), (0, 1), (1, 1), (2, 1)]


class Surrogate:
    """Spline surrogate of ``A(theta)``, ``gamma(theta)`` and ``M_r(theta)`` from a table.

    Parameters
    ----------
    theta1, theta2
        Grid axes.
    A, gamma, metric
        Samples of shape (n1, n2, 3, 2), (n1, n2, 3), (n1, n2, 2, 2), finite everywhere
        (invalid cells already filled by the table).
    distance
        Optional callable ``theta (..., 2) -> (..., npairs)`` of smooth pair distances, and
        ``distance_casadi`` its CasADi counterpart, supplied by the table.
    clearance
        The smallest allowed pair distance (``swimmer.clearance``), kept as
        ``clearance_required``.
    patches
        Optional refinement patches: objects with attributes ``p``, ``q`` (axes), ``A``,
        ``gamma``, ``metric`` (samples on the ``(p, q)`` grid, shapes as above) and ``p_ramp``,
        ``q_ramp`` (the blending bumps), see :class:`PatchedSpline`.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.linspace(-1.0, 1.0, 6)
    >>> A = np.zeros((6, 6, 3, 2)); A[..., 2, 0] = 1.0
    >>> s = Surrogate(g, g, A, np.zeros((6, 6, 3)), np.tile(np.eye(2), (6, 6, 1, 1)))
    >>> float(np.round(s.connection([0.1, 0.2])[2, 0], 12))
    1.0
    """

    def __init__(self, theta1, theta2, A, gamma, metric, distance=None, distance_casadi=None, clearance=0.0, patches=()):
        self.theta1 = np.asarray(theta1, dtype=float)
        self.theta2 = np.asarray(theta2, dtype=float)
        self.patches = list(patches)

        def fields(A, gamma, metric):
            A, gamma, metric = (np.asarray(v, dtype=float) for v in (A, gamma, metric))
            return (
                np.stack([A[:, :, i, j] for i, j in _A_INDEX], axis=-1),
                gamma,
                metric_pack(metric),
            )

        base = fields(A, gamma, metric)
        pf = [fields(pt.A, pt.gamma, pt.metric) for pt in self.patches]
        splines = []
        for k in range(3):
            patches_k = [Patch(pt.p, pt.q, f[k], pt.p_ramp, pt.q_ramp) for pt, f in zip(self.patches, pf)]
            splines.append(PatchedSpline(GridSpline(self.theta1, self.theta2, base[k]), patches_k))
        self._A, self._gamma, self._M = splines
        self._distance = distance
        self._distance_casadi = distance_casadi
        self.clearance_required = float(clearance)
        self._casadi = None

    # -- numpy face ---------------------------------------------------------------------------
    @staticmethod
    def _unflatten_A(v: NDArray) -> NDArray:
        out = np.empty(v.shape[:-1] + (3, 2))
        for k, (i, j) in enumerate(_A_INDEX):
            out[..., i, j] = v[..., k]
        return out

    def connection(self, theta: ArrayLike) -> NDArray:
        """``A(theta)``, shape (..., 3, 2)."""
        return self._unflatten_A(self._A(theta))

    def connection_derivative(self, theta: ArrayLike, wrt: int) -> NDArray:
        """``dA/dtheta_wrt`` (wrt = 0 or 1), shape (..., 3, 2)."""
        return self._unflatten_A(self._A(theta, dx=int(wrt == 0), dy=int(wrt == 1)))

    def curvature(self, theta: ArrayLike) -> NDArray:
        """``gamma(theta)`` (spline of the BEM curvature samples), shape (..., 3)."""
        return self._gamma(theta)

    def curvature_derivative(self, theta: ArrayLike, wrt: int) -> NDArray:
        return self._gamma(theta, dx=int(wrt == 0), dy=int(wrt == 1))

    def metric(self, theta: ArrayLike) -> NDArray:
        """Reduced metric ``M_r(theta)``, shape (..., 2, 2)."""
        return metric_unpack(self._M(theta))

    def metric_derivative(self, theta: ArrayLike, wrt: int) -> NDArray:
        return metric_unpack(self._M(theta, dx=int(wrt == 0), dy=int(wrt == 1)))

    def distances(self, theta: ArrayLike) -> NDArray:
        """Smooth signed distance of each constrained link pair, shape (..., npairs)."""
        if self._distance is None:
            raise RuntimeError("this surrogate has no distance functions (build it from a table)")
        return self._distance(theta)

    def clearance(self, theta: ArrayLike, required: float | None = None) -> NDArray:
        """Smallest smooth pair distance minus the required clearance (>= 0 means valid).

        ``required`` defaults to :attr:`clearance_required`; raises RuntimeError without
        distance functions (:meth:`distances`).
        """
        need = self.clearance_required if required is None else required
        return np.min(self.distances(theta), axis=-1) - need

    def jet(self, field: str, theta: ArrayLike, order: int) -> NDArray:
        """Jet of ``field`` (``"A"`` column-major, ``"gamma"``, ``"metric"`` as ``(M11, M21, M22)``,
        ``"distance"``) at shapes (P, 2): (n, P, m), the multi-indices of :func:`gaitopt.surrogate.jets.multi_indices`.

        Examples
        --------
        >>> import numpy as np
        >>> g = np.linspace(-1.0, 1.0, 6)
        >>> A = np.zeros((6, 6, 3, 2)); A[..., 2, 0] = np.linspace(0.0, 1.0, 6)[:, None]  # A_20 = (theta1 + 1) / 2
        >>> s = Surrogate(g, g, A, np.zeros((6, 6, 3)), np.tile(np.eye(2), (6, 6, 1, 1)))
        >>> s.jet("A", [[0.0, 0.0]], 1)[:, 0, 2].round(12).tolist()  # value, d/dtheta1, d/dtheta2
        [0.5, 0.5, 0.0]
        """
        th = np.asarray(theta, dtype=float).reshape(-1, 2)
        if field != "distance":
            return {"A": self._A, "gamma": self._gamma, "metric": self._M}[field].jet(th, order)
        dist = self._distance
        if hasattr(dist, "jet"):  # one spline of all pairs (a GridSpline)
            return dist.jet(th, order)
        if dist is None or not hasattr(dist, "splines"):
            raise RuntimeError("this surrogate has no distance splines (build it from a table)")
        mi = multi_indices(order)
        out = np.zeros((len(mi), th.shape[0], len(dist.splines)))
        for c, (sp, var) in enumerate(zip(dist.splines, dist.variables)):
            if len(var) == 2:
                out[:, :, c] = sp.jet(th, order)[..., 0]
                continue
            for i, ab in enumerate(mi):
                if ab[1 - var[0]] == 0:
                    out[i, :, c] = sp(th[:, var[0]], nu=ab[var[0]])
        return out

    # -- CasADi face --------------------------------------------------------------------------
    def casadi(self):
        """CasADi Functions of ``theta`` (2x1): ``A`` (3x2), ``gamma`` (3x1), ``metric`` (2x2),
        and ``distance`` (npairs x 1) when available.  Exact first and second derivatives."""
        if self._casadi is None:
            import casadi as ca

            th = ca.MX.sym("theta", 2)
            fA = self._A.casadi("A_spline")
            fg = self._gamma.casadi("gamma_spline")
            fM = self._M.casadi("M_spline")
            m = fM(th)
            out = {
                "A": ca.Function("A", [th], [ca.reshape(fA(th), 3, 2)], ["theta"], ["A"]),
                "gamma": ca.Function("gamma", [th], [fg(th)], ["theta"], ["gamma"]),
                "metric": ca.Function(
                    "metric", [th], [ca.vertcat(ca.horzcat(m[0], m[1]), ca.horzcat(m[1], m[2]))], ["theta"], ["M"]
                ),
            }
            if self._distance_casadi is not None:
                out["distance"] = self._distance_casadi
            self._casadi = out
        return self._casadi

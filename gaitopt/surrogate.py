"""Bicubic spline surrogate of the connection, curvature and reduced metric, with numpy and CasADi faces.

Both faces evaluate the *same* tensor-product B-spline: the coefficients are computed once by
scipy (FITPACK interpolation, ``s = 0``) and handed to ``casadi.Function.bspline`` with the same
knots, so the two agree to rounding (tests/test_surrogate.py).  CasADi's spline is zero outside
its knots, which is why tables cover the optimiser's box with a margin.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import RectBivariateSpline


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
    """

    def __init__(self, theta1, theta2, A, gamma, metric, distance=None, distance_casadi=None, clearance=0.0):
        A = np.asarray(A, dtype=float)
        gamma = np.asarray(gamma, dtype=float)
        metric = np.asarray(metric, dtype=float)
        self.theta1 = np.asarray(theta1, dtype=float)
        self.theta2 = np.asarray(theta2, dtype=float)
        self._A = GridSpline(self.theta1, self.theta2, np.stack([A[:, :, i, j] for i, j in _A_INDEX], axis=-1))
        self._gamma = GridSpline(self.theta1, self.theta2, gamma)
        self._M = GridSpline(
            self.theta1, self.theta2, np.stack([metric[:, :, 0, 0], metric[:, :, 1, 0], metric[:, :, 1, 1]], axis=-1)
        )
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
        return self._metric_from(self._M(theta))

    def metric_derivative(self, theta: ArrayLike, wrt: int) -> NDArray:
        return self._metric_from(self._M(theta, dx=int(wrt == 0), dy=int(wrt == 1)))

    @staticmethod
    def _metric_from(v: NDArray) -> NDArray:
        out = np.empty(v.shape[:-1] + (2, 2))
        out[..., 0, 0] = v[..., 0]
        out[..., 1, 0] = out[..., 0, 1] = v[..., 1]
        out[..., 1, 1] = v[..., 2]
        return out

    def distances(self, theta: ArrayLike) -> NDArray:
        """Smooth signed distance of each constrained link pair, shape (..., npairs)."""
        if self._distance is None:
            raise RuntimeError("this surrogate has no distance functions (build it from a table)")
        return self._distance(theta)

    def clearance(self, theta: ArrayLike) -> NDArray:
        """Smallest smooth pair distance minus the required clearance (>= 0 means valid)."""
        return np.min(self.distances(theta), axis=-1) - self.clearance_required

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

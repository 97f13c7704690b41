"""Jets of the surrogate's B-splines: values and all partial derivatives up to an order, vectorised over points.

A *jet* of order ``k`` of ``m`` fields at ``P`` shapes is an array ``(n, P, m)`` holding
``d^(a+b) f / dx^a dy^b`` for the multi-indices ``(a, b)`` of :func:`multi_indices` (``a + b <= k``,
by total degree).  The gait NLP (:mod:`gaitopt.optimal.nlp`) evaluates the splines this way, once
per point and evaluation, and hands the numbers to its ``SX`` functions as a Taylor model (its
:func:`taylor` polynomial), instead of differentiating CasADi's ``MX`` B-spline nodes once per
Hessian colour.  The jets evaluate the very B-splines of :mod:`gaitopt.surrogate.splines`
(same knots and coefficients; derivatives of the basis by Piegl & Tiller's algorithm A2.3), so
they agree with the numpy and CasADi faces to rounding (tests/surrogate/test_jets.py).
"""

from __future__ import annotations

from math import comb, factorial

import numpy as np
from numpy.typing import NDArray


def multi_indices(order: int) -> list[tuple[int, int]]:
    """The multi-indices ``(a, b)`` with ``a + b <= order``, by total degree, ``a`` descending.

    Examples
    --------
    >>> multi_indices(2)
    [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
    """
    return [(n - b, b) for n in range(order + 1) for b in range(n + 1)]


def basis_derivatives(t: NDArray, x: NDArray, nd: int, k: int = 3, span: NDArray | None = None) -> tuple[NDArray, NDArray]:
    """Span indices and the ``k + 1`` non-zero B-spline basis functions with derivatives ``0..nd`` at ``x``.

    Returns ``span`` (P,) and ``ders`` (nd + 1, P, k + 1): ``ders[j, :, r]`` is the ``j``-th
    derivative of basis function ``span - k + r`` (Piegl & Tiller, *The NURBS Book*, A2.3).
    Points outside the knots are clamped to the end spans (the optimiser's box lies inside them);
    ``span`` may be given (then ``x`` may sit on the span's left knot).

    Examples
    --------
    >>> t = np.array([0.0] * 4 + [1.0] * 4)  # Bernstein basis on [0, 1]
    >>> basis_derivatives(t, np.array([0.5]), 1)[1][:, 0].round(6).tolist()
    [[0.125, 0.375, 0.375, 0.125], [-0.75, -0.75, 0.75, 0.75]]
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if span is None:
        span = np.clip(np.searchsorted(t, x, side="right") - 1, k, t.size - k - 2)
    P = x.size
    left = np.zeros((k + 1, P))
    right = np.zeros((k + 1, P))
    ndu = np.zeros((k + 1, k + 1, P))
    ndu[0, 0] = 1.0
    for j in range(1, k + 1):
        left[j] = x - t[span + 1 - j]
        right[j] = t[span + j] - x
        saved = np.zeros(P)
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    ders = np.zeros((nd + 1, P, k + 1))
    ders[0] = ndu[:, k].T
    for r in range(k + 1):
        a = np.zeros((2, k + 1, P))
        a[0, 0] = 1.0
        s1, s2 = 0, 1
        for n in range(1, nd + 1):
            d = np.zeros(P)
            rk, pk = r - n, k - n
            if r >= n:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = n - 1 if r - 1 <= pk else k - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, n] = -a[s1, n - 1] / ndu[pk + 1, r]
                d = d + a[s2, n] * ndu[r, pk]
            ders[n, :, r] = d
            s1, s2 = s2, s1
    fac = 1.0
    for n in range(1, nd + 1):
        fac *= k - n + 1
        ders[n] *= fac
    return span, ders


class Basis:
    """The cubic B-spline basis of a knot vector as one polynomial per span, for fast repeated evaluation.

    On span ``s`` (``t[s] <= x < t[s+1]``) the four non-zero basis functions are cubics in
    ``u = x - t[s]``; their Taylor coefficients at ``u = 0`` (exact, from
    :func:`basis_derivatives`) are computed once, so an evaluation is a span search and a small
    matrix product.

    Examples
    --------
    >>> b = Basis(np.array([0.0] * 4 + [1.0] * 4))
    >>> b.derivatives(np.array([0.5]), 1)[1][:, 0].round(6).tolist()
    [[0.125, 0.375, 0.375, 0.125], [-0.75, -0.75, 0.75, 0.75]]
    """

    k = 3

    def __init__(self, t: NDArray) -> None:
        self.t = np.asarray(t, dtype=float)
        self.inner = self.t[self.k + 1 : self.t.size - self.k - 1]
        spans = np.arange(self.k, self.t.size - self.k - 1)
        _, ders = basis_derivatives(self.t, self.t[spans], self.k, self.k, spans)
        fact = np.array([factorial(n) for n in range(self.k + 1)], dtype=float)
        self.taylor = np.zeros((self.t.size, self.k + 1, self.k + 1))  # [span, power e, basis r]
        self.taylor[spans] = (ders / fact[:, None, None]).transpose(1, 0, 2)

    def derivatives(self, x: NDArray, nd: int) -> tuple[NDArray, NDArray]:
        """``span`` (P,) and the basis derivatives ``0..nd`` (nd + 1, P, 4), as :func:`basis_derivatives`."""
        x = np.asarray(x, dtype=float).reshape(-1)
        span = np.searchsorted(self.inner, x, side="right") + self.k  # clamped to the end spans
        U = (x - self.t[span])[:, None] ** _POWERS  # (P, e): 1, u, u^2, u^3
        n = min(nd, self.k) + 1
        # d^n/du^n u^e = e!/(e-n)! u^(e-n)
        shifted = U[:, _SHIFT[:n]] * _FALLING[:n]  # (P, n, e)
        ders = np.einsum("pne,per->npr", shifted, self.taylor[span])
        if nd >= n:
            ders = np.concatenate([ders, np.zeros((nd + 1 - n,) + ders.shape[1:])])
        return span, ders


_POWERS = np.arange(4)
_SHIFT = np.maximum(_POWERS[None, :] - _POWERS[:, None], 0)  # [n, e] -> e - n (0 where e < n)
#: falling factorials e! / (e - n)! for the derivatives of u^e, [n, e]
_FALLING = np.array([[factorial(e) / factorial(e - n) if e >= n else 0.0 for e in range(4)] for n in range(4)])


def curve_jet(basis: Basis, c: NDArray, x: NDArray, order: int) -> NDArray:
    """Derivatives ``0..order`` of the 1-D cubic B-spline with coefficients ``c`` at ``x``: (order + 1, P)."""
    span, ders = basis.derivatives(x, order)
    C = np.asarray(c, dtype=float)[span[:, None] - basis.k + np.arange(basis.k + 1)]
    return np.einsum("npr,pr->np", ders, C)


def tensor_jet(bx: Basis, by: Basis, coeffs: NDArray, pts: NDArray, order: int) -> NDArray:
    """Jet (:func:`multi_indices`) of the tensor-product cubic B-spline with coefficients ``(ncx, ncy, m)`` at ``pts`` (P, 2)."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    k = bx.k
    sx, dx = bx.derivatives(pts[:, 0], order)
    sy, dy = by.derivatives(pts[:, 1], order)
    r = np.arange(k + 1)
    G = coeffs[(sx[:, None] - k + r)[:, :, None], (sy[:, None] - k + r)[:, None, :]]  # (P, 4, 4, m)
    rows = np.einsum("apr,prsm->apsm", dx, G)
    idx = multi_indices(order)
    a, b = [ab[0] for ab in idx], [ab[1] for ab in idx]
    return np.einsum("nps,npsm->npm", dy[b], rows[a])


def _product_tensor(order: int) -> NDArray:
    """``P[i, j, l]``: the coefficient of ``f_j g_l`` in ``(f g)_i`` (Leibniz's rule)."""
    idx = {ab: i for i, ab in enumerate(multi_indices(order))}
    out = np.zeros((len(idx),) * 3)
    for (a, b), i in idx.items():
        for a1 in range(a + 1):
            for b1 in range(b + 1):
                out[i, idx[a1, b1], idx[a - a1, b - b1]] += comb(a, a1) * comb(b, b1)
    return out


def _rotation_matrix(order: int) -> NDArray:
    """``R[i, j]``: the theta-jet entry ``i`` as a combination of the (p, q)-jet entries ``j``."""
    idx = {ab: i for i, ab in enumerate(multi_indices(order))}
    out = np.zeros((len(idx), len(idx)))
    for (i, j), n in idx.items():
        for a in range(i + 1):
            for b in range(j + 1):
                out[n, idx[a + b, i + j - a - b]] += comb(i, a) * comb(j, b) * (-1.0) ** a
    return out


_PRODUCT = {k: _product_tensor(k) for k in range(4)}
_ROTATION = {k: _rotation_matrix(k) for k in range(4)}


def leibniz(f: NDArray, g: NDArray, order: int) -> NDArray:
    """The jet of the product ``f g`` from the jets of ``f`` and ``g`` (same shapes ``(n, ...)``).

    Examples
    --------
    >>> x = np.array([[2.0], [1.0], [0.0]])  # jet of f = x at x = 2: (f, f_x, f_y)
    >>> leibniz(x, x, 1).ravel().tolist()  # x^2: (4, 4, 0)
    [4.0, 4.0, 0.0]
    """
    n = f.shape[0]
    return np.einsum("ijl,jq,lq->iq", _PRODUCT[order], f.reshape(n, -1), g.reshape(n, -1)).reshape(f.shape)


def rotate_jet(jet: NDArray, order: int) -> NDArray:
    """The jet in ``theta`` of a jet in patch coordinates ``p = theta2 - theta1``, ``q = theta1 + theta2``.

    ``d/dtheta1 = -d/dp + d/dq`` and ``d/dtheta2 = d/dp + d/dq``, expanded binomially.
    """
    n = jet.shape[0]
    return (_ROTATION[order] @ jet.reshape(n, -1)).reshape(jet.shape)


def taylor(jet, delta, order: int, shift: tuple[int, int] = (0, 0)):
    """The Taylor polynomial ``sum_(a,b) jet[a + sa, b + sb] d1^a d2^b / (a! b!)`` (``a + b <= order - sa - sb``).

    ``jet`` is indexable by the position of a multi-index of :func:`multi_indices` (``order``);
    ``delta = (d1, d2)`` may be numbers or CasADi symbols.  With ``shift`` it is the Taylor
    polynomial of that partial derivative.  At ``delta = 0`` it equals the jet's entry and its
    derivatives up to ``order - |shift|`` are exact.

    Examples
    --------
    >>> jet = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]  # f, f_x, f_y, f_xx, f_xy, f_yy
    >>> taylor(jet, (0.5, 0.0), 2), taylor(jet, (0.0, 0.0), 2, shift=(1, 0))
    (2.5, 2.0)
    """
    idx = {ab: i for i, ab in enumerate(multi_indices(order))}
    sa, sb = shift
    out = 0.0
    for (a, b) in multi_indices(order - sa - sb):
        term = jet[idx[a + sa, b + sb]]
        if a or b:
            term = term * (delta[0] ** a if a else 1.0) * (delta[1] ** b if b else 1.0) / (factorial(a) * factorial(b))
        out = out + term
    return out

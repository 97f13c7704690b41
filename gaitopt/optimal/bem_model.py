"""The direct BEM as an optimiser model: the body's connection and link gaps at all NLP points at once, as CasADi callbacks.

No table: at the ``P`` collocation points of the NLP the body's spectral BEM gives the connection
``A(theta)`` (eq. 2.9, ``xi = -A theta'``) with its exact shape derivatives
(``connection_and_derivatives``: the BEM system differentiated along the links' motions) and,
for the ``energy`` objective, the reduced metric ``M_r`` (its shape derivatives by central
differences of the exact ``M_r``).  The link gaps are the exact ellipse distances
(:func:`gaitopt.physics.distance.ellipse_distances`); their shape gradient is the central
difference of the exact distance (step :data:`DISTANCE_STEP`; the distance is smooth where the
links are apart, and its Newton solve is converged to rounding, so the difference is accurate to
about ``1e-9``).

:class:`PointFields` evaluates them for all points in one Python call and remembers the last
shapes, so IPOPT's value and Jacobian calls at one iterate share one BEM solve per point.
:class:`FieldCallback` is the CasADi face: ``theta (n x P) -> field (m x P)``, with a Jacobian
callback that returns the block-diagonal exact derivatives.  :class:`BemModel` is the same body
as a :class:`~gaitopt.physics.model.ConnectionModel` for the :class:`~gaitopt.optimal.solution.Solution`
of a BEM solve (poses, costs, the curvature map of its figure).

Examples
--------
>>> from gaitopt import Swimmer
>>> fields = PointFields(Swimmer(hydrodynamics="decoupled"))
>>> vals, jac = fields.connection(np.array([[0.3, -0.2], [0.1, 0.5]]))
>>> vals.shape, jac.shape   # (P, 3 n), (P, 3 n, n)
((2, 6), (2, 6, 2))
"""

from __future__ import annotations

import inspect
from functools import cached_property

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics import se2
from gaitopt.physics.bem import OverlapError
from gaitopt.physics.swimmer import InvalidShapeError

#: central-difference step (radians) of the link-gap gradient and of the metric's derivatives
DISTANCE_STEP = 1e-5
METRIC_STEP = 1e-5
#: central-difference step (radians) of the second shape derivatives (of the exact first ones)
HESSIAN_STEP = 1e-4
#: the grid of :attr:`BemModel.gamma` (the curvature map of a BEM solution's figure)
MAP_SAMPLES = 41


def n_shape(body) -> int:
    """The number of shape variables of a body (2 for the paper's :class:`~gaitopt.Swimmer`)."""
    return int(getattr(body, "n_shape", 2))


def _accepts_check(method) -> bool:
    return "check" in inspect.signature(method).parameters


class PointFields:
    """A body's connection (and metric) and link gaps at many shapes, with their shape derivatives.

    Parameters
    ----------
    body
        A :class:`~gaitopt.Swimmer` or an N-link chain: ``connection_and_derivatives(theta,
        metric=...)`` at one shape (``A, dA_1, ..., dA_n[, M]`` or ``A, [dA_k], [M]``),
        ``link_distances(theta)`` vectorised, ``link_pairs()``.
    metric
        Also the reduced metric ``M_r``'s upper triangle (row-major) after ``A`` in
        :meth:`connection`.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> f = PointFields(Swimmer(hydrodynamics="decoupled"), metric=True)
    >>> f.n, f.m_connection, f.m_distance
    (2, 9, 3)
    """

    def __init__(self, body, metric: bool = False) -> None:
        self.body, self.metric, self.n = body, bool(metric), n_shape(body)
        self.m_connection = 3 * self.n + (self.n * (self.n + 1) // 2 if metric else 0)
        self.m_distance = len(body.link_pairs())
        self._triu = np.triu_indices(self.n)
        self._check = _accepts_check(body.connection_and_derivatives)
        self._last: dict[str, tuple[bytes, tuple[NDArray, NDArray]]] = {}
        #: BEM solves so far (one per point and distinct iterate; the metric's differences count too)
        self.bem_calls = 0

    def _remember(self, name: str, theta: NDArray, compute) -> tuple[NDArray, NDArray]:
        key = theta.tobytes()
        hit = self._last.get(name)
        if hit is None or hit[0] != key:
            hit = (key, compute(theta))
            self._last[name] = hit
        return hit[1]

    def _at(self, th: NDArray, metric: bool):
        """``(A (3, n), [dA_k], M or None)`` at one shape; raises InvalidShapeError / OverlapError."""
        kw = {"check": False} if self._check else {}
        res = self.body.connection_and_derivatives(th, metric=metric, **kw)
        self.bem_calls += 1
        if isinstance(res[1], (list, tuple)):  # the chain API: (A, [dA_k], [M])
            return res[0], list(res[1]), (res[2] if metric else None)
        return res[0], list(res[1 : 1 + self.n]), (res[1 + self.n] if metric else None)

    def connection(self, theta: ArrayLike) -> tuple[NDArray, NDArray]:
        """``A`` column-major (and ``M_r``'s upper triangle) at shapes ``(P, n)``: values ``(P, m)``
        and their exact shape derivatives ``(P, m, n)``; NaN at shapes where the links overlap."""
        return self._remember("connection", np.ascontiguousarray(theta, dtype=float), self._connection)

    def _connection(self, theta: NDArray) -> tuple[NDArray, NDArray]:
        P, n = theta.shape
        vals, jac = np.full((P, self.m_connection), np.nan), np.full((P, self.m_connection, n), np.nan)
        for p, th in enumerate(theta):
            try:
                A, dA, M = self._at(th, self.metric)
                vals[p, : 3 * n] = A.reshape(-1, order="F")
                jac[p, : 3 * n] = np.stack([d.reshape(-1, order="F") for d in dA], axis=-1)
                if self.metric:
                    vals[p, 3 * n :] = M[self._triu]
                    for k in range(n):  # dM_r/dtheta_k by central differences of the exact M_r
                        e = np.zeros(n)
                        e[k] = METRIC_STEP
                        Mp, Mm = self._at(th + e, True)[2], self._at(th - e, True)[2]
                        jac[p, 3 * n :, k] = (Mp - Mm)[self._triu] / (2.0 * METRIC_STEP)
            except (InvalidShapeError, OverlapError):
                continue
        return vals, jac

    def distances(self, theta: ArrayLike, gradient: bool = True) -> tuple[NDArray, NDArray | None]:
        """Exact link gaps at shapes ``(P, n)`` (every pair of ``link_pairs()``): values ``(P, npairs)``
        and, with ``gradient``, the central-difference gradient ``(P, npairs, n)`` of the exact distance
        (None without; IPOPT's line search asks for values only)."""
        th = np.ascontiguousarray(theta, dtype=float)
        if gradient:
            return self._remember("distance_gradient", th, self._distances)
        hit = self._last.get("distance_gradient")
        if hit is not None and hit[0] == th.tobytes():
            return hit[1][0], None
        return self._remember("distance", th, lambda t: (np.asarray(self.body.link_distances(t)), None))

    def _distances(self, theta: NDArray) -> tuple[NDArray, NDArray]:
        P, n = theta.shape
        steps = np.concatenate([np.zeros((1, n)), DISTANCE_STEP * np.eye(n), -DISTANCE_STEP * np.eye(n)])
        d = np.asarray(self.body.link_distances((theta[None, :, :] + steps[:, None, :]).reshape(-1, n)))
        d = d.reshape(2 * n + 1, P, -1)
        grad = (d[1 : n + 1] - d[n + 1 :]) / (2.0 * DISTANCE_STEP)  # (n, P, npairs)
        return d[0], np.moveaxis(grad, 0, -1)


    def hessian(self, field: str, theta: ArrayLike) -> NDArray:
        """Second shape derivatives ``(P, m, n, n)`` of ``field`` (``"connection"`` or ``"distance"``):
        central differences (step :data:`HESSIAN_STEP`) of its first derivatives, for all shifted
        shapes in one batch (the connection's are exact, so its Hessian is accurate to ``~1e-8``);
        the gaps' by the second-order stencil of the exact distance (:meth:`_distance_hessian`)."""
        th = np.ascontiguousarray(theta, dtype=float)
        compute = self._connection if field == "connection" else self._distances

        def second(t: NDArray) -> NDArray:
            P, n = t.shape
            steps = np.concatenate([HESSIAN_STEP * np.eye(n), -HESSIAN_STEP * np.eye(n)])  # (2n, n)
            _, jac = compute((t[None, :, :] + steps[:, None, :]).reshape(-1, n))
            jac = jac.reshape(2, n, P, *jac.shape[1:])  # (+-, l, P, m, k)
            H = np.moveaxis((jac[0] - jac[1]) / (2.0 * HESSIAN_STEP), 0, -1)  # (P, m, k, l)
            return 0.5 * (H + np.swapaxes(H, -1, -2))

        if field == "connection":
            return self._remember("connection_hessian", th, lambda t: (second(t), None))[0]
        return self._remember("distance_hessian", th, lambda t: (self._distance_hessian(t), None))[0]

    def _distance_hessian(self, theta: NDArray) -> NDArray:
        """The gaps' second derivatives ``(P, npairs, n, n)`` by the second-order central stencil
        of the exact distance (step :data:`HESSIAN_STEP`; ``2 n^2`` shifted shapes, one batch)."""
        P, n = theta.shape
        h, E = HESSIAN_STEP, np.eye(n)
        pairs = [(k, l) for k in range(n) for l in range(k + 1, n)]
        steps = [s * h * E[k] for k in range(n) for s in (1.0, -1.0)]
        steps += [(a * E[k] + b * E[l]) * h for k, l in pairs for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
        d = np.asarray(self.body.link_distances((theta[None] + np.array(steps)[:, None, :]).reshape(-1, n)))
        d = d.reshape(len(steps), P, -1)
        d0 = self.distances(theta, gradient=False)[0]
        H = np.empty((P, d.shape[-1], n, n))
        for k in range(n):
            H[:, :, k, k] = (d[2 * k] - 2.0 * d0 + d[2 * k + 1]) / h**2
        for q, (k, l) in enumerate(pairs):
            pp, pm, mp, mm = d[2 * n + 4 * q : 2 * n + 4 * q + 4]
            H[:, :, k, l] = H[:, :, l, k] = (pp - pm - mp + mm) / (4.0 * h**2)
        return H


class FieldCallback(ca.Callback):
    """CasADi callback ``theta (n x P) -> field (m x P)`` of one :class:`PointFields` field, with an exact Jacobian.

    ``field`` is ``"connection"`` or ``"distance"``.  Column ``p`` of the output is the field at
    shape ``p`` (column-major ``A``, then ``M_r``'s upper triangle; or the gap of every pair).

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> cb = FieldCallback("A", PointFields(Swimmer(hydrodynamics="decoupled")), "connection", 3)
    >>> cb(ca.DM.zeros(2, 3)).shape
    (6, 3)
    """

    def __init__(self, name: str, fields: PointFields, field: str, points: int) -> None:
        ca.Callback.__init__(self)
        self.fields, self.field, self.points = fields, field, int(points)
        self.n = fields.n
        self.m = fields.m_connection if field == "connection" else fields.m_distance
        self.construct(name, {})

    def evaluate(self, theta_flat: NDArray, jacobian: bool = False) -> tuple[NDArray, NDArray | None]:
        """``(values (P, m), jacobian (P, m, n))`` at the column-major ``theta`` buffer (the
        distances' jacobian only when asked: they are not a BEM solve)."""
        theta = np.asarray(theta_flat, dtype=float).reshape(self.points, self.n)
        if self.field == "connection":
            return self.fields.connection(theta)
        return self.fields.distances(theta, gradient=jacobian)

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, self.points)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.m, self.points)

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        # column-major buffers: theta (n x P) is P rows of n angles; the output is P rows of m entries
        vals, _ = self.evaluate(np.frombuffer(arg[0], dtype=np.float64))
        np.frombuffer(res[0], dtype=np.float64)[:] = vals.ravel()
        return 0

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _FieldJacobian(name, self)
        return self._jacobian


class _FieldJacobian(ca.Callback):
    """The block-diagonal Jacobian ``d field / d theta`` ``(m P x n P)`` of a :class:`FieldCallback`."""

    def __init__(self, name: str, parent: FieldCallback) -> None:
        ca.Callback.__init__(self)
        self.parent = parent
        m, n, P = parent.m, parent.n, parent.points
        r, c = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
        pt = np.arange(P)[:, None, None]
        self.sparsity = ca.Sparsity.triplet(m * P, n * P, (pt * m + r).ravel().tolist(), (pt * n + c).ravel().tolist())
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self.parent.get_sparsity_in(0) if i == 0 else self.parent.get_sparsity_out(0)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self.sparsity

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._hessian = _FieldHessian(name, self)
        return self._hessian

    def eval(self, arg):
        _, jac = self.parent.evaluate(np.asarray(arg[0]).ravel(order="F"), jacobian=True)
        # CasADi stores the nonzeros column by column: point p, angle k, then the m rows
        return [ca.DM(self.sparsity, jac.transpose(0, 2, 1).ravel())]


class _FieldHessian(ca.Callback):
    """The second derivatives of a :class:`FieldCallback`: ``d vec(jacobian) / d theta`` (block
    diagonal per point), and zero with respect to the nominal output."""

    def __init__(self, name: str, jac: _FieldJacobian) -> None:
        ca.Callback.__init__(self)
        self.jac, parent = jac, jac.parent
        m, n, P = parent.m, parent.n, parent.points
        p, i, k, l = (a.ravel() for a in np.meshgrid(np.arange(P), np.arange(m), np.arange(n), np.arange(n), indexing="ij"))
        rows = (p * n + k) * (m * P) + p * m + i  # entry (p m + i, p n + k) of the Jacobian, column-major
        self.sparsity = ca.Sparsity.triplet(m * P * n * P, n * P, rows.tolist(), (p * n + l).tolist())
        # the order CasADi stores the nonzeros in (column by column) as an index into H (P, m, n, n)
        order = np.lexsort((rows, p * n + l))
        self.order = np.ravel_multi_index((p[order], i[order], k[order], l[order]), (P, m, n, n))
        self.ins = [jac.get_sparsity_in(0), jac.get_sparsity_in(1), jac.sparsity]
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 3

    def get_n_out(self) -> int:
        return 2

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self.ins[i]

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self.sparsity if i == 0 else ca.Sparsity(self.jac.sparsity.numel(), self.ins[1].numel())

    def eval(self, arg):
        parent = self.jac.parent
        theta = np.asarray(arg[0]).ravel(order="F").reshape(parent.points, parent.n)
        H = parent.fields.hessian(parent.field, theta)
        return [ca.DM(self.sparsity, H.ravel()[self.order]), ca.DM(self.get_sparsity_out(1))]


class BemModel:
    """A body's direct BEM as a :class:`~gaitopt.physics.model.ConnectionModel` (vectorised over shapes).

    What a :class:`~gaitopt.optimal.solution.Solution` asks of its model: ``connection`` (poses),
    ``metric`` and ``metric_derivative`` (costs), and for a two-angle body a sampled curvature map
    (``theta1``, ``theta2``, ``gamma``, ``valid`` on a :data:`MAP_SAMPLES`-point grid of the shape
    box, computed when first drawn).  Shapes where the links overlap give NaN.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> BemModel(Swimmer(hydrodynamics="decoupled"), 2.6).connection(np.zeros((4, 2))).shape
    (4, 3, 2)
    """

    def __init__(self, body, theta_max: float) -> None:
        self.body, self.theta_max, self.n = body, float(theta_max), n_shape(body)
        self.fields = PointFields(body, metric=True)

    def _batch(self, name: str, theta: ArrayLike, shape: tuple[int, ...]) -> NDArray:
        """The body's ``name`` (``connection`` or ``metric``) at shapes ``(..., n)`` in one batch without the
        clearance check; shape by shape, NaN where the links overlap, when the batch meets an overlap."""
        th = np.asarray(theta, dtype=float)
        flat = th.reshape(-1, self.n)
        method = getattr(self.body, name)
        kw = {"check": False} if _accepts_check(method) else {}
        try:
            out = np.asarray(method(flat, **kw))
        except (InvalidShapeError, OverlapError):
            out = np.full((flat.shape[0], *shape), np.nan)
            for p, t in enumerate(flat):
                try:
                    out[p] = method(t, **kw)
                except (InvalidShapeError, OverlapError):
                    pass
        return out.reshape(th.shape[:-1] + shape)

    def connection(self, theta: ArrayLike) -> NDArray:
        """``A(theta)``, ``(..., 3, n)`` (eq. 2.9)."""
        return self._batch("connection", theta, (3, self.n))

    def metric(self, theta: ArrayLike) -> NDArray:
        """``M_r(theta)``, ``(..., n, n)``."""
        return self._batch("metric", theta, (self.n, self.n))

    def metric_derivative(self, theta: ArrayLike, wrt: int) -> NDArray:
        """``dM_r/dtheta_wrt`` by central differences of the exact ``M_r`` (step :data:`METRIC_STEP`)."""
        e = np.zeros(self.n)
        e[wrt] = METRIC_STEP
        th = np.asarray(theta, dtype=float)
        return (self.metric(th + e) - self.metric(th - e)) / (2.0 * METRIC_STEP)

    def curvature(self, theta: ArrayLike) -> NDArray:
        """Curvature ``gamma`` (eq. 4.2) on the slice of the first two joints, ``(..., 3)``."""
        th = np.asarray(theta, dtype=float)
        flat = th.reshape(-1, self.n)
        out = np.full((flat.shape[0], 3), np.nan)
        for p, t in enumerate(flat):
            try:
                A, dA, _ = self.fields._at(t, False)
                out[p] = se2.curvature(A[:, :2], dA[0][:, :2], dA[1][:, :2])
            except (InvalidShapeError, OverlapError):
                pass
        return out.reshape(th.shape[:-1] + (3,))

    @cached_property
    def theta1(self) -> NDArray:
        """The map grid of the first angle."""
        return np.linspace(-self.theta_max, self.theta_max, MAP_SAMPLES)

    @property
    def theta2(self) -> NDArray:
        """The map grid of the second angle."""
        return self.theta1

    @cached_property
    def valid(self) -> NDArray:
        """Map shapes whose links are at least the body's clearance apart."""
        grid = np.stack(np.meshgrid(self.theta1, self.theta2, indexing="ij"), -1)
        return np.min(self.body.link_distances(grid), axis=-1) >= float(self.body.clearance)

    @cached_property
    def gamma(self) -> NDArray:
        """The curvature on the map grid (NaN where the links overlap)."""
        if self.n != 2:
            raise AttributeError("the sampled curvature map is drawn for bodies with two shape angles only")
        grid = np.stack(np.meshgrid(self.theta1, self.theta2, indexing="ij"), -1)
        return self.curvature(grid)

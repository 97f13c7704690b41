"""Forward simulation of the reconstruction equation ``s' = -s A(theta) theta'`` on SE(2) (eq. 2.11)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from gaitopt.physics import se2
from gaitopt.physics.reconstruct import reconstruct

#: the methods :func:`simulate` offers: the Magnus quadrature and scipy's ``solve_ivp`` (the reference)
METHODS = ("magnus", "RK45", "DOP853", "Radau", "LSODA")


@dataclass
class ShapePath:
    """A prescribed shape path ``theta(t)`` with its rate ``theta'(t)``.

    Build one from samples with :meth:`from_samples` (cubic spline, periodic when the first
    and last shapes coincide) or from two callables.  ``vectorized`` says the callables map
    times (m,) to shapes (m, n) (n = 2 for the paper's bodies, N - 1 for a chain; otherwise they are called once per time); ``breaks`` are times
    where the path is not smooth (a spline's knots), which integration steps do not cross.

    Examples
    --------
    >>> p = ShapePath(lambda t: np.array([t, 0.0]), lambda t: np.array([1.0, 0.0]))
    >>> p.theta_at(np.array([0.5, 1.0])).tolist()
    [[0.5, 0.0], [1.0, 0.0]]
    """

    theta: Callable[[float], NDArray]
    dtheta: Callable[[float], NDArray]
    vectorized: bool = False
    breaks: NDArray | None = None

    def theta_at(self, t: ArrayLike) -> NDArray:
        """Shapes at the times ``t`` (m,), shape (m, 2)."""
        return self._at(self.theta, t)

    def dtheta_at(self, t: ArrayLike) -> NDArray:
        """Shape rates at the times ``t`` (m,), shape (m, 2)."""
        return self._at(self.dtheta, t)

    def _at(self, f: Callable, t: ArrayLike) -> NDArray:
        t = np.asarray(t, dtype=float).reshape(-1)
        if self.vectorized:
            return np.asarray(f(t), dtype=float).reshape(t.size, -1)
        return np.array([np.asarray(f(tk), dtype=float).reshape(-1) for tk in t]).reshape(t.size, -1)

    @classmethod
    def from_samples(cls, t: ArrayLike, theta: ArrayLike, periodic: bool | None = None) -> ShapePath:
        t = np.asarray(t, dtype=float)
        th = np.asarray(theta, dtype=float)
        if th.ndim != 2 or th.shape[1] < 1 or th.shape[0] != t.size:
            raise ValueError(f"theta samples must have shape ({t.size}, n_shape), e.g. ({t.size}, 2), got {th.shape}")
        if t.size < 4:
            raise ValueError(f"need at least 4 samples of the shape path, got {t.size}")
        if not np.all(np.diff(t) > 0):
            raise ValueError("sample times t must be strictly increasing")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(th))):
            raise ValueError("shape path samples must be finite")
        if periodic is None:
            periodic = bool(np.allclose(th[0], th[-1], rtol=0.0, atol=1e-9))
        if periodic:
            th = th.copy()
            th[-1] = th[0]
        sp = CubicSpline(t, th, axis=0, bc_type="periodic" if periodic else "not-a-knot")
        dsp = sp.derivative()
        return cls(sp, dsp, vectorized=True, breaks=t)

    @classmethod
    def from_spline(cls, spline) -> ShapePath:
        """From any scipy spline-like object with a ``derivative()`` method (vectorised over times)."""
        return cls(spline, spline.derivative(), vectorized=True, breaks=getattr(spline, "x", None))


def _as_path(theta) -> ShapePath:
    if isinstance(theta, ShapePath):
        return theta
    if isinstance(theta, tuple) and len(theta) == 2 and all(callable(f) for f in theta):
        return ShapePath(*theta)
    if callable(theta) and hasattr(theta, "derivative"):
        return ShapePath.from_spline(theta)
    raise TypeError("theta must be an array of samples, a ShapePath, a (theta, dtheta) pair or a spline")


def simulate(
    model,
    t: ArrayLike,
    theta,
    s0: ArrayLike = (0.0, 0.0, 0.0),
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "magnus",
    progress: Callable[[float], None] | None = None,
) -> NDArray:
    """Integrate the middle link's pose for a prescribed shape path.

    Parameters
    ----------
    model
        Anything with ``.connection(theta) -> (3, 2)``: a :class:`~gaitopt.Swimmer` (direct BEM)
        or a surrogate.
    t
        Output times (increasing); integration runs from ``t[0]`` to ``t[-1]``.
    theta
        The shape path: samples of shape (len(t), 2) (cubic spline through them, periodic when
        the first and last coincide), a :class:`ShapePath`, a ``(theta, dtheta)`` pair of
        callables, or a scipy spline.
    s0
        Initial pose (x, y, beta).
    rtol, atol
        Accuracy.  For ``"magnus"`` (:func:`gaitopt.physics.reconstruct.reconstruct`) relative
        to the motion: translation errors at most ``rtol`` times the distance travelled plus
        ``atol``, heading errors at most ``rtol`` times ``min(angle turned, 1)`` plus ``atol``;
        for the scipy methods ``solve_ivp``'s per-component tolerances.
    method
        ``"magnus"`` (default: error-controlled Lie-group quadrature with batched connection
        calls) or a ``scipy.integrate.solve_ivp`` method (``"DOP853"``, ``"RK45"``, ...), the
        reference.
    progress
        Optional callable given the fraction done (``"magnus"`` only), e.g. for
        :class:`gaitopt.io.progress.Progress`.

    Returns
    -------
    ndarray, shape (len(t), 3)
        Poses (x, y, beta) of the middle link at the times ``t``.

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt import Swimmer
    >>> sw = Swimmer(hydrodynamics="decoupled")
    >>> t = np.linspace(0, 2 * np.pi, 65)
    >>> th = np.c_[-1.5 + 0.46 * np.cos(t), 1.5 - 0.46 * np.sin(t)]
    >>> simulate(sw, t, th).shape
    (65, 3)
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
        raise ValueError("t must be a strictly increasing 1-D array with at least 2 times")
    if isinstance(theta, np.ndarray) or isinstance(theta, list):
        path = ShapePath.from_samples(t, theta)
    else:
        path = _as_path(theta)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not (np.isfinite(rtol) and rtol > 0 and np.isfinite(atol) and atol >= 0):
        raise ValueError(f"rtol must be positive and atol non-negative (both finite), got {rtol!r}, {atol!r}")
    if method == "magnus":
        return reconstruct(model, path, t, np.asarray(s0, dtype=float), rtol=rtol, atol=atol, progress=progress)[0]

    from scipy.integrate import solve_ivp  # the reference methods only (its import is not free)

    def rhs(tt, s):
        th = np.asarray(path.theta(tt), dtype=float)
        xi = -model.connection(th) @ np.asarray(path.dtheta(tt), dtype=float)
        return se2.pose_rate(s, xi)

    sol = solve_ivp(rhs, (t[0], t[-1]), np.asarray(s0, dtype=float), method=method, t_eval=t, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"integration failed: {sol.message}")
    return sol.y.T


def loop46(delta: float = 0.0, center: ArrayLike = (-1.5, 1.5), radius: float = 0.46) -> ShapePath:
    """The paper's loop (4.6): ``theta1 = -1.5 + .46 cos(t + delta)``, ``theta2 = 1.5 - .46 sin(t + delta)``,
    ``t in [0, 2 pi]`` (clockwise in the shape plane), with its exact rate.

    Examples
    --------
    >>> loop46().theta(0.0).tolist()
    [-1.04, 1.5]
    """
    c1, c2 = (float(c) for c in center)

    def th(t):
        a = np.asarray(t, dtype=float) + delta
        return np.stack([c1 + radius * np.cos(a), c2 - radius * np.sin(a)], axis=-1)

    def dth(t):
        a = np.asarray(t, dtype=float) + delta
        return np.stack([-radius * np.sin(a), -radius * np.cos(a)], axis=-1)

    return ShapePath(th, dth, vectorized=True)

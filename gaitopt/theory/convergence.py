"""Convergence of the Magnus expansion (paper sec. 4.5): small circles and 2:1 Lissajous loops, simulated
and compared with :func:`gaitopt.theory.magnus.predict_small_loop` of the same model as they shrink.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.theory.magnus import DEFAULT_SAMPLES, net_twist, predict_small_loop

#: tolerances of the simulations that the predictions are compared with
SIM_RTOL, SIM_ATOL = 1e-11, 1e-13


def circle(center: ArrayLike, radius: float, phase: float = 0.0, clockwise: bool = False) -> ShapePath:
    """Loop ``theta(t)``, ``t`` in [0, 1]: circle of ``radius`` about ``center`` from angle ``phase``.

    Returns a :class:`~gaitopt.physics.motion.ShapePath` (exact rate), usable by
    :func:`gaitopt.theory.magnus.predict_small_loop` and :func:`gaitopt.physics.motion.simulate`.

    Examples
    --------
    >>> circle([0.0, 0.0], 1.0).theta(0.25).round(12).tolist()   # counter-clockwise: a quarter turn
    [0.0, 1.0]
    """
    c = np.asarray(center, dtype=float)
    w = (-1.0 if clockwise else 1.0) * 2 * np.pi

    def th(t):
        ang = phase + w * np.asarray(t, dtype=float)
        return np.stack([c[0] + radius * np.cos(ang), c[1] + radius * np.sin(ang)], axis=-1)

    def dth(t):
        ang = phase + w * np.asarray(t, dtype=float)
        return np.stack([-w * radius * np.sin(ang), w * radius * np.cos(ang)], axis=-1)

    return ShapePath(th, dth)


def lissajous21(center: ArrayLike, radius: float) -> ShapePath:
    """2:1 Lissajous figure eight ``center + radius (sin 4 pi t, sin 2 pi t)``, ``t`` in [0, 1].

    Its two lobes are traversed in opposite senses, so the net enclosed area is zero and the
    second-order term vanishes; the net motion is third order (paper sec. 4.5).

    Examples
    --------
    >>> lissajous21([0.0, 0.0], 1.0).theta(0.125).round(6).tolist()
    [1.0, 0.707107]
    """
    c = np.asarray(center, dtype=float)
    w = 2 * np.pi

    def th(t):
        t = np.asarray(t, dtype=float)
        return np.stack([c[0] + radius * np.sin(2 * w * t), c[1] + radius * np.sin(w * t)], axis=-1)

    def dth(t):
        t = np.asarray(t, dtype=float)
        return np.stack([2 * w * radius * np.cos(2 * w * t), w * radius * np.cos(w * t)], axis=-1)

    return ShapePath(th, dth)


@dataclass
class ConvergenceStudy:
    """Errors of the 2nd- and 3rd-order predictions against simulation, per base shape and radius.

    ``err2[b, e]``, ``err3[b, e]``: error norm ``|d(u, v)| / length + |d omega|`` for base ``b``
    and radius ``eps[e]``; ``net[b, e]`` the same norm of the simulated motion itself.
    """

    bases: NDArray
    eps: NDArray
    err2: NDArray
    err3: NDArray
    net: NDArray
    length: float
    kind: str
    base_at: str = "center"

    def slopes(self) -> tuple[NDArray, NDArray]:
        """Least-squares log-log slopes of ``err2`` and ``err3`` against ``eps``, per base."""
        le = np.log(self.eps)
        s2 = np.array([np.polyfit(le, np.log(e), 1)[0] for e in self.err2])
        s3 = np.array([np.polyfit(le, np.log(e), 1)[0] for e in self.err3])
        return s2, s3

    def rows(self) -> list[dict]:
        out = []
        for b, base in enumerate(self.bases):
            for e, eps in enumerate(self.eps):
                out.append(
                    {
                        "loop": self.kind,
                        "base_at": self.base_at,
                        "theta1": float(base[0]),
                        "theta2": float(base[1]),
                        "eps": float(eps),
                        "net_motion": float(self.net[b, e]),
                        "error_order2": float(self.err2[b, e]),
                        "error_order3": float(self.err3[b, e]),
                    }
                )
        return out


def twist_norm(xi: ArrayLike, length: float) -> float:
    """``|(u, v)| / length + |omega|``: a size of a twist in radians."""
    x = np.asarray(xi, dtype=float)
    return float(np.hypot(x[0], x[1]) / length + abs(x[2]))


def convergence_study(
    model,
    bases: ArrayLike,
    eps: ArrayLike,
    length: float,
    kind: str = "circle",
    base_at: str = "center",
    samples: int = DEFAULT_SAMPLES,
    progress: Callable[[], None] | None = None,
) -> ConvergenceStudy:
    """Simulate small loops of size ``eps`` about each base and compare with the predictions.

    ``kind`` is ``"circle"`` (counter-clockwise, starting at angle 0.3 rad) or ``"lissajous"``
    (2:1 figure eight, :func:`lissajous21`).  ``base_at="center"`` expands about the loop's
    centre, ``"start"`` about its first point (the paper's choice).  The same ``model`` is used
    for the prediction and the simulation, so the errors are those of the truncated expansion.
    """
    bases = np.atleast_2d(np.asarray(bases, dtype=float))
    eps = np.asarray(eps, dtype=float)
    err2 = np.zeros((len(bases), eps.size))
    err3 = np.zeros_like(err2)
    net = np.zeros_like(err2)
    for b, c in enumerate(bases):
        for e, r in enumerate(eps):
            curve = circle(c, r, phase=0.3) if kind == "circle" else lissajous21(c, r)
            sim = net_twist(simulate(model, np.array([0.0, 1.0]), curve, rtol=SIM_RTOL, atol=SIM_ATOL))
            base = c if base_at == "center" else None
            pred = predict_small_loop(model, curve, base=base, order=3, samples=samples)
            err2[b, e] = twist_norm(sim - pred.terms[2], length)
            err3[b, e] = twist_norm(sim - pred.xi, length)
            net[b, e] = twist_norm(sim, length)
            if progress is not None:
                progress()
    return ConvergenceStudy(bases, eps, err2, err3, net, float(length), kind, base_at)

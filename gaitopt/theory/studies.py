"""Geometry studies of the curvature (paper sec. 4.2-4.4, Figs. 8 and 14).

* :func:`diagonal_curvature` -- ``gamma_omega`` along the C-shape line ``theta1 = -theta2``
  against the distance ``r`` from the origin, ``theta = (-r, r) / sqrt 2`` (the quadrant of
  loop (4.6)), by direct BEM; ``NaN`` beyond the first inadmissible shape.
* :func:`gap_study` (Fig. 8a: hinge gap varied at aspect ratio 10), :func:`aspect_study`
  (Fig. 8b: aspect ratio varied at fixed gap and overall length ``6a + 4c``, i.e. fixed ``a``),
  :func:`link_study` (Fig. 14: three-link vs two-link).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.physics.swimmer import Swimmer

SQRT2 = float(np.sqrt(2.0))


def diagonal_shapes(r: ArrayLike) -> NDArray:
    """Shapes ``(-r, r) / sqrt(2)`` on the C-shape line ``theta1 = -theta2`` (r >= 0)."""
    r = np.asarray(r, dtype=float)
    return np.stack([-r / SQRT2, r / SQRT2], axis=-1)


def diagonal_curvature(
    swimmer: Swimmer, r: ArrayLike, progress: Callable[[], None] | None = None
) -> tuple[NDArray, NDArray]:
    """``gamma_omega`` (1/rad) along ``theta1 = -theta2`` at distances ``r`` (rad) from the origin.

    Returns ``(gamma_omega, valid)``; shapes from the first inadmissible one outwards (links
    closer than the swimmer's clearance) are ``NaN`` and not valid.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> g, ok = diagonal_curvature(Swimmer(hydrodynamics="decoupled"), [0.0, 1.0])
    >>> bool(ok.all())
    True
    """
    P = diagonal_shapes(r)
    out = np.full(len(P), np.nan)
    ok = np.zeros(len(P), bool)
    for k, th in enumerate(P):
        if not swimmer.is_valid(th):
            if progress is not None:
                for _ in range(len(P) - k):
                    progress()
            break
        out[k] = swimmer.curvature(th)[2]
        ok[k] = True
        if progress is not None:
            progress()
    return out, ok


@dataclass
class DiagonalStudy:
    """``gamma_omega`` along the C-shape line for a family of bodies.

    ``values[m, k]`` belongs to body ``m`` (parameter ``params[m]``) at ``r[k]``.
    """

    name: str
    parameter: str
    params: list
    r: NDArray
    values: NDArray
    valid: NDArray
    swimmers: list = field(repr=False)

    def rows(self) -> list[dict]:
        out = []
        for m, p in enumerate(self.params):
            for k, rr in enumerate(self.r):
                out.append(
                    {
                        "study": self.name,
                        self.parameter: p,
                        "r": float(rr),
                        "gamma_omega": float(self.values[m, k]) if self.valid[m, k] else None,
                    }
                )
        return out

    def ordering(self, r_min: float = 0.0) -> dict:
        """How consistently ``gamma_omega`` increases with the parameter.

        On the ``r > r_min`` where all bodies are valid: the fraction of ``r`` at which the
        curves are strictly increasing in the parameter, and the mean over those ``r`` of
        ``gamma_omega`` for each body.
        """
        both = self.valid.all(axis=0) & (self.r > r_min)
        if not both.any():
            return {"common_r": 0, "increasing_fraction": None, "mean": [None] * len(self.params)}
        V = self.values[:, both]
        inc = np.all(np.diff(V, axis=0) > 0, axis=0)
        rr = self.r[both]
        runs, start = [], None
        for k, flag in enumerate(inc):  # maximal runs of consecutive r where the order holds
            if flag and start is None:
                start = k
            if start is not None and (not flag or k == inc.size - 1):
                end = k if flag else k - 1
                runs.append([float(rr[start]), float(rr[end])])
                start = None
        return {
            "common_r": int(both.sum()),
            "r_range": [float(rr.min()), float(rr.max())],
            "increasing_fraction": float(inc.mean()),
            "increasing_ranges": runs,
            "mean": [float(x) for x in V.mean(axis=1)],
        }

    def gains(self, r_values: ArrayLike) -> dict:
        """Gain of ``gamma_omega`` per unit parameter between successive bodies at given ``r``
        (the nearest sampled ``r`` at which every body is valid)."""
        both = self.valid.all(axis=0)
        out = {}
        p = np.asarray(self.params, dtype=float)
        for r0 in np.atleast_1d(r_values):
            if not both.any():
                break
            k = int(np.flatnonzero(both)[np.argmin(np.abs(self.r[both] - r0))])
            g = np.diff(self.values[:, k]) / np.diff(p)
            out[f"{self.r[k]:.3g}"] = [float(x) for x in g]
        return out


def _study(name, parameter, params, swimmers, r, progress) -> DiagonalStudy:
    r = np.asarray(r, dtype=float)
    vals, oks = [], []
    for sw in swimmers:
        g, ok = diagonal_curvature(sw, r, progress)
        vals.append(g)
        oks.append(ok)
    return DiagonalStudy(name, parameter, list(params), r, np.array(vals), np.array(oks), list(swimmers))


def gap_study(
    gaps: ArrayLike = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
    r: ArrayLike | None = None,
    aspect_ratio: float = 10.0,
    semi_major: float = 20.0,
    hydrodynamics: str = "coupled",
    progress: Callable[[], None] | None = None,
) -> DiagonalStudy:
    """Fig. 8(a): ``gamma_omega`` along ``theta1 = -theta2`` for several hinge gaps ``c``.

    Examples
    --------
    >>> s = gap_study(gaps=(1.0, 2.0), r=[0.5], hydrodynamics="decoupled")
    >>> s.values.shape
    (2, 1)
    """
    r = np.linspace(0.0, 3.2, 33) if r is None else r
    sws = [Swimmer(semi_major=semi_major, aspect_ratio=aspect_ratio, hinge_gap=float(c), hydrodynamics=hydrodynamics) for c in gaps]
    return _study("gap", "hinge_gap", [float(c) for c in gaps], sws, r, progress)


def aspect_study(
    aspect_ratios: ArrayLike = (4.0, 5.0, 7.5, 10.0, 15.0, 20.0),
    r: ArrayLike | None = None,
    hinge_gap: float = 2.0,
    overall_length: float = 128.0,
    hydrodynamics: str = "coupled",
    progress: Callable[[], None] | None = None,
) -> DiagonalStudy:
    """Fig. 8(b): several aspect ratios ``a/b`` at fixed gap ``c`` and overall length ``6a + 4c``.

    With the gap and the overall (straight) length fixed, ``a = (overall_length - 4c) / 6`` is
    fixed too (20 for the defaults) and only the thickness ``b`` changes.
    """
    r = np.linspace(0.0, 3.2, 33) if r is None else r
    a = (overall_length - 4.0 * hinge_gap) / 6.0
    if a <= 0:
        raise ValueError(f"overall_length {overall_length} is too short for hinge gap {hinge_gap}")
    sws = [Swimmer(semi_major=a, aspect_ratio=float(ar), hinge_gap=hinge_gap, hydrodynamics=hydrodynamics) for ar in aspect_ratios]
    return _study("aspect", "aspect_ratio", [float(x) for x in aspect_ratios], sws, r, progress)


def link_study(
    r: ArrayLike | None = None, hydrodynamics: str = "coupled", progress: Callable[[], None] | None = None
) -> DiagonalStudy:
    """Fig. 14: three-link vs two-link body (paper dimensions) along ``theta1 = -theta2``."""
    r = np.linspace(0.0, 3.2, 33) if r is None else r
    sws = [Swimmer(links=3, hydrodynamics=hydrodynamics), Swimmer(links=2, hydrodynamics=hydrodynamics)]
    return _study("links", "links", [3, 2], sws, r, progress)

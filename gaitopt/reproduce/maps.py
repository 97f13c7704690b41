"""The curvature maps of the report (:class:`Maps`: a shipped table or a grid sampled on the fly) and
the CSV rows beside its figures (written by :func:`gaitopt.io.atomic.write_csv`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gaitopt.physics.swimmer import Swimmer
from gaitopt.reproduce.settings import MAX_PLOT_POINTS
from gaitopt.surrogate.sampled import sample_maps
from gaitopt.surrogate.splines import Surrogate
from gaitopt.surrogate.store import cache_path, get_table, shipped_table_path
from gaitopt.surrogate.table import table_key


@dataclass
class Maps:
    """A curvature map and its surrogate, whatever its source."""

    name: str
    swimmer: Swimmer
    theta1: NDArray
    theta2: NDArray
    gamma: NDArray
    valid: NDArray
    source: str
    _table: object = field(repr=False, default=None)
    _surrogate: object = field(repr=False, default=None)

    @property
    def surrogate(self) -> Surrogate:
        """The spline surrogate of the table (built on first use)."""
        if self._surrogate is None:
            self._surrogate = self._table.surrogate()
        return self._surrogate

    def on(self, theta1: NDArray, theta2: NDArray) -> NDArray:
        """``gamma`` on another grid (the surrogate's spline)."""
        P = np.stack(np.meshgrid(theta1, theta2, indexing="ij"), -1)
        return self.surrogate.curvature(P)


def sampled_maps(name: str, sw: Swimmer, axis: NDArray, tick: Callable[[], None]) -> Maps:
    """The maps of ``sw`` sampled by the direct BEM on the grid ``axis x axis`` (``tick`` per shape), the
    physics computed where the links are at least half the clearance apart.

    Examples
    --------
    >>> import numpy as np
    >>> m = sampled_maps("d3", Swimmer(hydrodynamics="decoupled"), np.linspace(-1, 1, 3), lambda: None)
    >>> m.gamma.shape, m.source
    ((3, 3, 3), 'sampled directly on a 3x3 grid')
    """
    m = sample_maps(sw, axis, min_gap=0.5 * sw.clearance, progress=tick)
    return Maps(name, sw, m.theta1, m.theta2, m.gamma, m.valid, f"sampled directly on a {axis.size}x{axis.size} grid", m)


def tabled_maps(name: str, sw: Swimmer, fallback_axis: NDArray, tick: Callable[[], None]) -> Maps:
    """The maps of ``sw``'s shipped or cached table (every k-th node, at most ~121 per axis), else
    :func:`sampled_maps` on ``fallback_axis`` (a table build takes minutes on all cores: never from here)."""
    if shipped_table_path(sw) is None and not cache_path(table_key(sw)).exists():
        m = sampled_maps(name, sw, fallback_axis, tick)
        m.source += " (no shipped or cached table; `gaitopt table build` makes one)"
        return m
    tab = get_table(sw, progress=False)
    tick()
    t1, t2 = np.asarray(tab.theta1), np.asarray(tab.theta2)
    k = max(1, int(np.ceil(max(t1.size, t2.size) / MAX_PLOT_POINTS)))
    src = f"shipped table ({t1.size}x{t2.size} grid" + (f", every {k}th node plotted)" if k > 1 else ")")
    return Maps(name, sw, t1[::k], t2[::k], np.asarray(tab.gamma)[::k, ::k], np.asarray(tab.valid, bool)[::k, ::k], src, tab)


def map_rows(m: Maps) -> list[dict]:
    """One CSV row per grid node: ``theta1, theta2, valid, gamma_u, gamma_v, gamma_omega``."""
    g = m.gamma
    return [{"theta1": a, "theta2": b, "valid": int(m.valid[i, j]), "gamma_u": g[i, j, 0], "gamma_v": g[i, j, 1], "gamma_omega": g[i, j, 2]}
            for i, a in enumerate(m.theta1) for j, b in enumerate(m.theta2)]

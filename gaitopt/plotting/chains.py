"""The figure of the chains study: ``gamma_omega`` on 2-D slices of each body's shape space (:mod:`gaitopt.theory.chains`).

Examples
--------
>>> import numpy as np
>>> t = np.linspace(-1, 1, 5); g = np.zeros((5, 5, 3)); ok = np.ones((5, 5), bool)
>>> len(slices_figure([("4 links", (0, 1), (t, t, g, ok))]).axes) >= 1
True
"""

from __future__ import annotations

from matplotlib.figure import Figure

from gaitopt.plotting.common import GAMMA_LABEL, GAMMA_UNITS, new_figure
from gaitopt.plotting.shape_space import map_panel


def slices_figure(maps: list, component: int = 2) -> Figure:
    """One panel per ``(title, (i, j), (t_i, t_j, gamma, valid))``: the curvature component (0 u,
    1 v, 2 omega) over joints ``i, j`` (0-based) with the others straight, invalid shapes hatched."""
    name = ("u", "v", "omega")[component]
    fig = new_figure(1, len(maps), size=(4.6 * len(maps), 4.2))
    for ax, (title, (i, j), (ti, tj, gamma, valid)) in zip(fig.axes, maps):
        map_panel(ax, ti, tj, gamma[..., component], valid, GAMMA_LABEL[name], GAMMA_UNITS[name])
        ax.set_xlabel(rf"$\theta_{i + 1}$ (rad)")
        ax.set_ylabel(rf"$\theta_{j + 1}$ (rad)")
        ax.set_title(title + ", other joints 0")
    return fig

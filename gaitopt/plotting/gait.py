"""The gait figure: the shape loop on a curvature map, the gait along time, and the body's start and end in the plane.

One figure in two styles.  The ``gait.png`` of ``gaitopt solve``, ``inspect`` and ``compare``
(``paper=False``): the loop with direction arrows on a surrogate's curvature map, shape
snapshots in the body frame, the filled swimmer at start and end with the middle link's path.
The paper's Figs. 5 and 7 (``paper=True``, :func:`gaitopt.plotting.paper.rotation_figure`): the
loop on a sampled ``gamma_omega`` map with the invalid shapes hatched, the rotation ``beta(t)``,
and the outlined swimmer at start (dotted) and end (solid).

Examples
--------
>>> import numpy as np
>>> from types import SimpleNamespace
>>> from gaitopt import Swimmer
>>> s = np.linspace(0, 2 * np.pi, 9)
>>> g = SimpleNamespace(t=s, theta=np.c_[np.cos(s), np.sin(s)], poses=np.c_[s, 0 * s, 0.1 * s])
>>> t = np.linspace(-2, 2, 11); Z = np.add.outer(t, t); ok = np.ones(Z.shape, bool)
>>> len(gait_figure(g, Swimmer(), (t, t, Z, ok), title="demo", paper=True).axes) >= 3
True
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from numpy.typing import NDArray

from gaitopt.plotting.body import body_path, draw_swimmer, link_centres, plane_limits
from gaitopt.plotting.common import GAMMA_LABEL, GAMMA_UNITS, new_figure, paper_figure
from gaitopt.plotting.shape_space import curvature_map, map_panel, shape_loop


def gait_figure(
    gait,
    swimmer,
    field,
    title: str = "",
    component: str = "omega",
    theta_max: float | None = None,
    snapshots: int = 8,
    paper: bool = False,
) -> Figure:
    """Three panels: the loop on the curvature map, the gait along time, the body at start and end.

    Parameters
    ----------
    gait
        A :class:`~gaitopt.io.gaitfile.Gait` (or anything with ``t`` (n,), ``theta`` (n, 2) and
        middle-link ``poses`` (n, 3)).
    swimmer
        The :class:`~gaitopt.physics.swimmer.Swimmer` or :class:`~gaitopt.physics.chain.Chain` drawn (all links).
    field
        With three or more joint angles the first panel shows them along time instead and ``field`` is unused.
        ``paper=False``: a surrogate or table (see :func:`~gaitopt.plotting.shape_space.curvature_map`).
        ``paper=True``: the sampled map ``(theta1, theta2, Z, valid)`` of the curvature ``component``.
    title
        Figure title (none when empty).
    component, theta_max
        The curvature component shown and the shape range (``paper=False``).
    snapshots
        Number of shapes drawn along the gait in the middle panel (``paper=False``).
    paper
        False: loop with arrows, ``snapshots`` shapes, filled bodies and path.  True: the paper's
        style: hatched invalid shapes, ``beta(t)``, outlined bodies framed in the plane.

    Examples
    --------
    See the module docstring.
    """
    if paper:
        fig = paper_figure((16.5, 4.6))
        axs = fig.subplots(1, 3)
    else:
        fig = new_figure(1, 3, size=(15.0, 4.6))
        axs = fig.axes[:3]
    if np.shape(gait.theta)[1] == 2:
        _loop_on_map(axs[0], gait.theta, field, component, theta_max, swimmer.clearance, paper)
    else:  # three or more joint angles: no 2-D map of the whole shape space
        _angles_panel(axs[0], gait.t, gait.theta)
    if paper:
        _rotation_panel(axs[1], gait.t, gait.poses)
    else:
        _snapshot_panel(axs[1], swimmer, gait.theta, gait.t.size, snapshots)
    _start_and_end(axs[2], swimmer, gait.theta, gait.poses, paper)
    if title:
        fig.suptitle(title)
    return fig


def _loop_on_map(ax, theta: NDArray, field, component: str, theta_max: float | None, clearance: float,
                paper: bool) -> None:
    """The shape loop on the curvature map (see :func:`gait_figure` for ``field`` and ``paper``)."""
    if paper:
        theta1, theta2, Z, valid = field
        map_panel(ax, theta1, theta2, Z, valid, GAMMA_LABEL[component], GAMMA_UNITS[component])
        ax.plot(theta[:, 0], theta[:, 1], color="r", lw=2, label="shape path")
        ax.plot([theta[0, 0]], [theta[0, 1]], "o", color="r", ms=6, label="start / end")
        ax.legend(loc="lower left", fontsize=7)
        return
    curvature_map(ax, field, component, theta_max=theta_max, clearance=clearance)
    shape_loop(ax, theta)
    ax.set_title("shape loop on the curvature map")


def _angles_panel(ax, t: NDArray, theta: NDArray) -> None:
    """The joint angles along time (bodies with three or more joints)."""
    for k in range(theta.shape[1]):
        ax.plot(t, theta[:, k], lw=1.5, label=rf"$\theta_{k + 1}$")
    ax.legend(loc="best", fontsize=7)
    ax.set_xlabel("t (time units)")
    ax.set_ylabel("joint angle (rad)")
    ax.set_title("joint angles along the gait")
    ax.grid(alpha=0.3)


def _snapshot_panel(ax, swimmer, theta: NDArray, n: int, snapshots: int) -> None:
    """``snapshots`` shapes evenly spaced along the ``n`` samples, in the body frame, coloured by phase."""
    cmap = colormaps["viridis"]
    idx = np.linspace(0, n - 1, snapshots + 1)[:-1].astype(int) if snapshots else []
    for k, i in enumerate(idx):
        colour = cmap(k / max(len(idx) - 1, 1))
        draw_swimmer(ax, swimmer, theta[i], facecolor=colour, edgecolor=colour, alpha=0.35)
    ax.set_title(f"{len(idx)} shapes along the gait (body frame, dark to light)")
    ax.set_xlabel("x (body)")
    ax.set_ylabel("y (body)")


def _rotation_panel(ax, t: NDArray, poses: NDArray) -> None:
    """The middle link's rotation ``beta(t)`` with its net value."""
    ax.plot(t, poses[:, 2], color="b", lw=2)
    ax.axhline(poses[-1, 2], color="b", lw=0.8, ls=":")
    ax.set_xlabel("t (time units; the net motion does not depend on the speed)")
    ax.set_ylabel(r"$\beta$ (rad)")
    ax.set_title(rf"rotation of the middle link, net $\beta$ = {poses[-1, 2]:.4f} rad")
    ax.grid(alpha=0.3)


def _start_and_end(ax, swimmer, theta: NDArray, poses: NDArray, paper: bool) -> None:
    """The swimmer at the first and last sample and the middle link's path between."""
    if paper:
        draw_swimmer(ax, swimmer, theta[0], poses[0], outline=True, ls=":", edgecolor="0.35")
        draw_swimmer(ax, swimmer, theta[-1], poses[-1], outline=True, edgecolor="k")
        ax.plot(poses[:, 0], poses[:, 1], color="b", lw=1, label="middle link centre")
        ax.legend(loc="best", fontsize=7)
        ax.set_title("initial (dotted) and final (solid) configuration")
        ends = link_centres(swimmer, [(theta[0], poses[0]), (theta[-1], poses[-1])])
        plane_limits(ax, ends, 1.15 * (swimmer.a + swimmer.b), "x (length units)", "y (length units)")
        return
    draw_swimmer(ax, swimmer, theta[0], poses[0], facecolor="0.8", alpha=0.5)
    draw_swimmer(ax, swimmer, theta[-1], poses[-1], facecolor="tab:orange", alpha=0.5)
    body_path(ax, poses)
    ax.set_title("body frame's path (start grey, end orange)")

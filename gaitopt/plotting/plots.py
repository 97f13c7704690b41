"""Shared plotting helpers: curvature map with the invalid region, swimmer drawings, body paths.

All helpers draw on a given matplotlib ``Axes``; :func:`new_figure` makes figures without
pyplot (no display, no global state), so they are safe in scripts and worker processes.

Examples
--------
>>> fig = new_figure(1, 1)
>>> from gaitopt import Swimmer
>>> draw_swimmer(fig.axes[0], Swimmer(), (0.5, -0.5))  # doctest: +ELLIPSIS
[<matplotlib.patches.Ellipse object at ...>, ...]
"""

from __future__ import annotations

import io

import numpy as np
from numpy.typing import ArrayLike

#: curvature components by name (twist order u, v, omega)
COMPONENTS = {"u": 0, "x": 0, "v": 1, "y": 1, "omega": 2, "beta": 2}
_LABELS = {0: r"$\gamma_u$", 1: r"$\gamma_v$", 2: r"$\gamma_\omega$"}


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] | None = None):
    """A pyplot-free figure with a grid of axes (``fig.axes`` in row order)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size or (4.2 * cols, 4.0 * rows), layout="constrained")
    fig.subplots(rows, cols, squeeze=False)
    return fig


def figure_png(fig, dpi: int = 120) -> bytes:
    """The figure rendered as PNG bytes (write them atomically with :mod:`gaitopt.io.atomic`)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _component(component) -> int:
    if isinstance(component, int) and component in (0, 1, 2):
        return component
    if component in COMPONENTS:
        return COMPONENTS[component]
    raise ValueError(f"component must be one of {sorted(COMPONENTS)} or 0, 1, 2; got {component!r}")


def curvature_map(
    ax,
    surrogate_or_table,
    component="omega",
    theta_max: float | None = None,
    n: int = 161,
    clearance: float | None = None,
    shade_invalid: bool = True,
    cmap: str = "RdBu_r",
    colorbar: bool = True,
    vmax: float | None = None,
):
    """Draw one curvature component over the shape plane, with the invalid region shaded.

    Parameters
    ----------
    ax
        Matplotlib axes.
    surrogate_or_table
        A :class:`~gaitopt.surrogate.splines.Surrogate` (evaluated on an ``n x n`` grid) or a table
        with ``theta1``, ``theta2``, ``gamma`` (n1, n2, 3) and ``valid`` (n1, n2) arrays.
    component
        ``"u"``, ``"v"`` or ``"omega"`` (or 0, 1, 2).
    theta_max
        Draw ``|theta_i| <= theta_max`` (default: the whole grid).
    clearance
        Required gap for the validity shading of a surrogate (default: the surrogate's own).
    vmax
        Colour limit (default: the 98th percentile of ``|gamma|`` over the valid shapes, since the
        curvature grows steeply next to contact).

    Returns
    -------
    The ``QuadMesh`` of the colour map.

    Examples
    --------
    >>> fig = new_figure()
    >>> # curvature_map(fig.axes[0], swimmer.table().surrogate(), "omega", theta_max=2.6)
    """
    c = _component(component)
    src = surrogate_or_table
    if isinstance(getattr(src, "gamma", None), np.ndarray) and hasattr(src, "valid"):
        t1, t2 = np.asarray(src.theta1), np.asarray(src.theta2)
        gam = np.asarray(src.gamma)[..., c]
        valid = np.asarray(src.valid, dtype=bool)
        if theta_max is not None:
            i = np.abs(t1) <= theta_max + 1e-12
            j = np.abs(t2) <= theta_max + 1e-12
            t1, t2, gam, valid = t1[i], t2[j], gam[np.ix_(i, j)], valid[np.ix_(i, j)]
    else:
        lo1, hi1 = src.theta1[0], src.theta1[-1]
        lo2, hi2 = src.theta2[0], src.theta2[-1]
        if theta_max is not None:
            lo1, hi1, lo2, hi2 = max(lo1, -theta_max), min(hi1, theta_max), max(lo2, -theta_max), min(hi2, theta_max)
        t1, t2 = np.linspace(lo1, hi1, n), np.linspace(lo2, hi2, n)
        grid = np.stack(np.meshgrid(t1, t2, indexing="ij"), -1)
        gam = src.curvature(grid)[..., c]
        try:
            need = src.clearance_required if clearance is None else clearance
            valid = np.min(src.distances(grid), axis=-1) >= need
        except RuntimeError:
            valid = np.ones(gam.shape, bool)
    if vmax is None:
        vals = np.abs(gam[valid]) if valid.any() else np.abs(gam).ravel()
        vmax = float(np.percentile(vals, 98)) if vals.size else 1.0
        vmax = vmax if vmax > 0 else 1.0
    mesh = ax.pcolormesh(t1, t2, gam.T, cmap=cmap, vmin=-vmax, vmax=vmax, shading="nearest", rasterized=True)
    if shade_invalid and not valid.all():
        ax.contourf(t1, t2, (~valid).T.astype(float), levels=[0.5, 1.5], colors="0.55", alpha=0.85)
        ax.contour(t1, t2, valid.T.astype(float), levels=[0.5], colors="k", linewidths=0.8)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, shrink=0.8, label="curvature " + _LABELS[c])
    ax.set_xlabel(r"$\theta_1$ (rad)")
    ax.set_ylabel(r"$\theta_2$ (rad)")
    ax.set_aspect("equal")
    return mesh


def shape_loop(ax, theta: ArrayLike, arrows: int = 4, **style):
    """Draw a shape path ``theta`` (n, 2) with direction arrows; returns the line."""
    th = np.asarray(theta, dtype=float)
    kw = {"color": "k", "lw": 1.8}
    kw.update(style)
    (line,) = ax.plot(th[:, 0], th[:, 1], **kw)
    n = th.shape[0]
    for m in range(arrows):
        i = min(int((n - 1) * (m + 0.5) / arrows), n - 2)
        ax.annotate(
            "", xy=th[i + 1], xytext=th[i], arrowprops={"arrowstyle": "-|>", "color": kw["color"], "lw": 1.2}
        )
    ax.plot(*th[0], "o", color=kw["color"], ms=4)
    return line


def draw_swimmer(ax, swimmer, theta: ArrayLike, pose: ArrayLike = (0.0, 0.0, 0.0), **style):
    """Draw the swimmer's links as ellipses at shape ``theta``, middle link at ``pose`` (x, y, beta).

    ``style`` goes to :class:`matplotlib.patches.Ellipse` (defaults: light fill, dark edge).
    Returns the list of patches.
    """
    from matplotlib.patches import Ellipse as EllipsePatch

    kw = {"facecolor": "tab:blue", "edgecolor": "k", "alpha": 0.6, "lw": 0.8}
    kw.update(style)
    patches = []
    for e in swimmer.ellipses(np.asarray(theta, dtype=float), frame=np.asarray(pose, dtype=float)):
        patch = EllipsePatch(e.center, 2 * e.a, 2 * e.b, angle=np.degrees(e.angle), **kw)
        ax.add_patch(patch)
        patches.append(patch)
    ax.set_aspect("equal")
    ax.autoscale_view()
    return patches


def body_path(ax, poses: ArrayLike, **style):
    """Draw the middle link's path (x, y) with start and end marked; returns the line."""
    P = np.asarray(poses, dtype=float)
    kw = {"color": "tab:red", "lw": 1.5}
    kw.update(style)
    (line,) = ax.plot(P[:, 0], P[:, 1], **kw)
    ax.plot(P[0, 0], P[0, 1], "o", color=kw["color"], ms=4)
    ax.plot(P[-1, 0], P[-1, 1], "s", color=kw["color"], ms=4)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_aspect("equal")
    return line


def gait_figure(gait, swimmer, surrogate, title: str = "", component: str = "omega", theta_max: float | None = None,
                snapshots: int = 8):
    """Three panels: the loop on the curvature map, shape snapshots along the gait, the body path.

    ``gait`` is a :class:`~gaitopt.io.gaitfile.Gait` (its poses are drawn in the third panel).
    """
    fig = new_figure(1, 3, size=(15.0, 4.6))
    ax1, ax2, ax3 = fig.axes[:3]
    curvature_map(ax1, surrogate, component, theta_max=theta_max, clearance=swimmer.clearance)
    shape_loop(ax1, gait.theta)
    ax1.set_title("shape loop on the curvature map")
    # snapshots in the body frame (middle link fixed), coloured by phase
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    idx = np.linspace(0, gait.t.size - 1, snapshots + 1)[:-1].astype(int) if snapshots else []
    for n, i in enumerate(idx):
        colour = cmap(n / max(len(idx) - 1, 1))
        draw_swimmer(ax2, swimmer, gait.theta[i], facecolor=colour, edgecolor=colour, alpha=0.35)
    ax2.set_title(f"{len(idx)} shapes along the gait (body frame, dark to light)")
    ax2.set_xlabel("x (body)")
    ax2.set_ylabel("y (body)")
    # path in the plane, with the swimmer at start and end
    draw_swimmer(ax3, swimmer, gait.theta[0], gait.poses[0], facecolor="0.8", alpha=0.5)
    draw_swimmer(ax3, swimmer, gait.theta[-1], gait.poses[-1], facecolor="tab:orange", alpha=0.5)
    body_path(ax3, gait.poses)
    ax3.set_title("middle link's path (start grey, end orange)")
    if title:
        fig.suptitle(title)
    return fig

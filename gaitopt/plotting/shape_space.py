"""Shape-space panels: a field over (theta1, theta2) with the invalid shapes marked, curvature maps, shape loops.

:func:`field_mesh` is the one drawing of a field ``Z[i, j]`` at ``(theta1[i], theta2[j])`` with the
shapes closer than the clearance marked, in one of two styles: ``"hatch"`` (the paper's: masked,
grey hatched background) or ``"shade"`` (the ``gait.png`` figures': a grey overlay with a black
border).  :func:`map_panel` (paper figures) and :func:`curvature_map` (a surrogate's or table's
curvature, eq. 4.2) build on it.

Examples
--------
>>> import numpy as np
>>> from gaitopt.plotting.common import new_figure
>>> t = np.linspace(-1, 1, 5); Z = np.add.outer(t, t); ok = np.abs(Z) < 1.5
>>> mesh = map_panel(new_figure().axes[0], t, t, Z, ok, r"$\\gamma_\\omega$", "1/rad")
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Patch
from numpy.typing import ArrayLike, NDArray

from gaitopt.plotting.common import GAMMA_LABEL, INVALID_COLOR, component_index, symmetric_limit

_INDEX_LABEL = {0: GAMMA_LABEL["u"], 1: GAMMA_LABEL["v"], 2: GAMMA_LABEL["omega"]}


def shape_axes(ax, theta1: NDArray, theta2: NDArray) -> None:
    """Label a shape-space axes: theta1, theta2 in radians, limits of the grid, equal aspect.

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt.plotting.common import new_figure
    >>> t = np.linspace(-1, 1, 5); ok = np.add.outer(t, t) < 1.5
    >>> ax = new_figure().axes[0]; shape_axes(ax, t, t); [float(x) for x in ax.get_xlim()]
    [-1.0, 1.0]
    """
    ax.set_xlabel(r"$\theta_1$ (rad)")
    ax.set_ylabel(r"$\theta_2$ (rad)")
    ax.set_xlim(theta1[0], theta1[-1])
    ax.set_ylim(theta2[0], theta2[-1])
    ax.set_aspect("equal")


def hatch_invalid(ax, theta1: NDArray, theta2: NDArray, valid: NDArray) -> None:
    """Hatch the invalid shapes (``valid`` False) over whatever the axes show.

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt.plotting.common import new_figure
    >>> t = np.linspace(-1, 1, 5); ok = np.add.outer(t, t) < 1.5
    >>> hatch_invalid(new_figure().axes[0], t, t, ok)
    """
    inv = (~valid).astype(float)
    if inv.any():
        ax.contourf(theta1, theta2, inv.T, levels=[0.5, 1.5], colors="none", hatches=["//"])


def draw_zero_contour(ax, theta1: NDArray, theta2: NDArray, Z: NDArray, **style) -> None:
    """The ``Z = 0`` contour (``Z`` may be masked); nothing when the field has no zero crossing.

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt.plotting.common import new_figure
    >>> t = np.linspace(-1, 1, 5); ok = np.add.outer(t, t) < 1.5
    >>> draw_zero_contour(new_figure().axes[0], t, t, np.add.outer(t, t), colors="k")
    """
    try:
        ax.contour(theta1, theta2, Z.T, levels=[0.0], **style)
    except (ValueError, TypeError):  # no zero crossing
        pass


def invalid_legend(fig) -> None:
    """The figure legend entry of the hatched invalid region.

    Examples
    --------
    >>> from gaitopt.plotting.common import new_figure
    >>> fig = new_figure(); invalid_legend(fig); len(fig.legends)
    1
    """
    fig.legend(
        handles=[Patch(facecolor=INVALID_COLOR, hatch="//", edgecolor="0.4", label="links closer than the clearance")],
        loc="lower right",
        fontsize=7,
    )


def field_mesh(
    ax,
    theta1: NDArray,
    theta2: NDArray,
    Z: NDArray,
    valid: NDArray,
    limit: float,
    cmap: str = "RdBu_r",
    invalid: str | None = "hatch",
):
    """Colour map of ``Z[i, j]`` on ``[-limit, limit]`` with the invalid shapes marked; returns the mesh.

    ``invalid``: ``"hatch"`` (masked field on a grey background, hatched), ``"shade"`` (field under
    a grey overlay with a black border) or None (not marked).

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt.plotting.common import new_figure
    >>> t = np.linspace(-1, 1, 5); ok = np.add.outer(t, t) < 1.5
    >>> field_mesh(new_figure().axes[0], t, t, np.add.outer(t, t), ok, limit=2.0).norm.vmax
    2.0
    """
    if invalid == "hatch":
        ax.set_facecolor(INVALID_COLOR)
        Z = np.ma.array(Z, mask=~(valid & np.isfinite(Z)))
    mesh = ax.pcolormesh(theta1, theta2, Z.T, cmap=cmap, vmin=-limit, vmax=limit, shading="nearest", rasterized=True)
    if invalid == "hatch":
        hatch_invalid(ax, theta1, theta2, valid)
    elif invalid == "shade" and not valid.all():
        ax.contourf(theta1, theta2, (~valid).T.astype(float), levels=[0.5, 1.5], colors="0.55", alpha=0.85)
        ax.contour(theta1, theta2, valid.T.astype(float), levels=[0.5], colors="k", linewidths=0.8)
    return mesh


def map_panel(
    ax,
    theta1: NDArray,
    theta2: NDArray,
    Z: NDArray,
    valid: NDArray,
    label: str,
    unit: str,
    zero_contour: bool = True,
    cmap: str = "RdBu_r",
    limit: float | None = None,
):
    """A paper panel: field ``Z`` hatched where invalid, dashed zero contour, colour bar ``label (unit)``.

    The colour limit defaults to the largest ``|Z|`` over the valid shapes
    (:func:`~gaitopt.plotting.common.symmetric_limit`).  Returns the mesh.
    """
    vmax = symmetric_limit(Z, valid) if limit is None else limit
    mesh = field_mesh(ax, theta1, theta2, Z, valid, vmax, cmap, invalid="hatch")
    if zero_contour and valid.sum() > 3:
        Zm = np.ma.array(Z, mask=~(valid & np.isfinite(Z)))
        draw_zero_contour(ax, theta1, theta2, Zm, colors="k", linewidths=0.9, linestyles="--")
    cb = ax.figure.colorbar(mesh, ax=ax, shrink=0.85)
    cb.set_label(f"{label} ({unit})")
    ax.set_title(label)
    shape_axes(ax, theta1, theta2)
    return mesh


def _sample(src, c: int, theta_max: float | None, n: int, clearance: float | None):
    """``(theta1, theta2, gamma_c, valid)`` of a table (its grid) or a surrogate (an ``n x n`` grid)."""
    if isinstance(getattr(src, "gamma", None), np.ndarray) and hasattr(src, "valid"):
        t1, t2 = np.asarray(src.theta1), np.asarray(src.theta2)
        gam = np.asarray(src.gamma)[..., c]
        valid = np.asarray(src.valid, dtype=bool)
        if theta_max is not None:
            i = np.abs(t1) <= theta_max + 1e-12
            j = np.abs(t2) <= theta_max + 1e-12
            t1, t2, gam, valid = t1[i], t2[j], gam[np.ix_(i, j)], valid[np.ix_(i, j)]
        return t1, t2, gam, valid
    lo1, hi1 = src.theta1[0], src.theta1[-1]
    lo2, hi2 = src.theta2[0], src.theta2[-1]
    if theta_max is not None:
        lo1, hi1, lo2, hi2 = max(lo1, -theta_max), min(hi1, theta_max), max(lo2, -theta_max), min(hi2, theta_max)
    t1, t2 = np.linspace(lo1, hi1, n), np.linspace(lo2, hi2, n)
    grid = np.stack(np.meshgrid(t1, t2, indexing="ij"), -1)
    gam = src.curvature(grid)[..., c]
    try:
        valid = src.clearance(grid, clearance) >= 0
    except RuntimeError:
        valid = np.ones(gam.shape, bool)
    return t1, t2, gam, valid


def curvature_map(
    ax,
    surrogate_or_table,
    component: str | int = "omega",
    theta_max: float | None = None,
    n: int = 161,
    clearance: float | None = None,
    shade_invalid: bool = True,
    cmap: str = "RdBu_r",
    colorbar: bool = True,
    vmax: float | None = None,
):
    """Draw one curvature component (eq. 4.2) over the shape plane, with the invalid region shaded.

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
        Colour limit (default: the largest ``|gamma|`` over the valid shapes drawn, those at least
        the clearance apart: :func:`~gaitopt.plotting.common.symmetric_limit`).

    Returns
    -------
    The ``QuadMesh`` of the colour map.

    Examples
    --------
    >>> from gaitopt.plotting.common import new_figure
    >>> # curvature_map(new_figure().axes[0], surrogate_for(Swimmer()), "omega", theta_max=2.6)
    """
    c = component_index(component)
    t1, t2, gam, valid = _sample(surrogate_or_table, c, theta_max, n, clearance)
    if vmax is None:
        vmax = symmetric_limit(gam, valid)
    mesh = field_mesh(ax, t1, t2, gam, valid, vmax, cmap, invalid="shade" if shade_invalid else None)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, shrink=0.8, label="curvature " + _INDEX_LABEL[c])
    ax.set_xlabel(r"$\theta_1$ (rad)")
    ax.set_ylabel(r"$\theta_2$ (rad)")
    ax.set_aspect("equal")
    return mesh


def shape_loop(ax, theta: ArrayLike, arrows: int = 4, **style):
    """Draw a shape path ``theta`` (n, 2) with direction arrows and its start marked; returns the line."""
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

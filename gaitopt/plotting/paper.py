"""The paper report's figures (``gaitopt reproduce``), each drawn from arrays and written atomically as PNG.

Curvature maps (paper Figs. 2, 4, 12), map comparisons (Figs. 9, 13), the rotation gaits (Figs. 5,
7), the group motion for several start phases (Fig. 6), the curvature along the diagonal (Figs. 8,
14), the sideways gait (Fig. 15), the Magnus expansion's convergence and the controllability maps.
Shape angles are in radians, positions in the paper's length units (``a = 20``); shapes closer
than the clearance are masked and shown on a grey, hatched background.  :func:`gaitopt.plotting.common.set_fast`
gives draft quality.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.ticker import FixedLocator, NullFormatter
from numpy.typing import ArrayLike, NDArray

from gaitopt.plotting.common import (
    GAMMA_LABEL,
    GAMMA_UNITS,
    INVALID_COLOR,
    paper_figure,
    save_figure,
    symmetric_limit,
)
from gaitopt.plotting.gait import gait_figure
from gaitopt.plotting.shape_space import draw_zero_contour, hatch_invalid, invalid_legend, map_panel, shape_axes


def curvature_maps(
    path: str | Path,
    theta1: NDArray,
    theta2: NDArray,
    gamma: NDArray,
    valid: NDArray,
    components: Sequence[str] = ("omega", "u", "v"),
    title: str = "",
    loops: Sequence[tuple[NDArray, dict]] = (),
    points: Sequence[tuple[ArrayLike, dict]] = (),
) -> None:
    """Maps of curvature components (paper Figs. 2, 4, 12); ``loops``/``points`` drawn on the first."""
    idx = {"u": 0, "v": 1, "omega": 2}
    n = len(components)
    fig = paper_figure((5.2 * n, 4.4))
    axs = fig.subplots(1, n, squeeze=False)[0]
    for ax, c in zip(axs, components):
        map_panel(ax, theta1, theta2, gamma[..., idx[c]], valid, GAMMA_LABEL[c], GAMMA_UNITS[c])
    for pts, style in loops:
        axs[0].plot(pts[:, 0], pts[:, 1], **{"color": "k", "lw": 1.8, **style})
    for xy, style in points:
        axs[0].plot([xy[0]], [xy[1]], **{"marker": "o", "ms": 7, "ls": "none", **style})
    if loops or points:
        axs[0].legend(loc="lower left", fontsize=7, framealpha=0.8)
    invalid_legend(fig)
    if title:
        fig.suptitle(title)
    save_figure(fig, path)


def comparison_maps(
    path: str | Path,
    theta1: NDArray,
    theta2: NDArray,
    Z1: NDArray,
    Z2: NDArray,
    valid: NDArray,
    labels: tuple[str, str],
    title: str = "",
    unit: str = GAMMA_UNITS["omega"],
) -> None:
    """Two maps on a common colour scale and their difference (paper Figs. 9, 13)."""
    fig = paper_figure((15.6, 4.4))
    axs = fig.subplots(1, 3)
    lim = max(symmetric_limit(Z1, valid), symmetric_limit(Z2, valid))
    map_panel(axs[0], theta1, theta2, Z1, valid, labels[0], unit, limit=lim)
    map_panel(axs[1], theta1, theta2, Z2, valid, labels[1], unit, limit=lim)
    map_panel(axs[2], theta1, theta2, Z1 - Z2, valid, f"{labels[0]} $-$ {labels[1]}", unit, cmap="PuOr_r")
    invalid_legend(fig)
    if title:
        fig.suptitle(title)
    save_figure(fig, path)


def rotation_figure(
    path: str | Path,
    swimmer,
    maps: tuple[NDArray, NDArray, NDArray, NDArray],
    t: NDArray,
    theta: NDArray,
    poses: NDArray,
    title: str,
) -> None:
    """Paper Figs. 5 / 7: the loop on the ``gamma_omega`` map ``maps = (theta1, theta2, gamma_omega, valid)``,
    ``beta(t)``, initial and final configuration (:func:`~gaitopt.plotting.gait.gait_figure` in the paper style).

    Examples
    --------
    >>> import os, tempfile, numpy as np
    >>> from gaitopt import Swimmer
    >>> s = np.linspace(0, 2 * np.pi, 9); th = np.c_[np.cos(s), np.sin(s)]; poses = np.c_[s, 0 * s, 0.1 * s]
    >>> t = np.linspace(-2, 2, 11); maps = (t, t, np.add.outer(t, t), np.ones((11, 11), bool))
    >>> f = os.path.join(tempfile.mkdtemp(), "fig05.png")
    >>> rotation_figure(f, Swimmer(), maps, s, th, poses, "demo"); os.path.getsize(f) > 0
    True
    """
    gait = SimpleNamespace(t=t, theta=theta, poses=poses)
    save_figure(gait_figure(gait, swimmer, maps, title=title, component="omega", paper=True), path)


def group_motion_figure(path: str | Path, runs: Sequence[dict], title: str) -> None:
    """Paper Fig. 6: middle-link path and ``beta(t)`` for several start phases ``delta``.

    ``runs``: dicts with ``label``, ``color``, ``t``, ``poses``.
    """
    fig = paper_figure((11.5, 4.6))
    axs = fig.subplots(1, 2)
    for r in runs:
        p = r["poses"]
        axs[0].plot(p[:, 0], p[:, 1], color=r["color"], lw=1.6, label=r["label"])
        axs[0].plot([p[-1, 0]], [p[-1, 1]], "o", color=r["color"], ms=5)
        axs[1].plot(r["t"], p[:, 2], color=r["color"], lw=1.6, label=r["label"])
    axs[0].plot([0], [0], "k+", ms=10)
    axs[0].set_xlabel("x (length units)")
    axs[0].set_ylabel("y (length units)")
    axs[0].set_aspect("equal", adjustable="datalim")
    axs[0].set_title("(a) translation of the middle link")
    axs[1].set_xlabel("t")
    axs[1].set_ylabel(r"$\beta$ (rad)")
    axs[1].set_title("(b) rotation")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    save_figure(fig, path)


def diagonal_figure(path: str | Path, panels: Sequence[dict], title: str) -> None:
    """Paper Figs. 8 / 14: ``gamma_omega`` against ``r`` along ``theta1 = -theta2``.

    ``panels``: dicts with ``r``, ``curves`` (list of ``(label, values)``), ``title``.
    """
    fig = paper_figure((6.0 * len(panels), 4.4))
    axs = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, p in zip(axs, panels):
        for label, vals in p["curves"]:
            ax.plot(p["r"], vals, lw=1.8, marker=".", ms=4, label=label)
        ax.set_xlabel(r"$r$ (rad), distance from the origin along $\theta_1 = -\theta_2$")
        ax.set_ylabel(r"$\gamma_\omega$ (1/rad)")
        ax.set_title(p["title"])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    save_figure(fig, path)


def sideways_figure(
    path: str | Path,
    theta1: NDArray,
    theta2: NDArray,
    gamma: NDArray,
    valid: NDArray,
    loop: NDArray | None,
    point: ArrayLike | None,
    title: str,
) -> None:
    """Paper Fig. 15: ``gamma_v`` contours, zero contours of ``gamma_omega`` (blue) and ``gamma_u`` (magenta), the loop (black)."""
    fig = paper_figure((6.6, 5.6))
    ax = fig.subplots()
    ax.set_facecolor(INVALID_COLOR)
    ok = valid & np.all(np.isfinite(gamma), axis=-1)
    gv = np.ma.array(gamma[..., 1], mask=~ok)
    lim = symmetric_limit(gamma[..., 1], ok)
    cs = ax.contourf(theta1, theta2, gv.T, levels=np.linspace(-lim, lim, 21), cmap="RdBu_r", extend="both")
    ax.contour(theta1, theta2, gv.T, levels=np.linspace(-lim, lim, 21), colors="0.3", linewidths=0.3)
    cb = fig.colorbar(cs, ax=ax, shrink=0.85)
    cb.set_label(rf"{GAMMA_LABEL['v']} ({GAMMA_UNITS['v']})")
    for k, color, lab in ((2, "b", r"$\gamma_\omega = 0$"), (0, "m", r"$\gamma_u = 0$")):
        draw_zero_contour(ax, theta1, theta2, np.ma.array(gamma[..., k], mask=~ok), colors=color, linewidths=1.6)
        ax.plot([], [], color=color, lw=1.6, label=lab)
    if loop is not None:
        ax.plot(loop[:, 0], loop[:, 1], "k", lw=2.2, label="sideways gait")
    if point is not None:
        ax.plot([point[0]], [point[1]], "k*", ms=9, label=r"$\gamma_\omega = \gamma_u = 0$")
    hatch_invalid(ax, theta1, theta2, valid)
    ax.legend(loc="lower left", fontsize=7, framealpha=0.85)
    shape_axes(ax, theta1, theta2)
    ax.set_title(title)
    invalid_legend(fig)
    save_figure(fig, path)


def magnus_figure(path: str | Path, studies: Sequence, title: str) -> None:
    """Log-log errors of the 2nd- and 3rd-order Magnus predictions against the loop size."""
    fig = paper_figure((6.0 * len(studies), 4.6))
    axs = fig.subplots(1, len(studies), squeeze=False)[0]
    colors = ["C0", "C1", "C2", "C3", "C4", "C5"]
    for ax, st in zip(axs, studies):
        for b, base in enumerate(st.bases):
            c = colors[b % len(colors)]
            lab = f"({base[0]:.2f}, {base[1]:.2f})"
            ax.loglog(st.eps, st.err2[b], "o--", color=c, ms=4, label=f"2nd order, {lab}")
            ax.loglog(st.eps, st.err3[b], "s-", color=c, ms=4, label=f"3rd order, {lab}")
            if st.kind == "lissajous":
                ax.loglog(st.eps, st.net[b], ":", color=c, lw=1, label=f"net motion, {lab}")
        e = st.eps
        ref = np.nanmax(np.r_[st.err2.ravel(), st.err3.ravel()])
        ax.loglog(e, ref * (e / e.max()) ** 3, "k-", lw=0.8, alpha=0.6, label=r"$\propto \epsilon^3$")
        ax.loglog(e, 0.3 * ref * (e / e.max()) ** 4, "k-.", lw=0.8, alpha=0.6, label=r"$\propto \epsilon^4$")
        ax.xaxis.set_major_locator(FixedLocator(e))
        ax.set_xticklabels([f"{x:g}" for x in e])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(r"loop size $\epsilon$ (rad)")
        ax.set_ylabel(r"error $|\Delta(u,v)|/l + |\Delta\omega|$ (rad)")
        where = getattr(st, "base_at", "center")
        ax.set_title({"circle": f"circles of radius ε, expanded about the {'centre' if where == 'center' else 'start point'}",
                      "lissajous": "2:1 Lissajous loops (zero area), about the centre"}.get(st.kind, st.kind), fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6, ncol=1)
    fig.suptitle(title)
    save_figure(fig, path)


def controllability_figure(path: str | Path, cm, title: str) -> None:
    """Span of the first bracket, the map of the bracket order needed, and the gait condition."""
    fig = paper_figure((16.5, 4.6))
    axs = fig.subplots(1, 3)
    t1, t2, v = cm.theta1, cm.theta2, cm.valid
    for ax in axs:
        ax.set_facecolor(INVALID_COLOR)
        shape_axes(ax, t1, t2)
    mesh = axs[0].pcolormesh(t1, t2, np.ma.array(cm.span1, mask=~v).T, cmap="viridis", vmin=0, vmax=1, shading="auto")
    fig.colorbar(mesh, ax=axs[0], shrink=0.85).set_label("smallest singular value (normalised)")
    axs[0].set_title(r"span of $\{A_1, A_2, \gamma\}$ (first bracket)", fontsize=10)
    cmap = ListedColormap(["#4daf4a", "#ff7f00", "#e41a1c"])
    lev = axs[1].pcolormesh(t1, t2, np.ma.array(cm.level, mask=~v).T, cmap=cmap, vmin=0.5, vmax=3.5, shading="auto")
    cb = fig.colorbar(lev, ax=axs[1], shrink=0.85, ticks=[1, 2, 3])
    cb.ax.set_yticklabels(["1st bracket", "2nd order", "not spanned"])
    m2 = cm.degenerate_span2.min() if len(cm.degenerate_span2) else float("nan")
    axs[1].set_title(f"bracket order needed (span < {cm.tol:g} counts as lost);\nmin 2nd-order span on the red curve: {m2:.2f}",
                     fontsize=9)
    for ax in axs[:2]:
        if len(cm.degenerate):
            ax.plot(cm.degenerate[:, 0], cm.degenerate[:, 1], ".", color="r", ms=2.0, label=r"det$(A_1, A_2, \gamma) = 0$")
            ax.legend(loc="lower left", fontsize=7)
    mesh = axs[2].pcolormesh(t1, t2, np.ma.array(cm.gait_span2, mask=~v).T, cmap="viridis", vmin=0, vmax=1, shading="auto")
    fig.colorbar(mesh, ax=axs[2], shrink=0.85).set_label("smallest singular value (normalised)")
    if len(cm.gait_degenerate):
        axs[2].plot(cm.gait_degenerate[:, 0], cm.gait_degenerate[:, 1], ".", color="r", ms=2.0,
                    label=r"det$(\gamma, D_1\gamma, D_2\gamma) = 0$")
        axs[2].legend(loc="lower left", fontsize=7)
    axs[2].set_title(r"gait condition: span of $\{\gamma, D_1\gamma, D_2\gamma\}$", fontsize=10)
    fig.suptitle(title)
    invalid_legend(fig)
    save_figure(fig, path)

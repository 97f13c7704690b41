"""Pictures of a tracking run: the animated GIF of the swimmer along its path, and the static figures.

:func:`animate_tracking` draws every link as an ellipse (``matplotlib.patches.Ellipse``) at its
simulated pose, the desired path, the centroid's trail, and an inset with the shape-space point
tracing its loop; it is written with matplotlib's :class:`~matplotlib.animation.PillowWriter`
(no external binaries).  :func:`figure_tracking`, :func:`figure_fit` and :func:`figure_limits`
are the static figures of ``gaitopt track`` (desired vs actual path, errors, shapes; the
family's fit of eq. 5.2; the adiabatic method's error against displacement per period over
radius of curvature).  Every file is written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.ticker import FuncFormatter, NullFormatter
from numpy.typing import NDArray

from gaitopt.io.atomic import atomic_path
from gaitopt.plotting.body import draw_swimmer, link_centres, plane_limits
from gaitopt.plotting.common import DPI, blank_figure, save_figure

#: line colours per method
COLORS = {"adiabatic": "tab:blue", "optimal": "tab:red", "desired": "black"}


def _link_geometry(swimmer, theta: NDArray, pose: NDArray) -> list[tuple[tuple[float, float], float]]:
    return [(e.center, np.degrees(e.angle)) for e in swimmer.ellipses(theta, pose)]


def _shape_inset(ax, theta: NDArray):
    """Inset of ``ax``: the shape loop in grey; returns the (empty) lines of the recent trace and the current point."""
    ins = ax.inset_axes([0.02, 0.62, 0.34, 0.34])
    ins.plot(theta[:, 0], theta[:, 1], color="0.8", lw=0.6)
    (loop,) = ins.plot([], [], color="tab:red", lw=1.0)
    (dot,) = ins.plot([], [], "o", color="tab:red", ms=3)
    m = max(0.5, float(np.max(np.abs(theta))) * 1.1)
    ins.set_xlim(-m, m)
    ins.set_ylim(-m, m)
    ins.set_aspect("equal")
    ins.tick_params(labelsize=5, length=2)
    ins.set_xlabel(r"$\theta_1$", fontsize=6, labelpad=0)
    ins.set_ylabel(r"$\theta_2$", fontsize=6, labelpad=0)
    ins.axhline(0, color="0.9", lw=0.5)
    ins.axvline(0, color="0.9", lw=0.5)
    return loop, dot


def animate_tracking(
    file: str | Path, swimmer, path, t: NDArray, theta: NDArray, poses: NDArray, frames: int = 120, dpi: int = 72,
    fps: int = 15, title: str = "", figsize: tuple[float, float] = (6.0, 4.6),
) -> Path:
    """Write an animated GIF of the swimmer following ``path``.

    Parameters
    ----------
    file
        Output ``.gif``.
    swimmer
        The :class:`~gaitopt.Swimmer` (its ellipses are drawn).
    path
        The :class:`~gaitopt.tracking.paths.DesiredPath` (drawn in black), or None.
    t, theta, poses
        Samples of the run: times (n,), shapes (n, 2), middle-link poses (n, 3).
    frames, dpi, fps
        Number of frames (evenly spaced in time), resolution and frame rate; these set the
        file size (about 10 kB per frame at the defaults).

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from gaitopt import Swimmer
    >>> t = np.linspace(0, 1, 5); th = np.zeros((5, 2)); s = np.c_[t, 0 * t, 0 * t]
    >>> f = os.path.join(tempfile.mkdtemp(), "a.gif")
    >>> animate_tracking(f, Swimmer(hydrodynamics="decoupled"), None, t, th, s, frames=3).suffix
    '.gif'
    """
    file = Path(file)
    t, theta, poses = (np.asarray(v, dtype=float) for v in (t, theta, poses))
    idx = np.unique(np.linspace(0, t.size - 1, max(2, int(frames))).round().astype(int))
    cen = swimmer.centroid(theta, poses)
    fig = blank_figure(figsize)
    ax = fig.subplots()
    pts = [cen]
    if path is not None:
        des = path.position(np.linspace(0.0, path.duration, 1500))
        ax.plot(des[:, 0], des[:, 1], color=COLORS["desired"], lw=1.2, label="desired")
        pts.append(des)
    # the frame must hold every link at every drawn time
    ends = link_centres(swimmer, [(theta[k], poses[k]) for k in idx])
    plane_limits(ax, np.vstack([*pts, ends]), swimmer.a * 1.2)
    if title:
        ax.set_title(title, fontsize=10)
    (trail,) = ax.plot([], [], color="tab:blue", lw=1.0, label="centroid")
    patches = draw_swimmer(ax, swimmer, theta[idx[0]], poses[idx[0]], facecolor="tab:orange", edgecolor="k", lw=0.6,
                           alpha=0.9)
    ax.legend(loc="lower right", fontsize=7)
    loop, dot = _shape_inset(ax, theta)
    clock = ax.text(0.98, 0.97, "", transform=ax.transAxes, ha="right", va="top", fontsize=7)
    span = max(1, idx[1] - idx[0]) if idx.size > 1 else 1
    tail = max(2 * span, t.size // 20)

    def draw(i):
        k = idx[i]
        trail.set_data(cen[: k + 1, 0], cen[: k + 1, 1])
        for p, (c, ang) in zip(patches, _link_geometry(swimmer, theta[k], poses[k])):
            p.set_center(c)
            p.set_angle(ang)
        j = max(0, k - tail)
        loop.set_data(theta[j : k + 1, 0], theta[j : k + 1, 1])
        dot.set_data([theta[k, 0]], [theta[k, 1]])
        clock.set_text(f"t = {t[k]:.1f}")
        return [trail, *patches, loop, dot, clock]

    anim = FuncAnimation(fig, draw, frames=idx.size, blit=False)
    with atomic_path(file) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
    return file


def figure_tracking(file: str | Path, problem, out: dict) -> None:
    """Desired vs actual centroid paths, distance to the path over time, shape paths, and the
    adiabatic offset ``B(t)`` with the path's curvature against the family's range."""
    sw, path = problem.swimmer, problem.path
    res = out["results"]
    fig = blank_figure((11, 8.2))
    axs = fig.subplots(2, 2, gridspec_kw={"width_ratios": [1.6, 1]})
    ax = axs[0, 0]
    dense = path.position(np.linspace(0.0, path.duration, 2000))
    ax.plot(dense[:, 0], dense[:, 1], color="k", lw=1.5, label="desired")
    for name, r in res.items():
        c = r.centroid
        ax.plot(c[:, 0], c[:, 1], color=COLORS.get(name, None), lw=1.0,
                label=f"{name}: max {r.metrics['max_error']:.3g}, rms {r.metrics['rms_error']:.3g}")
        # swimmer outlines every few cycles
        n_snap = 6
        for k in np.linspace(0, r.t.size - 1, n_snap).round().astype(int):
            draw_swimmer(ax, sw, r.theta[k], r.poses[k], facecolor="none", edgecolor=COLORS.get(name, "0.5"), lw=0.5,
                         alpha=0.6)
    ax.plot(*dense[0], "ko", ms=4)
    ax.set_aspect("equal")
    ax.set_title(f"{problem.name}: desired and actual (direct BEM) centroid paths", fontsize=10)
    ax.legend(fontsize=8)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax = axs[0, 1]
    for name, r in res.items():
        ax.plot(r.t, path.distance(r.centroid), color=COLORS.get(name, None), lw=1.0, label=name)
    ax.set_xlabel("t")
    ax.set_ylabel("distance to the desired path")
    ax.legend(fontsize=8)
    ax.set_title("tracking error", fontsize=10)
    ax = axs[1, 0]
    for name, r in res.items():
        ax.plot(r.theta[:, 0], r.theta[:, 1], color=COLORS.get(name, None), lw=0.5, alpha=0.8,
                label=f"{name}: effort {r.metrics['effort']:.3g}")
    box = problem.optimal.box
    ax.plot([-box, box, box, -box, -box], [-box, -box, box, box, -box], color="0.6", lw=0.8, ls="--", label="box")
    ax.plot([-2.6, 2.6], [2.6, -2.6], color="0.85", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$\theta_1$")
    ax.set_ylabel(r"$\theta_2$")
    ax.set_title("shape paths", fontsize=10)
    ax.legend(fontsize=8)
    ax = axs[1, 1]
    t = out["t"]
    fit = out["fit"]
    ax.plot(t, path.curvature(t), color="k", lw=1.0, label=r"path $\kappa(t)$")
    lo, hi = fit.kappa_range
    ax.axhspan(lo, hi, color="tab:blue", alpha=0.12, label="family's curvature range")
    ax.set_xlabel("t")
    ax.set_ylabel(r"$\kappa$")
    if "adiabatic" in res:
        ax2 = ax.twinx()
        ax2.plot(t, res["adiabatic"].info["offset"], color="tab:blue", lw=1.0, label="B(t) (adiabatic)")
        ax2.set_ylabel("B")
        ax2.legend(fontsize=8, loc="lower right")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("curvature and offset (eq. 5.4)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, file, dpi=DPI, bbox_inches="tight")


def figure_fit(file: str | Path, fit) -> None:
    """The family's per-period curvature and displacement against the offset, with the fits (eq. 5.2)."""
    fig = blank_figure((12, 3.6))
    axs = fig.subplots(1, 3)
    B = fit.offsets
    u = fit.usable
    Bd = np.linspace(*fit.B_range, 400)
    ax = axs[0]
    ax.plot(B[u], fit.kappa[u], "o", color="tab:blue", ms=4, label="simulated (usable)")
    ax.plot(B[~u], fit.kappa[~u], "x", color="0.5", ms=4, label="simulated (not used)")
    ax.plot(Bd, fit.kappa_fit(Bd), color="tab:blue", lw=1, label=rf"$2\sin(\hat\beta/2)/\hat\delta$, degree {fit.delta_poly.degree()} fits")
    ax.set_ylim(1.3 * fit.kappa_range[0], 1.3 * fit.kappa_range[1])
    ax.set_xlabel("B")
    ax.set_ylabel(r"$\langle\kappa\rangle = 2\sin(\beta/2)/\delta$")
    ax.legend(fontsize=7)
    ax.set_title(f"curvature per period, {fit.label}", fontsize=10)
    ax = axs[1]
    ax.plot(B[u], fit.delta[u], "o", color="tab:green", ms=4)
    ax.plot(B[~u], fit.delta[~u], "x", color="0.5", ms=4)
    ax.plot(Bd, fit.delta_poly(Bd), color="tab:green", lw=1)
    ax.set_xlabel("B")
    ax.set_ylabel(r"$\delta$ (displacement per period)")
    ax.set_title("displacement per period", fontsize=10)
    ax = axs[2]
    kd = np.linspace(*fit.kappa_range, 400)
    ax.plot(kd, fit.inverse(kd), color="tab:purple", lw=1, label=r"$B = P(\kappa)$")
    ax.plot(fit.kappa[u], B[u], "o", color="tab:purple", ms=4)
    ax.set_xlabel(r"$\kappa$")
    ax.set_ylabel("B")
    ax.set_title("inverse", fontsize=10)
    fig.tight_layout()
    save_figure(fig, file, dpi=DPI, bbox_inches="tight")


def figure_limits(file: str | Path, rows: list[dict], title: str = "") -> None:
    """Adiabatic tracking error against ``delta / R_min`` (displacement per period over the
    path's smallest radius of curvature), from a sweep of path scales."""
    x = np.array([r["delta_over_radius"] for r in rows])
    fig = blank_figure((10, 3.8))
    axs = fig.subplots(1, 2)
    for key, lab in (("max_error", "max distance"), ("rms_error", "RMS distance")):
        axs[0].loglog(x, [r[key] / r["min_radius"] for r in rows], "o-", label=lab)
    axs[0].set_xlabel(r"$\bar\delta / R_{\min}$")
    axs[0].set_ylabel(r"error / $R_{\min}$")
    axs[0].legend(fontsize=8)
    axs[0].grid(True, which="both", alpha=0.3)
    axs[1].loglog(x, [r["max_heading_error"] for r in rows], "o-", color="tab:purple", label="max heading error")
    axs[1].loglog(x, [r["rms_heading_error"] for r in rows], "s-", color="tab:orange", label="RMS heading error")
    axs[1].set_xlabel(r"$\bar\delta / R_{\min}$")
    axs[1].set_ylabel("rad")
    axs[1].legend(fontsize=8)
    axs[1].grid(True, which="both", alpha=0.3)
    for ax in axs:
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, file, dpi=DPI, bbox_inches="tight")

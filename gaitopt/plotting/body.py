"""Drawings of the body in the plane: the swimmer's links as ellipses, the middle link's path, plane limits.

Examples
--------
>>> from gaitopt import Swimmer
>>> from gaitopt.plotting.common import new_figure
>>> draw_swimmer(new_figure().axes[0], Swimmer(), (0.5, -0.5))  # doctest: +ELLIPSIS
[<matplotlib.patches.Ellipse object at ...>, ...]
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from matplotlib.patches import Ellipse as EllipsePatch
from numpy.typing import ArrayLike, NDArray

#: link style of :func:`draw_swimmer`: filled (``gait.png``) and outlined (paper figures)
FILLED = {"facecolor": "tab:blue", "edgecolor": "k", "alpha": 0.6, "lw": 0.8}
OUTLINE = {"fill": False, "lw": 1.4, "edgecolor": "k"}


def draw_swimmer(
    ax, swimmer, theta: ArrayLike, pose: ArrayLike = (0.0, 0.0, 0.0), outline: bool = False, **style
) -> list[EllipsePatch]:
    """Draw the swimmer's links as ellipses at shape ``theta``, middle link at ``pose`` (x, y, beta).

    Parameters
    ----------
    ax
        Matplotlib axes (set to equal aspect and rescaled).
    swimmer
        The :class:`~gaitopt.physics.swimmer.Swimmer` (its ``ellipses``).
    theta, pose
        Shape angles (2,) and the middle link's pose in the plane (3,).
    outline
        False: filled links (:data:`FILLED`).  True: outlined links (:data:`OUTLINE`) with the middle
        link's frame marked (a cross at its centre and an arrow along its heading).
    style
        Overrides of the :class:`matplotlib.patches.Ellipse` style (full names: ``facecolor``, not ``fc``).

    Returns
    -------
    The list of patches.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> from gaitopt.plotting.common import new_figure
    >>> len(draw_swimmer(new_figure().axes[0], Swimmer(), (0.0, 0.0), (1.0, 2.0, 0.5), outline=True))
    3
    """
    kw = {**(OUTLINE if outline else FILLED), **style}
    patches = []
    for e in swimmer.ellipses(np.asarray(theta, dtype=float), frame=np.asarray(pose, dtype=float)):
        patch = EllipsePatch(e.center, 2 * e.a, 2 * e.b, angle=np.degrees(e.angle), **kw)
        ax.add_patch(patch)
        patches.append(patch)
    if outline:
        x, y, b = np.asarray(pose, dtype=float)
        ax.plot([x], [y], marker="+", color=kw["edgecolor"], ms=8)
        ax.annotate("", xy=(x + 0.6 * swimmer.a * np.cos(b), y + 0.6 * swimmer.a * np.sin(b)), xytext=(x, y),
                    arrowprops={"arrowstyle": "->", "color": kw["edgecolor"], "lw": 1.0})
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


def link_centres(swimmer, configs: Iterable[tuple[ArrayLike, ArrayLike]]) -> NDArray:
    """Centres (m, 2) of every link over the configurations ``(theta, pose)``.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> link_centres(Swimmer(), [((0.0, 0.0), (0.0, 0.0, 0.0))]).shape
    (3, 2)
    """
    return np.array([e.center for th, pose in configs for e in swimmer.ellipses(th, frame=pose)])


def plane_limits(ax, points: NDArray, pad: float, xlabel: str = "x", ylabel: str = "y") -> None:
    """Frame ``points`` (m, 2) with a margin ``pad`` at equal aspect, and label the axes.

    Examples
    --------
    >>> import numpy as np
    >>> from gaitopt.plotting.common import new_figure
    >>> ax = new_figure().axes[0]; plane_limits(ax, np.array([[0.0, 0.0], [4.0, 2.0]]), 1.0); [float(x) for x in ax.get_xlim()]
    [-1.0, 5.0]
    """
    lo, hi = points.min(axis=0) - pad, points.max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)

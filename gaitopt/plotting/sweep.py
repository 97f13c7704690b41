"""The sweep figure (``sweep.png``): the optimal cost against a swept parameter, one line per value of the others.

Drawn from plain lists (``gaitopt.optimal.sweep`` passes them in): the line joins the points
that passed; points that failed (the BEM verification missed the target or the clearance) are
open markers off the line, and points without a cost (no convergence: NaN) are gaps in it; costs that span more than a factor 100 (objectives of different units) on a log
scale; parameters that are not numbers (``objective = path, energy``) are placed at equal
steps with their values as tick labels.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from gaitopt.plotting.common import new_figure


def sweep_figure(
    x: Sequence,
    cost: Sequence[float | None],
    passed: Sequence[bool],
    groups: Sequence[str] | None = None,
    xlabel: str = "parameter",
    ylabel: str = "optimal cost",
    title: str = "",
) -> Figure:
    """Cost against ``x``, one line per distinct label of ``groups`` (in their order of appearance).

    Parameters
    ----------
    x
        The swept parameter at each point (numbers, or any values shown as tick labels).
    cost
        The optimal cost at each point (None or NaN: not drawn, a gap in the line).
    passed
        Whether each point passed: filled markers joined by the line; failed points: open markers, not joined.
    groups
        The label of each point's line (a 2-D sweep: the other parameters' values); None or all
        empty: one line without a legend.

    Examples
    --------
    >>> fig = sweep_figure([0.1, 0.2, 0.1, 0.2], [1.0, 2.0, 1.5, 2.5], [True, True, True, False],
    ...                    ["n = 1", "n = 1", "n = 2", "n = 2"])
    >>> len(fig.axes[0].get_lines()), fig.axes[0].get_legend() is not None
    (6, True)
    """
    fig = new_figure(size=(5.5, 4.0))
    ax = fig.axes[0]
    numeric = all(isinstance(v, (int, float, np.number)) and not isinstance(v, bool) for v in x)
    labels = list(dict.fromkeys(x)) if not numeric else []
    xs = np.array([float(v) if numeric else labels.index(v) for v in x])
    ys = np.array([np.nan if c is None else float(c) for c in cost])
    ok = np.array([bool(p) for p in passed])
    groups = list(groups) if groups is not None else [""] * len(xs)
    for name in dict.fromkeys(groups):
        sel = np.array([g == name for g in groups])
        order = np.argsort(xs[sel], kind="stable")
        gx, gy, gok = xs[sel][order], ys[sel][order], ok[sel][order]
        (line,) = ax.plot(gx, np.where(gok, gy, np.nan), "-", label=name or None)  # failed points break the line
        ax.plot(gx[gok], gy[gok], "o", color=line.get_color())
        ax.plot(gx[~gok], gy[~gok], "o", mfc="none", color=line.get_color())
    finite = ys[np.isfinite(ys)]
    if finite.size and finite.min() > 0 and finite.max() > 100 * finite.min():  # lines of costs far apart
        ax.set_yscale("log")
    if labels:
        ax.set_xticks(range(len(labels)), [str(v) for v in labels])
    if any(groups):
        ax.legend(fontsize="small")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize="medium")
    if not ok.all():
        ax.text(0.02, 0.98, "open markers: failed (see sweep.csv)", transform=ax.transAxes, va="top", fontsize="small")
    return fig

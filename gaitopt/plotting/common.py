"""What every figure shares: pyplot-free figure creation, PNG bytes, atomic saving, colour limits and labels.

Figures are :class:`matplotlib.figure.Figure` objects drawn by the Agg canvas
(:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`): no pyplot, no display, no global
backend, so they are safe in scripts, tests and worker processes.  Two layouts exist:
:func:`new_figure` (a grid of axes, used by the ``gait.png`` figures of ``solve``, ``inspect`` and
``compare``) and :func:`paper_figure` (the paper report's figures, with a draft mode
:func:`set_fast`).  Curvature components ``gamma_u, gamma_v`` are in length/rad^2 and
``gamma_omega`` in 1/rad.

Examples
--------
>>> fig = new_figure(1, 2)
>>> len(fig.axes), figure_png(fig)[:4] == b"\\x89PNG"
(2, True)
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from gaitopt.io.atomic import write_with

#: curvature components by name (twist order u, v, omega)
COMPONENTS = {"u": 0, "x": 0, "v": 1, "y": 1, "omega": 2, "beta": 2}
#: units of the curvature components (u, v, omega)
GAMMA_UNITS = {"u": "length/rad$^2$", "v": "length/rad$^2$", "omega": "1/rad"}
#: axis labels of the curvature components by name
GAMMA_LABEL = {"u": r"$\gamma_u$", "v": r"$\gamma_v$", "omega": r"$\gamma_\omega$"}
#: background colour of the shapes closer than the clearance (paper figures)
INVALID_COLOR = "0.82"
#: resolution of the saved paper figures (and of the tracking figures)
DPI = 110
_FAST = {"on": False}


def component_index(component: str | int) -> int:
    """The twist index (0, 1, 2) of a curvature component given by name or index.

    Examples
    --------
    >>> component_index("omega"), component_index("v"), component_index(0)
    (2, 1, 0)
    """
    if isinstance(component, int) and component in (0, 1, 2):
        return component
    if component in COMPONENTS:
        return COMPONENTS[component]
    raise ValueError(f"component must be one of {sorted(COMPONENTS)} or 0, 1, 2; got {component!r}")


def blank_figure(figsize: tuple[float, float], layout: str | None = None) -> Figure:
    """An empty figure drawn by the Agg canvas (no pyplot, no display).

    Examples
    --------
    >>> blank_figure((3.0, 2.0)).get_size_inches().tolist()
    [3.0, 2.0]
    """
    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] | None = None) -> Figure:
    """A constrained-layout figure with a grid of axes (``fig.axes`` in row order).

    Examples
    --------
    >>> len(new_figure(2, 3).axes)
    6
    """
    fig = blank_figure(size or (4.2 * cols, 4.0 * rows), layout="constrained")
    fig.subplots(rows, cols, squeeze=False)
    return fig


def set_fast(on: bool) -> bool:
    """Draft quality for the paper figures (no constrained layout, lower resolution): about twice as
    fast.  Returns the previous setting, to restore it.

    Examples
    --------
    >>> was = set_fast(True); paper_figure((4.0, 3.0)).get_layout_engine() is None
    True
    >>> set_fast(was)
    True
    """
    was = _FAST["on"]
    _FAST["on"] = bool(on)
    return was


def paper_figure(figsize: tuple[float, float]) -> Figure:
    """An empty paper-report figure (constrained layout, or fixed margins in draft mode).

    Examples
    --------
    >>> was = set_fast(False); paper_figure((5.0, 4.0)).get_layout_engine() is not None
    True
    >>> _ = set_fast(was)
    """
    if _FAST["on"]:
        fig = blank_figure(figsize)
        fig.subplots_adjust(left=0.06, right=0.97, bottom=0.13, top=0.86, wspace=0.45)
        return fig
    fig = blank_figure(figsize, layout="constrained")
    fig.get_layout_engine().set(w_pad=0.12, wspace=0.06)
    return fig


def figure_png(fig: Figure, dpi: int = 120) -> bytes:
    """The figure rendered as PNG bytes (write them atomically with :mod:`gaitopt.io.atomic`)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_figure(fig: Figure, path: str | Path, dpi: int | None = None, bbox_inches: str | None = None) -> None:
    """Write the figure atomically (format from the suffix of ``path``).

    ``dpi`` defaults to the paper resolution :data:`DPI` (64 in draft mode, :func:`set_fast`).

    Examples
    --------
    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "a.png")
    >>> save_figure(new_figure(), f); os.path.getsize(f) > 0
    True
    """
    if dpi is None:
        dpi = 64 if _FAST["on"] else DPI
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches=bbox_inches))


def symmetric_limit(Z: NDArray, valid: NDArray) -> float:
    """Colour limit of a signed field: the largest ``|Z|`` over the valid, finite values (over all
    finite values where none is valid; 1.0 where that is empty or zero).

    The maximum, not a percentile: optimal loops run along the clearance, where the curvature is
    largest, and a percentile would clip them to one colour.  Every signed map uses this limit.

    Examples
    --------
    >>> symmetric_limit(np.array([-3.0, 1.0, 2.0]), np.array([True, True, False]))
    3.0
    >>> symmetric_limit(np.array([0.0, np.nan]), np.array([True, True]))
    1.0
    """
    finite = np.isfinite(Z)
    z = np.abs(Z[(valid & finite) if np.any(valid & finite) else finite])
    top = float(z.max()) if z.size else 0.0
    return top if top > 0 else 1.0

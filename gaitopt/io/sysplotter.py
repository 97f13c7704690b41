"""sysplotter interop: shape-change ``.mat`` files with ``alpha1``, ``alpha2``, ``t``, written and read.

sysplotter (Hatton's Geometric System Plotter, MATLAB) keeps a gait as a parameter file in its
``Shape_Changes`` folder holding three variables: ``alpha1`` and ``alpha2`` (column vectors of
the two shape variables) and ``t`` (the sample times, a row vector from ``0`` to the period).
Its gait optimiser saves exactly these three after closing the loop (last sample equal to the
first), and the shape-change function that reads them back fits a cubic spline through the
samples: *periodic* when the first and last samples are exactly equal (end slopes both the
centred difference ``(alpha(2) - alpha(end-1)) / (t(end) - t(end-2))``), else a plain
not-a-knot spline.  :func:`write_sysplotter` writes that layout, :func:`read_sysplotter` reads it
(and gaitopt's own ``gait.mat``, which holds the same three variables among others), and
:meth:`ShapeChange.spline` rebuilds the spline as sysplotter does, so a gait drawn or optimised
in sysplotter can be simulated here (``gaitopt simulate GAIT.mat``).

gaitopt's shape angles are the hinge angles of the outer links, measured clockwise
(docs/theory.md); they are written as they are (``alpha_i = theta_i``).  A sysplotter system
whose joint angles are measured the other way needs ``sign=-1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.io import loadmat, savemat
from scipy.io.matlab import MatReadError

from gaitopt.errors import UserError
from gaitopt.io.atomic import write_with
from gaitopt.io.gaitfile import check_shape_samples, read_gait_csv

#: how close (absolute, rad) the last sample must be to the first for a closed loop to be written exactly closed
CLOSE_TOL = 1e-9


@dataclass
class ShapeChange:
    """A sysplotter shape change: sample times ``t`` (n,) and shapes ``theta`` (n, 2).

    Attributes
    ----------
    t : ndarray (n,)
        Strictly increasing sample times.
    theta : ndarray (n, 2)
        ``alpha1``, ``alpha2`` at those times.
    """

    t: NDArray
    theta: NDArray

    @property
    def closed(self) -> bool:
        """Whether the loop is closed as sysplotter tests it: first and last samples exactly equal."""
        return bool(np.array_equal(self.theta[0], self.theta[-1]))

    @property
    def period(self) -> float:
        """The time the samples span, ``t[-1] - t[0]``."""
        return float(self.t[-1] - self.t[0])

    def spline(self) -> CubicSpline:
        """The cubic spline sysplotter's shape-change function fits through the samples.

        Closed loops: clamped at both ends with the centred-difference slope across the join;
        open paths: not-a-knot (MATLAB's ``spline`` with as many values as times).

        Examples
        --------
        >>> t = np.linspace(0, 2 * np.pi, 33)
        >>> sc = ShapeChange(t, np.c_[np.cos(t), np.sin(t)])
        >>> sc.theta[-1] = sc.theta[0]
        >>> bool(abs(sc.spline()(1.0)[0] - np.cos(1.0)) < 1e-5)
        True
        """
        t, th = self.t, self.theta
        if not self.closed or t.size < 3:
            return CubicSpline(t, th, bc_type="not-a-knot")
        slope = (th[1] - th[-2]) / (t[-1] - t[-3])
        return CubicSpline(t, th, bc_type=((1, slope), (1, slope)))


def write_sysplotter(path: str | Path, t: ArrayLike, theta: ArrayLike, closed: bool | None = None, sign: int = 1) -> Path:
    """Write a gait as a sysplotter shape-change file (``alpha1``, ``alpha2`` columns, ``t`` row), atomically.

    Parameters
    ----------
    path
        The ``.mat`` file.
    t, theta
        Sample times (n,) and shapes (n, 2), e.g. ``gait.t`` and ``gait.theta`` of a
        :class:`~gaitopt.io.gaitfile.Gait`.
    closed
        Write the last sample equal to the first, so that sysplotter fits its periodic spline.
        Default: when they differ by at most :data:`CLOSE_TOL`.  A closed loop whose ends
        differ by more is a :class:`~gaitopt.errors.UserError`.
    sign
        ``-1`` flips the angles for a system measured the other way round.

    Examples
    --------
    >>> import tempfile
    >>> t = np.linspace(0.0, 2 * np.pi, 9)
    >>> f = write_sysplotter(Path(tempfile.mkdtemp()) / "g.mat", t, np.c_[np.cos(t), np.sin(t)])
    >>> sc = read_sysplotter(f); sc.closed, sc.theta.shape
    (True, (9, 2))
    """
    sc = _checked(np.asarray(t, dtype=float).ravel(), np.asarray(theta, dtype=float), str(path))
    if sign not in (1, -1):
        raise ValueError(f"sign must be 1 or -1, got {sign!r}")
    th = sign * sc.theta
    gap = float(np.max(np.abs(th[-1] - th[0])))
    if closed is None:
        closed = gap <= CLOSE_TOL
    if closed:
        if gap > CLOSE_TOL:
            raise UserError(f"{path}: closed = true but the last shape differs from the first by {gap:.3g} rad")
        th[-1] = th[0]
    mat = {"alpha1": th[:, 0:1], "alpha2": th[:, 1:2], "t": sc.t[None, :]}
    path = Path(path)
    write_with(path, lambda tmp: savemat(tmp, mat))
    return path


def read_sysplotter(path: str | Path, sign: int = 1) -> ShapeChange:
    """Read ``alpha1``, ``alpha2`` and ``t`` from a sysplotter shape-change file (or gaitopt's ``gait.mat``).

    A missing file, a file scipy cannot read, a missing variable, a third shape variable
    (``alpha3``: gaitopt's bodies have two), lengths that differ, fewer than 4 samples, values
    that are not finite or times that do not increase are one-line
    :class:`~gaitopt.errors.UserError`\\ s naming the file.  ``sign`` as in :func:`write_sysplotter`.
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such file")
    try:
        d = loadmat(p)
    except (MatReadError, ValueError, OSError, NotImplementedError, TypeError) as err:
        raise UserError(f"{path}: not a MATLAB .mat file scipy can read ({err})") from None
    missing = [k for k in ("alpha1", "alpha2", "t") if k not in d]
    if missing:
        raise UserError(f"{path}: lacks the variable(s) {', '.join(missing)}; a sysplotter shape change holds alpha1, alpha2, t")
    if "alpha3" in d:
        raise UserError(f"{path}: holds alpha3: a shape change of 3 or more shape variables; gaitopt's bodies have 2 (alpha1, alpha2)")
    try:
        cols = [np.asarray(d[k], dtype=float).ravel() for k in ("alpha1", "alpha2", "t")]
    except (TypeError, ValueError):
        raise UserError(f"{path}: alpha1, alpha2 and t must be numeric arrays") from None
    if not (cols[0].size == cols[1].size == cols[2].size):
        raise UserError(f"{path}: alpha1, alpha2, t have {cols[0].size}, {cols[1].size}, {cols[2].size} values; equal lengths are required")
    sc = _checked(cols[2], np.c_[cols[0], cols[1]], str(path))
    sc.theta = sign * sc.theta
    return sc


def read_shape_samples(path: str | Path) -> tuple[NDArray, NDArray]:
    """``t`` (n,) and ``theta`` (n, 2) of a gait file: a ``.mat`` (:func:`read_sysplotter`) or a CSV
    (:func:`~gaitopt.io.gaitfile.read_gait_csv`), chosen by the suffix.

    Examples
    --------
    >>> import tempfile
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> f = write_sysplotter(Path(tempfile.mkdtemp()) / "g.mat", t, np.c_[t, t ** 2])
    >>> read_shape_samples(f)[1][-1].tolist()
    [1.0, 1.0]
    """
    if Path(path).suffix.lower() == ".mat":
        sc = read_sysplotter(path)
        return sc.t, sc.theta
    return read_gait_csv(path)


def _checked(t: NDArray, theta: NDArray, where: str) -> ShapeChange:
    """``ShapeChange(t, theta)`` after the checks :func:`read_sysplotter` lists."""
    check_shape_samples(t, theta, where, ("alpha1", "alpha2"))
    return ShapeChange(t.copy(), theta.copy())

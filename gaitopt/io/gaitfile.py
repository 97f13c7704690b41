"""Gait trajectories on disk: CSV, JSON, NPZ and MATLAB .mat, each written atomically.

One :class:`Gait` (a shape path sampled on a fine uniform grid, with the body's poses) is
written by :func:`write_gait` as ``gait.csv`` (``t,theta1,theta2,dtheta1,dtheta2,x,y,beta``,
loadable by ``gaitopt simulate``), ``gait.json`` (the caller's metadata plus the samples),
``gait.npz`` and ``gait.mat`` (``t``, ``alpha1``, ``alpha2`` as MATLAB gait tools expect, plus
the other columns).  Used by ``gaitopt solve``, ``inspect`` and ``track``.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError, shown
from gaitopt.io.atomic import check_set_member, write_json, write_text, write_with

CSV_COLUMNS = ("t", "theta1", "theta2", "dtheta1", "dtheta2", "x", "y", "beta")


@dataclass
class Gait:
    """A sampled gait: times, shapes, shape rates and middle-link poses.

    Attributes
    ----------
    t : ndarray (n,)
        Times on a uniform grid from 0 to the period (or segment duration).
    theta, dtheta : ndarray (n, 2)
        Shape angles and their rates.
    poses : ndarray (n, 3)
        Middle-link pose (x, y, beta) along the gait (from whichever model the producer says).
    """

    t: NDArray
    theta: NDArray
    dtheta: NDArray
    poses: NDArray

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        n = self.t.size
        for name in ("theta", "dtheta", "poses"):
            v = np.asarray(getattr(self, name), dtype=float)
            want = 3 if name == "poses" else 2
            if v.shape != (n, want):
                raise ValueError(f"Gait.{name} must have shape ({n}, {want}), got {v.shape}")
            setattr(self, name, v)

    def table(self) -> NDArray:
        """The CSV columns (:data:`CSV_COLUMNS`) as an (n, 8) array."""
        return np.column_stack([self.t, self.theta, self.dtheta, self.poses])

    def csv_text(self) -> str:
        """The CSV file's text: a header of :data:`CSV_COLUMNS`, then one row per sample at full precision.

        Examples
        --------
        >>> g = Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]])
        >>> g.csv_text().splitlines()[0]
        't,theta1,theta2,dtheta1,dtheta2,x,y,beta'
        """
        buf = io.StringIO()
        np.savetxt(buf, self.table(), delimiter=",", header=",".join(CSV_COLUMNS), comments="", fmt="%.17g")
        return buf.getvalue()

    def as_dict(self) -> dict:
        """The samples as JSON-able lists: ``t``, ``theta``, ``dtheta``, ``poses``."""
        return {name: getattr(self, name).tolist() for name in ("t", "theta", "dtheta", "poses")}


def write_gait(out_dir: str | Path, gait: Gait, info: dict, stem: str = "gait") -> dict[str, Path]:
    """Write ``<stem>.csv/.json/.npz/.mat`` into ``out_dir`` atomically; return their paths.

    ``info`` (JSON-serialisable) goes into the JSON file beside the samples.

    Examples
    --------
    >>> import tempfile
    >>> g = Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]])
    >>> sorted(write_gait(tempfile.mkdtemp(), g, {"source": "demo"}))
    ['csv', 'json', 'mat', 'npz']
    """
    from scipy.io import savemat

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {ext: out / f"{stem}.{ext}" for ext in ("csv", "json", "npz", "mat")}
    write_text(paths["csv"], gait.csv_text())
    write_json(paths["json"], {**info, "samples": gait.as_dict()})
    arrays = {"t": gait.t, "theta": gait.theta, "dtheta": gait.dtheta, "poses": gait.poses}

    def _npz(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    write_with(paths["npz"], _npz)
    mat = {
        "t": gait.t[:, None],
        "alpha1": gait.theta[:, 0:1],
        "alpha2": gait.theta[:, 1:2],
        "dalpha1": gait.dtheta[:, 0:1],
        "dalpha2": gait.dtheta[:, 1:2],
        "x": gait.poses[:, 0:1],
        "y": gait.poses[:, 1:2],
        "beta": gait.poses[:, 2:3],
    }
    write_with(paths["mat"], lambda tmp: savemat(tmp, mat, do_compression=True))
    return paths


def read_gait_npz(path: str | Path) -> Gait:
    """Load a gait written by :func:`write_gait` from its ``.npz`` file.

    Examples
    --------
    >>> import tempfile
    >>> g = Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]])
    >>> read_gait_npz(write_gait(tempfile.mkdtemp(), g, {})["npz"]).poses[-1].tolist()
    [1.0, 2.0, 3.0]
    """
    check_set_member(path)
    with np.load(path) as d:
        return Gait(d["t"], d["theta"], d["dtheta"], d["poses"])


def read_gait_csv(path: str | Path) -> tuple[NDArray, NDArray]:
    """Read the ``t, theta1, theta2`` columns of a CSV with a header (other columns ignored).

    Returns ``t`` (n,) and ``theta`` (n, 2).  Raises :class:`~gaitopt.errors.UserError` (naming
    the file) when the file is missing, lacks a column, is not numeric, has no or fewer than 4
    data rows, holds non-finite values, ``t`` does not increase strictly, or it belongs to an
    incomplete output set (:func:`gaitopt.io.atomic.check_set_member`).

    Examples
    --------
    >>> import os, tempfile
    >>> f = os.path.join(tempfile.mkdtemp(), "g.csv")
    >>> _ = open(f, "w").write("t,theta1,theta2\\n0,0,0\\n1,0.1,0\\n2,0.1,0.1\\n3,0,0\\n")
    >>> t, theta = read_gait_csv(f); theta.shape
    (4, 2)
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such file")
    check_set_member(p)
    try:
        with p.open() as f:
            header = f.readline().strip()
        names = [h.strip() for h in header.split(",")]
        missing = [c for c in ("t", "theta1", "theta2") if c not in names]
        if missing:
            raise UserError(f"{path}: header {shown(header)} lacks column(s) {', '.join(missing)}; required: t,theta1,theta2")
        with warnings.catch_warnings():  # numpy's "input contained no data": handled below, not leaked
            warnings.simplefilter("ignore")
            data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    except UserError:
        raise
    except (ValueError, OSError) as err:
        raise UserError(f"{path}: cannot read numeric CSV data ({shown(str(err))})") from None
    if data.size == 0:
        raise UserError(f"{path}: no data rows below the header; at least 4 samples are required")
    if data.shape[1] != len(names):
        raise UserError(f"{path}: rows have {data.shape[1]} values but the header names {len(names)} columns")
    t = data[:, names.index("t")]
    th = data[:, [names.index("theta1"), names.index("theta2")]]
    check_shape_samples(t, th, str(path), ("theta1", "theta2"))
    return t, th


def check_shape_samples(t: NDArray, theta: NDArray, where: str, names: tuple[str, str] = ("theta1", "theta2")) -> None:
    """One-line :class:`~gaitopt.errors.UserError` unless ``theta`` is (len(t), 2), there are at least 4
    samples, all finite, and ``t`` increases strictly (``where`` names the file, ``names`` the angle columns).

    Examples
    --------
    >>> check_shape_samples(np.array([0.0, 1.0, 1.0, 2.0]), np.zeros((4, 2)), "g.csv")
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: g.csv: t is not strictly increasing at sample 3 (t = 1.0); t must increase
    """
    if theta.ndim != 2 or theta.shape != (t.size, 2):
        raise UserError(f"{where}: shapes of shape {theta.shape} for {t.size} times; ({t.size}, 2) is required")
    if t.size < 4:
        raise UserError(f"{where}: {t.size} samples; at least 4 are required")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(theta))):
        raise UserError(f"{where}: non-finite values in t, {names[0]} or {names[1]}; finite numbers are required")
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 2
        raise UserError(f"{where}: t is not strictly increasing at sample {i} (t = {float(t[i - 1])!r}); t must increase")

"""Gait trajectories on disk: CSV, JSON, NPZ and MATLAB .mat, each written atomically, with their metadata.

One :class:`Gait` (a shape path sampled on a fine uniform grid, with the body's poses from one
or two models and, optionally, every link's pose) is written by :func:`write_gait` as
``gait.csv`` (``t,theta1..,dtheta1..`` and the pose columns, loadable by ``gaitopt simulate``),
``gait.json`` (the caller's metadata plus the samples), ``gait.npz`` and ``gait.mat`` (``t``,
``alpha1``, ``alpha2``.. as MATLAB gait tools expect, plus the other columns).  Used by
``gaitopt solve``, ``inspect``, ``compare`` and ``track``.

Which model gave the poses is in the names: ``x_bem, y_bem, beta_bem`` are the direct-BEM
re-simulation (the reference), ``x_surrogate, y_surrogate, beta_surrogate`` the spline
surrogate's prediction (the optimiser's model); plain ``x, y, beta`` only for a gait whose
producer did not say (:attr:`Gait.model` ``None``).  The metadata sections ``body``, ``units``
and ``poses`` of ``info`` (:func:`gaitopt.optimal.export.export_info`) go into gait.json, into
gait.mat (``body`` and ``units`` structs, ``metadata`` as JSON text) and into the CSV header as
comment lines ``# body: {...}`` that :func:`read_gait_csv` skips (and :func:`read_csv_metadata` reads).
"""

from __future__ import annotations

import io
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError, shown
from gaitopt.io.atomic import check_set_member, write_json, write_text, write_with

#: the models that give a gait's poses, as the pose columns name them (``x_<model>``, ...)
POSE_MODELS = {
    "bem": "direct-BEM re-simulation through the samples (the reference)",
    "surrogate": "the spline surrogate's prediction through the samples (the optimiser's model)",
}
#: the pose components, in the order of a pose row
POSE_NAMES = ("x", "y", "beta")
#: the metadata sections of ``info`` that also go into the CSV header and gait.mat
META_SECTIONS = ("body", "units", "poses")
#: the CSV columns of a two-angle gait whose poses' model is not given
CSV_COLUMNS = ("t", "theta1", "theta2", "dtheta1", "dtheta2", "x", "y", "beta")


def pose_columns(model: str | None) -> tuple[str, str, str]:
    """The three pose column names of a model (``x_bem`` ...; ``x, y, beta`` for ``None``).

    Examples
    --------
    >>> pose_columns("bem"), pose_columns(None)
    (('x_bem', 'y_bem', 'beta_bem'), ('x', 'y', 'beta'))
    """
    return POSE_NAMES if model is None else tuple(f"{n}_{model}" for n in POSE_NAMES)


@dataclass
class Gait:
    """A sampled gait: times, shapes, shape rates, the body frame's poses and optionally every link's.

    Attributes
    ----------
    t : ndarray (n,)
        Times on a uniform grid from 0 to the period (or segment duration).
    theta, dtheta : ndarray (n, k)
        Shape (joint) angles and their rates (k = 2 for the paper's bodies).
    poses : ndarray (n, 3)
        Body-frame pose (x, y, beta) along the gait, in the initial body frame, from ``model``.
    model : {"bem", "surrogate"} or None
        Which model integrated ``poses`` (:data:`POSE_MODELS`); ``None``: not said.
    other_poses : dict
        The poses of the other model(s), by name (e.g. ``{"surrogate": ...}`` beside BEM poses).
    link_poses : ndarray (n, N, 3) or None
        Every link's centroid and major-axis angle in the world frame (the initial body frame),
        links numbered from the head (:func:`gaitopt.optimal.export.world_link_poses`).

    Examples
    --------
    >>> g = Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]], model="bem")
    >>> g.columns()[-3:]
    ('x_bem', 'y_bem', 'beta_bem')
    """

    t: NDArray
    theta: NDArray
    dtheta: NDArray
    poses: NDArray
    model: str | None = None
    other_poses: dict = field(default_factory=dict)
    link_poses: NDArray | None = None

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        n = self.t.size
        th = np.asarray(self.theta, dtype=float)
        k = th.shape[1] if th.ndim == 2 and th.shape[1] >= 1 else 2
        for name in ("theta", "dtheta", "poses"):
            v = np.asarray(getattr(self, name), dtype=float)
            want = 3 if name == "poses" else k
            if v.shape != (n, want):
                raise ValueError(f"Gait.{name} must have shape ({n}, {want}), got {v.shape}")
            setattr(self, name, v)
        if self.model is not None and self.model not in POSE_MODELS:
            raise ValueError(f"Gait.model must be one of {sorted(POSE_MODELS)} or None, got {self.model!r}")
        other = {}
        for m, v in self.other_poses.items():
            v = np.asarray(v, dtype=float)
            if m not in POSE_MODELS or m == self.model or self.model is None or v.shape != (n, 3):
                raise ValueError(f"Gait.other_poses[{m!r}]: poses ({n}, 3) of a model in {sorted(POSE_MODELS)} "
                                 f"other than Gait.model ({self.model!r}) are required, got {v.shape}")
            other[m] = v
        self.other_poses = other
        if self.link_poses is not None:
            lp = np.asarray(self.link_poses, dtype=float)
            if lp.ndim != 3 or lp.shape[0] != n or lp.shape[2] != 3:
                raise ValueError(f"Gait.link_poses must have shape ({n}, links, 3), got {lp.shape}")
            self.link_poses = lp

    @property
    def n_shape(self) -> int:
        """The number of shape angles k."""
        return int(self.theta.shape[1])

    def poses_by_model(self) -> dict:
        """All poses by model, ``poses`` first: ``{model: (n, 3) array}`` (key ``None`` when not said)."""
        return {self.model: self.poses, **self.other_poses}

    def columns(self) -> tuple[str, ...]:
        """The CSV columns: ``t``, ``theta1..k``, ``dtheta1..k`` and three pose columns per model.

        Examples
        --------
        >>> Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]]).columns() == CSV_COLUMNS
        True
        """
        k = range(1, self.n_shape + 1)
        poses = [c for m in self.poses_by_model() for c in pose_columns(m)]
        return ("t", *(f"theta{i}" for i in k), *(f"dtheta{i}" for i in k), *poses)

    def table(self) -> NDArray:
        """The CSV columns (:meth:`columns`) as an (n, columns) array."""
        return np.column_stack([self.t, self.theta, self.dtheta, *self.poses_by_model().values()])

    def csv_text(self, meta: dict | None = None) -> str:
        """The CSV file's text: ``# name: {json}`` lines of ``meta``, the header of :meth:`columns`, then
        one row per sample at full precision.

        Examples
        --------
        >>> g = Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]])
        >>> g.csv_text({"units": {"angle": "rad"}}).splitlines()[:2]
        ['# units: {"angle": "rad"}', 't,theta1,theta2,dtheta1,dtheta2,x,y,beta']
        """
        head = "".join(f"# {k}: {json.dumps(v, separators=(', ', ': '))}\n" for k, v in (meta or {}).items())
        buf = io.StringIO()
        np.savetxt(buf, self.table(), delimiter=",", header=",".join(self.columns()), comments="", fmt="%.17g")
        return head + buf.getvalue()

    def arrays(self) -> dict:
        """The samples by name, as in gait.npz and gait.json: ``t``, ``theta``, ``dtheta``, ``poses`` (of
        ``model``, named in ``poses_model``), ``poses_<model>`` for each of :attr:`other_poses`, and
        ``link_x``, ``link_y``, ``link_angle`` (n, N) when the link poses are known."""
        out = {"t": self.t, "theta": self.theta, "dtheta": self.dtheta, "poses": self.poses}
        out.update({f"poses_{m}": v for m, v in self.other_poses.items()})
        if self.link_poses is not None:
            out.update(link_x=self.link_poses[..., 0], link_y=self.link_poses[..., 1], link_angle=self.link_poses[..., 2])
        return out

    def as_dict(self) -> dict:
        """The samples as JSON-able lists (:meth:`arrays`) and ``poses_model``."""
        return {"poses_model": self.model, **{k: v.tolist() for k, v in self.arrays().items()}}


def write_gait(out_dir: str | Path, gait: Gait, info: dict, stem: str = "gait") -> dict[str, Path]:
    """Write ``<stem>.csv/.json/.npz/.mat`` into ``out_dir`` atomically; return their paths.

    ``info`` (JSON-serialisable) goes into the JSON file beside the samples; its sections
    :data:`META_SECTIONS` (``body``, ``units``, ``poses``) also go into the CSV header, the npz
    (``metadata``, JSON text) and the .mat (structs ``body``, ``units`` and ``metadata`` as JSON text).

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
    meta = {k: info[k] for k in META_SECTIONS if info.get(k) is not None}
    paths = {ext: out / f"{stem}.{ext}" for ext in ("csv", "json", "npz", "mat")}
    write_text(paths["csv"], gait.csv_text(meta))
    write_json(paths["json"], {**info, "samples": gait.as_dict()})
    arrays = {**gait.arrays(), "poses_model": np.array(gait.model or ""), "metadata": np.array(json.dumps(meta))}

    def _npz(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    write_with(paths["npz"], _npz)
    write_with(paths["mat"], lambda tmp: savemat(tmp, _mat_variables(gait, meta), do_compression=True))
    return paths


def _mat_variables(gait: Gait, meta: dict) -> dict:
    """gait.mat's variables: column vectors ``t``, ``alpha1..k``, ``dalpha1..k``, the pose columns of
    :meth:`Gait.columns`, ``link_x/link_y/link_angle`` (samples x links), and the metadata."""
    mat = {"t": gait.t[:, None]}
    for i in range(gait.n_shape):
        mat[f"alpha{i + 1}"] = gait.theta[:, i : i + 1]
        mat[f"dalpha{i + 1}"] = gait.dtheta[:, i : i + 1]
    for m, p in gait.poses_by_model().items():
        mat.update({c: p[:, j : j + 1] for j, c in enumerate(pose_columns(m))})
    if gait.link_poses is not None:
        mat.update({k: v for k, v in gait.arrays().items() if k.startswith("link_")})
    body = meta.get("body")
    if body:
        links = body.get("links", [])
        mat["body"] = {**{k: v for k, v in body.items() if k != "links" and v is not None},
                       **{k: np.array([[float(lk.get(k, 0.0)) for lk in links]]) for k in ("semi_major", "semi_minor",
                                                                                        "hinge_gap", "virtual")}}
    if meta.get("units"):
        mat["units"] = meta["units"]
    mat["metadata"] = json.dumps(meta)
    return mat


def read_gait_npz(path: str | Path) -> Gait:
    """Load a gait written by :func:`write_gait` from its ``.npz`` file (poses of every model, link poses).

    Examples
    --------
    >>> import tempfile
    >>> g = Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]])
    >>> read_gait_npz(write_gait(tempfile.mkdtemp(), g, {})["npz"]).poses[-1].tolist()
    [1.0, 2.0, 3.0]
    """
    check_set_member(path)
    with np.load(path) as d:
        model = str(d["poses_model"]) if "poses_model" in d.files else ""
        model = model or None
        other = {m: d[f"poses_{m}"] for m in POSE_MODELS if m != model and model and f"poses_{m}" in d.files}
        links = np.stack([d["link_x"], d["link_y"], d["link_angle"]], axis=-1) if "link_x" in d.files else None
        return Gait(d["t"], d["theta"], d["dtheta"], d["poses"], model=model, other_poses=other, link_poses=links)


def _csv_head(p: Path) -> tuple[list[str], str, int]:
    """The ``#`` lines above the header, the header line and its line index (0-based)."""
    comments = []
    with p.open() as f:
        for i, line in enumerate(f):
            if not line.startswith("#"):
                return comments, line.strip(), i
            comments.append(line[1:].strip())
    return comments, "", len(comments)


def read_csv_metadata(path: str | Path) -> dict:
    """The metadata sections in a gait CSV's ``# name: {json}`` comment lines (:func:`write_gait`); ``{}`` if none.

    Comment lines that are not ``name: JSON`` are skipped.

    Examples
    --------
    >>> import tempfile
    >>> g = Gait([0.0, 1.0], [[0, 0], [1, 1]], [[1, 1], [1, 1]], [[0, 0, 0], [1, 2, 3]])
    >>> read_csv_metadata(write_gait(tempfile.mkdtemp(), g, {"units": {"angle": "rad"}})["csv"])
    {'units': {'angle': 'rad'}}
    """
    out = {}
    for line in _csv_head(Path(path))[0]:
        name, _, value = line.partition(":")
        try:
            out[name.strip()] = json.loads(value)
        except ValueError:
            continue
    return out


def read_gait_csv(path: str | Path) -> tuple[NDArray, NDArray]:
    """Read the ``t, theta1, theta2[, theta3 ...]`` columns of a CSV with a header (other columns ignored).

    Lines starting with ``#`` above the header (the metadata, :func:`read_csv_metadata`) are skipped.
    Returns ``t`` (n,) and ``theta`` (n, k), k >= 2 the number of consecutive ``theta<i>`` columns.
    Raises :class:`~gaitopt.errors.UserError` (naming the file) when the file is missing, lacks a
    column, is not numeric, has no or fewer than 4 data rows, holds non-finite values, ``t`` does
    not increase strictly, or it belongs to an incomplete output set
    (:func:`gaitopt.io.atomic.check_set_member`).

    Examples
    --------
    >>> import os, tempfile
    >>> f = os.path.join(tempfile.mkdtemp(), "g.csv")
    >>> _ = open(f, "w").write("# a comment\\nt,theta1,theta2\\n0,0,0\\n1,0.1,0\\n2,0.1,0.1\\n3,0,0\\n")
    >>> t, theta = read_gait_csv(f); theta.shape
    (4, 2)
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: no such file")
    check_set_member(p)
    try:
        _, header, at = _csv_head(p)
        names = [h.strip() for h in header.split(",")]
        missing = [c for c in ("t", "theta1", "theta2") if c not in names]
        if missing:
            raise UserError(f"{path}: header {shown(header)} lacks column(s) {', '.join(missing)}; required: t,theta1,theta2")
        with warnings.catch_warnings():  # numpy's "input contained no data": handled below, not leaked
            warnings.simplefilter("ignore")
            data = np.loadtxt(p, delimiter=",", skiprows=at + 1, ndmin=2)
    except UserError:
        raise
    except (ValueError, OSError) as err:
        raise UserError(f"{path}: cannot read numeric CSV data ({shown(str(err))})") from None
    if data.size == 0:
        raise UserError(f"{path}: no data rows below the header; at least 4 samples are required")
    if data.shape[1] != len(names):
        raise UserError(f"{path}: rows have {data.shape[1]} values but the header names {len(names)} columns")
    angles = [f"theta{i}" for i in range(1, len(names) + 1)]
    angles = angles[: next(i for i, a in enumerate(angles + [""]) if a not in names)]
    t = data[:, names.index("t")]
    th = data[:, [names.index(a) for a in angles]]
    check_shape_samples(t, th, str(path), tuple(angles))
    return t, th


def check_shape_samples(t: NDArray, theta: NDArray, where: str, names: tuple[str, ...] = ("theta1", "theta2")) -> None:
    """One-line :class:`~gaitopt.errors.UserError` unless ``theta`` is (len(t), len(names)), there are at
    least 4 samples, all finite, and ``t`` increases strictly (``where`` names the file, ``names`` the angle columns).

    Examples
    --------
    >>> check_shape_samples(np.array([0.0, 1.0, 1.0, 2.0]), np.zeros((4, 2)), "g.csv")
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: g.csv: t is not strictly increasing at sample 3 (t = 1.0); t must increase
    """
    k = len(names)
    if theta.ndim != 2 or theta.shape != (t.size, k):
        raise UserError(f"{where}: shapes of shape {theta.shape} for {t.size} times; ({t.size}, {k}) is required")
    if t.size < 4:
        raise UserError(f"{where}: {t.size} samples; at least 4 are required")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(theta))):
        raise UserError(f"{where}: non-finite values in t, {', '.join(names[:-1])} or {names[-1]}; finite numbers are required")
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 2
        raise UserError(f"{where}: t is not strictly increasing at sample {i} (t = {float(t[i - 1])!r}); t must increase")

"""What an exported gait carries besides its samples: the body, its conventions and units, and every link's pose.

:func:`export_info` is the ``body``, ``units`` and ``poses`` sections that
:func:`gaitopt.io.gaitfile.write_gait` puts into gait.json, the CSV header and gait.mat, so that
another tool can re-check a gait without gaitopt; :func:`exported_gait` assembles the
:class:`~gaitopt.io.gaitfile.Gait` that is written: the direct-BEM poses first (the reference),
the surrogate's beside them, and :func:`world_link_poses` of the BEM poses.  Used by
``gaitopt solve`` (:meth:`gaitopt.optimal.solution.Solution.export`), ``inspect`` and ``compare``.

The body is duck-typed: a :class:`~gaitopt.physics.swimmer.Swimmer` (the paper's bodies, paper
angles) or an N-link chain with ``as_dict()`` and ``link_poses(theta)`` (chain angles).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.errors import UserError
from gaitopt.io.gaitfile import POSE_MODELS, Gait, pose_columns
from gaitopt.physics import se2
from gaitopt.physics.chain import Chain
from gaitopt.physics.geometry import link_poses
from gaitopt.physics.swimmer import Swimmer, SwimmerParameterError

#: the paper's angle convention, the one of the exported ``theta1, theta2`` of its bodies (docs/theory.md)
PAPER_ANGLES = ("paper (clockwise): theta1 is the clockwise angle of link 1 (the head, at +x when straight) "
                "relative to the middle link, theta2 the clockwise angle of the tail link relative to the middle "
                "link; link angles are counterclockwise in the world frame; radians")
#: the frame of the paper's bodies: the middle link (virtual for the 2-link body)
PAPER_FRAME = "link:2"


def _paper_body(body) -> bool:
    """Whether ``body`` is the paper-body API (a Swimmer: an int ``links``, paper angles)."""
    return isinstance(getattr(body, "links", None), int)


def body_metadata(body) -> dict:
    """The ``body`` section of an exported gait: ``links`` (head to tail: ``semi_major``, ``semi_minor``,
    ``hinge_gap``, ``virtual``), ``hydrodynamics``, ``frame``, ``angle_convention``, ``clearance``, ``rho``;
    for a chain its whole ``as_dict()`` (``tol``, ``frame_box``, ``frame_grid`` too: the settings that
    define a min-perturbation frame), which :func:`body_from_metadata` rebuilds exactly.

    The paper's 2-link body is three links with a virtual (massless, fluid-free) middle one.

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> d = body_metadata(Swimmer(links=2, hydrodynamics="decoupled"))
    >>> [lk["virtual"] for lk in d["links"]], d["links"][0]["semi_minor"], d["frame"]
    ([False, True, False], 2.0, 'link:2')
    """
    if not _paper_body(body):
        return dict(body.as_dict())
    one = {"semi_major": float(body.a), "semi_minor": float(body.b), "hinge_gap": float(body.hinge_gap)}
    links = [{**one, "virtual": k == 1 and body.links == 2} for k in range(3)]
    return {"links": links, "hydrodynamics": body.hydrodynamics, "frame": PAPER_FRAME, "angle_convention": PAPER_ANGLES,
            "clearance": float(body.clearance), "rho": float(body.rho)}


def body_link_poses(body, theta: ArrayLike) -> NDArray:
    """Every link's pose (x, y, angle) in the body frame, links head to tail (virtual ones included).

    Shapes (..., k) -> (..., N, 3).  For the paper's bodies from
    :func:`gaitopt.physics.geometry.link_poses` (reordered head, middle, tail; the 2-link body's
    virtual middle link is the frame itself), for a chain its ``link_poses``.

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> body_link_poses(Swimmer(hydrodynamics="decoupled"), [0.0, 0.0])[:, 0].tolist()  # x: head, middle, tail
    [44.0, 0.0, -44.0]
    """
    th = np.asarray(theta, dtype=float)
    if not _paper_body(body):
        return np.asarray(body.link_poses(th), dtype=float)
    rows = link_poses(th, body.l, body.links)  # link 1, link 2 (tail)[, middle]
    middle = rows[..., 2, :] if body.links == 3 else np.zeros_like(rows[..., 0, :])
    return np.stack([rows[..., 0, :], middle, rows[..., 1, :]], axis=-2)


def world_link_poses(body, theta: ArrayLike, poses: ArrayLike) -> NDArray:
    """Every link's centroid and major-axis angle in the world frame (the initial body frame).

    ``theta`` (n, k) the shapes, ``poses`` (n, 3) the body frame's poses; returns (n, N, 3):
    ``g_link = g_frame x_link`` (:func:`gaitopt.physics.se2.compose`).

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> p = world_link_poses(Swimmer(hydrodynamics="decoupled"), [[0.0, 0.0]], [[1.0, 0.0, np.pi / 2]])
    >>> p[0, 0].round(9).tolist()  # the head, 44 ahead of the middle link's centroid, which points along +y
    [1.0, 44.0, 1.570796327]
    """
    rel = body_link_poses(body, theta)  # (n, N, 3)
    g = np.asarray(poses, dtype=float)
    return np.moveaxis(se2.compose(g.T[:, :, None], np.moveaxis(rel, -1, 0)), 0, -1)


def export_info(body, models: tuple[str, ...]) -> dict:
    """The ``body``, ``units`` and ``poses`` sections of an exported gait with poses from ``models``.

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> info = export_info(Swimmer(hydrodynamics="decoupled"), ("bem", "surrogate"))
    >>> info["poses"]["columns"]["bem"], info["units"]["angle"]
    (['x_bem', 'y_bem', 'beta_bem'], 'rad')
    """
    return {
        "body": body_metadata(body),
        "units": {"length": "the body's length unit (the unit of semi_major; the paper's links have semi_major 20)",
                  "time": "the gait's time unit (t; the period is the problem's gait.period)",
                  "angle": "rad"},
        "poses": {
            "frame": "the body frame's pose (x, y, beta) in the initial body frame; link_x, link_y, link_angle "
                     "(samples x links, head to tail): every link's centroid and major-axis angle in the same frame, "
                     "from the direct-BEM re-simulation",
            "models": {m: POSE_MODELS[m] for m in models},
            "columns": {m: list(pose_columns(m)) for m in models},
            "primary": models[0] if models else None,
        },
    }


def exported_gait(body, t: ArrayLike, theta: ArrayLike, dtheta: ArrayLike, bem: ArrayLike | None = None,
                surrogate: ArrayLike | None = None) -> tuple[Gait, dict]:
    """The gait to write and its metadata (:func:`export_info`): BEM poses first, the surrogate's beside them.

    With BEM poses (finite), the link poses are those of the BEM motion; without them (an
    unverified gait) only the surrogate's poses are written.

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> t = np.linspace(0.0, 1.0, 3)
    >>> g, meta = exported_gait(Swimmer(hydrodynamics="decoupled"), t, np.zeros((3, 2)), np.zeros((3, 2)),
    ...                       bem=np.zeros((3, 3)), surrogate=np.zeros((3, 3)))
    >>> g.model, sorted(g.other_poses), g.link_poses.shape, meta["poses"]["primary"]
    ('bem', ['surrogate'], (3, 3, 3), 'bem')
    """
    have_bem = bem is not None and bool(np.all(np.isfinite(bem)))
    if not have_bem and surrogate is None:
        raise ValueError("exported_gait needs the BEM or the surrogate poses")
    if have_bem:
        other = {} if surrogate is None else {"surrogate": surrogate}
        gait = Gait(t, theta, dtheta, bem, model="bem", other_poses=other,
                    link_poses=world_link_poses(body, theta, bem))
    else:
        gait = Gait(t, theta, dtheta, surrogate, model="surrogate")
    return gait, export_info(body, tuple(gait.poses_by_model()))


#: the Swimmer parameters a legacy gait.json (``swimmer`` or ``problem.swimmer``) may hold
_SWIMMER_KEYS = ("links", "semi_major", "aspect_ratio", "hinge_gap", "hydrodynamics", "clearance", "rho")


def body_from_metadata(meta: dict, where: str):
    """The body of an exported gait's metadata: its ``body`` section (:func:`body_metadata`) or, in
    files written before it existed, the ``swimmer`` (or ``problem.swimmer``) parameters.

    The paper's bodies (3 equal links, or 2 with a virtual middle link, framed on the middle link)
    come back as a :class:`~gaitopt.physics.swimmer.Swimmer`, other chains as
    ``gaitopt.physics.chain.Chain.from_dict``.  A body that cannot be rebuilt is a one-line
    :class:`~gaitopt.errors.UserError` naming ``where``.

    Examples
    --------
    >>> from gaitopt.physics.swimmer import Swimmer
    >>> sw = Swimmer(links=2, hydrodynamics="decoupled")
    >>> body_from_metadata({"body": body_metadata(sw)}, "gait.json") == sw
    True
    """
    body = meta.get("body")
    if body is None:
        legacy = meta.get("swimmer") or (meta.get("problem") or {}).get("swimmer")
        if not isinstance(legacy, dict):
            raise UserError(f"{where}: holds no body (a 'body' or 'swimmer' section)")
        params = {k: legacy[k] for k in _SWIMMER_KEYS if legacy.get(k) is not None}
    else:
        params = _paper_parameters(body)
        if params is None:
            try:
                return Chain.from_dict(body)
            except (TypeError, ValueError, KeyError) as err:
                raise UserError(f"{where}: body: {err}") from None
    try:
        return Swimmer(**params)
    except (TypeError, SwimmerParameterError) as err:
        raise UserError(f"{where}: body: {err}") from None


def _paper_parameters(body: dict) -> dict | None:
    """The Swimmer parameters of a ``body`` section that is one of the paper's bodies, else None."""
    links = body.get("links") or []
    if not str(body.get("angle_convention", "")).startswith("paper"):
        return None  # chain angles (theta2 mirrored against the paper's): a Chain
    if len(links) != 3 or links[0].get("virtual") or links[2].get("virtual"):
        return None
    if body.get("frame") not in (None, PAPER_FRAME):
        return None
    keys = ("semi_major", "semi_minor", "hinge_gap")
    if any(lk.get(k) != links[0].get(k) for lk in links[:2] for k in keys) or links[2].get("semi_major") != links[0].get(
            "semi_major") or links[2].get("semi_minor") != links[0].get("semi_minor"):
        return None
    a, b = links[0]["semi_major"], links[0]["semi_minor"]
    out = {"links": 2 if links[1].get("virtual") else 3, "semi_major": a, "aspect_ratio": a / b,
           "hinge_gap": links[0]["hinge_gap"], "hydrodynamics": body.get("hydrodynamics", "coupled")}
    out.update({k: body[k] for k in ("clearance", "rho") if body.get(k) is not None})
    return out

"""``gaitopt simulate``: the final pose of a gait CSV, integrated with the direct BEM connection.

The body is the one the gait was made for: read from the ``gait.json`` beside the file (the same
stem; for ``gait_sysplotter.mat`` the ``gait.json``), else from the CSV's own ``# body:`` header
line or gait.mat's ``metadata`` (:mod:`gaitopt.io.gaitfile`).  Body options (``--links`` ...)
override what the file says; a gait with neither is refused (one line, exit 2) rather than
simulated as a body it may not be.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitopt.cli.common import SWIMMER_FLAGS, add_swimmer_args, finite_float, swimmer_from_args
from gaitopt.errors import UserError
from gaitopt.io.gaitfile import read_csv_metadata
from gaitopt.io.progress import Progress
from gaitopt.io.sysplotter import read_shape_samples
from gaitopt.optimal.export import body_from_metadata, body_metadata
from gaitopt.physics.motion import simulate
from gaitopt.physics.reconstruct import IntegrationError, bem_tolerance
from gaitopt.physics.swimmer import Swimmer

#: default accuracy of ``gaitopt simulate``, the verification's (:data:`gaitopt.optimal.solution.SIMULATION`)
RTOL = 1e-6
#: the accuracies ``--rtol`` may ask for
RTOL_RANGE = (1e-10, 1e-2)


def rtol_value(text: str) -> float:
    """argparse type of ``--rtol``: a finite number in [1e-10, 1e-2] (below 1e-10 the BEM's own
    accuracy, :data:`gaitopt.physics.reconstruct.MIN_BEM_TOL`, is no longer negligible).

    Examples
    --------
    >>> rtol_value("1e-8")
    1e-08
    """
    v = finite_float(text)
    if not RTOL_RANGE[0] <= v <= RTOL_RANGE[1]:
        raise argparse.ArgumentTypeError(f"{text!r}: a number in [{RTOL_RANGE[0]:g}, {RTOL_RANGE[1]:g}] is allowed, e.g. 1e-6")
    return v


def register(sub) -> None:
    """Add the ``simulate`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser("simulate", help="simulate a gait CSV (t,theta1,theta2) or .mat (sysplotter: alpha1,alpha2,t) with the direct BEM connection",
                       description="Simulate a gait with the direct BEM connection. The body is the one in the gait.json beside "
                       "the file (or the CSV's '# body:' line, gait.mat's metadata); body options override it, their defaults "
                       "filling the rest. A file with neither is refused (exit 2).")
    p.add_argument("gait", help="CSV file with a header containing t,theta1,theta2, or a .mat file with alpha1, alpha2, t (sysplotter shape change, gait.mat)")
    add_swimmer_args(p, defaults=False)  # absent: the body of the gait's metadata (the module docstring)
    p.add_argument("--rtol", type=rtol_value, default=RTOL,
                   help=f"accuracy relative to the motion (default {RTOL:g}, the verification's); the BEM tolerance follows it")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def gait_metadata(gait: str | Path) -> tuple[dict, str] | None:
    """The metadata of an exported gait file and where it was found, or None.

    The JSON file of the same stem beside it (``gait.csv`` -> ``gait.json``; ``<stem>_sysplotter.mat``
    -> ``<stem>.json``), else the CSV's ``# name: {json}`` header lines, else a .mat's ``metadata``.
    """
    p = Path(gait)
    stems = [p.stem] + ([p.stem.removesuffix("_sysplotter")] if p.stem.endswith("_sysplotter") else [])
    for stem in stems:
        f = p.with_name(stem + ".json")
        if f.is_file():
            try:
                return json.loads(f.read_text()), str(f)
            except (OSError, ValueError) as err:
                raise UserError(f"{f}: cannot read the gait's metadata ({err})") from None
    if p.suffix.lower() == ".csv":
        meta = read_csv_metadata(p)
        return (meta, f"{p} (header)") if "body" in meta else None
    if p.suffix.lower() == ".mat":
        from scipy.io import loadmat

        text = loadmat(p).get("metadata")
        if text is None or not text.size:
            return None
        try:
            meta = json.loads(str(text[0]))
        except ValueError:
            meta = None
        if not isinstance(meta, dict):
            raise UserError(f"{p}: its 'metadata' is not a JSON object (as gaitopt writes it); "
                            "give the body with the body options, e.g. --links 3, or a gait.json beside it")
        return meta, f"{p} (metadata)"
    return None


def body_of(args: argparse.Namespace, shapes: int):
    """The body to simulate ``args.gait`` with: the gait's metadata overridden by the body options, or the
    options alone; a one-line :class:`UserError` when neither says, or the body has another number of
    shape angles than the file (``shapes``)."""
    given = [k for k in SWIMMER_FLAGS if hasattr(args, k)] + (["decoupled"] if getattr(args, "decoupled", False) else [])
    found = gait_metadata(args.gait)
    hint = "give the body the gait was made for, e.g. --links 2 or --links 3 (with --semi-major, --aspect-ratio, --hinge-gap, --decoupled)"
    if found is None and not given:
        raise UserError(f"{args.gait}: no gait.json beside it and no body options: {hint}")
    try:
        body = None if found is None else body_from_metadata(*found)
    except UserError as err:
        if not given or "holds no body" not in str(err):
            raise UserError(f"{err}; {hint}" if "holds no body" in str(err) else str(err)) from None
        body = found = None  # the options say it all
    if given:
        if body is not None and not isinstance(body, Swimmer):
            raise UserError(f"{args.gait}: body options apply to the paper's bodies; {found[1]} holds an N-link chain")
        body = swimmer_from_args(args, base=body)  # the options over the file's body
    n = getattr(body, "n_shape", 2)
    if n != shapes:
        raise UserError(f"{args.gait}: {shapes} shape angles but the body ({found[1] if found else 'options'}) has {n}")
    return body


def run(args: argparse.Namespace) -> int:
    """Integrate the gait CSV ``args.gait`` with the direct BEM connection; print the final pose (or JSON)."""
    t, th = read_shape_samples(args.gait)
    sw = body_of(args, th.shape[1])
    sw.check_shapes(th)  # every sample, vectorised; the first invalid one is named
    sw = replace(sw, tol=bem_tolerance(args.rtol))  # as accurate as --rtol needs, no more
    bar = Progress(1.0, "simulate")
    try:
        poses = simulate(sw, t, th, rtol=args.rtol, atol=1e-12, progress=lambda f: bar.update(f - bar.done))
    except IntegrationError as err:
        raise UserError(f"{args.gait}: {err} (the samples are too rough for this accuracy); "
                        f"a larger --rtol, e.g. {min(1e-3, 100 * args.rtol):g}, is needed") from None
    finally:
        bar.close()
    out = {
        "final_pose": poses[-1].tolist(),
        "swimmer": {"links": getattr(sw, "n_links", sw.links), "hydrodynamics": sw.hydrodynamics},
        "body": body_metadata(sw),
        "rtol": args.rtol,
        "bem_tol": sw.tol,
        "t": [float(t[0]), float(t[-1])],
        "samples": int(t.size),
        "closed": bool(np.allclose(th[0], th[-1], atol=1e-9, rtol=0.0)),
    }
    if args.json:
        print(json.dumps(out))
    else:
        x, y, b = poses[-1]
        print(f"final pose: x = {x:.10g}, y = {y:.10g}, beta = {b:.10g} rad")
    return 0

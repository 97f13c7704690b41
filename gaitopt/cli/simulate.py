"""``gaitopt simulate``: the final pose of a gait CSV, integrated with the direct BEM connection."""

from __future__ import annotations

import argparse
import json

import numpy as np

from gaitopt.cli.common import add_swimmer_args, finite_float, swimmer_from_args
from gaitopt.errors import UserError
from gaitopt.io.progress import Progress
from gaitopt.io.sysplotter import read_shape_samples
from gaitopt.physics.motion import simulate
from gaitopt.physics.reconstruct import IntegrationError, bem_tolerance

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
    p = sub.add_parser("simulate", help="simulate a gait CSV (t,theta1,theta2) or .mat (sysplotter: alpha1,alpha2,t) with the direct BEM connection")
    p.add_argument("gait", help="CSV file with a header containing t,theta1,theta2, or a .mat file with alpha1, alpha2, t (sysplotter shape change, gait.mat)")
    add_swimmer_args(p)
    p.add_argument("--rtol", type=rtol_value, default=RTOL,
                   help=f"accuracy relative to the motion (default {RTOL:g}, the verification's); the BEM tolerance follows it")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Integrate the gait CSV ``args.gait`` with the direct BEM connection; print the final pose (or JSON)."""
    sw = swimmer_from_args(args)
    t, th = read_shape_samples(args.gait)
    sw.check_shapes(th)  # every sample, vectorised; the first invalid one is named
    sw = sw.with_(tol=bem_tolerance(args.rtol))  # as accurate as --rtol needs, no more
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
        "swimmer": {"links": sw.links, "hydrodynamics": sw.hydrodynamics},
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

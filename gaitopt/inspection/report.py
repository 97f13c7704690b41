"""What a designed inspection gait does: its direct-BEM simulation, report, exported files and the sideways tables.

:func:`simulate_gait` re-simulates a :class:`~gaitopt.inspection.loops.LoopGait` with the direct
BEM and returns a :class:`gaitopt.io.gaitfile.Gait`; :func:`gait_report` and :func:`export_gait`
describe and write it like an optimal gait (``gait.csv/json/npz/mat/png``).  For sideways gaits
(paper sec. 4.5) :func:`sideways_scaling` and :func:`sideways_points` tabulate how the parasitic
motion depends on the loop's size and on the zero-curvature crossing, written by
:func:`write_scaling` and :func:`write_points`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gaitopt.errors import UserError
from gaitopt.inspection.design import sideways_gait, zero_curvature_points
from gaitopt.inspection.loops import LoopGait
from gaitopt.io.atomic import output_set, write_json, write_text, write_with
from gaitopt.io.gaitfile import Gait, write_gait
from gaitopt.optimal.export import exported_gait
from gaitopt.optimal.objectives import gait_costs
from gaitopt.physics.motion import simulate
from gaitopt.physics.swimmer import Swimmer
from gaitopt.plotting.common import figure_png
from gaitopt.plotting.gait import gait_figure


def simulate_gait(swimmer: Swimmer, g: LoopGait, samples: int = 401, rtol: float = 1e-10) -> Gait:
    """Simulate one cycle of a designed loop with ``swimmer`` (direct BEM) on a uniform grid.

    Returns an :class:`gaitopt.io.gaitfile.Gait` whose poses come from the direct BEM connection
    (reconstruction equation, eq. 2.11).

    Examples
    --------
    >>> from gaitopt.inspection.loops import circle_loop
    >>> gait = simulate_gait(Swimmer(hydrodynamics="decoupled"), circle_loop((-1.5, 1.5), 0.3), 9)
    >>> gait.poses.shape
    (9, 3)
    """
    t, th, dth = g.samples(samples)
    poses = simulate(swimmer, t, g.path(), rtol=rtol)
    return Gait(t, th, dth, poses)


def gait_report(swimmer: Swimmer, g: LoopGait, gait: Gait, surrogate=None) -> dict:
    """Numbers describing a simulated design: achieved motion, costs, extremes, clearance.

    ``min_clearance`` is the closest approach between two links (exact ellipse distance) over
    the samples, as in ``gaitopt solve``'s gait.json.
    """
    d, where = swimmer.min_gap(gait.theta[:-1])
    out = {
        "kind": g.kind,
        "period": g.period,
        "params": g.params,
        "achieved_bem": gait.poses[-1].tolist(),
        "max_abs_theta": float(np.max(np.abs(gait.theta))),
        "min_clearance": d,
        "min_clearance_theta": where.tolist(),
        "clearance_required": float(swimmer.clearance),
    }
    if surrogate is not None:
        out["achieved_surrogate"] = simulate(surrogate, np.array([0.0, g.period]), g.path())[-1].tolist()
        dd = g.accelerations(gait.t.size)
        out["cost"] = {k: float(v) for k, v in gait_costs(gait.t, gait.theta, gait.dtheta, surrogate, dd).items()}
    return out


def export_gait(out_dir: str | Path, swimmer: Swimmer, g: LoopGait, gait: Gait, surrogate, extra: dict | None = None) -> dict:
    """Write ``gait.csv/json/npz/mat/png`` into ``out_dir`` like ``gaitopt solve``; return the report.

    Everything (report, figure) is computed before the first file is written; the files form one
    output set (:func:`gaitopt.io.atomic.output_set`): previous set or new set, never a mix.
    """
    report = gait_report(swimmer, g, gait, surrogate)
    predicted = None if surrogate is None else simulate(surrogate, gait.t, g.path())
    written, meta = exported_gait(swimmer, gait.t, gait.theta, gait.dtheta, bem=gait.poses, surrogate=predicted)
    info = {**meta, "source": "inspection", "swimmer": swimmer.as_dict(), "design": g.design, **report, **(extra or {})}
    comp = "v" if g.kind == "sideways" else "omega"
    x, y, b = report["achieved_bem"]
    title = f"inspection gait ({g.kind}): final pose (BEM) {x:.4g}, {y:.4g}, {b:.4g}"
    png = figure_png(gait_figure(gait, swimmer, surrogate, title=title, component=comp))
    with output_set(out_dir) as stage:
        paths = write_gait(stage, written, info)
        paths["png"] = stage / "gait.png"
        write_with(paths["png"], lambda tmp: tmp.write_bytes(png))
    return {"paths": {k: str(Path(out_dir) / v.name) for k, v in paths.items()}, **report}


def sideways_scaling(swimmer: Swimmer, surrogate, distances, point: int | None = None) -> list[dict]:
    """Simulate sideways gaits of several sizes with ``swimmer``: parasitic motion versus radius.

    Returns one row per distance: radius, area, achieved (x, y, beta) and the ratios
    ``|x / y|`` and ``|beta| / |y|``.
    """
    rows = []
    for D in distances:
        g = sideways_gait(surrogate, D, point=point, swimmer=swimmer)
        x, y, b = simulate_gait(swimmer, g, 65).poses[-1]
        r = g.params["radius"]
        rows.append({"distance": float(D), "radius": r, "area": math.pi * r * r, "x": x, "y": y, "beta": b,
                     "x_over_y": abs(x / y), "beta_over_y": abs(b / y), "first_order_y": g.design["first_order"]["y"]})
    return rows


def write_scaling(out_dir: str | Path, rows: list[dict], swimmer: Swimmer) -> None:
    """``scaling.md`` and ``scaling.json``: the table of :func:`sideways_scaling`."""
    out = Path(out_dir)
    lines = [
        f"Sideways gaits of the {swimmer.links}-link body ({swimmer.hydrodynamics}), direct BEM, one cycle:",
        "",
        "| target y | radius | area | x (BEM) | y (BEM) | beta (BEM) | abs(x/y) | abs(beta)/abs(y) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['distance']:.4g} | {r['radius']:.4g} | {r['area']:.4g} | {r['x']:.3e} | {r['y']:.5g} | "
                     f"{r['beta']:.3e} | {r['x_over_y']:.3e} | {r['beta_over_y']:.3e} |")
    write_text(out / "scaling.md", "\n".join(lines) + "\n")
    write_json(out / "scaling.json", {"swimmer": swimmer.as_dict(), "rows": rows})


def sideways_points(swimmer: Swimmer, surrogate, distance: float, period: float = 2.0 * math.pi,
                    samples: int = 65) -> list[dict]:
    """The sideways circle about every zero-curvature crossing, simulated with ``swimmer``.

    One row per crossing of :func:`~gaitopt.inspection.design.zero_curvature_points` (first-order
    radius for ``distance``; rows whose circle leaves the valid shapes are marked ``fits: False``
    and not simulated), with the BEM motion and the path cost ``int abs(theta')^2 dt`` at ``period``.
    """
    rows = []
    for k, p in enumerate(zero_curvature_points(surrogate)):
        row = {"point": k, "theta": p["theta"], "gamma_v": p["gamma"][1]}
        try:
            g = sideways_gait(surrogate, distance, point=k, period=period, swimmer=swimmer)
        except UserError as err:
            rows.append({**row, "fits": False, "why": str(err)})
            continue
        gait = simulate_gait(swimmer, g, samples)
        x, y, b = gait.poses[-1]
        path = gait_costs(gait.t, gait.theta, gait.dtheta, surrogate, g.accelerations(samples))["path"]
        rows.append({**row, "fits": True, "radius": g.params["radius"], "clockwise": g.params["clockwise"],
                     "x": x, "y": y, "beta": b, "x_over_y": abs(x / y), "beta_over_y": abs(b / y), "path_cost": path})
    return rows


def write_points(out_dir: str | Path, rows: list[dict], swimmer: Swimmer, distance: float) -> None:
    """``points.md`` and ``points.json``: the table of :func:`sideways_points`."""
    out = Path(out_dir)
    lines = [
        f"Sideways circles about each zero-curvature crossing, {swimmer.links}-link body ({swimmer.hydrodynamics}), "
        f"first-order radius for y = {distance:g}, direct BEM, one cycle of period 2 pi:",
        "",
        "| crossing | theta | gamma_v | radius | x (BEM) | y (BEM) | beta (BEM) | abs(x/y) | path cost |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        th = f"({r['theta'][0]:.4f}, {r['theta'][1]:.4f})"
        if not r["fits"]:
            lines.append(f"| {r['point']} | {th} | {r['gamma_v']:.4g} | (circle leaves the valid shapes) | | | | | |")
            continue
        lines.append(f"| {r['point']} | {th} | {r['gamma_v']:.4g} | {r['radius']:.4g} | {r['x']:.4g} | {r['y']:.5g} | "
                     f"{r['beta']:.3e} | {r['x_over_y']:.3g} | {r['path_cost']:.4g} |")
    write_text(out / "points.md", "\n".join(lines) + "\n")
    write_json(out / "points.json", {"swimmer": swimmer.as_dict(), "distance": distance, "rows": rows})

"""Optimal gait versus curvature-inspection gait for the same target (``gaitopt compare``).

For a problem file with a pure rotation target (``beta``) or a sideways target (``y``, with ``x``
and ``beta`` zero or free) on a closed loop, :func:`compare_problem`

1. designs the matching inspection gait at the problem's period (:mod:`gaitopt.inspection.design`):
   a circle about a centre (default (-1.5, 1.5), the paper's (4.6)), or, when the problem's loop
   starts at the straight shape, the loop from straight (Fig. 7); for ``y`` a small circle about
   a zero of ``(gamma_omega, gamma_u)`` whose radius is refined on the surrogate to meet ``y``;
2. solves the optimal gait (:func:`gaitopt.optimal.multistart.solve_problem`), seeded with the inspection gait
   as well as the usual multistart loops, so the optimum can only improve on it;
3. re-simulates both with the direct BEM, evaluates each under all three objectives (path,
   energy, torque: :func:`gaitopt.optimal.objectives.gait_costs` on the same surrogate and fine grid),
   and records the largest joint angle, the closest approach between links, the enclosed
   curvature (eq. 3.5), the loop's length in shape space and its area.

It writes ``comparison.json`` (``{"target", "optimal": G, "inspection": G, ...}``),
``comparison.md``, ``comparison.png`` (both loops on the curvature map) and the two exported
gaits (``optimal/`` and ``inspection/``: gait.csv/json/npz/mat/png).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from gaitopt.errors import UserError
from gaitopt.inspection.design import circle_rotation_gait, rotation_gait_from_straight, sideways_gait
from gaitopt.inspection.loops import LoopGait
from gaitopt.inspection.report import simulate_gait
from gaitopt.inspection.stokes import enclosed_curvatures
from gaitopt.io.atomic import check_output_dir, output_set, write_json, write_text, write_with
from gaitopt.io.gaitfile import Gait, write_gait
from gaitopt.optimal.export import exported_gait
from gaitopt.optimal.multistart import solve_problem
from gaitopt.optimal.objectives import gait_costs
from gaitopt.optimal.problem import Problem
from gaitopt.physics.motion import simulate
from gaitopt.physics.swimmer import Swimmer
from gaitopt.plotting.common import figure_png, new_figure
from gaitopt.plotting.gait import gait_figure
from gaitopt.plotting.shape_space import curvature_map, draw_zero_contour, shape_loop
from gaitopt.surrogate.store import surrogate_for

#: relative slack when checking that the optimum costs no more than the inspection gait
COST_SLACK = 1e-3
COMPONENT_NAMES = ("x", "y", "beta")


class NotConverged(RuntimeError):
    """No start of the optimal-gait solve converged (``gaitopt compare`` exits with status 1)."""


def inspection_for(problem: Problem, surrogate, centre: ArrayLike | None = None, swimmer: Swimmer | None = None) -> LoopGait:
    """The inspection gait matching ``problem``'s target, at its period and inside its shape box.

    Raises :class:`UserError` for targets the inspection method does not cover (open segments,
    forward motion, rotation combined with displacement).
    """
    g, tgt, src = problem.gait, problem.target, problem.source
    if not g.closed:
        raise UserError(f"{src}: gait.closed = false: compare needs a closed loop (inspection gaits are loops)")
    comps = {k: v for k, v in zip(COMPONENT_NAMES, (tgt.x, tgt.y, tgt.beta)) if v is not None}
    nonzero = {k for k, v in comps.items() if v != 0}
    opts = {"period": g.period, "swimmer": swimmer, "theta_max": g.theta_max}
    if nonzero == {"beta"}:
        straight = g.start is not None and np.allclose(g.start, 0.0)
        if g.start is not None and not straight:
            raise UserError(f"{src}: gait.start = {list(g.start)}: compare supports loops starting at [0, 0] or free")
        if straight:
            if centre is not None:
                raise UserError("centre: not used when the problem's loop starts straight (gait.start = [0, 0])")
            return rotation_gait_from_straight(surrogate, tgt.beta, **opts)
        return circle_rotation_gait(surrogate, tgt.beta, centre=(-1.5, 1.5) if centre is None else centre, **opts)
    if nonzero == {"y"}:
        if g.start is not None:
            raise UserError(f"{src}: gait.start = {list(g.start)}: the sideways inspection gait is a circle about a "
                            "zero-curvature point; remove gait.start")
        return sideways_gait(surrogate, tgt.y, refine=True, **opts)
    raise UserError(
        f"{src}: target = {tgt.as_dict()}: compare supports a net rotation (beta) or a sideways move (y), with the "
        "other components zero or free"
    )


def loop_geometry(surrogate, theta: np.ndarray) -> dict:
    """Length and signed area of a closed shape loop (n, 2), and the curvature it encloses (eq. 3.5)."""
    th = np.asarray(theta, dtype=float)
    if not np.allclose(th[0], th[-1], atol=1e-9):
        th = np.vstack([th, th[:1]])
    seg = np.diff(th, axis=0)
    x, y = th[:-1, 0], th[:-1, 1]
    area = 0.5 * float(np.sum(x * seg[:, 1] - y * seg[:, 0]))  # shoelace, ccw positive
    enclosed = enclosed_curvatures(surrogate, th[:-1])
    return {
        "loop_length": float(np.sum(np.linalg.norm(seg, axis=1))),
        "loop_area": area,
        "enclosed_curvature": enclosed,
        "predicted_beta": -enclosed["omega"],  # Theorem 3.1, eq. (3.5)
    }


def _gait_summary(gait, costs: dict, swimmer, surrogate, csv_path: Path, extra: dict, clearance_tol: float) -> dict:
    gap, where = swimmer.min_gap(gait.theta)
    return {
        "achieved_bem": gait.poses[-1].tolist(),
        "cost": {name: float(costs[name]) for name in ("path", "energy", "torque")},
        "period": float(gait.t[-1] - gait.t[0]),
        "max_abs_theta": float(np.max(np.abs(gait.theta))),
        "min_clearance": gap,
        "min_clearance_theta": where.tolist(),
        "clearance_required": float(swimmer.clearance),
        "clearance_ok": bool(gap >= swimmer.clearance * (1.0 - clearance_tol)),
        "gait_csv": str(csv_path),
        **loop_geometry(surrogate, gait.theta),
        **extra,
    }


def _solve_optimal(problem, sur, insp: LoopGait, starts, workers, verbose, progress):
    """The optimal gait, seeded with the inspection gait too, verified with the direct BEM."""
    t_s, th_s, _ = insp.samples(201)
    sol = solve_problem(problem, sur, starts=starts, workers=workers, verbose=verbose, initial_guesses=[(t_s, th_s)],
                        progress=progress)
    if not sol.success:
        raise NotConverged(f"{problem.name}: no start converged: {sol.status}: {sol.explanation}")
    # the optimum presses against the clearance; the BEM accepts shapes down to the problem's
    # verification allowance (verify.clearance_tol) -- Swimmer.connection rejects anything closer
    # than its own clearance, so simulate with the allowance as that clearance
    sw = problem.swimmer
    sol.verify(sw.with_(clearance=sw.clearance * (1.0 - problem.verify.clearance_tol)))
    return sol


def _write_inspection(out: Path, problem, sur, insp: LoopGait, gait: Gait, costs: dict) -> dict:
    """Export the inspection gait to ``out`` (gait.csv/json/npz/mat/png); return the paths."""
    sw = problem.swimmer
    info = {
        "source": "inspection",
        "problem": problem.as_dict(),
        "swimmer": sw.as_dict(),
        "design": insp.design,
        "params": insp.params,
        "kind": insp.kind,
        "achieved_bem": gait.poses[-1].tolist(),
        "costs": costs,
    }
    written, meta = exported_gait(sw, gait.t, gait.theta, gait.dtheta, bem=gait.poses,
                                  surrogate=simulate(sur, gait.t, insp.path()))
    paths = write_gait(out, written, {**meta, **info})
    comp = "omega" if problem.target.beta else "v"
    fig = figure_png(gait_figure(gait, sw, sur, title=f"inspection gait ({insp.kind})", component=comp,
                                 theta_max=problem.gait.theta_max))
    write_with(out / "gait.png", lambda tmp: tmp.write_bytes(fig))
    return paths


def _cost_check(G_opt: dict, G_insp: dict, obj: str) -> dict:
    """Whether the optimum is no costlier under its own objective than an inspection gait meeting the target."""
    not_costlier = bool(G_opt["cost"][obj] <= G_insp["cost"][obj] * (1.0 + COST_SLACK))
    # the optimum can only be required to beat gaits that solve the same problem: an inspection
    # gait whose parasitic motion misses a targeted component (sideways: x, beta) is not one
    feasible = bool(G_insp["target_errors"]["target_met"])
    if feasible:
        cost_check = "passed" if not_costlier else "FAILED"
    else:
        cost_check = "not applicable: the inspection gait misses the target (" + ", ".join(
            f"{k} {v:.3g}" for k, v in G_insp["target_errors"].items() if k.endswith("_error")) + ")"
    return {
        "cost_ratio_optimal_over_inspection": {k: G_opt["cost"][k] / G_insp["cost"][k] for k in G_opt["cost"]},
        "optimal_not_costlier": not_costlier,
        "inspection_meets_target": feasible,
        "cost_check": cost_check,
    }


def compare_problem(problem: Problem, out_dir: str | Path, surrogate=None, starts: int | None = None,
                    workers: int | None = None, verbose: bool = False, centre: ArrayLike | None = None,
                    progress: Callable[[str], None] | None = print) -> dict:
    """Solve ``problem``, design its inspection gait, compare them and write the outputs.

    Returns the ``comparison.json`` dictionary.  ``out_dir`` is checked first; nothing is written
    until both gaits are computed, and the files form one output set
    (:func:`gaitopt.io.atomic.output_set`).

    Examples
    --------
    >>> from gaitopt.optimal.problem import load_problem
    >>> res = compare_problem(load_problem("problems/rotate_pi4.toml"), "results/compare_rotate_pi4")  # doctest: +SKIP
    >>> res["optimal"]["cost"]["path"] <= res["inspection"]["cost"]["path"]  # doctest: +SKIP
    True
    """
    say = progress or (lambda s: None)
    t0 = time.perf_counter()
    if problem.objective == "efficiency":  # the inspection designs meet a given target
        raise UserError(f"{problem.source}: objective = 'efficiency': compare needs a [target]; "
                        "'path', 'energy' or 'torque' is allowed")
    sw = problem.swimmer
    out = check_output_dir(out_dir, "out_dir")
    sur = surrogate_for(sw) if surrogate is None else surrogate

    # 1. the inspection gait, simulated with the direct BEM on the problem's fine grid
    n = problem.verify.samples
    insp = inspection_for(problem, sur, centre=centre, swimmer=sw)
    insp_gait = simulate_gait(sw, insp, n)
    insp_costs = gait_costs(insp_gait.t, insp_gait.theta, insp_gait.dtheta, sur, insp.accelerations(n))
    say(f"inspection gait ({insp.kind}, {insp.params}): BEM pose {np.round(insp_gait.poses[-1], 6).tolist()}, "
        f"{problem.objective} cost {insp_costs[problem.objective]:.6g}")
    # 2. the optimal gait, seeded with the inspection gait too
    sol = _solve_optimal(problem, sur, insp, starts, workers, verbose, progress)
    # 3. everything is computed: write, as one output set (previous or new, never a mix)
    with output_set(out, "out_dir") as stage:
        paths_opt = {k: out / "optimal" / p.name for k, p in sol.export(stage / "optimal").items()}
        paths_insp = {k: out / "inspection" / p.name
                      for k, p in _write_inspection(stage / "inspection", problem, sur, insp, insp_gait, insp_costs).items()}
        bem_opt = Gait(sol.gait.t, sol.gait.theta, sol.gait.dtheta, sol.bem_poses)
        G_opt = _gait_summary(
            bem_opt, sol.costs, sw, sur, paths_opt["csv"],
            {"objective_value_nlp": sol.objective, "status": sol.status, "passed": sol.passed,
             "target_errors": sol.errors, "best_start": sol.best_start, "best_start_label": sol.label,
             "inspection_seed": sol.starts[0] if sol.starts else {}, "local_minima": len(sol.local_minima)},
            problem.verify.clearance_tol,
        )
        G_insp = _gait_summary(
            insp_gait, insp_costs, sw, sur, paths_insp["csv"],
            {"kind": insp.kind, "params": insp.params, "target_errors": sol.target_errors(insp_gait.poses[-1])},
            problem.verify.clearance_tol,
        )
        obj = problem.objective
        result = {
            "problem": problem.name,
            "source": problem.source,
            "objective": obj,
            "swimmer": sw.as_dict(),
            "target": problem.target.as_dict(),
            "optimal": G_opt,
            "inspection": G_insp,
            **_cost_check(G_opt, G_insp, obj),
            "command": "gaitopt " + " ".join(sys.argv[1:]) if sys.argv and "gaitopt" in sys.argv[0] else None,
            "wall_s": time.perf_counter() - t0,
        }
        fig = figure_png(comparison_figure(problem, sur, sol.gait.theta, insp_gait.theta, result))
        write_json(stage / "comparison.json", result)
        write_text(stage / "comparison.md", comparison_markdown(result))
        write_with(stage / "comparison.png", lambda tmp: tmp.write_bytes(fig))
    if result["cost_check"] == "FAILED":
        say(f"WARNING: the optimum costs more than the inspection gait under its own objective ({obj}): "
            f"{G_opt['cost'][obj]:.6g} > {G_insp['cost'][obj]:.6g}, although both meet the target")
    return result


def comparison_figure(problem, surrogate, theta_opt, theta_insp, result):
    """Both loops on the curvature map (gamma_omega for rotations, gamma_v for sideways moves)."""
    comp = "omega" if problem.target.beta else "v"
    fig = new_figure(1, 2 if comp == "v" else 1, size=(11.0, 5.6) if comp == "v" else (6.2, 5.8))
    axes = fig.axes
    curvature_map(axes[0], surrogate, comp, theta_max=problem.gait.theta_max, clearance=problem.swimmer.clearance)
    shape_loop(axes[0], theta_opt, color="k", label="optimal")
    shape_loop(axes[0], theta_insp, color="tab:green", label="inspection")
    if comp == "omega" and np.dot(np.mean(theta_opt, 0), np.mean(theta_insp, 0)) < 0:
        # mirror symmetry of the body: theta -> -theta flips gamma_omega, so the mirrored loop
        # traversed backwards turns the body the same way (and costs the same)
        shape_loop(axes[0], -np.asarray(theta_opt)[::-1], color="0.3", ls="--", lw=1.2, arrows=2,
                   label="optimal, mirrored and reversed (same beta)")
    axes[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=8, frameon=False)
    axes[0].set_title(f"{problem.name}: optimal (black) vs inspection (green)")
    if comp == "v":  # zoom on the sideways loops, with the zero contours of gamma_omega and gamma_u
        ax = axes[1]
        both = np.vstack([theta_opt, theta_insp])
        lo, hi = both.min(0), both.max(0)
        pad = 0.5 * max(hi - lo) + 0.05
        mid = 0.5 * (lo + hi)
        g1 = np.linspace(mid[0] - pad, mid[0] + pad, 121)
        g2 = np.linspace(mid[1] - pad, mid[1] + pad, 121)
        P = np.stack(np.meshgrid(g1, g2, indexing="ij"), -1)
        gam = surrogate.curvature(P)
        cs = ax.contourf(g1, g2, gam[..., 1].T, 30, cmap="RdBu_r")
        fig.colorbar(cs, ax=ax, shrink=0.8, label=r"$\gamma_v$")
        draw_zero_contour(ax, g1, g2, gam[..., 2], colors="tab:blue", linewidths=1.2)
        draw_zero_contour(ax, g1, g2, gam[..., 0], colors="m", linewidths=1.2)
        shape_loop(ax, theta_opt, color="k")
        shape_loop(ax, theta_insp, color="tab:green")
        ax.set_aspect("equal")
        ax.set_title(r"zoom: zero contours of $\gamma_\omega$ (blue), $\gamma_u$ (magenta)")
        ax.set_xlabel(r"$\theta_1$ (rad)")
        ax.set_ylabel(r"$\theta_2$ (rad)")
    return fig


def comparison_markdown(r: dict) -> str:
    """The comparison table (Markdown)."""
    o, i = r["optimal"], r["inspection"]
    sw = r["swimmer"]
    tgt = ", ".join(f"{k} = {v:.6g}" for k, v in r["target"].items())

    def row(name, f):
        return f"| {name} | {f(o)} | {f(i)} |"

    rows = [
        f"## {r['problem']}: optimal ({r['objective']}) vs curvature inspection",
        "",
        f"{sw['links']}-link body, {sw['hydrodynamics']} hydrodynamics; target {tgt}; period {o['period']:.6g}; "
        f"inspection gait: {i['kind']} {_fmt_params(i['params'])}.",
        "",
        "| | optimal | inspection |",
        "|---|---:|---:|",
        row("achieved x (BEM)", lambda g: f"{g['achieved_bem'][0]:.5g}"),
        row("achieved y (BEM)", lambda g: f"{g['achieved_bem'][1]:.5g}"),
        row("achieved beta (BEM, rad)", lambda g: f"{g['achieved_bem'][2]:.5g}"),
        row("cost: path  int abs(theta')^2 dt", lambda g: f"{g['cost']['path']:.5g}"),
        row("cost: energy  int theta'^T M_r theta' dt", lambda g: f"{g['cost']['energy']:.5g}"),
        row("cost: torque  int abs(tau)^2 dt", lambda g: f"{g['cost']['torque']:.5g}"),
        row("largest joint angle abs(theta) (rad)", lambda g: f"{g['max_abs_theta']:.4g}"),
        row(f"closest approach of links (clearance {o['clearance_required']:.3g})", lambda g: f"{g['min_clearance']:.4g}"),
        row("loop length in shape space (rad)", lambda g: f"{g['loop_length']:.4g}"),
        row("loop area (rad^2, ccw > 0)", lambda g: f"{g['loop_area']:.4g}"),
        row("enclosed gamma_omega (eq. 3.5)", lambda g: f"{g['enclosed_curvature']['omega']:.5g}"),
        "",
        "Cost ratio optimal / inspection: "
        + ", ".join(f"{k} {v:.3f}" for k, v in r["cost_ratio_optimal_over_inspection"].items())
        + f". Optimal no costlier under its own objective ({r['objective']}): {'yes' if r['optimal_not_costlier'] else 'no'}"
        + f" (check: {r['cost_check']}).",
        "",
    ]
    return "\n".join(rows)


def _fmt_params(p: dict) -> str:
    parts = []
    for k, v in p.items():
        if isinstance(v, float):
            parts.append(f"{k} = {v:.4g}")
        elif isinstance(v, list):
            parts.append(f"{k} = ({', '.join(f'{x:.4g}' for x in v)})")
        else:
            parts.append(f"{k} = {v}")
    return "(" + ", ".join(parts) + ")"

"""Optimal gait versus curvature-inspection gait for the same target: ``gaitopt compare``.

For a problem file with a pure rotation target (``beta``) or a sideways target (``y``, with ``x``
and ``beta`` zero or free) on a closed loop, :func:`compare_problem`

1. designs the matching inspection gait at the problem's period (:mod:`gaitopt.inspection.gaits`): a
   circle about a centre (default (-1.5, 1.5), the paper's (4.6)), or, when the problem's loop
   starts at the straight shape, the loop from straight (Fig. 7); for ``y`` a small circle about
   a zero of ``(gamma_omega, gamma_u)`` whose radius is refined on the surrogate to meet ``y``;
2. solves the optimal gait (:func:`gaitopt.optimal.ocp.solve_problem`), seeded with the inspection gait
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

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from gaitopt.errors import UserError
from gaitopt.inspection import gaits

#: relative slack when checking that the optimum costs no more than the inspection gait
COST_SLACK = 1e-3
COMPONENT_NAMES = ("x", "y", "beta")


class NotConverged(RuntimeError):
    """No start of the optimal-gait solve converged (``gaitopt compare`` exits with status 1)."""


def inspection_for(problem, surrogate, centre=None, swimmer=None) -> gaits.LoopGait:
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
                raise UserError("--centre: not used when the problem's loop starts straight (gait.start = [0, 0])")
            return gaits.rotation_gait_from_straight(surrogate, tgt.beta, **opts)
        return gaits.circle_rotation_gait(surrogate, tgt.beta, centre=(-1.5, 1.5) if centre is None else centre, **opts)
    if nonzero == {"y"}:
        if g.start is not None:
            raise UserError(f"{src}: gait.start = {list(g.start)}: the sideways inspection gait is a circle about a "
                            "zero-curvature point; remove gait.start")
        return gaits.sideways_gait(surrogate, tgt.y, refine=True, **opts)
    raise UserError(
        f"{src}: target = {tgt.as_dict()}: compare supports a net rotation (beta) or a sideways move (y), with the "
        "other components zero or free"
    )


def loop_geometry(surrogate, theta: np.ndarray) -> dict:
    """Length and signed area of a closed shape loop (n, 2), and the curvature it encloses."""
    th = np.asarray(theta, dtype=float)
    if not np.allclose(th[0], th[-1], atol=1e-9):
        th = np.vstack([th, th[:1]])
    seg = np.diff(th, axis=0)
    x, y = th[:-1, 0], th[:-1, 1]
    area = 0.5 * float(np.sum(x * seg[:, 1] - y * seg[:, 0]))  # shoelace, ccw positive
    enclosed = gaits.enclosed_curvatures(surrogate, th[:-1])
    return {
        "loop_length": float(np.sum(np.linalg.norm(seg, axis=1))),
        "loop_area": area,
        "enclosed_curvature": enclosed,
        "predicted_beta": -enclosed["omega"],  # Theorem 3.1, eq. (3.5)
    }


def _gait_summary(gait, costs: dict, swimmer, surrogate, csv_path: Path, extra: dict, clearance_tol: float) -> dict:
    gaps = np.array([swimmer.min_distance(th) for th in gait.theta])
    k = int(np.argmin(gaps))
    return {
        "achieved_bem": gait.poses[-1].tolist(),
        "cost": {name: float(costs[name]) for name in ("path", "energy", "torque")},
        "period": float(gait.t[-1] - gait.t[0]),
        "max_abs_theta": float(np.max(np.abs(gait.theta))),
        "min_clearance": float(gaps[k]),
        "min_clearance_theta": gait.theta[k].tolist(),
        "clearance_required": float(swimmer.clearance),
        "clearance_ok": bool(gaps[k] >= swimmer.clearance * (1.0 - clearance_tol)),
        "gait_csv": str(csv_path),
        **loop_geometry(surrogate, gait.theta),
        **extra,
    }


def compare_problem(problem, out_dir, surrogate=None, starts=None, workers=None, verbose=False, centre=None,
                    progress=print) -> dict:
    """Solve ``problem``, design its inspection gait, compare them and write the outputs.

    Returns the ``comparison.json`` dictionary.  Nothing is written until both gaits are
    computed; every file is written atomically.

    Examples
    --------
    >>> from gaitopt.optimal.problem import load_problem
    >>> res = compare_problem(load_problem("problems/rotate_pi4.toml"), "results/compare_rotate_pi4")  # doctest: +SKIP
    >>> res["optimal"]["cost"]["path"] <= res["inspection"]["cost"]["path"]  # doctest: +SKIP
    True
    """
    from gaitopt.io.atomic import write_json, write_text, write_with
    from gaitopt.io.gaitfile import Gait, write_gait
    from gaitopt.optimal.objectives import gait_costs
    from gaitopt.optimal.ocp import default_surrogate, solve_problem
    from gaitopt.plotting.plots import figure_png

    say = progress or (lambda s: None)
    t0 = time.perf_counter()
    sw = problem.swimmer
    sur = default_surrogate(problem) if surrogate is None else surrogate
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a folder")

    # 1. the inspection gait, simulated with the direct BEM on the problem's fine grid
    n = problem.verify.samples
    insp = inspection_for(problem, sur, centre=centre, swimmer=sw)
    insp_gait = gaits.simulate_gait(sw, insp, n)
    insp_costs = gait_costs(insp_gait.t, insp_gait.theta, insp_gait.dtheta, sur, insp.accelerations(n))
    say(f"inspection gait ({insp.kind}, {insp.params}): BEM pose {np.round(insp_gait.poses[-1], 6).tolist()}, "
        f"{problem.objective} cost {insp_costs[problem.objective]:.6g}")

    # 2. the optimal gait, seeded with the inspection gait too
    t_s, th_s, _ = insp.samples(201)
    sol = solve_problem(problem, sur, starts=starts, workers=workers, verbose=verbose, initial_guesses=[(t_s, th_s)],
                        progress=progress)
    if not sol.success:
        raise NotConverged(f"{problem.name}: no start converged: {sol.status}: {sol.explanation}")
    # the optimum presses against the clearance; the BEM accepts shapes down to the problem's
    # verification allowance (verify.clearance_tol) -- Swimmer.connection rejects anything closer
    # than its own clearance, so simulate with the allowance as that clearance
    allowance = sw.clearance * (1.0 - problem.verify.clearance_tol)
    sol.verify(sw.with_(clearance=allowance))
    opt_costs = sol.costs
    seeded = sol.starts[0] if sol.starts else {}

    # 3. everything is computed: write
    paths_opt = sol.export(out / "optimal")
    info_insp = {
        "source": "inspection",
        "problem": problem.as_dict(),
        "swimmer": gaits.swimmer_info(sw),
        "design": insp.design,
        "params": insp.params,
        "kind": insp.kind,
        "achieved_bem": insp_gait.poses[-1].tolist(),
        "costs": insp_costs,
    }
    paths_insp = write_gait(out / "inspection", insp_gait, info_insp)
    fig_insp = figure_png(_gait_fig(insp_gait, sw, sur, problem, f"inspection gait ({insp.kind})"))
    write_with(out / "inspection" / "gait.png", lambda tmp: tmp.write_bytes(fig_insp))

    bem_opt = Gait(sol.gait.t, sol.gait.theta, sol.gait.dtheta, sol.bem_poses)
    G_opt = _gait_summary(
        bem_opt, opt_costs, sw, sur, paths_opt["csv"],
        {"objective_value_nlp": sol.objective, "status": sol.status, "passed": sol.passed,
         "target_errors": sol.errors, "best_start": sol.best_start, "best_start_label": sol.label,
         "inspection_seed": seeded, "local_minima": len(sol.local_minima)},
        problem.verify.clearance_tol,
    )
    G_insp = _gait_summary(
        insp_gait, insp_costs, sw, sur, paths_insp["csv"],
        {"kind": insp.kind, "params": insp.params, "target_errors": sol.target_errors(insp_gait.poses[-1])},
        problem.verify.clearance_tol,
    )
    obj = problem.objective
    ratio = {k: G_opt["cost"][k] / G_insp["cost"][k] for k in G_opt["cost"]}
    not_costlier = bool(G_opt["cost"][obj] <= G_insp["cost"][obj] * (1.0 + COST_SLACK))
    # the optimum can only be required to beat gaits that solve the same problem: an inspection
    # gait whose parasitic motion misses a targeted component (sideways: x, beta) is not one
    feasible = bool(G_insp["target_errors"]["target_met"])
    if feasible:
        cost_check = "passed" if not_costlier else "FAILED"
    else:
        cost_check = "not applicable: the inspection gait misses the target (" + ", ".join(
            f"{k} {v:.3g}" for k, v in G_insp["target_errors"].items() if k.endswith("_error")) + ")"
    result = {
        "problem": problem.name,
        "source": problem.source,
        "objective": obj,
        "swimmer": gaits.swimmer_info(sw),
        "target": problem.target.as_dict(),
        "optimal": G_opt,
        "inspection": G_insp,
        "cost_ratio_optimal_over_inspection": ratio,
        "optimal_not_costlier": not_costlier,
        "inspection_meets_target": feasible,
        "cost_check": cost_check,
        "command": "gaitopt " + " ".join(sys.argv[1:]) if sys.argv and "gaitopt" in sys.argv[0] else None,
        "wall_s": time.perf_counter() - t0,
    }
    fig = figure_png(comparison_figure(problem, sur, sol.gait.theta, insp_gait.theta, result))
    write_json(out / "comparison.json", result)
    write_text(out / "comparison.md", comparison_markdown(result))
    write_with(out / "comparison.png", lambda tmp: tmp.write_bytes(fig))
    if cost_check == "FAILED":
        say(f"WARNING: the optimum costs more than the inspection gait under its own objective ({obj}): "
            f"{G_opt['cost'][obj]:.6g} > {G_insp['cost'][obj]:.6g}, although both meet the target")
    return result


def _gait_fig(gait, swimmer, surrogate, problem, title):
    from gaitopt.plotting.plots import gait_figure

    comp = "omega" if problem.target.beta else "v"
    return gait_figure(gait, swimmer, surrogate, title=title, component=comp, theta_max=problem.gait.theta_max)


def comparison_figure(problem, surrogate, theta_opt, theta_insp, result):
    """Both loops on the curvature map (gamma_omega for rotations, gamma_v for sideways moves)."""
    from gaitopt.plotting.plots import curvature_map, new_figure, shape_loop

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
        ax.contour(g1, g2, gam[..., 2].T, [0.0], colors="tab:blue", linewidths=1.2)
        ax.contour(g1, g2, gam[..., 0].T, [0.0], colors="m", linewidths=1.2)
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


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
def _cmd_compare(args: argparse.Namespace) -> int:
    from gaitopt.optimal.problem import load_problem

    problem = load_problem(args.problem)
    out = Path(args.out) if args.out else Path("results") / f"compare_{problem.name}"
    try:
        res = compare_problem(problem, out, starts=args.starts, workers=args.workers, verbose=args.verbose,
                              centre=args.centre)
    except NotConverged as err:
        print(f"gaitopt: compare: {err}", file=sys.stderr)
        return 1
    o, i = res["optimal"], res["inspection"]
    obj = res["objective"]
    print(f"optimal:    BEM pose {np.round(o['achieved_bem'], 5).tolist()}, {obj} cost {o['cost'][obj]:.6g}")
    print(f"inspection: BEM pose {np.round(i['achieved_bem'], 5).tolist()}, {obj} cost {i['cost'][obj]:.6g}")
    print(f"wrote comparison.json, comparison.md, comparison.png, optimal/, inspection/ to {out}/")
    if res["cost_check"] == "FAILED":
        print(f"gaitopt: compare: the optimum costs more than the inspection gait under {obj}", file=sys.stderr)
        return 3
    return 0


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a positive integer is allowed")
    return v


def register_cli(subparsers) -> None:
    """Add ``gaitopt compare PROBLEM.toml [--out DIR] [--starts N] [--workers N] [--centre C1 C2] [--verbose]``."""
    p = subparsers.add_parser(
        "compare",
        help="optimal gait vs the curvature-inspection gait for the same target (costs, motion, clearance)",
        description="Solve a problem file, design the curvature-inspection gait for the same target and period, "
        "re-simulate both with the direct BEM and tabulate them (comparison.json/md/png). Exit 0 ok, 1 not converged, "
        "2 bad input, 3 the optimum costs more than an inspection gait that meets the same target.",
    )
    p.add_argument("problem", help="problem file (TOML) with a rotation (beta) or sideways (y) target")
    p.add_argument("--out", help="output folder (default results/compare_<problem name>/)")
    p.add_argument("--starts", type=_positive_int, help="multistart loops besides the inspection seed (default: solver.starts)")
    p.add_argument("--workers", type=_positive_int, help="worker processes (default: min(starts, CPUs))")
    p.add_argument("--centre", "--center", nargs=2, type=float, default=None, metavar=("TH1", "TH2"),
                   help="centre of the inspection circle for rotations (default -1.5 1.5)")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's raw output")
    p.set_defaults(func=_cmd_compare)


"""Parts 3 and 4: our IPOPT collocation against the Fourier-SQP baseline, and how the solve scales.

Part 3, per problem file (``problems/{rotate_pi4,sideways,segment}.toml``), side by side in one
process on the same surrogate (the shipped table's) and from the **same start**: the first
seeded initial loop of :func:`gaitopt.optimal.guesses.initial_loops`, turned into the NLP start vector by
:meth:`GaitOCP.guess` (which picks the traversal direction and phase); the baseline starts from
the 4-harmonic least-squares fit of that same shape path.

* time to solution: ours = building the NLP and the IPOPT solver + one IPOPT solve (a fresh
  :class:`~gaitopt.optimal.nlp.GaitOCP` per run, so nothing is cached between runs); baseline = one
  SLSQP run (its set-up is negligible).  Median of ``repeats`` runs, alternating the two;
* cost: each method's objective (both exact for the path effort: Gauss quadrature of the
  piecewise polynomial, resp. the closed form of the Fourier series), and the common fine-grid
  Simpson evaluation (:func:`gaitopt.optimal.objectives.gait_costs`) as a cross-check;
* target error after re-simulation with the direct BEM (not the surrogate): both gaits sampled
  on the problem's fine grid and integrated by :func:`gaitopt.physics.motion` exactly as
  :meth:`gaitopt.optimal.solution.Solution.verify` does, errors by
  :meth:`~gaitopt.optimal.solution.Solution.target_errors` (rotation in radians, displacement relative);
  ``target_error`` is the larger of the two;
* model evaluations: for ours IPOPT's counts of NLP function / derivative calls, each of which
  evaluates the spline surrogate at all ``N d`` collocation points; for the baseline the number
  of forward simulations, each ``2 steps + 1`` surrogate evaluations.

Part 4: build + solve time of ``rotate_pi4`` against the number of collocation intervals, and
against the table resolution: the shipped table (base grid + refinement patches), its base grid
alone, and the base grid subsampled by 2 and 4 (coarser tables from exactly the same samples, the
same pair-distance functions); the BEM target error shows what a coarser surrogate costs in accuracy.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np
from _common import ROOT, shipped_table
from fourier_sqp import FourierGait, FourierSQP

from gaitopt.optimal.guesses import initial_loops
from gaitopt.optimal.multistart import solution_from_raw
from gaitopt.optimal.nlp import GaitOCP
from gaitopt.optimal.objectives import gait_costs
from gaitopt.optimal.problem import load_problem
from gaitopt.physics.motion import simulate
from gaitopt.physics.swimmer import InvalidShapeError
from gaitopt.surrogate.splines import Surrogate

PROBLEMS = ["rotate_pi4", "sideways", "segment"]
INTERVALS_FULL = [50, 100, 200, 400]
INTERVALS_QUICK = [20]
#: table variants: 0 = the shipped table (base grid + refinement patches), k >= 1 = its base grid
#: only, every k-th line
SUBSAMPLE_FULL = [0, 1, 2, 4]
SUBSAMPLE_QUICK = [2]
#: goal of issue 8: at least 10x faster than Fourier-SQP at equal or lower cost
GOAL_SPEEDUP = 10.0


def load(name: str):
    return load_problem(ROOT / "problems" / f"{name}.toml")


def common_start(problem, surrogate):
    """The NLP start vector and the Fourier fit of the same shape path."""
    guess = initial_loops(problem, surrogate, 1)[0]
    ocp = GaitOCP(problem, surrogate)
    w0, _ = ocp.guess(guess)
    T = problem.gait.period
    t = np.linspace(0.0, T, 512, endpoint=False)
    th = ocp.trajectory(w0).theta(t)
    fit = FourierGait.fit(t, th, T)
    residual = float(np.max(np.abs(fit.theta(t) - th)))
    return w0, fit, residual


def _ipopt_counts(ocp: GaitOCP) -> dict:
    if ocp.solver is None:  # the call counts are only in the IPOPT solver's stats
        return {}
    stats = ocp.solver.stats()
    return {k[len("n_call_"):]: int(v) for k, v in stats.items() if k.startswith("n_call_nlp")}


def solve_ours(problem, surrogate, w0) -> dict:
    """Build a fresh OCP and solve it once from ``w0``; timings, counts and the Solution."""
    c0 = time.process_time()
    t0 = time.perf_counter()
    ocp = GaitOCP(problem, surrogate)
    ocp.build()
    t1 = time.perf_counter()
    raw = ocp.solve_raw(w0, ocp.parameters())
    t2 = time.perf_counter()
    cpu = time.process_time() - c0
    counts = _ipopt_counts(ocp)
    points = problem.gait.intervals * problem.gait.degree
    spline_calls = sum(counts.get(k, 0) for k in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l"))
    return {
        "total_s": t2 - t0,
        "cpu_s": cpu,
        "build_s": t1 - t0,
        "solve_s": t2 - t1,
        "raw": raw,
        "ocp": ocp,
        "calls": counts,
        "model_evaluations": spline_calls,
        "connection_points": spline_calls * points,
    }


def baseline_for(problem, surrogate) -> FourierSQP:
    g = problem.gait
    if g.closed:
        start = g.start
    else:
        if g.start is None or g.end is None or not np.allclose(g.start, g.end):
            raise ValueError(f"{problem.name}: a Fourier (periodic) gait needs start == end for an open segment")
        start = g.start
    tgt = problem.target.vector()
    return FourierSQP(
        surrogate,
        g.period,
        {i: tgt[i] for i in problem.target.components},
        objective=problem.objective,
        start_shape=start,
        bounds=([-g.theta_max] * 2, [g.theta_max] * 2),
        rate_max=g.rate_max,
        distance=surrogate.distances,
        # the same margin as the NLP: d >= clearance (1 + clearance_safety) at the imposed points
        clearance=float(problem.swimmer.clearance) * (1.0 + getattr(g, "clearance_safety", 0.0)),
    )


def bem_check(problem, sol, theta_fn, rtol: float) -> dict:
    """Re-simulate a gait with the direct BEM on the problem's fine grid; errors and exact gap.

    The simulation runs with clearance 0 (only overlap is refused): a gait pressed against the
    clearance constraint may dip below it by rounding, and the gap is reported separately.
    """
    sw = problem.swimmer
    t = np.linspace(0.0, problem.gait.period, problem.verify.samples)
    th = theta_fn(t)
    if problem.gait.closed:
        th[-1] = th[0]
    t0 = time.perf_counter()
    gaps = sw.min_distances(th)
    try:
        poses = simulate(sw.with_(clearance=0.0), t, th, rtol=rtol)
    except InvalidShapeError as err:  # the gait makes links overlap: no physics to compare with
        return {"achieved": None, "errors": {}, "target_error": float("nan"), "min_gap": float(gaps.min()),
                "clearance": float(sw.clearance), "simulate_s": time.perf_counter() - t0, "failed": str(err)}
    errs = sol.target_errors(poses[-1])
    return {
        "achieved": poses[-1].tolist(),
        "errors": errs,
        "target_error": max(errs.get("rotation_error", 0.0), errs.get("displacement_error", 0.0)),
        "min_gap": float(gaps.min()),
        "clearance": float(sw.clearance),
        "simulate_s": time.perf_counter() - t0,
    }


def surrogate_dip(problem, surrogate, theta_fn, samples: int = 2001) -> float:
    """Largest dip of the smooth (surrogate) pair distances below the clearance on a fine grid (>= 0)."""
    th = theta_fn(np.linspace(0.0, problem.gait.period, samples))
    return float(max(0.0, problem.swimmer.clearance - np.min(surrogate.distances(th))))


def accepted(problem, bem: dict) -> bool:
    """Passes the verification of :meth:`gaitopt.optimal.solution.Solution.verify`: BEM target within the
    [verify] tolerances and the exact gap at least ``clearance (1 - clearance_tol)``."""
    v = problem.verify
    e = bem["errors"]
    if bem.get("failed") or not e:
        return False
    ok = e.get("rotation_error", 0.0) <= v.rotation_tol and e.get("displacement_error", 0.0) <= v.displacement_tol
    return bool(ok and bem["min_gap"] >= bem["clearance"] * (1.0 - v.clearance_tol))


def compare(problem, repeats: int, rtol: float, surrogate=None, log=print) -> dict:
    """Our solver against the baseline on one problem (a loaded problem file)."""
    name = problem.name
    sur = shipped_table(problem.swimmer).surrogate() if surrogate is None else surrogate
    w0, fit, fit_res = common_start(problem, sur)
    base = baseline_for(problem, sur)
    ours_runs, base_runs = [], []
    for _ in range(repeats):  # alternate, so that load changes hit both alike
        ours_runs.append(solve_ours(problem, sur, w0))
        base_runs.append(base.solve(fit))
    o, b = ours_runs[-1], base_runs[-1]
    ours_s = statistics.median(r["total_s"] for r in ours_runs)
    ours_solve_s = statistics.median(r["solve_s"] for r in ours_runs)
    base_s = statistics.median(r.wall_s for r in base_runs)
    sol = solution_from_raw(o["ocp"], o["raw"])
    T = problem.gait.period
    tf = np.linspace(0.0, T, 4001)
    ours_check = gait_costs(tf, sol.trajectory.theta(tf), sol.trajectory.dtheta(tf), sur)[problem.objective]
    base_check = gait_costs(tf, b.gait.theta(tf), b.gait.dtheta(tf), sur)[problem.objective]
    ours_bem = bem_check(problem, sol, sol.trajectory.theta, rtol)
    base_bem = bem_check(problem, sol, b.gait.theta, rtol)
    tgt = np.array(problem.target.vector())
    comps = list(problem.target.components)
    base_sur_err = sol.target_errors(b.motion)
    row = {
        "problem": name,
        "objective": problem.objective,
        "target": problem.target.as_dict(),
        "intervals": problem.gait.intervals,
        "degree": problem.gait.degree,
        "ours_s": ours_s,
        "ours_solve_only_s": ours_solve_s,
        "ours_build_s": statistics.median(r["build_s"] for r in ours_runs),
        "baseline_s": base_s,
        "speedup": base_s / ours_s,
        "speedup_solve_only": base_s / ours_solve_s,
        "ours_cpu_s": statistics.median(r["cpu_s"] for r in ours_runs),
        "baseline_cpu_s": statistics.median(r.cpu_s for r in base_runs),
        "speedup_cpu": statistics.median(r.cpu_s for r in base_runs) / statistics.median(r["cpu_s"] for r in ours_runs),
        "ours_cost": o["raw"]["objective"],
        "baseline_cost": b.cost,
        "cost_ratio_baseline_over_ours": b.cost / o["raw"]["objective"],
        "ours_cost_fine_grid": ours_check,
        "baseline_cost_fine_grid": base_check,
        "ours_target_error": ours_bem["target_error"],
        "baseline_target_error": base_bem["target_error"],
        "ours_bem": ours_bem,
        "baseline_bem": base_bem,
        "ours_passed": accepted(problem, ours_bem) and o["raw"]["success"],
        "baseline_passed": accepted(problem, base_bem) and b.success,
        "ours_status": o["raw"]["status"],
        "ours_iterations": o["raw"]["iterations"],
        "ours_constraint_violation": o["raw"]["constraint_violation"],
        "ours_model_evaluations": o["model_evaluations"],
        "ours_connection_points": o["connection_points"],
        "ours_ipopt_calls": o["calls"],
        "baseline_status": b.status,
        "baseline_success": b.success,
        "baseline_iterations": b.iterations,
        "baseline_model_evaluations": b.simulations,
        "baseline_connection_points": b.connection_evaluations,
        "baseline_surrogate_target_error": max(base_sur_err.get("rotation_error", 0.0),
                                               base_sur_err.get("displacement_error", 0.0)),
        "baseline_surrogate_motion_residual": float(np.max(np.abs(b.motion[comps] - tgt[comps]))),
        "baseline_min_surrogate_clearance": b.min_clearance,
        "start_fourier_fit_residual": fit_res,
        "runs": repeats,
        "ours_runs_s": [r["total_s"] for r in ours_runs],
        "baseline_runs_s": [r.wall_s for r in base_runs],
    }
    log(
        f"  {name}: ours {ours_s:.3f} s (solve {ours_solve_s:.3f}), J={row['ours_cost']:.6g}, BEM err "
        f"{row['ours_target_error']:.1e} | Fourier-SQP {base_s:.3f} s, J={b.cost:.6g}, BEM err "
        f"{row['baseline_target_error']:.1e}, {b.status} | speedup {row['speedup']:.1f}x"
    )
    return row


def multistart(problem, starts: int, rtol: float | None, surrogate=None, log=print) -> dict:
    """Best of the same ``starts`` seeded initial loops for both methods (serial, one run each).

    ``rtol`` None skips the BEM re-simulation of the two best gaits."""
    sur = shipped_table(problem.swimmer).surrogate() if surrogate is None else surrogate
    loops = initial_loops(problem, sur, starts)
    probe = GaitOCP(problem, sur)
    T = problem.gait.period
    t = np.linspace(0.0, T, 512, endpoint=False)
    w0s = [probe.guess(g)[0] for g in loops]
    fits = [FourierGait.fit(t, probe.trajectory(w).theta(t), T) for w in w0s]
    base = baseline_for(problem, sur)
    tgt = np.array(problem.target.vector())
    comps = list(problem.target.components)

    t0 = time.perf_counter()
    ocp = GaitOCP(problem, sur)
    ocp.build()
    p = ocp.parameters()
    ours = [ocp.solve_raw(w, p) for w in w0s]
    ours_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    bases = [base.solve(f) for f in fits]
    base_s = time.perf_counter() - t0

    # converged, for both alike: the solver reports success, the target is met on the surrogate, and
    # the smooth clearance holds on a fine grid within the verification tolerance (both methods
    # impose it at discrete times only)
    dip = problem.verify.clearance_tol * float(problem.swimmer.clearance)
    ok_ours = [i for i, r in enumerate(ours) if r["success"]
               and surrogate_dip(problem, sur, ocp.trajectory(r["w"]).theta) <= dip]
    ok_base = [i for i, r in enumerate(bases) if r.success and np.max(np.abs(r.motion[comps] - tgt[comps])) < 1e-6
               and surrogate_dip(problem, sur, r.gait.theta) <= dip]
    out = {
        "starts": starts,
        "ours_s": ours_s,
        "baseline_s": base_s,
        "speedup": base_s / ours_s,
        "ours_converged": len(ok_ours),
        "baseline_converged": len(ok_base),
        "ours_costs": [r["objective"] if r["success"] else None for r in ours],
        "baseline_costs": [r.cost if i in ok_base else None for i, r in enumerate(bases)],
    }
    sol_ref = None
    if ok_ours:
        i = min(ok_ours, key=lambda k: ours[k]["objective"])
        sol_ref = solution_from_raw(ocp, ours[i])
        out["ours_best_cost"] = ours[i]["objective"]
        if rtol is not None:
            out["ours_best_target_error"] = bem_check(problem, sol_ref, sol_ref.trajectory.theta, rtol)["target_error"]
    if ok_base:
        j = min(ok_base, key=lambda k: bases[k].cost)
        out["baseline_best_cost"] = bases[j].cost
        if sol_ref is not None and rtol is not None:
            out["baseline_best_target_error"] = bem_check(problem, sol_ref, bases[j].gait.theta, rtol)["target_error"]
    log(f"  {problem.name} multistart x{starts}: ours {ours_s:.2f} s, best J={out.get('ours_best_cost')} "
        f"({len(ok_ours)} ok) | Fourier-SQP {base_s:.2f} s, best J={out.get('baseline_best_cost')} ({len(ok_base)} ok)")
    return out


def subsampled_surrogate(table, k: int) -> Surrogate:
    """The surrogate of ``table``'s base grid on every ``k``-th grid line (end lines kept), without
    the refinement patches; the same pair-distance functions as the full table."""
    full = table.surrogate()
    dist = table.pair_distances()

    def idx(n):
        i = list(range(0, n, k))
        return i if i[-1] == n - 1 else i + [n - 1]

    i1, i2 = idx(len(table.theta1)), idx(len(table.theta2))
    sel = np.ix_(i1, i2)
    return Surrogate(
        np.asarray(table.theta1)[i1],
        np.asarray(table.theta2)[i2],
        np.asarray(table.A)[sel],
        np.asarray(table.gamma)[sel],
        np.asarray(table.metric)[sel],
        distance=dist,
        distance_casadi=dist.casadi(),
        clearance=full.clearance_required,
    )


def scaling(quick: bool, repeats: int, rtol: float | None, log=print) -> dict:
    """Solve time of rotate_pi4 against intervals and against the table resolution.

    ``rtol`` None skips the BEM re-simulation of the table-resolution runs."""
    problem = load("rotate_pi4")
    table = shipped_table(problem.swimmer)
    sur = table.surrogate()
    guess = initial_loops(problem, sur, 1)[0]
    rows_n = []
    for N in INTERVALS_QUICK if quick else INTERVALS_FULL:
        pr = replace(problem, gait=replace(problem.gait, intervals=N))
        w0, _ = GaitOCP(pr, sur).guess(guess)
        runs = [solve_ours(pr, sur, w0) for _ in range(repeats)]
        r = runs[-1]
        rows_n.append({
            "intervals": N,
            "variables": int(w0.size),
            "total_s": statistics.median(x["total_s"] for x in runs),
            "build_s": statistics.median(x["build_s"] for x in runs),
            "solve_s": statistics.median(x["solve_s"] for x in runs),
            "iterations": r["raw"]["iterations"],
            "status": r["raw"]["status"],
            "cost": r["raw"]["objective"],
        })
        log(f"  N={N}: {rows_n[-1]['total_s']:.3f} s ({rows_n[-1]['iterations']} it, J={rows_n[-1]['cost']:.6g})")
    rows_t = []
    for k in SUBSAMPLE_QUICK if quick else SUBSAMPLE_FULL:
        s = sur if k == 0 else subsampled_surrogate(table, k)
        w0, _ = GaitOCP(problem, s).guess(guess)
        runs = [solve_ours(problem, s, w0) for _ in range(repeats)]
        r = runs[-1]
        sol = solution_from_raw(r["ocp"], r["raw"])
        bem = bem_check(problem, sol, sol.trajectory.theta, rtol) if rtol is not None else {"target_error": None}
        rows_t.append({
            "subsample": k,
            "variant": {0: "shipped (base grid + patches)", 1: "base grid only"}.get(k, f"base grid, every {k}th line"
                                                                               .replace("2th", "2nd")),
            "patches": len(getattr(s, "patches", []) or []),
            "step": float(s.theta1[1] - s.theta1[0]),
            "grid": [len(s.theta1), len(s.theta2)],
            "total_s": statistics.median(x["total_s"] for x in runs),
            "solve_s": statistics.median(x["solve_s"] for x in runs),
            "iterations": r["raw"]["iterations"],
            "status": r["raw"]["status"],
            "cost": r["raw"]["objective"],
            "bem_target_error": bem["target_error"],
        })
        log(f"  table step {rows_t[-1]['step']:.4g}: {rows_t[-1]['total_s']:.3f} s, BEM err {bem['target_error']}")
    return {"problem": "rotate_pi4", "intervals": rows_n, "table_resolution": rows_t}


def run(quick: bool = False, log=print) -> dict:
    repeats = 1 if quick else 3
    # BEM re-simulation tolerance: at 1e-8 the reported target errors are good to ~2e-7 (rotate_pi4
    # against rtol 1e-10), far below the verification tolerances of 1e-3, at a third of the cost
    rtol = 1e-6 if quick else 1e-8
    names = PROBLEMS[:1] if quick else PROBLEMS
    rows = [compare(load(n), repeats, rtol, log=log) for n in names]
    for r in rows:
        pr = load(r["problem"])
        r["multistart"] = multistart(pr, 2 if quick else pr.solver.starts, None if quick else rtol, log=log)
    goal_rows = [
        {
            "problem": r["problem"],
            "speedup": r["speedup"],
            "cost_ok": r["ours_cost"] <= r["baseline_cost"] * (1.0 + 1e-6),
            "ours_passed": r["ours_passed"],
            "baseline_passed": r["baseline_passed"],
            "met": bool(r["speedup"] >= GOAL_SPEEDUP and r["ours_cost"] <= r["baseline_cost"] * (1.0 + 1e-6)
                        and r["ours_passed"]),
        }
        for r in rows
    ]
    goal = {"target_speedup": GOAL_SPEEDUP, "per_problem": goal_rows, "met": all(g["met"] for g in goal_rows)}
    log("  scaling:")
    scale = scaling(quick, repeats, None if quick else rtol, log=log)
    return {"rows": rows, "goal": goal, "scaling": scale, "repeats": repeats, "bem_rtol": rtol}

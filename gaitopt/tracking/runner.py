"""Running a tracking problem: both methods simulated with the BEM, the limits sweep, and the output files.

:func:`solve_track` fits the gait family (:mod:`gaitopt.tracking.family`) with the problem's
surrogate, plans the adiabatic shape path, runs the optimal tracker
(:mod:`gaitopt.tracking.tracker`) from it, and simulates each method's shape path with the direct
BEM (:func:`run_method`).  :func:`write_outputs` writes tracking.json, the gait files, body paths,
fit.json, figures and GIFs; :func:`sweep_limits` and :func:`write_limits` measure the adiabatic
method on scaled copies of the path.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gaitopt.errors import UserError, config_error
from gaitopt.io.atomic import output_set, write_csv, write_json, write_text
from gaitopt.io.gaitfile import Gait, write_gait
from gaitopt.optimal.export import export_info, world_link_poses
from gaitopt.physics.motion import ShapePath
from gaitopt.physics.swimmer import Swimmer
from gaitopt.surrogate.sampled import sampled_surrogate
from gaitopt.surrogate.splines import Surrogate
from gaitopt.surrogate.store import surrogate_for
from gaitopt.surrogate.table import table_key
from gaitopt.tracking.family import AdiabaticPlan, FamilyFit, GaitFamily, fit_family, plan_adiabatic
from gaitopt.tracking.metrics import simulate_piecewise, tracking_metrics
from gaitopt.tracking.optimal_family import fit_optimal_family
from gaitopt.tracking.paths import DesiredPath
from gaitopt.tracking.problem import TrackProblem
from gaitopt.tracking.tracker import track_optimal

#: the columns of limits.csv, in order
LIMIT_KEYS = ("scale", "min_radius", "length", "cycles", "delta_mean", "delta_over_radius", "saturated_fraction",
              "max_error", "rms_error", "max_time_error", "rms_time_error", "final_error", "max_heading_error",
              "rms_heading_error", "effort", "min_clearance")


@dataclass
class MethodResult:
    """One method's tracking run on the output grid: shapes, rates, BEM poses, metrics."""

    name: str
    t: NDArray
    theta: NDArray
    dtheta: NDArray
    poses: NDArray
    metrics: dict
    info: dict

    @property
    def centroid(self) -> NDArray:
        return self.info["_centroid"]


def run_method(
    name: str, path: DesiredPath, swimmer: Swimmer, shape: ShapePath, start: NDArray, t: NDArray, window: float,
    model=None, rtol: float = 1e-8, predicted_model=None, breaks: ArrayLike = (),
) -> MethodResult:
    """Simulate ``shape`` from ``start`` with ``model`` (default: the swimmer, direct BEM),
    restarting at ``breaks`` (:func:`simulate_piecewise`), and measure it; ``predicted_model``
    (e.g. the surrogate) adds the predicted metrics."""
    model = swimmer if model is None else model
    theta = shape.theta(t)
    dtheta = shape.dtheta(t)
    t0 = time.perf_counter()
    poses = simulate_piecewise(model, t, shape, breaks, start, rtol=rtol)
    sim_s = time.perf_counter() - t0
    metrics = tracking_metrics(path, swimmer, t, theta, dtheta, poses, window)
    metrics["min_clearance"] = swimmer.min_gap(theta[:: max(1, t.size // 2000)])[0] - swimmer.clearance
    info = {"simulation_seconds": sim_s, "_centroid": swimmer.centroid(theta, poses)}
    if predicted_model is not None:
        pp = simulate_piecewise(predicted_model, t, shape, breaks, start, rtol=rtol)
        pm = tracking_metrics(path, swimmer, t, theta, dtheta, pp, window)
        info["predicted"] = {k: pm[k] for k in ("max_error", "rms_error", "final_error")}
    return MethodResult(name, t, theta, dtheta, poses, metrics, info)


def problem_surrogate(problem: TrackProblem) -> tuple[Surrogate, str]:
    """The surrogate a problem asks for (``track.surrogate``) and a word on where it came from."""
    if problem.surrogate == "sampled":
        if problem.swimmer.hydrodynamics != "decoupled":
            raise UserError('track.surrogate = "sampled" needs swimmer.hydrodynamics = "decoupled"; use "table" for the coupled body')
        return sampled_surrogate(problem.swimmer), "sampled grid"
    return surrogate_for(problem.swimmer), "table"


def problem_fit(problem: TrackProblem, surrogate, source: str = "given") -> FamilyFit:
    """The gait family's fit (eq. 5.2) with the problem's settings, simulated with ``surrogate``."""
    sw = problem.swimmer
    offsets = None
    if problem.max_offset is not None:
        offsets = np.linspace(-problem.max_offset, problem.max_offset, problem.fit_points | 1)
        offsets[offsets.size // 2] = 0.0
        fam = GaitFamily(problem.amplitude)
        for b in (offsets[0], offsets[-1]):
            if not fam.loop_is_valid(sw, b):
                raise config_error(problem.file, "track.adiabatic.max_offset", problem.max_offset,
                                   f"the loop at B = {b:.4g} is not valid for this swimmer; use a smaller offset or leave it out (automatic)")
    return fit_family(surrogate, sw, problem.amplitude, offsets, problem.fit_points, problem.fit_degree,
                      model_name=f"surrogate ({source})", min_delta_ratio=problem.min_delta_ratio)


def problem_family(problem: TrackProblem, surrogate, source: str = "given", log: Callable[[str], None] | None = None) -> FamilyFit:
    """The gait family the problem asks for (``[family] kind``): the circle family's fit
    (:func:`problem_fit`) or the optimal family built on it
    (:func:`~gaitopt.tracking.optimal_family.fit_optimal_family`, cached for the table's and the
    sampled surrogates, not for a given one)."""
    fit = problem_fit(problem, surrogate, source)
    if problem.family != "optimal":
        return fit
    key = {"table": lambda: "table " + table_key(problem.swimmer), "sampled grid": lambda: "sampled grid"}.get(source)
    return fit_optimal_family(surrogate, problem.swimmer, fit, problem.optimal_family, cache_key=key() if key else None,
                              log=log, model_name=f"surrogate ({source})")


def sweep_limits(problem: TrackProblem, scales: ArrayLike, surrogate, model=None, log: Callable[[str], None] | None = None) -> list[dict]:
    """The adiabatic method's error on copies of the problem's path scaled by ``scales``.

    Scaling the path by ``f`` divides its curvature by ``f`` at the same speed, so the ratio
    ``delta / R_min`` of the mean displacement per period to the smallest radius of curvature
    sweeps while the gait family stays the same.  ``model`` simulates the motion (default: the
    surrogate, which the fit also uses, so the error is the method's own, not the surrogate's).
    """
    sw = problem.swimmer
    fit = problem_family(problem, surrogate)
    model = surrogate if model is None else model
    rows = []
    for f in np.asarray(scales, dtype=float):
        path = problem.path.scaled(f)
        plan = plan_adiabatic(path, fit, sw)
        period = path.duration / plan.cycles()
        t = np.linspace(0.0, path.duration, int(math.ceil(plan.cycles() * problem.samples_per_cycle)) + 1)
        r = run_method("adiabatic", path, sw, plan.shape_path(), plan.start, t, period, model=model, rtol=problem.rtol, breaks=plan.t)
        kmax = float(np.max(np.abs(path.curvature(np.linspace(0.0, path.duration, 4001)))))
        row = {"scale": float(f), "min_radius": 1.0 / kmax, "length": path.length(), "cycles": plan.cycles(),
               "delta_mean": path.length() / plan.cycles(), "saturated_fraction": float(np.mean(plan.saturated)),
               **r.metrics}
        row["delta_over_radius"] = row["delta_mean"] / row["min_radius"]
        rows.append(row)
        if log:
            log(f"  scale {f:g}: R_min {row['min_radius']:.4g}, delta/R_min {row['delta_over_radius']:.3g}, "
                f"max error {row['max_error']:.4g}, rms {row['rms_error']:.4g}, heading rms {row['rms_heading_error']:.3g} rad")
    return rows


def write_limits(problem: TrackProblem, rows: list[dict], out_dir: str | Path, model_name: str, source: str) -> None:
    """Write the sweep's rows (:func:`sweep_limits`) to limits.csv, limits.json and limits.png in ``out_dir``.

    ``model_name`` (``"surrogate"`` or ``"bem"``) is what simulated the runs, ``source`` where the
    surrogate came from (:func:`problem_surrogate`).

    Examples
    --------
    >>> p = load_track_problem("problems/track_circle.toml")  # doctest: +SKIP
    >>> sur, src = problem_surrogate(p)  # doctest: +SKIP
    >>> write_limits(p, sweep_limits(p, [0.5, 1.0], sur), "results/limits", "surrogate", src)  # doctest: +SKIP
    """
    from gaitopt.plotting.animate import figure_limits  # local: matplotlib is slow to import

    with output_set(out_dir) as od:
        write_csv(od / "limits.csv", [[r[k] for k in LIMIT_KEYS] for r in rows], columns=LIMIT_KEYS, fmt=".6g")
        write_json(od / "limits.json", {"problem": problem.name, "model": model_name, "surrogate": source, "rows": rows})
        figure_limits(od / "limits.png", rows,
                      title=f"{problem.name}: adiabatic tracking error vs displacement per period / radius of curvature")


def _run_adiabatic(problem: TrackProblem, plan: AdiabaticPlan, t: NDArray, period: float, bem, surrogate,
                   sat_frac: float) -> MethodResult:
    """The adiabatic plan (5.5) simulated with ``bem``, with the surrogate's prediction."""
    res = run_method("adiabatic", problem.path, problem.swimmer, plan.shape_path(), plan.start, t, period, model=bem,
                     rtol=problem.rtol, predicted_model=surrogate, breaks=plan.t)
    res.info.update({"cycles": plan.cycles(), "saturated_fraction": sat_frac, "offset": plan.offset(t),
                     "omega": plan.omega(t)})
    return res


def _run_optimal(problem: TrackProblem, plan: AdiabaticPlan, t: NDArray, period: float, bem, surrogate,
                 timings: dict, say: Callable[[str], None], ipopt_log: bool) -> MethodResult:
    """The optimal tracker from the adiabatic plan, its clearance checked finely, simulated with ``bem``."""
    sw, path = problem.swimmer, problem.path
    t0 = time.perf_counter()
    opt = track_optimal(path, surrogate, sw, plan, problem.optimal, bem=bem, rtol=problem.rtol, log=say, ipopt_log=ipopt_log)
    timings["optimal_solve"] = time.perf_counter() - t0
    shape = opt["shape"]
    fine = np.linspace(0.0, path.duration, max(2001, 64 * opt["intervals"] + 1))
    gap = sw.min_gap(shape.theta(fine))[0] - sw.clearance
    if gap < 0:
        raise UserError(
            f"{problem.file}: the optimal tracker's shapes come {-gap:.3g} closer than the clearance between its "
            "collocation points; raise track.optimal.check_points or intervals_per_cycle, or the margin"
        )
    t0 = time.perf_counter()
    r = run_method("optimal", path, sw, shape.shape_path(), plan.start, t, period, model=bem, rtol=problem.rtol,
                   predicted_model=surrogate, breaks=shape.t0)
    timings["optimal_simulation"] = time.perf_counter() - t0
    r.info.update({k: opt[k] for k in ("windows", "intervals", "h", "window_intervals", "step_intervals")})
    r.info["all_windows_succeeded"] = all(w["success"] for w in opt["windows"])
    r.info["_ipopt_log"] = opt["ipopt_log"]
    return r


def solve_track(problem: TrackProblem, surrogate=None, log: Callable[[str], None] | None = None,
                ipopt_log: bool = False, bem=None) -> dict:
    """Run the problem's methods; returns the fit, the plan and a :class:`MethodResult` per method.

    ``surrogate`` (default: the table's, or a sampled one with ``track.surrogate = "sampled"``)
    drives the fit's simulations, the optimal tracker's model and the predicted metrics;
    ``bem`` (default: the problem's swimmer, direct BEM) simulates the reported motion.
    """
    say = log or (lambda s: None)
    sw = problem.swimmer
    bem = sw if bem is None else bem
    timings = {}
    t0 = time.perf_counter()
    if surrogate is None:
        surrogate, src = problem_surrogate(problem)
    else:
        src = "given"
    timings["surrogate"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    fit = problem_family(problem, surrogate, src, say)
    timings["fit"] = time.perf_counter() - t0
    kr = fit.kappa_range
    say(f"fit ({problem.family} family): {fit.label}, {'beta' if problem.family == 'optimal' else 'B'} in [{fit.B_range[0]:.3f}, {fit.B_range[1]:.3f}], kappa in [{kr[0]:.4g}, {kr[1]:.4g}] "
        f"(min radius {1 / max(abs(k) for k in kr):.4g}), delta(0) = {fit.delta_poly(0.0):.4g}, "
        f"forward direction {fit.forward_direction:.4f} rad in the body frame")
    path = problem.path
    T = path.duration
    plan = plan_adiabatic(path, fit, sw)
    period = T / plan.cycles()
    if "optimal" in problem.methods and problem.optimal.horizon_cycles > 0:
        plan = plan_adiabatic(path, fit, sw, extra_time=(problem.optimal.horizon_cycles + 1.0) * period)
    n_out = int(math.ceil(plan.cycles() * problem.samples_per_cycle)) + 1
    t = np.linspace(0.0, T, max(n_out, 65))
    kap = path.curvature(t)
    sat_frac = float(np.mean(plan.saturated)) if plan.saturated.size else 0.0
    say(f"path: duration {T:.4g}, length {path.length():.4g}, max |kappa| {np.max(np.abs(kap)):.4g}, "
        f"{plan.cycles():.2f} gait cycles, mean displacement per cycle {path.length() / plan.cycles():.4g}"
        + (f"; curvature beyond the family's range {100 * sat_frac:.1f}% of the time" if sat_frac > 0 else ""))
    results: dict[str, MethodResult] = {}
    # the adiabatic plan is the optimal tracker's warm start and start state either way
    if "adiabatic" in problem.methods:
        t0 = time.perf_counter()
        res = results["adiabatic"] = _run_adiabatic(problem, plan, t, period, bem, surrogate, sat_frac)
        timings["adiabatic"] = time.perf_counter() - t0
        m = res.metrics
        say(f"adiabatic: max error {m['max_error']:.4g}, rms {m['rms_error']:.4g}, effort {m['effort']:.4g} "
            f"(BEM simulation {res.info['simulation_seconds']:.1f} s)")
    if "optimal" in problem.methods:
        r = results["optimal"] = _run_optimal(problem, plan, t, period, bem, surrogate, timings, say, ipopt_log)
        m = r.metrics
        say(f"optimal: max error {m['max_error']:.4g}, rms {m['rms_error']:.4g}, effort {m['effort']:.4g} "
            f"({len(r.info['windows'])} windows, {timings['optimal_solve']:.1f} s)")
    return {"fit": fit, "plan": plan, "results": results, "t": t, "period": period, "timings": timings,
            "surrogate_source": src, "surrogate": surrogate}


def _write_csv(file: Path, header: str, cols) -> None:
    """Columns ``cols`` (arrays, stacked side by side) as a CSV file with the header ``header``."""
    write_csv(file, np.column_stack(cols), columns=header.split(","), fmt=".12g")


def _method_summary(problem: TrackProblem, name: str, r: MethodResult) -> dict:
    """A method's entry of tracking.json (its file entries are added as they are written)."""
    m = {**r.metrics, "shape_csv": None}
    if "predicted" in r.info:
        m["predicted_by_surrogate"] = r.info["predicted"]
    if name == "adiabatic":
        m.update({"cycles": r.info["cycles"], "saturated_fraction": r.info["saturated_fraction"]})
    if name == "optimal":
        m.update({"all_windows_succeeded": r.info["all_windows_succeeded"], "windows": len(r.info["windows"]),
                  "feedback": problem.optimal.feedback})
    return m


def _write_method_files(problem: TrackProblem, out: dict, od: Path, name: str, r: MethodResult, m: dict) -> None:
    """A method's gait files and body path CSV; records their names in its summary ``m``."""
    info = {"problem": problem.name, "method": name, "swimmer": problem.swimmer.as_dict(), "metrics": r.metrics,
            "start_pose": out["plan"].start, "poses_from": "direct BEM simulation (gaitopt.physics.motion with the Swimmer)",
            **{k: v for k, v in r.info.items() if not k.startswith("_") and k not in ("offset", "omega")}}
    gait = Gait(r.t, r.theta, r.dtheta, r.poses, model="bem", link_poses=world_link_poses(problem.swimmer, r.theta, r.poses))
    info = {**export_info(problem.swimmer, ("bem",)), **info}  # the body, units and poses (gaitopt.optimal.export)
    m["shape_csv"] = write_gait(od, gait, info, stem=name)["csv"].name
    _write_csv(od / f"{name}_body_path.csv", "t,x,y,x_desired,y_desired", [r.t, r.centroid, problem.path.position(r.t)])
    m["body_path_csv"] = f"{name}_body_path.csv"


def _write_figures(problem: TrackProblem, out: dict, od: Path, methods: dict, say: Callable[[str], None]) -> None:
    """tracking.png, fit.png and (with ``problem.animate``) one GIF per method."""
    from gaitopt.plotting.animate import (  # local: matplotlib is slow to import
        animate_tracking,
        figure_fit,
        figure_tracking,
    )

    figure_tracking(od / "tracking.png", problem, out)
    figure_fit(od / "fit.png", out["fit"])
    if problem.animate:
        for name, r in out["results"].items():
            gif = od / f"{name}.gif"
            animate_tracking(gif, problem.swimmer, problem.path, r.t, r.theta, r.poses, frames=problem.gif_frames,
                             dpi=problem.gif_dpi, title=f"{problem.name}: {name}")
            methods[name]["gif"] = gif.name
            say(f"wrote {gif.name} ({gif.stat().st_size / 1e6:.2f} MB)")


def write_outputs(problem: TrackProblem, out: dict, out_dir: str | Path, log: Callable[[str], None] | None = None,
                  summary_only: bool = False) -> dict:
    """Write tracking.json, the per-method gait files, body paths, desired_path.csv, fit.json,
    figures and GIFs into ``out_dir``, as one output set (:func:`gaitopt.io.atomic.output_set`:
    the previous set or the new one, never a mix); with ``summary_only`` only tracking.json (its
    ``shape_csv`` entries are then null)."""
    with output_set(out_dir) as od:
        return _write_set(problem, out, od, log or (lambda s: None), summary_only)


def _write_set(problem: TrackProblem, out: dict, od: Path, say: Callable[[str], None], summary_only: bool) -> dict:
    """The files of :func:`write_outputs` in the (staging) folder ``od``; the summary."""
    sw, path, fit = problem.swimmer, problem.path, out["fit"]
    dense = np.linspace(0.0, path.duration, max(out["t"].size, 1001))
    methods = {}
    for name, r in out["results"].items():
        m = methods[name] = _method_summary(problem, name, r)
        if not summary_only:
            _write_method_files(problem, out, od, name, r, m)
    if not summary_only:
        _write_csv(od / "desired_path.csv", "t,x,y,v,kappa,heading",
                   [dense, path.position(dense), path.speed(dense), path.curvature(dense), path.tangent_angle(dense)])
        write_json(od / "fit.json", fit.as_dict())
        opt = out["results"].get("optimal")
        if opt is not None and opt.info.get("_ipopt_log"):
            write_text(od / "ipopt.log", opt.info["_ipopt_log"])
            methods["optimal"]["ipopt_log"] = "ipopt.log"
        _write_figures(problem, out, od, methods, say)
    summary = {
        "problem": problem.name, "file": problem.file, "swimmer": sw.as_dict(),
        "length_unit": f"the swimmer's geometry units (semi-major axis a = {sw.a:g})",
        "tracked_point": "centroid of the links",
        "path": {"duration": path.duration, "length": path.length(),
                 "max_abs_curvature": float(np.max(np.abs(path.curvature(dense))))},
        "options": {"family": problem.family, "amplitude": problem.amplitude, "fit_points": problem.fit_points, "fit_degree": problem.fit_degree,
                    "optimal": dict(problem.optimal.__dict__), "rtol": problem.rtol},
        "fit": {k: v for k, v in fit.as_dict().items() if k != "samples"},
        "period": out["period"], "surrogate": out["surrogate_source"], "timings": out["timings"],
        "methods": methods,
    }
    write_json(od / "tracking.json", summary)
    return summary

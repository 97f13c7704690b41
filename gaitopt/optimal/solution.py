"""A solved gait as a result: sampling, value, BEM verification and export (no transcription code).

:class:`Solution` holds the collocation solution (a :class:`~gaitopt.optimal.trajectory.Trajectory`)
that :mod:`gaitopt.optimal.multistart` made from an NLP result.  Its :attr:`gait`
samples the shape path on a fine uniform grid and integrates the poses with the surrogate
through exactly those samples (the same cubic-spline route that ``gaitopt simulate`` takes
for ``gait.csv``).  :meth:`Solution.verify` repeats that integration with the direct BEM
connection of the swimmer (not the surrogate), compares the achieved motion with the target,
and checks the exact link gaps on the fine grid.  :meth:`Solution.export` writes gait.csv,
gait.json, gait.npz, gait.mat, gait.png and ipopt.log, as one atomic output set.

``gaitopt solve`` (:mod:`gaitopt.cli.solve`) exits 3 when the verification fails.
"""

from __future__ import annotations

import time
from functools import cached_property
from pathlib import Path

import numpy as np

from gaitopt.io.atomic import output_set, write_text, write_with
from gaitopt.io.gaitfile import Gait, write_gait
from gaitopt.io.progress import Progress
from gaitopt.io.sysplotter import write_sysplotter
from gaitopt.optimal.efficiency import efficiency
from gaitopt.optimal.export import exported_gait
from gaitopt.optimal.objectives import cost_report, gait_costs
from gaitopt.optimal.problem import Problem, Target
from gaitopt.optimal.trajectory import Trajectory
from gaitopt.physics.bem import OverlapError
from gaitopt.physics.motion import simulate
from gaitopt.physics.reconstruct import IntegrationError, bem_tolerance
from gaitopt.physics.swimmer import InvalidShapeError
from gaitopt.plotting.common import figure_png
from gaitopt.plotting.gait import gait_figure

#: integrator settings of the re-simulations through the fine samples: the error-controlled Magnus
#: quadrature (:mod:`gaitopt.physics.reconstruct`) at 1e-6 of the motion, the BEM's tolerance matched
#: to it (:func:`~gaitopt.physics.reconstruct.bem_tolerance`).  On rotate_pi4 it agrees with DOP853
#: at rtol 1e-12 (BEM tol 1e-12) to 1.8e-7 in x, y and 6e-9 rad with 377 BEM calls; RK45 at the same
#: rtol is 3.6e-5 off with 704 calls (docs/benchmarks.md, "The direct-BEM verification";
#: benchmarks/bench_verify.py).  ``gaitopt simulate gait.csv`` integrates the same spline the same way.
SIMULATION = {"method": "magnus", "rtol": 1e-6, "atol": 1e-12}


class Solution:
    """An optimal gait of a :class:`~gaitopt.optimal.problem.Problem`.

    Attributes
    ----------
    objective : float
        Optimal value of the problem's objective (NLP quadrature).
    status, success, iterations
        IPOPT's return status, whether it is a converged local minimum, and its iteration count.
    explanation : str
        IPOPT's status in one line (:func:`gaitopt.optimal.ipopt.explain_status`).
    timings : dict
        ``build_s`` (NLP + solver), ``solve_s`` (IPOPT, best start), and for multistart
        ``all_starts_s``, ``wall_s``, ``workers``; ``verify_s`` after :meth:`verify`.
    local_minima : list of dict
        Distinct local minima among the converged starts (best first).
    achieved_bem : ndarray (3,) or None
        Final pose (x, y, beta) re-simulated with the direct BEM connection (after :meth:`verify`).
    min_clearance : float or None
        Smallest exact gap between two links on the fine grid (after :meth:`verify`).
    active : dict or None
        The active bounds (shape box, rate bound, clearance: where) and the optimal objective's
        sensitivities to them (:func:`gaitopt.optimal.sensitivity.active_constraints`).

    Examples
    --------
    >>> sol = solve_problem(load_problem("problems/rotate_pi4.toml"))  # doctest: +SKIP
    >>> sol.verify(); sol.passed  # doctest: +SKIP
    True
    >>> sol.export("results/rotate_pi4")  # doctest: +SKIP
    """

    def __init__(
        self,
        problem: Problem,
        surrogate,
        trajectory: Trajectory,
        target: Target,
        objective: float,
        status: str,
        iterations: int,
        constraint_violation: float,
        timings: dict,
        log: str = "",
        nlp_vector=None,
        multipliers: dict | None = None,
        label: str = "",
        *,
        success: bool,
        explanation: str,
        active: dict | None = None,
    ) -> None:
        self.problem = problem
        self.surrogate = surrogate
        self.trajectory = trajectory
        self.target = target
        self.objective = float(objective)
        self.status = status
        self.success = bool(success)
        self.explanation = explanation
        #: active bounds and the optimal cost's sensitivities (:func:`gaitopt.optimal.sensitivity.active_constraints`)
        self.active = active
        self.iterations = int(iterations)
        self.constraint_violation = float(constraint_violation)
        self.timings = dict(timings)
        self.log = log
        self.nlp_vector = nlp_vector
        self.multipliers = multipliers
        self.label = label
        self.local_minima: list[dict] = []
        self.starts: list[dict] = []
        self.best_start = 0
        self.achieved_bem: np.ndarray | None = None
        self.errors: dict | None = None
        self.passed: bool | None = None
        self.min_clearance: float | None = None
        self.min_clearance_time: float | None = None
        self.clearance_ok: bool | None = None
        self.verify_error: str | None = None
        self.bem_poses: np.ndarray | None = None
        self.verified_with: dict | None = None
        #: the exact link gap between the NLP's points, set by :func:`gaitopt.optimal.feasibility.enforce_clearance`
        self.feasibility: dict | None = None

    # -- sampling -------------------------------------------------------------------------------
    @cached_property
    def gait(self):
        """The gait on the fine uniform grid (``problem.verify.samples`` points), poses from the surrogate."""
        tr = self.trajectory
        t = np.linspace(0.0, tr.T, self.problem.verify.samples)
        theta = tr.theta(t)
        if self.problem.gait.closed:
            theta[-1] = theta[0]
        poses = simulate_recorded(self.surrogate, t, theta, SIMULATION, self.timings, "gait_integrator")
        return Gait(t, theta, tr.dtheta(t), poses)

    @property
    def achieved_surrogate(self) -> np.ndarray:
        """Final pose (x, y, beta) integrated with the surrogate through the fine samples."""
        return self.gait.poses[-1].copy()

    @property
    def achieved_nlp(self) -> np.ndarray:
        """Final pose of the NLP's own collocation polynomials."""
        return self.trajectory.final_pose()

    @cached_property
    def costs(self) -> dict[str, float]:
        """All three objectives of this gait on the fine grid (:func:`gaitopt.optimal.objectives.gait_costs`)."""
        t = self.gait.t
        return gait_costs(t, self.gait.theta, self.gait.dtheta, self.surrogate, ddtheta=self.trajectory.ddtheta(t))

    # -- verification ---------------------------------------------------------------------------
    def target_errors(self, achieved) -> dict:
        """Errors of ``achieved`` (x, y, beta) against the target, and whether they pass.

        Rotation: ``|beta - beta*|`` (radians).  Displacement: the norm of the error of the
        targeted x/y components, relative to the norm of their target values (or to the hinge
        distance ``l`` when those are zero).
        """
        v = self.problem.verify
        comps = self.target.components
        want = np.array(self.target.vector())
        out: dict = {}
        ok = True
        if 2 in comps:
            out["rotation_error"] = float(abs(achieved[2] - want[2]))
            ok &= out["rotation_error"] <= v.rotation_tol
        xy = [i for i in comps if i < 2]
        if xy:
            scale = float(np.linalg.norm(want[xy]))
            scale = scale if scale > 0 else self.problem.swimmer.l
            out["displacement_error"] = float(np.linalg.norm(np.asarray(achieved)[xy] - want[xy]) / scale)
            out["displacement_scale"] = scale
            ok &= out["displacement_error"] <= v.displacement_tol
        out["target_met"] = bool(ok)
        return out

    def verify(self, swimmer=None, **integrator):
        """Re-simulate the fine-grid gait with the direct BEM connection and check the target.

        Sets :attr:`achieved_bem`, :attr:`errors`, :attr:`min_clearance` and :attr:`passed`
        (target within the ``[verify]`` tolerances and exact gaps at least
        ``clearance (1 - clearance_tol)`` at every sample).  Returns ``self``.

        Parameters
        ----------
        swimmer
            The swimmer to simulate (default: the problem's).
        integrator
            Overrides of :data:`SIMULATION` passed to :func:`gaitopt.physics.motion.simulate`.
            The BEM runs at the tolerance that ``rtol`` needs (:func:`~gaitopt.physics.reconstruct.bem_tolerance`)
            unless the swimmer's own is looser.
        """
        sw = self.problem.swimmer if swimmer is None else swimmer
        settings = {**SIMULATION, **integrator}
        t0 = time.perf_counter()
        g = self.gait
        gaps = sw.min_distances(g.theta)
        self.min_clearance = float(gaps.min())
        self.min_clearance_time = float(g.t[int(np.argmin(gaps))])
        self.clearance_ok = bool(self.min_clearance >= sw.clearance * (1.0 - self.problem.verify.clearance_tol))
        self.verify_error = None
        bem = sw.with_(tol=bem_tolerance(settings["rtol"]))  # as accurate as the verification needs
        bar = Progress(1.0, "BEM verification")
        try:  # the gap is checked above; the BEM itself only needs the links apart
            poses = simulate_recorded(_Unchecked(bem), g.t, g.theta, settings, self.timings, "verify_integrator",
                                      progress=lambda f: bar.update(f - bar.done))
        except (InvalidShapeError, OverlapError) as err:
            poses = np.full((g.t.size, 3), np.nan)
            self.verify_error = str(err)
        finally:
            bar.close()
        self.bem_poses = poses
        self.achieved_bem = poses[-1].copy()
        self.errors = self.target_errors(self.achieved_bem)
        self.passed = bool(self.success and self.errors["target_met"] and self.clearance_ok)
        self.verified_with = {"links": sw.links if isinstance(sw.links, int) else sw.as_dict()["links"], "hydrodynamics": sw.hydrodynamics, "clearance": sw.clearance,
                              "bem_tol": bem.tol, "integrator": settings}
        self.timings["verify_s"] = time.perf_counter() - t0
        return self

    # -- reporting ------------------------------------------------------------------------------
    def info(self) -> dict:
        """Everything gait.json records besides the samples (JSON-serialisable)."""
        d = {
            "problem": self.problem.as_dict(),
            "objective": {"name": self.problem.objective, "value": self.objective, "all_costs": self.costs,
                          "costs": cost_report(self.costs, self.problem.gait.period, self.problem.swimmer),
                          **({"efficiency": self.efficiency_report()} if self.problem.efficiency else {})},
            "active_constraints": self.active,
            "target": self.target.as_dict(),
            "achieved": {
                "nlp": self.achieved_nlp.tolist(),
                "surrogate": self.achieved_surrogate.tolist(),
                "surrogate_errors": self.target_errors(self.achieved_surrogate),
                "bem": None if self.achieved_bem is None else self.achieved_bem.tolist(),
                "bem_errors": self.errors,
                "order": ["x", "y", "beta"],
            },
            "verification": None
            if self.passed is None
            else {
                "passed": self.passed,
                "swimmer": self.verified_with,
                "rotation_tol": self.problem.verify.rotation_tol,
                "displacement_tol": self.problem.verify.displacement_tol,
                "min_clearance": self.min_clearance,
                "min_clearance_t": self.min_clearance_time,
                "clearance_required": self.problem.swimmer.clearance,
                "clearance_ok": self.clearance_ok,
                "error": self.verify_error,
                "failed_reason": self.failed_reason(),
            },
            "solver": {
                "status": self.status,
                "success": self.success,
                "explanation": self.explanation,
                "iterations": self.iterations,
                "constraint_violation": self.constraint_violation,
                "best_start": self.best_start,
                "best_start_label": self.label,
                "starts": self.starts,
                "local_minima": self.local_minima,
            },
            "timings": self.timings,
            "feasibility": self.feasibility,
            "transcription": {
                "intervals": self.problem.gait.intervals,
                "degree": self.problem.gait.degree,
                "scheme": self.problem.gait.scheme,
                "variables": None if self.nlp_vector is None else int(np.size(self.nlp_vector)),
            },
        }
        return d

    def efficiency_report(self) -> dict:
        """For ``objective = "efficiency"``: ``eta`` on the fine grid (:func:`gaitopt.optimal.efficiency.efficiency`,
        the surrogate's displacement and cost), its unit, direction, effort and exponent ``k``."""
        e = self.problem.efficiency
        z = float(self.achieved_surrogate[e.component])
        eta = efficiency(z, self.costs[e.effort], self.problem.gait.period, e.k)
        return {"value": float(eta), "unit": e.unit(), "direction": e.direction, "effort": e.effort, "k": e.k,
                "displacement": z, "nlp_value": -self.objective}

    def failed_reason(self) -> str | None:
        """Why the verified gait failed, in one line (None when it passed or is not verified yet).

        Examples
        --------
        >>> sol.verify().failed_reason()  # doctest: +SKIP
        'exact link gap 0.9925 < 1 (the clearance) at t = 3.721'
        """
        if self.passed is None or self.passed:
            return None
        if not self.success:
            return f"the NLP did not converge: {self.status}"
        if self.verify_error:
            return f"the BEM re-simulation failed: {self.verify_error}"
        if not self.clearance_ok:
            return (f"exact link gap {self.min_clearance:.4g} < {self.problem.swimmer.clearance:.4g} (the clearance) "
                    f"at t = {self.min_clearance_time:.4g}")
        errs = ", ".join(f"{k} {v:.2e}" for k, v in self.errors.items() if k.endswith("_error"))
        return f"the BEM re-simulation misses the target ({errs}; verify.rotation_tol, verify.displacement_tol)"

    def summary(self) -> str:
        """A few lines for the terminal."""
        lines = [f"{self.problem.name}: {self.problem.objective} J = {self.objective:.8g} ({self.status}, {self.iterations} it)"]
        if self.problem.efficiency:
            e = self.efficiency_report()
            lines.append(f"  efficiency: eta = {e['value']:.6g} {e['unit']} ({e['direction']} per ({e['effort']} effort)^(1/{e['k']}), "
                         f"{e['displacement']:.6g} per cycle; J = -eta)")
        names = ("x", "y", "beta")
        fmt = ", ".join
        lines.append("  target:     " + fmt(f"{k} = {v:.6g}" for k, v in self.target.as_dict().items()))
        lines.append("  surrogate:  " + fmt(f"{n} = {v:.6g}" for n, v in zip(names, self.achieved_surrogate)))
        if self.achieved_bem is not None:
            errs = ", ".join(f"{k} {v:.2e}" for k, v in self.errors.items() if k.endswith("_error"))
            lines.append("  BEM:        " + fmt(f"{n} = {v:.6g}" for n, v in zip(names, self.achieved_bem)) + f"  (errors: {errs})")
            lines.append(
                f"  clearance:  min gap {self.min_clearance:.4g} (required {self.problem.swimmer.clearance:.4g}); "
                + ("PASSED" if self.passed else "FAILED")
            )
        report = cost_report(self.costs, self.problem.gait.period, self.problem.swimmer)
        lines.append("  costs:      " + "; ".join(
            f"{k} {c['value']:.5g} {c['unit']}" + ("" if c["normalised"] is None else f" (normalised {c['normalised']:.4g})")
            for k, c in report.items()))
        lines.append("  active:     " + describe_active(self.active))
        return "\n".join(lines)

    def figure(self):
        """The gait figure (:func:`gaitopt.plotting.gait.gait_figure`), poses from the BEM when verified."""
        g = self.gait
        poses = self.bem_poses
        shown = Gait(g.t, g.theta, g.dtheta, poses) if poses is not None else g
        comp = {0: "u", 1: "v", 2: "omega"}[self.target.driving_component()]
        title = f"{self.problem.name}: {self.problem.objective} J = {self.objective:.5g}, final pose " + ", ".join(
            f"{v:.4g}" for v in shown.poses[-1]
        )
        return gait_figure(shown, self.problem.swimmer, self.surrogate, title=title, component=comp,
                           theta_max=self.problem.gait.theta_max)

    def export(self, out_dir, sysplotter: bool = False) -> dict[str, Path]:
        """Write gait.csv/json/npz/mat, gait.png and ipopt.log into ``out_dir`` as one output set.

        With ``sysplotter``, also gait_sysplotter.mat, the shape change as sysplotter's optimiser
        saves it (:func:`gaitopt.io.sysplotter.write_sysplotter`; two shape variables only).

        Everything is computed before the first file is written, and the files are staged and
        swapped in together (:func:`gaitopt.io.atomic.output_set`): a failure or a kill leaves
        the previous complete set, never a mix.  Returns the final paths by kind.
        """
        g = self.gait  # written with the BEM poses first and the link poses (gaitopt.optimal.export)
        gait, meta = exported_gait(self.problem.swimmer, g.t, g.theta, g.dtheta, bem=self.bem_poses, surrogate=g.poses)
        info = {**meta, **self.info()}
        png = figure_png(self.figure())
        out = Path(out_dir)
        with output_set(out) as stage:
            paths = write_gait(stage, gait, info)
            paths["png"] = stage / "gait.png"
            write_with(paths["png"], lambda tmp: tmp.write_bytes(png))
            paths["log"] = stage / "ipopt.log"
            write_text(paths["log"], self.log)
            if sysplotter:
                paths["sysplotter"] = write_sysplotter(stage / "gait_sysplotter.mat", gait.t, gait.theta)
        return {kind: out / p.name for kind, p in paths.items()}


def describe_active(active: dict | None) -> str:
    """One line of the active constraints and their sensitivities for the summary.

    Examples
    --------
    >>> describe_active({"theta_max": {"value": 1.0, "active": False, "where": [], "d_objective": 0.0},
    ...           "rate_max": None, "clearance": {"value": 1.0, "active": False, "where": [], "d_objective": 0.0}})
    'none (the optimum is inside the shape box, clearance and rate bounds)'
    """
    if not active:
        return "not computed"
    parts = []
    for key in ("theta_max", "rate_max", "clearance"):
        c = active.get(key)
        if not c or not c["active"]:
            continue
        where = "; ".join(f"{g['where']} at {g['points']} pt, t = {g['t_min']:.3g}..{g['t_max']:.3g}" for g in c["where"][:3])
        more = f"; +{len(c['where']) - 3} more" if len(c["where"]) > 3 else ""
        if "d_objective_per_joint" in c:  # gait.theta_max as a list: one bound and one sensitivity per joint
            value = "[" + ", ".join(f"{v:.4g}" for v in c["value"]) + "]"
            sens = "[" + ", ".join(f"{v:.4g}" for v in c["d_objective_per_joint"]) + "]"
        else:
            value, sens = f"{c['value']:.4g}", f"{c['d_objective']:.4g}"
        parts.append(f"{key} = {value} ({where}{more}), dJ/d{key} = {sens}")
    return " | ".join(parts) if parts else "none (the optimum is inside the shape box, clearance and rate bounds)"


def simulate_recorded(model, t, theta, settings: dict, record: dict, key: str, **kw):
    """:func:`~gaitopt.physics.motion.simulate` with ``settings``; where the Magnus integrator does not
    reach ``rtol`` within its evaluation budget (a rough path), scipy's DOP853 at the same tolerances
    instead, and ``record[key]`` says so (gait.json ``timings``)."""
    try:
        return simulate(model, t, theta, **settings, **kw)
    except IntegrationError as err:
        record[key] = f"DOP853 (the Magnus integrator: {err})"
        return simulate(model, t, theta, **{**settings, "method": "DOP853"})


class _Unchecked:
    """The swimmer's connection without the clearance check (the BEM works up to contact)."""

    def __init__(self, swimmer) -> None:
        self.swimmer = swimmer

    def connection(self, theta):
        return self.swimmer.connection(theta, check=False)

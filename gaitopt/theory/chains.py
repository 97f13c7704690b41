"""How the number of links changes the cost of turning: optimal pi/4 gaits of 2- to 6-link chains of one total length, and curvature maps on 2-D slices of their shape spaces.

The bodies (:func:`equal_length_body`) have the tip-to-tip length of the paper's three-link body,
``6 a + 4 g = 128`` for ``a = 20``, ``g = 2``: the paper's two-link body (its virtual middle link
has the others' size, so the same length) and three-link body, and chains of ``N`` equal links
with ``2 N a + 2 (N - 1) g = 128`` (aspect ratio 10, hinge gaps 2).  Each is solved for the net
rotation ``beta`` per cycle at the least path effort with the direct BEM in the optimiser's loop
(:mod:`gaitopt.optimal.bem_solve`; the same model and transcription for every ``N``, so the costs
compare) and re-simulated on the direct BEM (:meth:`~gaitopt.optimal.solution.Solution.verify`).

The curvature maps (:func:`slice_curvature`) show ``gamma`` (eq. 4.2) of the connection restricted
to two joints with the others straight: on such a slice a small loop's net rotation is the
enclosed ``gamma_omega`` (Stokes), as for the paper's two-angle bodies.

Examples
--------
>>> round(equal_length_body(4).a[0], 6)  # (128 - 3 * 4) / 8
14.5
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gaitopt.optimal.bem_solve import solve
from gaitopt.optimal.problem import Problem, swimmer_section
from gaitopt.physics.chain import Chain

#: tip-to-tip length of the paper's three-link body (a = 20, hinge gaps 2): 6 a + 4 g
PAPER_LENGTH = 128.0
#: the NLP's extra clearance (gait.clearance_safety): with 16 intervals the exact gap between the points
#: dips ~1-2% below the points' (the 3-link optimum: 0.9895 with 0.01, 1.030 with 0.05)
CLEARANCE_SAFETY = 0.05


def equal_length_body(n: int, length: float = PAPER_LENGTH, aspect_ratio: float = 10.0, hinge_gap: float = 2.0,
                      hydrodynamics: str = "coupled"):
    """The ``n``-link body of tip-to-tip ``length``: the paper's bodies for ``n = 2, 3`` (as
    :class:`~gaitopt.physics.chain.Chain`, in chain angles), else ``n`` equal links.

    Examples
    --------
    >>> [round(equal_length_body(n).total_length, 9) for n in (2, 3, 5)]
    [128.0, 128.0, 128.0]
    """
    if n in (2, 3):
        a = (length - 4.0 * hinge_gap) / 6.0  # both paper bodies have three link-sized segments
        return Chain.paper(n, semi_major=a, aspect_ratio=aspect_ratio, hinge_gap=hinge_gap, hydrodynamics=hydrodynamics)
    a = (length - 2.0 * (n - 1) * hinge_gap) / (2.0 * n)
    return Chain.equal(n, semi_major=a, aspect_ratio=aspect_ratio, hinge_gap=hinge_gap, hydrodynamics=hydrodynamics)


def rotation_problem(body: Chain, beta: float = math.pi / 4, intervals: int = 16, starts: int = 2) -> Problem:
    """The least-path-effort closed gait turning ``body`` by ``beta`` per cycle, on the direct BEM."""
    return Problem.from_dict({
        "name": f"chains_{body.n_links}link", "objective": "path", "swimmer": swimmer_section(body),
        "gait": {"intervals": intervals, "degree": 3, "clearance_safety": CLEARANCE_SAFETY}, "target": {"beta": beta},
        "solver": {"model": "bem", "starts": starts},
    }, source=f"<chains study, {body.n_links} links>")


@dataclass
class ChainResult:
    """One body of the study: its optimum, verified on the direct BEM."""

    links: int
    """Links ``N`` (physical and virtual)."""
    semi_major: float
    """Semi-major axis of the (equal) links."""
    solution: object
    """The verified :class:`~gaitopt.optimal.solution.Solution`."""
    seconds: float
    """Wall time of the solve and the verification."""

    def row(self) -> dict:
        """The table row: cost, verified rotation, gap, iterations, time."""
        s = self.solution
        return {"links": self.links, "joints": s.problem.swimmer.n_shape, "semi_major": self.semi_major,
                "path_cost": float(s.objective), "beta_bem": float(s.achieved_bem[2]),
                "rotation_error": float(s.errors.get("rotation_error", math.nan)), "min_gap": float(s.min_clearance),
                "clearance": float(s.problem.swimmer.clearance), "passed": bool(s.passed), "status": s.status,
                "iterations": int(s.iterations), "seconds": self.seconds}


def solve_chains(links=(2, 3, 4, 5), beta: float = math.pi / 4, intervals: int = 16, starts: int = 2,
                 progress: Callable[[str], None] | None = print, hydrodynamics: str = "coupled") -> list[ChainResult]:
    """Solve and verify :func:`rotation_problem` for each number of links (bodies of :func:`equal_length_body`)."""
    out = []
    for n in links:
        body = equal_length_body(n, hydrodynamics=hydrodynamics)
        t0 = time.perf_counter()
        sol = solve(rotation_problem(body, beta, intervals, starts), progress=progress)
        sol.verify()
        out.append(ChainResult(n, float(body.a[0]), sol, time.perf_counter() - t0))
        if progress:
            r = out[-1].row()
            progress(f"{n} links: J = {r['path_cost']:.6g}, BEM beta = {r['beta_bem']:.6f}, gap {r['min_gap']:.3f}, "
                     f"{'passed' if r['passed'] else 'FAILED'} ({r['seconds']:.0f} s)")
    return out


def slice_curvature(body: Chain, pair: tuple[int, int], theta_max: float = 2.6, n: int = 41) -> tuple:
    """``gamma`` (eq. 4.2) on the slice of joints ``pair`` (0-based) with the other joints at 0.

    Returns ``(t, t, gamma (n, n, 3), valid (n, n))`` on the grid ``t = linspace(-theta_max,
    theta_max, n)`` (``gamma[i, j]`` at ``theta[pair] = (t[i], t[j])``); shapes closer than the
    clearance are invalid (NaN).

    Examples
    --------
    >>> t, _, g, ok = slice_curvature(Chain.equal(4, hydrodynamics="decoupled"), (0, 1), n=5)
    >>> g.shape, bool(ok[2, 2])
    ((5, 5, 3), True)
    """
    t = np.linspace(-theta_max, theta_max, n)
    T1, T2 = np.meshgrid(t, t, indexing="ij")
    th = np.zeros((n * n, body.n_shape))
    th[:, pair[0]], th[:, pair[1]] = T1.ravel(), T2.ravel()
    valid = body.min_distances(th) >= body.clearance
    gamma = np.full((n * n, 3), np.nan)
    for k in np.flatnonzero(valid):
        gamma[k] = body.curvature(th[k], pair=pair, check=False)
    return t, t, gamma.reshape(n, n, 3), valid.reshape(n, n)


def slices(body: Chain) -> list[tuple[int, int]]:
    """The slices drawn: each pair of neighbouring joints, ``(0, 1), (1, 2), ...``."""
    return [(k, k + 1) for k in range(body.n_shape - 1)]


def table_markdown(rows: list[dict], command: str) -> str:
    """The study's table as markdown, with the command that produced it."""
    lines = [f"Produced by `{command}`; path effort J = int |theta'|^2 dt per cycle (T = 2 pi), "
             "each body's optimum on the direct BEM, re-simulated on the direct BEM.  Every body is 128 long "
             "tip to tip; 2 links is the paper's two-link body (a virtual middle link of the links' size).", "",
             "| links | joints | a | J | BEM beta | rotation error | min gap (clearance) | passed | iterations | time (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['links']} | {r['joints']} | {r['semi_major']:.4g} | {r['path_cost']:.6g} | {r['beta_bem']:.6f} "
                     f"| {r['rotation_error']:.1e} | {r['min_gap']:.3f} ({r['clearance']:.3g}) | "
                     f"{'yes' if r['passed'] else 'no'} | {r['iterations']} | {r['seconds']:.0f} |")
    return "\n".join(lines) + "\n"


def curvature_grid(body: Chain, theta_max: float = 2.6, n: int = 41) -> list[tuple[tuple[int, int], tuple]]:
    """:func:`slice_curvature` of every slice of :func:`slices` (the maps of the study's figure)."""
    return [(pair, slice_curvature(body, pair, theta_max, n)) for pair in slices(body)]

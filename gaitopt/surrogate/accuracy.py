"""How well a table's surrogate matches the direct BEM: random test shapes, the check, the report and its markdown.

* :func:`accuracy_shapes` -- seeded random valid shapes, a third of them near the links 1-2
  contact and a third near any clearance boundary;
* :func:`check_accuracy` -- ``A``, ``gamma``, ``M_r`` of the surrogate against the direct BEM at those
  shapes (stored in the table's ``meta``);
* :func:`accuracy_report` -- that, the pair distances near the clearance and loop (4.6) simulated
  with both models (``gaitopt table check``); :func:`accuracy_markdown` writes it up.
"""

from __future__ import annotations

import concurrent.futures as cf
import time

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.physics.motion import loop46, simulate
from gaitopt.surrogate.distances import pair_distances
from gaitopt.surrogate.sampling import sample_physics
from gaitopt.surrogate.table import Table

#: fewest test shapes of an accuracy check (two in each third of :func:`accuracy_shapes`)
MIN_SAMPLES = 6


def _check_samples(samples) -> int:
    """``samples`` as an int, or a one-line :class:`UserError` naming it."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < MIN_SAMPLES:
        raise UserError(f"samples = {samples!r}: an integer >= {MIN_SAMPLES} is allowed (a third uniform, a third near each contact)")
    return int(samples)


def accuracy_shapes(table: Table, samples: int, seed: int = 0, box: float = 2.6) -> NDArray:
    """Seeded random valid shapes for accuracy checks, inside the grid and ``|theta_i| <= box``.

    A third uniform over the valid shapes, a third near the clearance boundary of links 1 and 2
    (their gap within ``b`` of the clearance: the tip-to-tip contact where the connection is
    steepest), a third near the clearance boundary of any pair (smallest gap within ``b/2`` of
    the clearance).  Returned in that order.

    Examples
    --------
    >>> from gaitopt.surrogate.store import get_table
    >>> from gaitopt import Swimmer
    >>> accuracy_shapes(get_table(Swimmer()), 6, seed=1).shape
    (6, 2)
    """
    sw = table.swimmer
    rng = np.random.default_rng(seed)
    lo = max(-box, table.theta1[0], table.theta2[0])
    hi = min(box, table.theta1[-1], table.theta2[-1])
    n = [samples - 2 * (samples // 3), samples // 3, samples // 3]
    got: list[list] = [[], [], []]
    for _ in range(500):
        cand = rng.uniform(lo, hi, (4000, 2))
        d12 = pair_distances(sw, cand, (1, 2))
        d = np.minimum(d12, sw.min_distances(cand)) if sw.links == 3 else d12
        ok = d >= sw.clearance
        masks = (ok, ok & (d12 < sw.clearance + sw.b), ok & (d < sw.clearance + 0.5 * sw.b))
        for k, m in enumerate(masks):
            got[k].extend(cand[m][: n[k] - len(got[k])])
        if all(len(g) >= m for g, m in zip(got, n)):
            break
    return np.array(got[0] + got[1] + got[2]).reshape(-1, 2)


def _stats(d: NDArray, scale: float, mask: NDArray) -> dict | None:
    """Max and RMS of the errors ``d`` at the shapes ``mask``, relative to ``scale`` (None: no shape)."""
    d = d[mask].reshape(int(mask.sum()), -1)
    return {"max": float(np.abs(d).max() / scale), "rms": float(np.sqrt(np.mean(d**2)) / scale)} if d.size else None


def check_accuracy(
    table: Table,
    samples: int = 200,
    seed: int = 0,
    box: float = 2.6,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    progress: bool = True,
) -> dict:
    """Surrogate against the direct BEM at random off-grid valid shapes; stored in ``table.meta["accuracy"]``.

    Shapes from :func:`accuracy_shapes` (uniform, near the links 1-2 contact, near any
    contact); the near-boundary statistics use "smallest gap < clearance + b/2" and "gap of
    links 1-2 < clearance + b".  Errors of ``A`` are relative to ``max |A|`` over the table's
    computed nodes, of ``gamma`` to ``max |gamma|`` likewise, of ``M_r`` to ``max |M_r|``.

    Examples
    --------
    >>> from gaitopt import Swimmer
    >>> from gaitopt.surrogate.build import build_table
    >>> tab = build_table(Swimmer(hydrodynamics="decoupled"), (-2.9, 2.9), 0.4, workers=1, progress=False)
    >>> check_accuracy(tab, samples=6, workers=1, progress=False)["samples"]
    6
    """
    th = accuracy_shapes(table, _check_samples(samples), seed, box)
    A, G, M = sample_physics(table.swimmer, th, workers, executor, progress, "accuracy check: BEM")
    s = table.surrogate()
    dA, dG, dM = s.connection(th) - A, s.curvature(th) - G, s.metric(th) - M
    scA = float(np.abs(table.A[table.computed]).max())
    scG = float(np.abs(table.gamma[table.computed]).max())
    scM = float(np.abs(table.metric[table.computed]).max())
    sw = table.swimmer
    near = sw.min_distances(th) < sw.clearance + 0.5 * sw.b
    near12 = pair_distances(sw, th, (1, 2)) < sw.clearance + sw.b
    every = np.ones(len(th), bool)
    worst = int(np.argmax(np.abs(dA).reshape(len(th), -1).max(axis=1)))
    acc = {
        "samples": int(len(th)),
        "near_boundary": int(near.sum()),
        "near_12": int(near12.sum()),
        "seed": seed,
        "box": box,
        "A": _stats(dA, scA, every),
        "A_near_boundary": _stats(dA, scA, near),
        "A_near_12": _stats(dA, scA, near12),
        "gamma": _stats(dG, scG, every),
        "gamma_near_boundary": _stats(dG, scG, near),
        "gamma_near_12": _stats(dG, scG, near12),
        "metric": _stats(dM, scM, every),
        "scales": {"max_abs_A": scA, "max_abs_gamma": scG, "max_abs_metric": scM},
        "worst_A_shape": th[worst].tolist(),
    }
    table.meta["accuracy"] = acc
    return acc


def _distance_errors(table: Table, samples: int, seed: int) -> dict:
    """Spline minus exact pair distances near each pair's constraint: on the feasible side (gap in
    ``[c, c + b]``) and on the infeasible side with the links still apart (gap in ``[0, c)``)."""
    sw = table.swimmer
    rng = np.random.default_rng(seed + 1)
    cand = rng.uniform(-2.6, 2.6, (40 * samples, 2))
    d = np.stack([pair_distances(sw, cand, p) for p in sw.link_pairs()], axis=-1)
    dist = table.pair_distances()
    out = {}
    for k, (i, j) in enumerate(sw.link_pairs()):
        row = {}
        for side, lo, hi in (("feasible", sw.clearance, sw.clearance + sw.b), ("infeasible", 0.0, sw.clearance)):
            sel = (d[:, k] >= lo) & (d[:, k] < hi)
            th = cand[sel][:samples]
            err = np.abs(dist(th)[:, k] - d[sel][:samples, k]) if len(th) else np.zeros(0)
            row[side] = {"shapes": int(len(th)), "max": float(err.max()) if err.size else None,
                         "rms": float(np.sqrt(np.mean(err**2))) if err.size else None}
        out[f"{i}{j}"] = row
    return out


def _loop46_comparison(table: Table, n: int = 129) -> dict:
    """Net motion of loop (4.6), ``n`` samples over one period, simulated with the surrogate and the direct BEM."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    loop = loop46().theta(t)
    s = table.surrogate()
    t1 = time.perf_counter()
    ps = simulate(s, t, loop)[-1]
    t2 = time.perf_counter()
    pb = simulate(table.swimmer, t, loop)[-1]
    t3 = time.perf_counter()
    return {
        "final_pose_surrogate": ps.tolist(),
        "final_pose_bem": pb.tolist(),
        "difference": (ps - pb).tolist(),
        "seconds_surrogate": t2 - t1,
        "seconds_bem": t3 - t2,
    }


def accuracy_report(table: Table, samples: int = 400, seed: int = 0, workers=None, progress: bool = True) -> dict:
    """Surrogate against the direct BEM: ``A``, ``gamma``, ``M_r`` at random valid off-grid shapes
    (:func:`check_accuracy`), the exact pair distances near contact, and the net motion of
    loop (4.6) simulated with both models (``gaitopt table check``)."""
    t0 = time.perf_counter()
    _check_samples(samples)
    acc = check_accuracy(table, samples=samples, seed=seed, workers=workers, progress=progress)
    dd = _distance_errors(table, samples, seed)
    loop = _loop46_comparison(table)
    return {
        "swimmer": table.swimmer.as_dict(),
        "table": table.meta.get("path"),
        "grid": table.meta["grid"],
        "patches": table.meta["patches"],
        "build_seconds": table.meta.get("build_seconds"),
        "valid_fraction": table.meta["valid_fraction"],
        "accuracy": acc,
        "distances_near_clearance": dd,
        "loop46": loop,
        "seconds": time.perf_counter() - t0,
    }


# ---------------------------------------------------------------------------------------------
# markdown
# ---------------------------------------------------------------------------------------------

_INTRO = (
    "Errors of the spline surrogate at seeded random valid off-grid shapes with |theta_i| <= 2.6 "
    "(`Table.check_accuracy`): a third uniform over the valid region, a third near the tip-to-tip "
    "contact of links 1 and 2 (their gap within b of the clearance), a third near any clearance "
    "boundary (smallest gap within b/2 of it), against the direct BEM at the same shapes; "
    "\"near\" columns: smallest gap within b/2 of the clearance, resp. links 1-2 within b.  `A` "
    "errors are relative to max |A| over the table, `gamma` to max |gamma|, `M_r` to max |M_r|.  "
    "Distances: spline minus exact signed distance, in length units (clearance = 1, b = 2), at "
    "random shapes (|theta_i| <= 2.6) where that pair's gap is within b above the clearance "
    "(feasible side) or between contact and the clearance (infeasible side)."
)


def _e(stats: dict | None, key: str = "max") -> str:
    """``stats[key]`` as ``1.23e-06``, or ``-`` where there were no shapes."""
    return "-" if stats is None or stats.get(key) is None else f"{stats[key]:.2e}"


def _connection_rows(reports: list[dict]) -> list[str]:
    """The table of ``A``, ``gamma``, ``M_r`` errors, one row per report."""
    out = [
        "| table | grid | build | shapes (near / near 1-2) | max dA | RMS dA | max dA near | max dA near 1-2 | max dgamma | RMS dgamma | max dM |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in reports:
        a = r["accuracy"]
        g = r["grid"]
        grid = f"{g['shape'][0]}x{g['shape'][1]}, step {g['actual_step']:.4g}" + "".join(f" + {p['shape'][0]}x{p['shape'][1]} patch" for p in r["patches"])
        out.append(
            f"| {r['swimmer']['links']}-link {r['swimmer']['hydrodynamics']} | {grid} | {r['build_seconds']:.0f} s | "
            f"{a['samples']} ({a['near_boundary']} / {a['near_12']}) | {_e(a['A'])} | {_e(a['A'], 'rms')} | {_e(a['A_near_boundary'])} | "
            f"{_e(a['A_near_12'])} | "
            f"{_e(a['gamma'])} | {_e(a['gamma'], 'rms')} | {_e(a['metric'])} |"
        )
    return out


def _distance_rows(reports: list[dict]) -> list[str]:
    """The table of pair-distance errors near the clearance."""
    out = ["| table | pair | side | shapes | max error | RMS error |", "|---|---|---|---:|---:|---:|"]
    for r in reports:
        for pair, sides in r["distances_near_clearance"].items():
            for side, v in sides.items():
                out.append(f"| {r['swimmer']['links']}-link | ({pair[0]}, {pair[1]}) | {side} | {v['shapes']} | {_e(v)} | {_e(v, 'rms')} |")
    return out


def _loop_rows(reports: list[dict]) -> list[str]:
    """The loop (4.6) comparison, one row per report."""
    out = [
        "Loop (4.6), theta1 = -1.5 + 0.46 cos t, theta2 = 1.5 - 0.46 sin t, one period, the same "
        "shape path simulated with the surrogate and with the direct BEM (`gaitopt.physics.motion`, rtol 1e-10):",
        "",
        "| table | net (x, y, beta), surrogate | net (x, y, beta), direct BEM | difference | time surrogate / BEM |",
        "|---|---|---|---|---:|",
    ]
    fmt = ", ".join
    for r in reports:
        lp = r["loop46"]
        out.append(
            f"| {r['swimmer']['links']}-link | ({fmt(f'{v:.8f}' for v in lp['final_pose_surrogate'])}) | "
            f"({fmt(f'{v:.8f}' for v in lp['final_pose_bem'])}) | ({fmt(f'{v:.1e}' for v in lp['difference'])}) | "
            f"{lp['seconds_surrogate']:.2f} s / {lp['seconds_bem']:.1f} s |"
        )
    return out


def accuracy_markdown(reports: list[dict], command: str) -> str:
    """Markdown summary of :func:`accuracy_report` results (``command``: how they were made)."""
    out = ["# Surrogate accuracy (shipped tables against the direct BEM)", "", f"Command: `{command}`", "", _INTRO, ""]
    out += _connection_rows(reports) + [""] + _distance_rows(reports) + [""] + _loop_rows(reports) + [""]
    return "\n".join(out)

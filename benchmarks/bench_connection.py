"""Part 1: cost and accuracy of one three-link coupled connection A(theta), per method and resolution.

Methods (all give ``A`` through the same reduction, eqs. 2.5-2.9; only the fluid added mass differs):

* ``bem_tol``: the package's spectral method, :class:`gaitopt.Swimmer` with ``tol`` (terms chosen
  per body by :func:`gaitopt.physics.bem.auto_terms`), timed as ``Swimmer(tol=...).connection(theta,
  check=False)`` (the clearance check is geometry, not hydrodynamics, and is left out for every
  method);
* ``bem_terms``: the same solver with a fixed number of Laurent terms per body;
* ``source_panels``: the Kanso et al. 2005 / sysplotter baseline (:mod:`source_panels`), panels
  per ellipse;
* ``nystrom``: :mod:`gaitopt.physics.nystrom`, the package's independent check (Kress quadrature);
* ``decoupled``: isolated-ellipse added masses (the decoupled analytic model), error against the
  *coupled* answer.

Reference: the spectral BEM with twice the terms that ``tol = 1e-15`` asks for.  Its own
convergence (against 1.5x the terms) and its agreement with an unrelated discretisation (Nyström)
are reported beside it.  Error = ``max |A - A_ref| / max |A_ref|`` per shape; the table gives the
worst and the median over the test shapes.
"""

from __future__ import annotations

import numpy as np
from _common import median_time, rel_error
from source_panels import PanelSwimmer

from gaitopt.physics.bem import auto_terms
from gaitopt.physics.nystrom import added_mass_nystrom
from gaitopt.physics.swimmer import Swimmer

#: hand-picked shapes: straight, S, C, near-contact C (links 1-2), near-contact links 1-3
FIXED_SHAPES = [(0.0, 0.0), (1.0, 1.0), (-1.5, 1.5), (-2.0, 2.0), (2.3, 0.3)]
#: the package's BEM tolerances and fixed term counts, the baseline's panels per ellipse
BEM_TOLS_FULL = [1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14]
BEM_TOLS_QUICK = [1e-4, 1e-8, 1e-12]
BEM_TERMS_FULL = [8, 12, 16, 24, 32, 48, 64]
BEM_TERMS_QUICK = [8, 24]
PANELS_FULL = [10, 20, 40, 80, 160, 320, 640]
PANELS_QUICK = [10, 20, 40]
NYSTROM_FULL = [128, 256, 512, 1024]
NYSTROM_QUICK = [64, 128]
#: goal of issue 8: relative error 1e-8 in under 1 ms
GOAL_ERROR = 1e-8
GOAL_MS = 1.0


def sample_shapes(swimmer: Swimmer, n_random: int = 3, seed: int = 0) -> list[tuple[float, float]]:
    """The fixed shapes plus ``n_random`` seeded random valid shapes in ``[-2.4, 2.4]^2``."""
    rng = np.random.default_rng(seed)
    out = [s for s in FIXED_SHAPES if swimmer.is_valid(s)]
    while n_random > 0:
        th = tuple(float(v) for v in rng.uniform(-2.4, 2.4, 2))
        if swimmer.is_valid(th):
            out.append(th)
            n_random -= 1
    return out


def reference(swimmer: Swimmer, theta, factor: float = 2.0):
    """Converged connection: spectral BEM with ``factor`` times the terms of ``tol = 1e-15``."""
    n = auto_terms(swimmer.ellipses(theta), 1e-15)
    terms = [int(np.ceil(factor * k)) for k in n]
    I = swimmer.total_inertia(theta, check=False, terms=terms)
    return swimmer.connection_from_inertia(theta, I), terms


def _row(method, resolution, fn, shapes, refs, repeats, min_time, extra=None):
    """Time ``fn(theta)`` over all shapes (median of repeats) and measure its error."""
    errs = [rel_error(fn(th), A) for th, A in zip(shapes, refs)]
    t = median_time(lambda: [fn(th) for th in shapes], repeats=repeats, warmup=0, min_time=min_time)
    row = {
        "method": method,
        "resolution": resolution,
        "ms_per_eval": 1e3 * t["median_s"] / len(shapes),
        "ms_min": 1e3 * t["min_s"] / len(shapes),
        "cpu_ms_per_eval": 1e3 * t["cpu_median_s"] / len(shapes),
        "rel_error": max(errs),
        "rel_error_median": float(np.median(errs)),
        "runs": t["runs"],
    }
    row.update(extra or {})
    return row


def run(quick: bool = False, log=print) -> dict:
    """Measure every method; returns ``{"rows": [...], "reference": {...}, "goal": {...}, "shapes": [...]}``."""
    sw = Swimmer()
    shapes = sample_shapes(sw, n_random=3)
    if quick:
        shapes = shapes[2:5]
    repeats, min_time = (3, 0.01) if quick else (7, 0.2)
    refs, ref_terms = zip(*[reference(sw, th) for th in shapes])
    ref_check = max(rel_error(reference(sw, th, 1.5)[0], A) for th, A in zip(shapes, refs))
    log(f"  reference: terms {ref_terms[0]}..., self-convergence (1.5x vs 2x terms) {ref_check:.1e}")
    rows = []

    for tol in BEM_TOLS_QUICK if quick else BEM_TOLS_FULL:
        s = Swimmer(tol=tol)
        sizes = [sum(2 * k + 1 for k in s.bem_terms(th)) for th in shapes]
        rows.append(
            _row("bem_tol", tol, lambda th, s=s: s.connection(th, check=False), shapes, refs, repeats, min_time,
                 {"unknowns_median": float(np.median(sizes))})
        )
        log(f"  bem tol={tol:.0e}: {rows[-1]['ms_per_eval']:.3f} ms, error {rows[-1]['rel_error']:.1e}")
    for n in BEM_TERMS_QUICK if quick else BEM_TERMS_FULL:
        def fn(th, n=n):
            return sw.connection_from_inertia(th, sw.total_inertia(th, check=False, terms=n))

        rows.append(_row("bem_terms", n, fn, shapes, refs, repeats, min_time, {"unknowns_median": 3 * (2 * n + 1)}))
        log(f"  bem terms={n}: {rows[-1]['ms_per_eval']:.3f} ms, error {rows[-1]['rel_error']:.1e}")
    for n in PANELS_QUICK if quick else PANELS_FULL:
        ps = PanelSwimmer(sw, n)
        rows.append(
            _row("source_panels", n, ps.connection, shapes, refs, repeats if n <= 160 else 3, min_time,
                 {"unknowns_median": 3 * n})
        )
        log(f"  source panels n={n}: {rows[-1]['ms_per_eval']:.3f} ms, error {rows[-1]['rel_error']:.1e}")
    for n in NYSTROM_QUICK if quick else NYSTROM_FULL:
        def fn(th, n=n):
            I = sw.body_inertia() + added_mass_nystrom(sw.ellipses(th), sw.rho, n)
            return sw.connection_from_inertia(th, 0.5 * (I + I.T))

        rows.append(_row("nystrom", n, fn, shapes, refs, 3, 0.0, {"unknowns_median": 3 * n}))
        log(f"  nystrom n={n}: {rows[-1]['ms_per_eval']:.3f} ms, error {rows[-1]['rel_error']:.1e}")
    dec = Swimmer(hydrodynamics="decoupled")
    rows.append(_row("decoupled", "analytic", lambda th: dec.connection(th, check=False), shapes, refs, repeats, min_time))
    log(f"  decoupled: {rows[-1]['ms_per_eval']:.3f} ms, error vs coupled {rows[-1]['rel_error']:.1e}")

    # independent check of the reference: first-order Richardson extrapolation of the two finest
    # panel solutions (the source-panel error falls like 1/n here, see results/benchmarks.md)
    pan = [r for r in rows if r["method"] == "source_panels"]
    n1, n2 = pan[-2]["resolution"], pan[-1]["resolution"]
    rich = max(
        rel_error(2.0 * PanelSwimmer(sw, n2).connection(th) - PanelSwimmer(sw, n1).connection(th), A)
        for th, A in zip(shapes, refs)
    )
    ny = [r for r in rows if r["method"] == "nystrom"][-1]
    # judged on the user-facing setting (tol, automatic terms): a fixed term count that happens to
    # suffice on these shapes is not a guarantee elsewhere
    ours = [r for r in rows if r["method"] == "bem_tol" and r["rel_error"] <= GOAL_ERROR]
    best = min(ours, key=lambda r: r["ms_per_eval"]) if ours else None
    best_cpu = min(ours, key=lambda r: r["cpu_ms_per_eval"]) if ours else None
    goal = {
        "target_rel_error": GOAL_ERROR,
        "target_ms": GOAL_MS,
        "fastest_ours_meeting_error": best,
        "met": bool(best is not None and best["ms_per_eval"] < GOAL_MS),
        # process CPU time: what the wall time would be without other jobs on the machine
        "fastest_ours_meeting_error_cpu": best_cpu,
        "met_cpu_time": bool(best_cpu is not None and best_cpu["cpu_ms_per_eval"] < GOAL_MS),
    }
    panels_at_10 = next(r for r in pan if r["resolution"] == 10)
    reference_info = {
        "definition": "spectral BEM, 2x the Laurent terms chosen for tol=1e-15",
        "self_convergence_1p5x_vs_2x": ref_check,
        "nystrom_finest": {"nodes": ny["resolution"], "rel_error": ny["rel_error"]},
        "source_panels_richardson": {"panels": [n1, n2], "rel_error": rich},
        "panels_10_rel_error": panels_at_10["rel_error"],
    }
    return {"rows": rows, "reference": reference_info, "goal": goal, "shapes": [list(s) for s in shapes]}


def plot(result: dict, path) -> None:
    """Accuracy against time per connection, one line per method, the goal region shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gaitopt.io.atomic import write_with

    labels = {
        "bem_tol": "gaitopt spectral BEM (tol)",
        "bem_terms": "gaitopt spectral BEM (fixed terms)",
        "source_panels": "source panels (Kanso 2005 / sysplotter)",
        "nystrom": "Nyström BIE (gaitopt's check)",
        "decoupled": "decoupled analytic (vs coupled)",
    }
    styles = {"bem_tol": "o-", "bem_terms": "s--", "source_panels": "^-", "nystrom": "d:", "decoupled": "*"}
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    ax.fill_between([1e-3, GOAL_MS], 1e-17, GOAL_ERROR, color="tab:green", alpha=0.12, label="goal: 1e-8 in < 1 ms")
    for method, label in labels.items():
        rs = [r for r in result["rows"] if r["method"] == method]
        if not rs:
            continue
        x = [r["ms_per_eval"] for r in rs]
        y = [max(r["rel_error"], 1e-16) for r in rs]
        ax.loglog(x, y, styles[method], label=label, ms=8 if method == "decoupled" else 5)
        for r, xi, yi in zip(rs, x, y):
            if method in ("source_panels", "nystrom", "bem_tol"):
                txt = f"{r['resolution']:.0e}" if method == "bem_tol" else str(r["resolution"])
                ax.annotate(txt, (xi, yi), textcoords="offset points", xytext=(4, 3), fontsize=7)
    xs = [r["ms_per_eval"] for r in result["rows"]]
    ax.set_xlim(0.5 * min(xs), 2.0 * max(xs))
    ax.set_ylim(1e-16, 2.0)
    ax.set_xlabel("time per connection A(θ) [ms]  (median, single-threaded BLAS)")
    ax.set_ylabel("max |A − A_ref| / max |A_ref|  (worst test shape)")
    ax.set_title("Three-link coupled connection: accuracy against cost")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    write_with(path, lambda p: fig.savefig(p, dpi=130))
    plt.close(fig)

"""Net rotation of the paper's loop (4.6) for the three- and two-link bodies, coupled and decoupled.

Command (writes results/paper_rotations.md and results/paper_rotations.json)::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/paper_rotations.py [--out results]

Loop (4.6): ``th1 = -1.5 + .46 cos t``, ``th2 = 1.5 - .46 sin t``, ``t in [0, 2 pi]``, integrated
along the exact analytic path (:func:`gaitopt.physics.motion.loop46`, no samples) with the direct BEM
connection.  Sections:

1. the net rotation and its convergence in the BEM tolerance ``tol`` and in the integrator's
   ``rtol``, beside the paper's 0.79 rad (three links, coupled) and 0.99 rad (two links);
2. an independent value of the same number: Theorem 3.1, the integral of ``gamma_omega`` over the
   enclosed disk (Gauss-Legendre x trapezoid quadrature of the package's curvature);
3. what the difference from the paper is *not*: a constant-source-panel BEM like the paper's
   (benchmarks/source_panels.py, Kanso et al. 2005) at 10-160 panels per ellipse, and other
   readings of the hinge gap ``c = 2``;
4. the small-loop rate: ``log s(T) = -eps gamma(th0) + error`` for ccw circles of area ``eps``.

Nothing here is tuned toward the paper's numbers.  About a minute and a half on one core.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
for p in (str(ROOT), str(HERE)):
    if p not in sys.path:
        sys.path.insert(0, p)

import numpy as np  # noqa: E402
from source_panels import PanelSwimmer  # noqa: E402

from gaitopt import ShapePath, Swimmer  # noqa: E402
from gaitopt.io.atomic import write_json, write_text  # noqa: E402
from gaitopt.physics import se2  # noqa: E402
from gaitopt.physics.motion import loop46, simulate  # noqa: E402

COMMAND = "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/paper_rotations.py"
PAPER = {3: 0.79, 2: 0.99}  # paper sec. 4.4, coupled links
TWO_PI = 2.0 * np.pi
CONVERGED = {"tol": 1e-12, "rtol": 1e-12, "atol": 1e-14}
TOLS = [1e-6, 1e-8, 1e-10, 1e-12]
RTOLS = [1e-6, 1e-8, 1e-10, 1e-12]

LOOP = loop46()
#: the reference integrator of these convergence studies: scipy's DOP853, whose rtol is a plain
#: local-error tolerance (the package's Magnus quadrature cannot resolve a connection to below
#: the BEM's own noise, so at rtol 1e-12 with BEM tol 1e-12 it would not terminate)
METHOD = "DOP853"


def rotation(model, rtol=CONVERGED["rtol"], atol=CONVERGED["atol"]):
    return float(simulate(model, [0.0, TWO_PI], LOOP, rtol=rtol, atol=atol, method=METHOD)[-1, 2])


def disk_integral(sw, centre=(-1.5, 1.5), r=0.46, nr=14, nphi=28):
    x, w = np.polynomial.legendre.leggauss(nr)
    rr, wr = 0.5 * r * (x + 1.0), 0.5 * r * w
    phi = TWO_PI * np.arange(nphi) / nphi
    pts = np.array([[centre[0] + ri * np.cos(p), centre[1] + ri * np.sin(p)] for ri in rr for p in phi])
    g = sw.curvature(pts).reshape(nr, nphi, 3)
    return float(np.einsum("i,ij->", wr * rr, g[..., 2]) * TWO_PI / nphi)


def section_rotations():
    rows = []
    for links in (3, 2):
        for hyd in ("coupled", "decoupled"):
            r = {"links": links, "hydrodynamics": hyd, "paper_coupled": PAPER[links]}
            if hyd == "coupled":
                r["vs_tol"] = {tol: rotation(Swimmer(links=links, tol=tol)) for tol in TOLS}
            sw = Swimmer(links=links, hydrodynamics=hyd, tol=CONVERGED["tol"])
            r["vs_rtol"] = {rt: rotation(sw, rtol=rt, atol=rt * 1e-2) for rt in RTOLS}
            r["converged"] = r["vs_rtol"][CONVERGED["rtol"]]
            t0 = time.perf_counter()
            r["stokes_disk_integral"] = disk_integral(sw)
            r["stokes_seconds"] = time.perf_counter() - t0
            r["stokes_coarser_grid"] = disk_integral(sw, nr=10, nphi=20)
            rows.append(r)
            print(f"  {links} links {hyd}: {r['converged']:.10f} rad", flush=True)
    return rows


def section_panels(panels=(10, 20, 40, 80, 160)):
    out = {}
    for links in (3, 2):
        out[links] = {n: rotation(PanelSwimmer(Swimmer(links=links), panels=n), rtol=1e-9, atol=1e-11) for n in panels}
        print(f"  panels {links} links: done", flush=True)
    return out


def section_hinge_gap(gaps=(1.0, 2.0, 3.0)):
    out = []
    for links in (3, 2):
        for hyd in ("coupled", "decoupled"):
            vals = {}
            for g in gaps:
                sw = Swimmer(links=links, hydrodynamics=hyd, hinge_gap=g, clearance=0.0)
                vals[g] = rotation(sw, rtol=1e-10, atol=1e-12)
            out.append({"links": links, "hydrodynamics": hyd, "rotation_by_hinge_gap": vals})
    return out


def section_small_loops(th0=(0.6, -0.9), radii=(0.2, 0.1, 0.05, 0.025, 0.0125)):
    sw = Swimmer(tol=CONVERGED["tol"])
    th0 = np.asarray(th0)
    g0 = sw.curvature(th0)
    rows = []
    for r in radii:
        path = ShapePath(
            lambda t, r=r: th0 + r * np.array([np.cos(t), np.sin(t)]),
            lambda t, r=r: r * np.array([-np.sin(t), np.cos(t)]),
        )
        eps = np.pi * r * r
        s = simulate(sw, [0.0, TWO_PI], path, rtol=1e-12, atol=1e-14, method=METHOD)[-1]
        d = se2.log(s) + eps * g0
        rows.append({"r": r, "eps": eps, "error_over_eps": float(np.linalg.norm(d) / eps), "rotation_error_over_eps": float(abs(d[2]) / eps)})
    le = np.log([r["eps"] for r in rows])
    rate = float(np.polyfit(le, np.log([r["error_over_eps"] for r in rows]), 1)[0])
    rate_w = float(np.polyfit(le, np.log([r["rotation_error_over_eps"] for r in rows]), 1)[0])
    return {"theta0": th0.tolist(), "gamma_theta0": g0.tolist(), "rows": rows, "rate": rate, "rotation_rate": rate_w}


def _by_body(rot):
    return {(r["links"], r["hydrodynamics"]): r for r in rot}


def _rotation_tables(rot, seconds):
    """Header and section 1: the converged rotations and their convergence in tol and rtol."""
    by = _by_body(rot)
    L = [
        "# Net rotation of the paper's loop (4.6)",
        "",
        f"Command: `{COMMAND}` ({seconds:.0f} s on one core).",
        "",
        "Loop (4.6): th1 = -1.5 + .46 cos t, th2 = 1.5 - .46 sin t, t in [0, 2 pi] (clockwise in the",
        "shape plane), exact analytic path, direct BEM connection, DOP853. Body: a = 20, a/b = 10,",
        "hinge gap 2 (conventions: docs/theory.md). Converged settings: BEM tol 1e-12, rtol 1e-12, atol 1e-14.",
        "",
        "## 1. Net rotation (rad)",
        "",
        "| body | paper (coupled) | ours, coupled | ours, decoupled | Stokes check, coupled | Stokes check, decoupled |",
        "|---|---|---|---|---|---|",
    ]
    for links in (3, 2):
        c, d = by[(links, "coupled")], by[(links, "decoupled")]
        L.append(
            f"| {links} links | {PAPER[links]:.2f} | {c['converged']:.6f} | {d['converged']:.6f} | "
            f"{c['stokes_disk_integral']:.6f} | {d['stokes_disk_integral']:.6f} |"
        )
    L += [
        "",
        "Stokes check: Theorem 3.1, beta = iint gamma_omega over the disk (the loop is clockwise), by",
        "14 x 28 Gauss-Legendre x trapezoid quadrature of `Swimmer.curvature` (difference from the",
        "10 x 20 grid: "
        + ", ".join(f"{abs(r['stokes_disk_integral'] - r['stokes_coarser_grid']):.0e}" for r in rot)
        + ").",
        "",
        "Convergence of the coupled value in the BEM tolerance (rtol 1e-12):",
        "",
        "| body | " + " | ".join(f"tol {t:g}" for t in TOLS) + " |",
        "|---|" + "---|" * len(TOLS),
    ]
    for links in (3, 2):
        L.append(f"| {links} links | " + " | ".join(f"{by[(links, 'coupled')]['vs_tol'][t]:.10f}" for t in TOLS) + " |")
    L += [
        "",
        "Convergence in the integrator's rtol (atol = rtol / 100; BEM tol 1e-12):",
        "",
        "| body | " + " | ".join(f"rtol {t:g}" for t in RTOLS) + " |",
        "|---|" + "---|" * len(RTOLS),
    ]
    for r in rot:
        L.append(f"| {r['links']} links {r['hydrodynamics']} | " + " | ".join(f"{r['vs_rtol'][t]:.10f}" for t in RTOLS) + " |")
    return L


def _alternatives_tables(rot, panels, gaps):
    """Section 2: the source-panel BEM and other readings of the hinge gap."""
    by = _by_body(rot)
    L = []
    L += ["", "## 2. What the differences are not", ""]
    ns = list(panels[3])
    L += [
        "A constant-strength source-panel BEM (the method of the paper's reference [4]; panels",
        "equispaced in the ellipse parameter), same reduction and integrator (rtol 1e-9):",
        "",
        "| body | " + " | ".join(f"{n} panels" for n in ns) + " | ours (converged) | paper |",
        "|---|" + "---|" * (len(ns) + 2),
    ]
    for links in (3, 2):
        L.append(
            f"| {links} links coupled | "
            + " | ".join(f"{panels[links][n]:.4f}" for n in ns)
            + f" | {by[(links, 'coupled')]['converged']:.4f} | {PAPER[links]:.2f} |"
        )
    gs = list(gaps[0]["rotation_by_hinge_gap"])
    L += [
        "",
        "Other readings of the paper's hinge dimension c = 2 (hinge gap g, clearance check off):",
        "",
        "| body | " + " | ".join(f"g = {g:g}" for g in gs) + " |",
        "|---|" + "---|" * len(gs),
    ]
    for r in gaps:
        L.append(f"| {r['links']} links {r['hydrodynamics']} | " + " | ".join(f"{r['rotation_by_hinge_gap'][g]:.4f}" for g in gs) + " |")
    return L


def _discussion(rot, panels, gaps):
    """Section 3: what the converged values and section 2 say about the paper's numbers."""
    by = _by_body(rot)
    L = []
    c3, d3, c2 = by[(3, "coupled")]["converged"], by[(3, "decoupled")]["converged"], by[(2, "coupled")]["converged"]
    d_tol = max(abs(r["vs_tol"][1e-8] - r["vs_tol"][1e-12]) for r in rot if "vs_tol" in r)
    d_rtol = max(abs(r["vs_rtol"][1e-8] - r["vs_rtol"][1e-12]) for r in rot)
    d_stokes = max(abs(r["stokes_disk_integral"] - r["converged"]) for r in rot)
    g3 = gaps[0]["rotation_by_hinge_gap"]
    gap_spread = max(abs(v / g3[2.0] - 1.0) for v in g3.values())
    p3 = list(panels[3].values())
    from_above = all(x > y for x, y in zip(p3, p3[1:])) and p3[-1] > c3
    bracket = [(n, m) for n, m in zip(list(panels[2]), list(panels[2])[1:]) if (panels[2][n] - 0.99) * (panels[2][m] - 0.99) <= 0]
    panel_text = [
        "A source-panel BEM like the paper's " + ("converges to our value from above" if from_above else "does not converge monotonically")
        + f" (section 2: {p3[0]:.3f} at {list(panels[3])[0]} panels per ellipse, {p3[-1]:.3f} at {list(panels[3])[-1]}), so a",
        "coarse 2006 panel resolution would have given a *larger* three-link rotation, not 0.79;",
    ]
    L += [
        "",
        "## 3. Discussion",
        "",
        "Our converged values are settled to the digits shown: the BEM agrees with the independent",
        "Nyström solution to rounding (results/bem_convergence.md); the rotation changes by at most",
        f"{d_tol:.0e} between BEM tol 1e-8 and 1e-12 and by at most {d_rtol:.0e} between rtol 1e-8 and 1e-12;",
        f"the Stokes area integral of the curvature reproduces it to {d_stokes:.0e}. The differences from the",
        "paper are therefore in the paper's computation or in the body it describes.",
        "",
        f"Three links: ours {c3:.3f} (coupled) against the paper's 0.79 ({100 * (c3 / 0.79 - 1):+.0f}%).",
        *panel_text,
        f"other readings of the hinge gap change our coupled value by at most {100 * gap_spread:.1f}%. We cannot",
        f"explain this difference. We note that our *decoupled* three-link value, {d3:.3f}, is within",
        f"{abs(100 * (d3 / 0.79 - 1)):.1f}% of the paper's coupled 0.79, and that the paper chose loop (4.6) to enclose a",
        "curvature volume of pi/4 = 0.785 by its own curvature (sec. 4.1, Fig. 4), so its 0.79 also",
        "reflects its own curvature values.",
        "",
        f"Two links: ours {c2:.3f} (coupled) against the paper's 0.99 ({100 * (c2 / 0.99 - 1):+.1f}%)."
        + (
            f" The source-panel BEM passes through 0.99 between {bracket[0][0]} and {bracket[0][1]} panels per ellipse:"
            " a resolution effect of this size is plausible for the paper's value."
            if bracket
            else " The source-panel BEM does not pass through 0.99 at the resolutions tried."
        ),
        "",
    ]
    return L


def _small_loops_table(small):
    """Section 4: the rate at which small circles approach the first Magnus term."""
    L = []
    L += [
        "## 4. Small loops: rate of log s(T) -> -eps gamma(th0)",
        "",
        f"Three links, coupled, ccw circles of radius r about th0 = {tuple(small['theta0'])} (area eps = pi r^2);",
        f"gamma(th0) = ({', '.join(f'{v:.5g}' for v in small['gamma_theta0'])}).",
        "",
        "| r | eps | abs(log s(T) + eps gamma) / eps | rotation part / eps |",
        "|---|---|---|---|",
    ]
    for r in small["rows"]:
        L.append(f"| {r['r']:g} | {r['eps']:.3e} | {r['error_over_eps']:.3e} | {r['rotation_error_over_eps']:.3e} |")
    L += [
        "",
        f"Fitted: error/eps ~ eps^{small['rate']:.3f} (expected 1/2: the translation part changes with the",
        "start point by a bracket O(r) x O(eps)); rotation part ~ eps^"
        f"{small['rotation_rate']:.3f} (expected 1: Abelian, and the linear term of gamma integrates to",
        "zero over a disk centred at th0).",
        "",
    ]
    return L


def markdown(rot, panels, gaps, small, seconds):
    """The Markdown report of the four sections."""
    L = _rotation_tables(rot, seconds) + _alternatives_tables(rot, panels, gaps) + _discussion(rot, panels, gaps) + _small_loops_table(small)
    return "\n".join(L)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "results"))
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    print("rotations", flush=True)
    rot = section_rotations()
    print("source panels", flush=True)
    panels = section_panels()
    print("hinge gap readings", flush=True)
    gaps = section_hinge_gap()
    print("small loops", flush=True)
    small = section_small_loops()
    seconds = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(
        out / "paper_rotations.json",
        {
            "command": COMMAND,
            "seconds": seconds,
            "loop": "th1 = -1.5 + .46 cos t, th2 = 1.5 - .46 sin t, t in [0, 2 pi]",
            "converged_settings": CONVERGED,
            "paper": PAPER,
            "rotations": rot,
            "source_panels": panels,
            "hinge_gap": gaps,
            "small_loops": small,
        },
    )
    write_text(out / "paper_rotations.md", markdown(rot, panels, gaps, small, seconds))
    print(f"wrote {out / 'paper_rotations.md'} and .json ({seconds:.0f} s)")


if __name__ == "__main__":
    main()

"""Added-mass convergence: error against resolution for the spectral BEM and the Nyström check.

Command (writes results/bem_convergence.md and results/bem_convergence.json)::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bem_convergence.py [--out results]

Tables:

1. a single paper link (a = 20, b = 2) and a 2:1 ellipse against Lamb's analytic added mass;
2. three-link (and two-link) shapes, including two within 1e-3 of the clearance limit, against a
   converged reference (the BEM with 150 terms per body; its agreement with the Nyström method at
   384 nodes per body is listed beside it), as a function of the BEM's Laurent terms per body and
   the Nyström nodes per body;
3. ``auto_terms``: the error obtained for a requested ``tol`` (the calibration of ``bem.RATE``),
   worst over the listed shapes and over random valid shapes.

Error = ``max_ij |M_ij - R_ij| / sqrt(R_ii R_jj)`` (unit-free; the rotational entries are ~5000x the
translational ones).  About a minute on one core.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from gaitopt import Ellipse, Swimmer, added_mass, isolated_added_mass  # noqa: E402
from gaitopt.io.atomic import write_json, write_text  # noqa: E402
from gaitopt.physics import bem  # noqa: E402
from gaitopt.physics.nystrom import added_mass_nystrom  # noqa: E402

COMMAND = "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bem_convergence.py"
BEM_TERMS = [4, 8, 12, 16, 24, 32, 40, 48, 56, 64, 80]
NYS_NODES = [32, 64, 96, 128, 160, 192, 256]
TOLS = [1e-6, 1e-8, 1e-10, 1e-12]
#: the value of bem.RATE before this benchmark's calibration, shown for comparison
FORMER_RATE = 2.5


def err(M, R):
    d = np.sqrt(np.abs(np.outer(np.diag(R), np.diag(R))))
    return float(np.max(np.abs(M - R) / d))


def shapes():
    sw3, sw2 = Swimmer(links=3), Swimmer(links=2)
    return [
        ("3 links, straight (0, 0)", sw3, (0.0, 0.0)),
        ("3 links, loop (4.6) centre (-1.5, 1.5)", sw3, (-1.5, 1.5)),
        ("3 links, C near contact (2.10418, -2.10418)", sw3, (2.10418, -2.10418)),
        ("3 links, fold near contact (2.39147, 0)", sw3, (2.39147, 0.0)),
        ("2 links, C near contact (2.10418, -2.10418)", sw2, (2.10418, -2.10418)),
    ]


def single_table():
    rows = []
    for e in (Ellipse(20.0, 2.0), Ellipse(2.0, 1.0)):
        ref = isolated_added_mass(e)
        r = {"ellipse": f"a={e.a:g}, b={e.b:g}", "bem": {}, "nystrom": {}}
        for n in (2, 4, 8):
            r["bem"][n] = err(added_mass([e], terms=n, symmetrize=False), ref)
        for n in NYS_NODES:
            r["nystrom"][n] = err(added_mass_nystrom([e], n=n), ref)
        rows.append(r)
    return rows


def multi_table():
    rows = []
    for name, sw, th in shapes():
        el = sw.ellipses(th)
        t0 = time.perf_counter()
        ref = added_mass(el, terms=150, symmetrize=False)
        t_ref = time.perf_counter() - t0
        nys_ref = added_mass_nystrom(el, n=384)
        r = {
            "shape": name,
            "theta": list(th),
            "min_gap": min(sw.distances(th).values()),
            "reference": "BEM, 150 terms per body",
            "reference_vs_nystrom384": err(nys_ref, ref),
            "reference_seconds": t_ref,
            "auto_terms_default_tol": bem.auto_terms(el, bem.DEFAULT_TOL),
            "bem": {n: err(added_mass(el, terms=n, symmetrize=False), ref) for n in BEM_TERMS},
            "nystrom": {n: err(added_mass_nystrom(el, n=n), ref) for n in NYS_NODES},
        }
        rows.append(r)
        print(f"  {name}: done", flush=True)
    return rows


def tol_table(n_random: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    sets = []
    for links in (3, 2):
        sw = Swimmer(links=links)
        listed = [th for _, s, th in shapes() if s.links == links]
        rand = []
        while len(rand) < n_random:
            th = tuple(rng.uniform(-2.6, 2.6, 2))
            if sw.is_valid(th):
                rand.append(th)
        for label, ths in (("listed shapes", listed), (f"{n_random} random valid shapes", rand)):
            sets.append((links, label, sw, ths, [added_mass_nystrom(sw.ellipses(th), n=384) for th in ths]))
    rows = []
    for rate in (bem.RATE, FORMER_RATE):
        for links, label, sw, ths, refs in sets:
            r = {"links": links, "shapes": label, "RATE": rate, "worst_error_over_tol": {}, "mean_max_terms": {}}
            for tol in TOLS:
                worst, terms = 0.0, []
                for th, R in zip(ths, refs):
                    el = sw.ellipses(th)
                    nk = bem.auto_terms(el, tol, rate=rate)
                    terms.append(max(nk))
                    worst = max(worst, err(added_mass(el, terms=nk, symmetrize=False), R) / tol)
                r["worst_error_over_tol"][tol] = worst
                r["mean_max_terms"][tol] = float(np.mean(terms))
            rows.append(r)
    return rows


def fmt(x):
    return f"{x:.1e}"


def markdown(single, multi, tols, seconds):
    L = [
        "# Added-mass convergence (spectral BEM and the independent Nyström check)",
        "",
        f"Command: `{COMMAND}` ({seconds:.0f} s on one core).",
        "",
        "Error = max_ij |M_ij - R_ij| / sqrt(R_ii R_jj) against the reference R named in each table.",
        "BEM: `gaitopt.physics.bem.added_mass(ellipses, terms=N)` (Laurent terms per body, 2N+1 collocation",
        "points). Nyström: `gaitopt.physics.nystrom.added_mass_nystrom(ellipses, n=n)` (n nodes per body, Kress",
        "product quadrature for the log-singular self term).",
        "",
        "## 1. Single ellipse against Lamb's analytic added mass",
        "",
        "| ellipse | BEM N=2 | N=4 | N=8 | " + " | ".join(f"Nyström n={n}" for n in NYS_NODES) + " |",
        "|---|" + "---|" * (3 + len(NYS_NODES)),
    ]
    for r in single:
        L.append(
            f"| {r['ellipse']} | "
            + " | ".join(fmt(r["bem"][n]) for n in (2, 4, 8))
            + " | "
            + " | ".join(fmt(r["nystrom"][n]) for n in NYS_NODES)
            + " |"
        )
    L += [
        "",
        "The BEM's self block is an exact Fourier basis: an isolated ellipse is exact (to rounding) with",
        "two terms. The Nyström self term converges like ((a - b)/(a + b))^n: (9/11)^n for a/b = 10.",
        "",
        "## 2. Linked ellipses against a converged reference (BEM, 150 terms per body)",
        "",
        "| shape | min gap | ref vs Nyström 384 | auto terms (tol 1e-10) | "
        + " | ".join(f"BEM N={n}" for n in BEM_TERMS)
        + " |",
        "|---|---|---|---|" + "---|" * len(BEM_TERMS),
    ]
    for r in multi:
        L.append(
            f"| {r['shape']} | {r['min_gap']:.4f} | {fmt(r['reference_vs_nystrom384'])} | {r['auto_terms_default_tol']} | "
            + " | ".join(fmt(r["bem"][n]) for n in BEM_TERMS)
            + " |"
        )
    L += ["", "| shape | " + " | ".join(f"Nyström n={n}" for n in NYS_NODES) + " |", "|---|" + "---|" * len(NYS_NODES)]
    for r in multi:
        L.append(f"| {r['shape']} | " + " | ".join(fmt(r["nystrom"][n]) for n in NYS_NODES) + " |")
    L += [
        "",
        "Both methods converge geometrically to the same matrix (rounding level ~1e-14 at the end);",
        "the near-contact shapes (gap within 1e-3 of the clearance 1 = 0.5 b) need more BEM",
        "terms, as `auto_terms` predicts from the Joukowski modulus of the nearest other body.",
        "",
        "## 3. `auto_terms(tol)`: worst error / tol",
        "",
        f"Current `bem.RATE = {tols[0]['RATE']}`; rows with RATE = {FORMER_RATE} (the former value, set",
        "temporarily by this benchmark) for comparison.",
        "",
        "| RATE | links | shapes | " + " | ".join(f"tol {t:g}" for t in TOLS) + " | mean max terms at tol 1e-10 |",
        "|---|---|---|" + "---|" * len(TOLS) + "---|",
    ]
    for r in tols:
        L.append(
            f"| {r['RATE']} | {r['links']} | {r['shapes']} | "
            + " | ".join(f"{r['worst_error_over_tol'][t]:.3f}" for t in TOLS)
            + f" | {r['mean_max_terms'][1e-10]:.1f} |"
        )
    L += [
        "",
        "Reference here: Nyström with 384 nodes per body. Values <= 1 mean the requested tolerance is",
        "met. The worst cases of the former RATE are two-link shapes with well-separated links, where",
        "only 4-8 terms are used and the error's prefactor exceeds 1 (tests/physics/test_bem.py checks the",
        "current value at 13 shapes, four tolerances).",
        "",
    ]
    return "\n".join(L)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "results"))
    p.add_argument("--random", type=int, default=40, help="random valid shapes per body in table 3")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    print("single ellipse", flush=True)
    single = single_table()
    print("linked ellipses", flush=True)
    multi = multi_table()
    print("auto_terms calibration", flush=True)
    tols = tol_table(args.random)
    seconds = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(
        out / "bem_convergence.json",
        {"command": COMMAND, "seconds": seconds, "single_ellipse": single, "linked": multi, "auto_terms": tols},
    )
    write_text(out / "bem_convergence.md", markdown(single, multi, tols, seconds))
    print(f"wrote {out / 'bem_convergence.md'} and .json ({seconds:.0f} s)")


if __name__ == "__main__":
    main()

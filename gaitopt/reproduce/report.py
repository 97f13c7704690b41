"""The paper report: :func:`run` regenerates the paper's results side by side with its claims.

Writes ``OUT/REPORT.md`` and, under ``OUT/report/``, one PNG per paper figure with the numbers
behind it (CSV / JSON of the same name).  Sources:

* curvature maps of the coupled bodies: the shipped tables (:func:`gaitopt.surrogate.store.get_table`);
  decoupled maps sampled on demand (:func:`gaitopt.surrogate.sampled.sample_maps`, cheap); in quick
  mode every map is sampled on the fly on a coarse grid (:mod:`gaitopt.reproduce.maps`);
* net motions: direct BEM simulation (:func:`gaitopt.physics.motion.simulate`);
* Fig. 8 / 14: direct BEM along the C-shape line (:mod:`gaitopt.theory.studies`);
* small-amplitude theory: :mod:`gaitopt.theory.magnus`, :mod:`gaitopt.theory.controllability` on the
  coupled surrogate;
* gait design: :mod:`gaitopt.inspection.design` (``rotation_gait_from_straight``, ``zero_curvature_points``).

One function per paper section, in :mod:`gaitopt.reproduce.sections_connection` (maps, loop (4.6),
the gait from straight, coupling), :mod:`gaitopt.reproduce.sections_geometry` (Figs. 8, 14) and
:mod:`gaitopt.reproduce.sections_motion` (sideways, Magnus, controllability, forward); the text is
:mod:`gaitopt.reproduce.writer`.  Nothing is tuned to the paper's numbers: each verdict in the claims
table compares a computed value with the paper's by the rule stated beside it.
"""

from __future__ import annotations

import time
from pathlib import Path

from gaitopt.io.atomic import default_output, output_set, write_json
from gaitopt.io.progress import Progress
from gaitopt.plotting.common import set_fast
from gaitopt.reproduce.sections_connection import coupling_section, from_straight_section, loop_section, maps_section
from gaitopt.reproduce.sections_geometry import geometry_section
from gaitopt.reproduce.sections_motion import controllability_section, forward_section, magnus_section, sideways_section
from gaitopt.reproduce.settings import Context, Settings
from gaitopt.reproduce.writer import write_report

#: the sections in the order they run (later ones use the maps and results of earlier ones)
SECTIONS = (
    maps_section,
    loop_section,
    from_straight_section,
    geometry_section,
    coupling_section,
    sideways_section,
    magnus_section,
    controllability_section,
    forward_section,
)
#: total weight of the progress steps of :data:`SECTIONS` (four maps of weight 4, then 33)
PROGRESS_TOTAL = 4 * 4 + 33


def run(out: str | Path | None = None, quick: bool = False, grid: int | None = None, progress: bool = True) -> dict:
    """Regenerate the report in ``out``; returns the computed results (also written as JSON).

    Parameters
    ----------
    out
        Output directory (created if missing): ``REPORT.md`` and ``report/``; default
        ``gaitopt-out/reproduce`` (:func:`~gaitopt.io.atomic.default_output`; results/regenerate.sh writes results/).
    quick
        Coarse grids sampled on the fly and loose tolerances (well under two minutes).
    grid
        Points per axis of the maps sampled on the fly, in [5, 241] (default 13 quick, 59 full).
    progress
        Show a progress bar on stderr.

    Examples
    --------
    >>> run("/tmp/repro", quick=True, grid=7, progress=False)  # doctest: +SKIP
    """
    out = default_output("reproduce") if out is None else out
    s = Settings.make(quick, grid)
    bar = Progress(total=PROGRESS_TOTAL, enabled=progress)
    # REPORT.md and report/ are one output set: staged, swapped in at the end (previous or new, never a mix)
    with output_set(out, "out") as stage:
        fig_dir = stage / "report"
        fig_dir.mkdir()
        ctx = Context(stage, fig_dir, s, bar)
        t0 = time.monotonic()
        was_fast = set_fast(s.quick)
        try:
            for section in SECTIONS:
                section(ctx)
        finally:
            set_fast(was_fast)  # the draft mode is this run's, not the process's
        ctx.results["runtime_s"] = time.monotonic() - t0
        write_json(ctx.path("results.json"), {"settings": s.as_json(), "results": ctx.results, "claims": ctx.claims})
        write_report(ctx)
    bar.close()
    return ctx.results

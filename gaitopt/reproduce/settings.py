"""What one report run shares: the paper's numbers, the run's resolution (:class:`Settings`) and the
:class:`Context` that collects results and the claims table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gaitopt.errors import UserError
from gaitopt.io.progress import Progress

#: what the paper states (numbers quoted from the text)
PAPER = {
    "beta_46_design": math.pi / 4,  # sec. 4.1: (4.6) encloses -pi/4 -> net rotation pi/4
    "beta_46_three_link": 0.79,  # sec. 4.4
    "beta_46_two_link": 0.99,  # sec. 4.4
    "beta_from_straight": math.pi / 2,  # sec. 4.1, Fig. 7
}
#: relative difference below which a number "agrees"
AGREE_REL = 0.05
#: half-width of the shape box of the curvature maps (rad)
THETA_MAX = 2.9
#: largest number of grid points per axis drawn and written to CSV
MAX_PLOT_POINTS = 121
#: allowed points per axis of maps sampled on the fly
GRID_RANGE = (5, 241)
#: default points per axis of maps sampled on the fly: quick mode, full mode
DEFAULT_GRID = {True: 13, False: 59}


@dataclass
class Settings:
    """Resolution of one run (``quick`` for tests and first-time users)."""

    quick: bool
    grid: int  # points per axis of maps sampled on the fly (quick: all maps; full: decoupled)
    n_t: int  # output samples of a simulated cycle
    rtol: float  # direct-BEM simulation tolerance
    r: NDArray  # distances along the C-shape line
    gaps: tuple
    aspects: tuple
    magnus_bases: tuple
    magnus_eps: tuple
    sideways_radii: tuple

    @classmethod
    def make(cls, quick: bool, grid: int | None = None) -> Settings:
        """The settings of a quick or a full run; ``grid`` overrides the on-the-fly grid.

        Examples
        --------
        >>> Settings.make(True).grid, Settings.make(False, grid=21).grid
        (13, 21)
        """
        lo, hi = GRID_RANGE
        if grid is not None and not (lo <= int(grid) <= hi):
            raise UserError(f"grid: {grid!r}: an integer number of points per axis in [{lo}, {hi}] is allowed")
        if quick:
            return cls(
                quick=True,
                grid=int(grid or DEFAULT_GRID[True]),
                n_t=97,
                rtol=1e-6,
                r=np.linspace(0.0, 3.0, 9 if grid is None or grid >= 9 else 6),
                gaps=(1.0, 2.0, 4.0),
                aspects=(5.0, 10.0, 20.0),
                magnus_bases=((-1.5, 1.5), (0.8, 0.4)),
                magnus_eps=(0.2, 0.1, 0.05),
                sideways_radii=(0.2, 0.1),
            )
        return cls(
            quick=False,
            grid=int(grid or DEFAULT_GRID[False]),
            n_t=401,
            rtol=1e-9,
            r=np.round(np.arange(0.0, 3.2001, 0.05), 10),
            gaps=(1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
            aspects=(4.0, 5.0, 7.5, 10.0, 15.0, 20.0),
            magnus_bases=((-1.5, 1.5), (0.8, 0.4), (0.0, -1.2)),
            magnus_eps=(0.2, 0.1, 0.05, 0.025, 0.0125),
            sideways_radii=(0.2, 0.1, 0.05, 0.025),
        )

    def as_json(self) -> dict:
        """The settings as JSON-able values (arrays as lists)."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}


@dataclass
class Context:
    """Where a run writes, its settings and progress bar, the maps, results and claims so far."""

    out: Path
    fig_dir: Path
    s: Settings
    bar: Progress
    maps: dict = field(default_factory=dict)
    results: dict = field(default_factory=dict)
    claims: list = field(default_factory=list)

    def path(self, name: str) -> Path:
        """The path of a figure or data file in ``report/``."""
        return self.fig_dir / name

    def claim(self, where: str, claim: str, paper: str, ours: str, agrees: bool | None, note: str = "") -> None:
        """Add a row to the claims table (``agrees``: True, False, or None for "n/a")."""
        verdict = {True: "agrees", False: "differs", None: "n/a"}[agrees]
        self.claims.append({"where": where, "claim": claim, "paper": paper, "reproduced": ours, "verdict": verdict, "note": note})

    def number_claim(self, where: str, claim: str, paper: float, ours: float, reason: str) -> None:
        """A numerical claim: agrees when the relative difference is at most :data:`AGREE_REL`;
        ``reason`` is appended to the note when it differs."""
        rel = abs(ours - paper) / abs(paper)
        ok = rel <= AGREE_REL
        note = f"relative difference {100 * rel:.1f}% (agree: <= {100 * AGREE_REL:.0f}%)"
        if not ok and reason:
            note += "; " + reason
        self.claim(where, claim, f"{paper:.4g}", f"{ours:.4g}", ok, note)

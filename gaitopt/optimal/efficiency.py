"""The efficiency objective: the most displacement in one direction per effort, with the gait's amplitude free.

The field's convention (Hatton et al. 2021; sysplotter's optimiser, ``solvedifffmincon.m``):
maximise ``z / effort``, with ``z`` the net displacement per cycle in a chosen direction (``x``,
``y`` or ``beta``; the other two SE(2) components held at 0) and the effort a cost of the loop
raised to the power that makes the ratio independent of how fast the loop is run.  A drift-free
system moves the same ``z`` whatever the timing, so running the same loop ``c`` times slower
(period ``c T``) scales an effort that is quadratic in the rates, ``int |theta'|^2 dt`` or
``int theta'^T M_r theta' dt``, by ``1 / c``, and ``int |tau|^2 dt`` (``tau ~ theta''``, ``theta'^2``)
by ``1 / c^3``.  With ``k`` such that the effort scales as ``c^(1 - k)`` the ratio

    eta = z / (T^(k - 1) J)^(1/k),        k = 2 (path, energy),  k = 4 (torque)

does not depend on ``c``: it is the speed ``z / T`` reached at unit mean effort rate ``J / T = 1``
(``eta = (z / T) / (J / T)^(1/k)``), so the fixed period of the NLP does not matter.  For the
quadratic efforts ``(T J)^(1/2)`` is, at the optimum (the NLP runs the loop at constant speed in
the effort's metric, which minimises ``J`` for a given path at fixed ``T``), the length of the
shape path: ``path`` gives ``z / s`` with ``s`` the flat path length (sysplotter's "pathlength
coord"), ``energy`` ``z / s_M`` with ``s_M`` the length in the kinetic-energy metric ``M_r``
(sysplotter's "pathlength metric", its path-length efficiency, exponent 1 on the length);
``torque`` is sysplotter's ``z / (int |tau|^2 dt)^(1/4)`` at its fixed period, times the constant
``T^(-3/4)``.  sysplotter's "mechanical power" cost (exponent 1/3) is not implemented: the net
signed work over a cycle is zero in a perfect fluid, but a power cost such as ``int |tau . theta'| dt``
is not (it scales as ``c^-2`` when the loop runs ``c`` times slower, hence ``k = 3``); it would need a
smoothed absolute value in the NLP.

The NLP (:mod:`gaitopt.optimal.nlp`) minimises ``-eta`` (so the multistart's "smallest objective"
is the most efficient gait); :attr:`~gaitopt.optimal.solution.Solution.objective` is ``-eta``.
A loop run ``n`` times per period has the same ``eta``; :func:`rate_bound` keeps the windings
resolvable by the intervals (``max_step``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

DIRECTIONS = ("x", "y", "beta")
EFFORTS = ("path", "energy", "torque")
#: the exponent k: the effort of a loop run c times slower is c^(1 - k) times its own
EXPONENT = {"path": 2, "energy": 2, "torque": 4}
#: the displacement per cycle the seed loops are sized for, in the direction's unit (hinge
#: distances l for x and y, radians for beta); the NLP then frees the amplitude
SEED_DISPLACEMENT = {"x": 1.0, "y": 1.0, "beta": 0.3}


@dataclass(frozen=True)
class EfficiencySettings:
    """Section ``[efficiency]`` of a problem file (with ``objective = "efficiency"``).

    Examples
    --------
    >>> e = EfficiencySettings("x", "torque")
    >>> e.component, e.k, e.target_components()
    (0, 4, {'y': 0.0, 'beta': 0.0})
    """

    direction: str = "x"
    """The displacement maximised: ``x`` (forward), ``y`` (sideways) or ``beta`` (rotation)."""
    effort: str = "path"
    """The effort it is divided by: ``path``, ``energy`` or ``torque`` (the minimum-effort objectives)."""
    max_step: float = 1.0
    """Largest change of a joint angle over one collocation interval (rad): the rate bound
    ``|theta_i'| <= max_step N / T``.  ``eta`` is the same for a loop run once or ``n`` times per
    period, and without it the NLP can wind a loop many times, too fast for its intervals to
    resolve (sideways: 27 windings in 24 intervals, links overlapping between the points)."""

    @property
    def component(self) -> int:
        """Index of the direction in ``(x, y, beta)``."""
        return DIRECTIONS.index(self.direction)

    @property
    def k(self) -> int:
        """The exponent ``k`` of ``eta = z / (T^(k-1) J)^(1/k)``."""
        return EXPONENT[self.effort]

    def target_components(self) -> dict[str, float]:
        """The other two components, held at 0 (the problem's ``Target``)."""
        return {name: 0.0 for name in DIRECTIONS if name != self.direction}

    def unit(self, length: str = "L") -> str:
        """The unit of ``eta``, e.g. ``"L/rad"`` (path, x) or ``"L/(rho L^4 time^-1)^(1/2)"`` (energy)."""
        z = "rad" if self.direction == "beta" else length
        effort = {"path": "rad", "energy": f"(rho {length}^4)^(1/2)", "torque": f"(rho {length}^4)^(1/2)"}[self.effort]
        return f"{z}/{effort}"


def parse_efficiency(reader) -> EfficiencySettings:
    """The :class:`EfficiencySettings` of an ``[efficiency]`` section (a :class:`~gaitopt.io.toml.SectionReader`).

    Examples
    --------
    >>> from gaitopt.io.toml import SectionReader
    >>> parse_efficiency(SectionReader({"direction": "y"}, "p.toml", "efficiency"))
    EfficiencySettings(direction='y', effort='path', max_step=1.0)
    """
    settings = EfficiencySettings(reader.choice("direction", "x", DIRECTIONS), reader.choice("effort", "path", EFFORTS),
                                  reader.number("max_step", EfficiencySettings.max_step, lo=0.0, hi=3.0, lo_open=True))
    reader.done()
    return settings


def efficiency(z, J, T: float, k: int):
    """``eta = z / (T^(k-1) J)^(1/k)`` for numbers, arrays or CasADi symbols (speed at unit mean effort rate).

    Examples
    --------
    >>> round(efficiency(2.0, 0.25, 4.0, 2), 12)  # z / sqrt(T J): 2 per unit path length
    2.0
    >>> round(efficiency(2.0, 0.25 / 2, 8.0, 2), 12)  # the same loop run twice as slowly: J halves
    2.0
    """
    return z / (T ** (k - 1) * J) ** (1.0 / k)


def seed_problem(problem):
    """The problem the initial loops are made for: for ``objective = "efficiency"`` the
    minimum-effort problem with the direction's target :data:`SEED_DISPLACEMENT` (the other
    components 0); any other problem unchanged.

    Examples
    --------
    >>> seed_problem(problem).target  # doctest: +SKIP
    Target(x=2.2, y=0.0, beta=0.0)
    """
    eff = getattr(problem, "efficiency", None)
    if problem.objective != "efficiency" or eff is None:
        return problem
    size = SEED_DISPLACEMENT[eff.direction] * (float(problem.swimmer.l) if eff.component < 2 else 1.0)
    target = dataclasses.replace(problem.target, **{eff.direction: size})
    return dataclasses.replace(problem, objective=eff.effort, target=target)


def rate_bound(problem) -> float | None:
    """The joint-rate bound the NLP imposes: ``gait.rate_max``, and for the efficiency objective at
    most ``efficiency.max_step`` per interval (``max_step N / T``); None when there is none.

    Examples
    --------
    >>> rate_bound(problem)  # doctest: +SKIP
    1.9098593171027443
    """
    g, eff = problem.gait, getattr(problem, "efficiency", None)
    caps = [g.rate_max] if g.rate_max is not None else []
    if problem.objective == "efficiency" and eff is not None:
        caps.append(eff.max_step * g.intervals / g.period)
    return min(caps) if caps else None

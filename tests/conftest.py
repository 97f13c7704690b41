"""The shared test fixtures: one decoupled swimmer and one coarse sampled model of it, built once
for the whole test run, and the small objects several test folders use.

The coarse model (:func:`gaitopt.surrogate.sampled.sampled_surrogate` on ``-2.8:0.2:2.8``) is
independent of the shipped tables; decoupled hydrodynamics makes the direct model cheap, so the
differences the tests measure against it are the surrogate's interpolation error, not a modelling
difference.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.optimal.problem import Problem, load_problem
from gaitopt.surrogate.build import build_table
from gaitopt.surrogate.sampled import sampled_surrogate
from gaitopt.tracking.family import fit_family
from gaitopt.tracking.paths import DesiredPath

ROOT = Path(__file__).resolve().parents[1]
#: the grid and run options of the tiny table (:func:`tiny`)
TINY = dict(theta_range=(-2.9, 2.9), step=0.4, workers=1, progress=False)


@pytest.fixture(scope="session")
def swimmer() -> Swimmer:
    """The decoupled paper body: the swimmer of :func:`coarse_surrogate`."""
    return Swimmer(hydrodynamics="decoupled")


@pytest.fixture(
    scope="session",
    params=[Swimmer(), Swimmer(links=2), Swimmer(hydrodynamics="decoupled"),
            Swimmer(links=2, hydrodynamics="decoupled", aspect_ratio=6.0)],
    ids=lambda s: f"{s.links}-{s.hydrodynamics}",
)
def swimmer_variant(request) -> Swimmer:
    """Each of four bodies in turn: 3 and 2 links, coupled and decoupled, one with other proportions."""
    return request.param


@pytest.fixture(scope="session")
def coarse_surrogate(swimmer):
    """Bicubic surrogate of :func:`swimmer` sampled on ``-2.8:0.2:2.8`` in both angles."""
    return sampled_surrogate(swimmer, limit=2.8, step=0.2)


@pytest.fixture(scope="session")
def body(swimmer, coarse_surrogate):
    """``(swimmer, coarse surrogate)``."""
    return swimmer, coarse_surrogate


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private, empty table cache folder (``$GAITOPT_CACHE``)."""
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture(scope="session")
def shipped(swimmer):
    """``shipped(name, **verify)``: a shipped problem with the decoupled swimmer (the coarse
    surrogate's) and a lighter output grid."""

    def load(name: str, **verify) -> Problem:
        p = load_problem(ROOT / "problems" / f"{name}.toml")
        return dataclasses.replace(p, swimmer=swimmer, verify=dataclasses.replace(p.verify, samples=129, **verify))

    return load


@pytest.fixture
def tiny_options() -> dict:
    """The grid and run options of :func:`tiny`."""
    return dict(TINY)


@pytest.fixture(scope="session")
def tiny(swimmer):
    """A decoupled table on the grid ``-2.9:0.4:2.9`` (no patches)."""
    return build_table(swimmer, **TINY)


@pytest.fixture(scope="session")
def fit(swimmer, coarse_surrogate):
    """The adiabatic gait family (5.1) fitted on the coarse surrogate."""
    return fit_family(coarse_surrogate, swimmer, 0.5, n_offsets=11, degree=5)


@pytest.fixture(scope="session")
def gentle_path() -> DesiredPath:
    """A gentle bend to track: ``R_min`` about 80 swimmer units, about 6 gait cycles."""
    return DesiredPath.from_functions(lambda t: t, lambda t: 8 * (1 - np.cos(np.pi * t / 80)), 0, 80, speed=2.0)

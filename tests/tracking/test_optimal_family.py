"""The optimal gait family over the turning rate (gaitopt.tracking.optimal_family).

Physics: the decoupled swimmer (cheap direct model) and the coarse surrogate sampled from it
(conftest); five members, so the family takes a few seconds to solve.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from gaitopt.cli import main
from gaitopt.tracking import optimal_family as of
from gaitopt.tracking import runner
from gaitopt.tracking.family import period_motion
from gaitopt.tracking.optimal_family import OptimalFamilySettings, fit_optimal_family
from gaitopt.tracking.problem import load_track_problem

SETTINGS = OptimalFamilySettings(members=5, intervals=16)


@pytest.fixture(scope="module")
def family_cache(tmp_path_factory):
    """A private table cache folder for this module's families (``$GAITOPT_CACHE``)."""
    folder = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GAITOPT_CACHE", str(folder))
        yield folder


@pytest.fixture(scope="module")
def family(coarse_surrogate, swimmer, fit, family_cache):
    return fit_optimal_family(coarse_surrogate, swimmer, fit, SETTINGS, cache_key="test")


def test_members_have_the_requested_rotation_and_displacement(family, coarse_surrogate, swimmer, fit):
    i0 = int(np.nonzero(fit.offsets == 0.0)[0][0])
    assert family.displacement == pytest.approx(fit.delta[i0])  # default: the circle family's delta(0)
    assert family.offsets.size == SETTINGS.members  # every member converged
    assert family.offsets[-1] == pytest.approx(family.settings["beta_max"]) and family.offsets[0] == -family.offsets[-1]
    for b, member in zip(family.offsets, family.members):
        # the blended family at the member's parameter, re-simulated on the surrogate
        m = period_motion(coarse_surrogate, swimmer, family.family, float(b))
        assert m["beta"] == pytest.approx(b, abs=1e-3)
        assert m["delta"] == pytest.approx(family.displacement, rel=1e-3)
        assert member["delta"] == pytest.approx(family.displacement, rel=SETTINGS.delta_tol)
    # the tightest member on the direct model (the swimmer itself): the surrogate's error only
    b = float(family.offsets[-1])
    m = period_motion(swimmer, swimmer, family.family, b)
    assert m["beta"] == pytest.approx(b, abs=5e-3)
    assert m["delta"] == pytest.approx(family.displacement, rel=5e-3)


def test_kappa_is_monotone_over_the_family(family, fit):
    assert family.B_range == pytest.approx((family.offsets[0], family.offsets[-1]))
    assert np.all(np.diff(family.kappa) > 0)
    B = np.linspace(*family.B_range, 401)
    assert np.all(np.diff(family.kappa_fit(B)) > 0)
    # by default it spans the circle family's curvatures
    assert family.kappa_range[1] == pytest.approx(max(abs(k) for k in fit.kappa_range), rel=1e-2)
    k = np.linspace(*family.kappa_range, 9)
    assert family.kappa_fit(family.offset_for(k)[0]) == pytest.approx(k, abs=1e-9)


def test_each_member_costs_less_than_the_circle_family_at_its_curvature(family, fit):
    """Effort per unit length at the same speed and curvature: what the tracker pays (5.4)."""
    lo, hi = fit.kappa_range
    inside = (family.kappa >= lo) & (family.kappa <= hi)
    assert inside.sum() >= 3
    B_circle, sat = fit.offset_for(family.kappa[inside])
    assert not sat.any()
    assert np.all(family.effort_per_length(family.offsets[inside]) < fit.effort_per_length(B_circle))
    # the blended loop's effort is the NLP's objective at every member (Fourier series of the loop)
    assert family.loop_effort(family.offsets) == pytest.approx([m["objective"] for m in family.members], rel=1e-2)


def test_blended_loops_stay_valid(family, swimmer):
    for b in np.linspace(*family.B_range, 9):
        assert family.family.loop_is_valid(swimmer, float(b))


def test_cached_family_is_reused(family, coarse_surrogate, swimmer, fit, family_cache, monkeypatch):
    assert len(list(family_cache.glob("family-*.npz"))) == 1

    def no_solve(*args, **kwargs):
        raise AssertionError("solved again")

    monkeypatch.setattr(of, "solve_members", no_solve)
    again = fit_optimal_family(coarse_surrogate, swimmer, fit, SETTINGS, cache_key="test")
    assert np.array_equal(again.loops.coefficients, family.loops.coefficients)
    assert again.members == family.members and np.array_equal(again.kappa, family.kappa)
    for other in (dataclasses.replace(SETTINGS, harmonics=9), SETTINGS):  # other settings, another surrogate
        with pytest.raises(AssertionError, match="solved again"):
            fit_optimal_family(coarse_surrogate, swimmer, fit, other, cache_key="test" if other is not SETTINGS else "other")


PROBLEM = """
name = "tiny"
[swimmer]
hydrodynamics = "decoupled"
[path]
kind = "parametric"
x = "t"
y = "4 * (1 - cos(pi * t / 40))"
t_range = [0, 40]
speed = 2.0
[track]
surrogate = "sampled"
methods = ["adiabatic"]
samples_per_cycle = 16
animate = false
[track.adiabatic]
fit_points = 9
[track.optimal]
intervals_per_cycle = 8
[family]
kind = "circle"            # the optimal family's settings are read with either kind
members = 3
intervals = 16
beta_max = 0.4
"""


def test_track_with_the_optimal_family_end_to_end(tmp_path, coarse_surrogate, monkeypatch):
    f = tmp_path / "tiny.toml"
    f.write_text(PROBLEM)
    p = load_track_problem(f)
    assert p.family == "circle" and p.optimal_family == OptimalFamilySettings(members=3, intervals=16, beta_max=0.4)
    monkeypatch.setattr(runner, "problem_surrogate", lambda p: (coarse_surrogate, "test grid"))
    out = tmp_path / "out"
    assert main(["track", str(f), "--out", str(out), "--quiet", "--family", "optimal"]) == 0
    d = json.loads((out / "tracking.json").read_text())
    assert d["options"]["family"] == "optimal" and d["fit"]["kind"] == "optimal"
    assert 0 < d["methods"]["adiabatic"]["rms_error"] <= d["methods"]["adiabatic"]["max_error"] < 10
    fit = json.loads((out / "fit.json").read_text())
    assert len(fit["members"]) == len(fit["samples"]["B"]) >= 3


@pytest.mark.parametrize(
    "edit, fragment",
    [
        ('[family]\nkind = "spiral"', 'family.kind = \'spiral\': one of "circle", "optimal"'),
        ('[family]\nkind = "optimal"\nmembers = 2', "family.members = 2"),
        ("[family]\nbeta_max = 4", "family.beta_max = 4"),
        ("[family]\nmember = 5", "family.member = 5: unknown key"),
    ],
)
def test_bad_family_sections(tmp_path, capsys, edit, fragment):
    f = tmp_path / "bad.toml"
    f.write_text('name = "bad"\n[path]\nkind = "parametric"\nx = "t"\ny = "0*t"\nt_range = [0, 50]\n' + edit + "\n")
    assert main(["track", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(f) in err and fragment in err

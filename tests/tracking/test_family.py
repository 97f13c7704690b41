"""The gait family (5.1), its fit kappa(B) (5.2) and the fit's inverse, and the tracked centroid.

Physics: the decoupled swimmer (cheap direct model) and a coarse surrogate sampled from it (conftest).
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.tracking.family import FamilyFit, GaitFamily, period_motion

#: the decoupled swimmer of the coarse surrogate (tests/conftest.py)
SW = Swimmer(hydrodynamics="decoupled")


def test_family_and_centroid():
    fam = GaitFamily(0.4)
    ph, B = np.linspace(0, 2 * np.pi, 9), 0.3
    th = fam.theta(ph, B)
    np.testing.assert_allclose(th[:, 0] + 1j * th[:, 1], 0.4 * np.exp(1j * ph) + B * (1 - 1j))  # (5.1)
    h = 1e-6
    fd = (fam.theta(ph + h, B + 0.2 * h) - fam.theta(ph - h, B - 0.2 * h)) / (2 * h)
    np.testing.assert_allclose(fam.dtheta(ph, B, 1.0, 0.2), fd, atol=1e-8)
    for sw in (SW, Swimmer(links=2, hydrodynamics="decoupled")):
        x, pose = np.array([0.7, -1.1]), np.array([3.0, -2.0, 0.4])
        want = np.mean([e.center for e in sw.ellipses(x, pose)], axis=0)
        np.testing.assert_allclose(sw.centroid(x, pose), want, atol=1e-12)


def test_fit_on_synthetic_samples_finds_usable_range_and_inverts():
    B = np.linspace(-2, 2, 21)
    delta = 14 * (1 - B**2 / 4.5)
    beta = 0.5 * B + 0.1 * B**3
    kappa = 2 * np.sin(beta / 2) / delta  # (5.2)
    z = np.zeros_like(B)
    f = FamilyFit(0.5, B, delta, beta, z, np.c_[z, z], kappa, degree=5)
    # delta >= 0.5 delta(0) for |B| <= 1.5: samples up to 1.4
    assert f.usable.sum() == 15 and f.B_range == pytest.approx((-1.4, 1.4))
    assert f.inverse_error()[0] < 1e-6 and f.residuals()["kappa"] < 1e-12
    k12 = 2 * np.sin((0.6 + 0.1 * 1.2**3) / 2) / (14 * (1 - 1.2**2 / 4.5))
    assert f.offset_for(k12)[0] == pytest.approx(1.2, abs=1e-6)
    Bsat, sat = f.offset_for([10.0, -10.0, 0.0])
    assert sat.tolist() == [True, True, False] and Bsat[:2] == pytest.approx([1.4, -1.4])


def test_fit_and_inverse_are_consistent(coarse_surrogate, fit):
    # the fit reproduces its samples, and its inverse is its inverse
    res = fit.residuals()
    kr = fit.kappa_range
    assert res["kappa"] < 0.02 * max(abs(k) for k in kr)
    assert max(fit.inverse_error()) < 1e-6
    # measured conventions: B = 0 swims straight; mirror symmetry kappa(-B) = -kappa(B), delta even
    i0 = int(np.nonzero(fit.offsets == 0)[0][0])
    assert abs(fit.beta[i0]) < 1e-6 and fit.delta[i0] > 5.0
    u = fit.usable
    np.testing.assert_allclose(fit.kappa[u], -fit.kappa[u][::-1], rtol=0.03, atol=1e-4)
    np.testing.assert_allclose(fit.delta[u], fit.delta[u][::-1], rtol=0.03)
    # a new simulation at B = P(kappa*) gives kappa* (surrogate), and nearly so with the direct model
    kstar = 0.6 * kr[1]
    B, sat = fit.offset_for(kstar)
    assert not sat
    got = period_motion(coarse_surrogate, SW, GaitFamily(0.5), float(B))["kappa"]
    assert got == pytest.approx(kstar, rel=0.02)
    direct = period_motion(SW, SW, GaitFamily(0.5), float(B), rtol=1e-8)["kappa"]
    assert direct == pytest.approx(kstar, rel=0.05)

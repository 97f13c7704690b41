"""The objectives follow their formulas: torques from Euler-Lagrange, consistent costs of sampled gaits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from gaitopt.optimal.objectives import UNITS, body_scales, cost_report, gait_costs, torques


def test_torque_formula_matches_euler_lagrange():
    """tau = d/dt (M v) - 1/2 v^T dM/dtheta v, by finite differences along a path."""

    def metric(th):
        a, b = th[..., 0], th[..., 1]
        m = np.empty(th.shape[:-1] + (2, 2))
        m[..., 0, 0] = 2 + np.sin(a) * np.cos(b)
        m[..., 0, 1] = m[..., 1, 0] = 0.3 * np.cos(a + 2 * b)
        m[..., 1, 1] = 1.5 + 0.5 * np.sin(b) ** 2 + 0.1 * a
        return m

    def dmetric(th, k, h=1e-6):
        e = np.zeros(2)
        e[k] = h
        return (metric(th + e) - metric(th - e)) / (2 * h)

    def path(t):
        return np.stack([0.7 * np.sin(t) + 0.2, 0.5 * np.cos(2 * t)], -1)

    t, h = 0.83, 1e-5
    th = path(np.array(t))
    v = (path(np.array(t + h)) - path(np.array(t - h))) / (2 * h)
    a = (path(np.array(t + h)) - 2 * th + path(np.array(t - h))) / h**2

    def momentum(s):
        vv = (path(np.array(s + h)) - path(np.array(s - h))) / (2 * h)
        return metric(path(np.array(s))) @ vv

    dp = (momentum(t + 1e-4) - momentum(t - 1e-4)) / 2e-4
    dL = np.array([0.5 * v @ dmetric(th, k) @ v for k in range(2)])
    expected = dp - dL
    M = metric(th)
    dM = [dmetric(th, k) for k in range(2)]
    got = torques([[M[0, 0], M[0, 1]], [M[1, 0], M[1, 1]]],
                  [[[d[0, 0], d[0, 1]], [d[1, 0], d[1, 1]]] for d in dM], list(v), list(a))
    assert np.allclose(got, expected, rtol=1e-5, atol=1e-6)


def test_gait_costs_energy_and_torque_consistency(coarse_surrogate):
    # a loop traversed at constant metric-free speed: energy equals the metric-weighted path,
    # and the torque of the time-reversed loop is the same
    t = np.linspace(0, 2 * np.pi, 801)
    th = np.c_[-1.0 + 0.3 * np.cos(t), 1.0 - 0.3 * np.sin(t)]
    dth = np.c_[-0.3 * np.sin(t), -0.3 * np.cos(t)]
    ddth = np.c_[-0.3 * np.cos(t), 0.3 * np.sin(t)]
    c = gait_costs(t, th, dth, coarse_surrogate, ddtheta=ddth)
    assert c["path"] == pytest.approx(2 * np.pi * 0.09, rel=1e-9)
    M = coarse_surrogate.metric(th)
    assert c["energy"] == pytest.approx(trapezoid(np.einsum("ni,nij,nj->n", dth, M, dth), t), rel=1e-5)
    rev = gait_costs(t, th[::-1], -dth[::-1], coarse_surrogate, ddtheta=ddth[::-1])
    assert rev["torque"] == pytest.approx(c["torque"], rel=1e-9)
    c2 = gait_costs(t, th, dth, coarse_surrogate)  # accelerations by finite differences
    assert c2["torque"] == pytest.approx(c["torque"], rel=1e-3)



def test_cost_report_units_and_normalised_forms_do_not_depend_on_the_period(coarse_surrogate, swimmer):
    # the same loop run in periods 2 pi and 5: the raw costs change (J ~ 1/T, 1/T^3), the normalised ones do not
    reports = []
    for T in (2 * np.pi, 5.0):
        t = np.linspace(0, T, 801)
        w = 2 * np.pi / T
        th = np.c_[-1.0 + 0.3 * np.cos(w * t), 1.0 - 0.3 * np.sin(w * t)]
        dth = w * np.c_[-0.3 * np.sin(w * t), -0.3 * np.cos(w * t)]
        ddth = w * w * np.c_[-0.3 * np.cos(w * t), 0.3 * np.sin(w * t)]
        reports.append(cost_report(gait_costs(t, th, dth, coarse_surrogate, ddtheta=ddth), T, swimmer))
    a, b = reports
    assert {k: v["unit"] for k, v in a.items()} == UNITS
    assert a["path"]["normalised"] == pytest.approx(0.09, rel=1e-9)  # a circle of radius 0.3: mean |theta'|^2 / w^2 = 0.3^2
    for name in ("path", "energy", "torque"):
        assert b[name]["value"] != pytest.approx(a[name]["value"], rel=1e-3)
        assert b[name]["normalised"] == pytest.approx(a[name]["normalised"], rel=1e-6)
    m, L = body_scales(swimmer)
    assert m == pytest.approx(3 * np.pi * swimmer.a * swimmer.b) and L == pytest.approx(4 * swimmer.l + 2 * swimmer.a)
    assert a["energy"]["normalised"] == pytest.approx(a["energy"]["value"] * 2 * np.pi / (4 * np.pi**2 * m * L * L))

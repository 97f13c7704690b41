"""Convergence of the Magnus expansion against simulation: circles (eps^3 / eps^4) and 2:1 Lissajous loops."""

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.theory.convergence import convergence_study, lissajous21
from gaitopt.theory.magnus import predict_small_loop

SW = Swimmer(hydrodynamics="decoupled")  # cheap, smooth; prediction and simulation use the same model
BASES = [(-1.5, 1.5), (0.8, 0.4)]


def _slope(eps, err):
    return np.polyfit(np.log(eps), np.log(err), 1)[0]


@pytest.mark.parametrize("base_at", ["center", "start"])
def test_circle_errors_scale_like_eps3_and_eps4(base_at):
    eps = np.array([0.1, 0.05, 0.025])
    st = convergence_study(SW, BASES, eps, SW.l, "circle", base_at, samples=2048)
    for b in range(len(BASES)):
        s2 = _slope(eps[-2:], st.err2[b, -2:])
        s3 = _slope(eps[-2:], st.err3[b, -2:])
        assert 2.6 < s2 < 3.4, (base_at, b, st.err2[b])
        assert s3 > 3.6, (base_at, b, st.err3[b])
        assert st.err3[b, -1] < st.err2[b, -1]  # and already smaller at this size


def test_lissajous_net_motion_is_third_order():
    eps = np.array([0.1, 0.05, 0.025])
    st = convergence_study(SW, BASES[:1], eps, SW.l, "lissajous", "center", samples=2048)
    # zero net area: the second-order prediction is (numerically) zero, so err2 == net motion
    np.testing.assert_allclose(st.err2, st.net, rtol=1e-6)
    assert 2.8 < _slope(eps, st.net[0]) < 3.2
    rel = st.err3[0] / st.net[0]
    assert rel[-1] < 0.05 and np.all(np.diff(rel) < 0)
    p = predict_small_loop(SW, lissajous21(BASES[0], 0.05), base=BASES[0])
    assert abs(p.area) < 1e-10
    assert np.linalg.norm(p.terms[3]) > 1e3 * np.linalg.norm(p.terms[2])

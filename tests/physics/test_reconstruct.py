"""The Magnus quadrature of s' = s xi (gaitopt.physics.reconstruct): accuracy against DOP853, order, error control."""

import numpy as np
import pytest

from gaitopt import ShapePath, Swimmer
from gaitopt.physics import se2
from gaitopt.physics.motion import loop46, simulate
from gaitopt.physics.reconstruct import compose_steps, magnus6, magnus_poses, reconstruct

DEC3 = Swimmer(hydrodynamics="decoupled")
#: coupled hydrodynamics, small and fast: two links, a loose BEM (both integrators see the same model)
COUP2 = Swimmer(links=2, tol=1e-6)
TWO_PI = 2.0 * np.pi
SPAN = np.array([0.0, TWO_PI])


def within(poses, ref, info, rtol):
    """The accuracy :func:`reconstruct` promises: rtol of the distance travelled / angle turned."""
    sxy, sb = info["scales"]
    err = np.abs(np.asarray(poses) - ref)
    return bool(err[..., :2].max() <= rtol * sxy and err[..., 2].max() <= rtol * min(sb, 1.0) + 1e-14)


@pytest.mark.parametrize("sw", [DEC3, COUP2], ids=["decoupled", "coupled"])
def test_agrees_with_dop853_within_its_rtol(sw):
    t = np.linspace(0.0, TWO_PI, 5)
    ref = simulate(sw, t, loop46(), rtol=1e-12, atol=1e-14, method="DOP853")
    for rtol in (1e-5, 1e-8):
        poses, info = reconstruct(sw, loop46(), t, rtol=rtol, atol=1e-14)
        assert within(poses, ref, info, rtol), (rtol, np.abs(poses - ref).max())
        assert info["evaluations"] < 400  # batched: a few hundred connection calls at most
    assert np.abs(ref[-1]).max() > 0.5  # a real motion, not a trivial zero


def test_spline_path_through_samples_agrees_with_dop853():
    # the route of gait.csv: a periodic cubic spline with a knot at every sample, steps never cross a knot
    t = np.linspace(0.0, TWO_PI, 17)
    th = loop46().theta_at(t)
    ref = simulate(DEC3, t, th, rtol=1e-12, atol=1e-14, method="DOP853")
    poses, info = reconstruct(DEC3, ShapePath.from_samples(t, th), t, rtol=1e-7, atol=1e-14)
    assert within(poses, ref, info, 1e-7), np.abs(poses - ref).max()


def test_sixth_order():
    exact = simulate(DEC3, SPAN, loop46(), rtol=1e-13, atol=1e-15, method="DOP853")[-1]
    path = loop46()

    def xi(t):
        return -np.einsum("kij,kj->ki", DEC3.connection(path.theta_at(t)), path.dtheta_at(t))

    errs = [np.abs(magnus_poses(xi, np.linspace(0.0, TWO_PI, n + 1))[-1] - exact).max() for n in (6, 12, 24)]
    orders = np.log2(np.array(errs[:-1]) / errs[1:])
    assert np.all(orders > 5.0), (errs, orders)  # ~h^6 (4th order would give ~4)


def test_magnus_step_on_a_screw_motion_and_composition():
    # constant twist: exactly one exponential; a linear twist: compare with a fine reference
    xi = np.array([0.7, -0.2, 1.3])
    om = magnus6(np.tile(xi, (1, 3, 1)), np.array([0.5]))
    np.testing.assert_allclose(om[0], 0.5 * xi, atol=1e-15)
    g = np.array([[1.0, 2.0, 0.3], [-0.5, 0.1, -1.1], [0.2, 0.2, 0.4]])
    want = [np.zeros(3)]
    for gk in g:
        want.append(se2.compose(want[-1], gk))
    np.testing.assert_allclose(compose_steps(np.zeros(3), g), want, atol=1e-14)


def test_error_control_refines_and_reports():
    loose = reconstruct(DEC3, loop46(), SPAN, rtol=1e-4)[1]
    tight = reconstruct(DEC3, loop46(), SPAN, rtol=1e-10)[1]
    assert tight["evaluations"] > loose["evaluations"] and tight["steps"] > loose["steps"]
    seen = []
    simulate(DEC3, SPAN, loop46(), rtol=1e-6, progress=seen.append)
    assert seen and seen[-1] == pytest.approx(1.0) and all(b >= a for a, b in zip(seen, seen[1:]))


def test_scipy_methods_stay_and_arguments_are_checked():
    a = simulate(DEC3, SPAN, loop46(), method="DOP853", rtol=1e-11, atol=1e-13)[-1]
    b = simulate(DEC3, SPAN, loop46(), rtol=1e-9)[-1]
    np.testing.assert_allclose(a, b, atol=1e-7)
    with pytest.raises(ValueError, match="method"):
        simulate(DEC3, SPAN, loop46(), method="euler")
    with pytest.raises(ValueError, match="rtol"):
        simulate(DEC3, SPAN, loop46(), rtol=0.0)


class Unchecked:
    """DEC3 without the clearance check (the path keeps its links apart; the reference's many calls are cheaper)."""

    def connection(self, theta):
        return DEC3.connection(theta, check=False)


def kinked_samples(n_intervals: int = 20, per_interval: int = 5, fast: float = 1.1):
    """Samples of a path like a collocation gait's: ``theta'`` jumps at every interval boundary and
    at the closure (loop (4.6) run at a speed alternating between ``fast`` and ``2 - fast``)."""
    h = TWO_PI / n_intervals
    t = np.linspace(0.0, TWO_PI, n_intervals * per_interval + 1)
    k = np.minimum((t // h).astype(int), n_intervals - 1)
    start = (k // 2) * 2 * h + np.where(k % 2 == 0, 0.0, fast * h)
    phase = start + np.where(k % 2 == 0, fast, 2.0 - fast) * (t - k * h)
    return t, loop46().theta_at(phase)


def test_kinked_spline_path_is_accurate_with_few_evaluations():
    # the route of a collocation gait's gait.csv (theta' kinks smoothed by the periodic spline into
    # third-derivative jumps): the error against DOP853 (rtol 1e-10, far below the 1e-6 checked) meets
    # the promise, and the refinement raises degrees instead of bisecting (bounded evaluations)
    t, th = kinked_samples()
    assert np.allclose(th[0], th[-1]) and np.abs(th - loop46().theta_at(t)).max() > 0.01  # really kinked
    ref = simulate(Unchecked(), t[[0, -1]], ShapePath.from_samples(t, th), rtol=1e-10, atol=1e-12, method="DOP853")
    poses, info = reconstruct(DEC3, ShapePath.from_samples(t, th), t[[0, -1]], rtol=1e-6, atol=1e-14)
    assert within(poses, ref, info, 1e-6), np.abs(poses - ref).max()
    assert info["evaluations"] < 1500, info

"""sysplotter shape-change files: the layout its optimiser saves (alpha1, alpha2 columns, t row),
the round trip gait -> .mat -> gait, its spline, one-line errors, and `gaitopt simulate GAIT.mat`
giving the motion of the CSV route."""

import json

import numpy as np
import pytest
from scipy.io import loadmat, savemat

from gaitopt.cli import main
from gaitopt.errors import UserError
from gaitopt.io.gaitfile import Gait, read_gait_csv, write_gait
from gaitopt.io.sysplotter import ShapeChange, read_shape_samples, read_sysplotter, write_sysplotter
from gaitopt.physics.motion import simulate


def loop_gait(n=65):
    """The paper's loop (4.6) sampled closed up to rounding, as a Gait."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    th = np.c_[-1.5 + 0.46 * np.cos(t), 1.5 - 0.46 * np.sin(t)]
    dth = np.c_[-0.46 * np.sin(t), -0.46 * np.cos(t)]
    return Gait(t, th, dth, np.zeros((n, 3)))


def test_layout_is_that_of_sysplotters_optimiser(tmp_path):
    g = loop_gait()
    d = loadmat(write_sysplotter(tmp_path / "g.mat", g.t, g.theta))
    assert {k for k in d if not k.startswith("__")} == {"alpha1", "alpha2", "t"}
    assert d["alpha1"].shape == (g.t.size, 1) and d["alpha2"].shape == (g.t.size, 1) and d["t"].shape == (1, g.t.size)
    assert d["alpha1"][0, 0] == d["alpha1"][-1, 0] and d["alpha2"][0, 0] == d["alpha2"][-1, 0]  # exactly closed


def test_round_trip_gait_to_mat_to_gait_is_exact(tmp_path):
    g = loop_gait()
    g.theta[-1] = g.theta[0]
    sc = read_sysplotter(write_sysplotter(tmp_path / "g.mat", g.t, g.theta))
    assert np.array_equal(sc.t, g.t) and np.array_equal(sc.theta, g.theta) and sc.closed
    flipped = read_sysplotter(write_sysplotter(tmp_path / "f.mat", g.t, g.theta, sign=-1))
    assert np.array_equal(flipped.theta, -g.theta)
    assert np.array_equal(read_sysplotter(tmp_path / "f.mat", sign=-1).theta, g.theta)


def test_open_paths_stay_open_and_a_closed_request_needs_closed_ends(tmp_path):
    t = np.linspace(0.0, 1.0, 6)
    th = np.c_[t, t**2]
    assert not read_sysplotter(write_sysplotter(tmp_path / "o.mat", t, th)).closed
    with pytest.raises(UserError, match="closed = true but the last shape differs"):
        write_sysplotter(tmp_path / "c.mat", t, th, closed=True)


def test_gaitopts_own_gait_mat_reads_as_a_shape_change(tmp_path):
    g = loop_gait()
    sc = read_sysplotter(write_gait(tmp_path, g, {})["mat"])
    assert np.array_equal(sc.t, g.t) and np.array_equal(sc.theta, g.theta)


def test_spline_is_sysplotters_periodic_clamped_spline():
    errors = []
    for n in (41, 81):
        t = np.linspace(0.0, 2.0 * np.pi, n)
        sc = ShapeChange(t, np.c_[np.cos(t), np.sin(2 * t)])
        sc.theta[-1] = sc.theta[0]
        sp = sc.spline()
        slope = (sc.theta[1] - sc.theta[-2]) / (t[-1] - t[-3])  # sysplotter's end slopes
        assert np.max(np.abs(sp(t) - sc.theta)) < 1e-14  # through the samples
        assert np.allclose(sp(t[0], 1), slope, atol=1e-14) and np.allclose(sp(t[-1], 1), slope, atol=1e-14)
        tt = np.linspace(0, 2 * np.pi, 301)
        errors.append(np.max(np.abs(sp(tt) - np.c_[np.cos(tt), np.sin(2 * tt)])))
    assert errors[1] < 2e-4 and errors[0] / errors[1] > 6  # third order: the centred end slope's error


@pytest.mark.parametrize(
    "content,fragment",
    [
        ({"alpha1": np.zeros(5), "t": np.arange(5.0)}, "lacks the variable(s) alpha2"),
        ({"alpha1": np.zeros(5), "alpha2": np.zeros(5), "alpha3": np.zeros(5), "t": np.arange(5.0)}, "holds alpha3"),
        ({"alpha1": np.zeros(5), "alpha2": np.zeros(4), "t": np.arange(5.0)}, "equal lengths are required"),
        ({"alpha1": np.zeros(3), "alpha2": np.zeros(3), "t": np.arange(3.0)}, "at least 4 are required"),
        ({"alpha1": np.zeros(5), "alpha2": np.zeros(5), "t": np.array([0, 1, 1, 2, 3.0])}, "not strictly increasing at sample 3"),
        ({"alpha1": np.r_[0, np.nan, 0, 0, 0], "alpha2": np.zeros(5), "t": np.arange(5.0)}, "non-finite"),
    ],
)
def test_bad_files_are_one_line_errors_naming_the_file(tmp_path, content, fragment):
    f = tmp_path / "bad.mat"
    savemat(f, content)
    with pytest.raises(UserError) as err:
        read_sysplotter(f)
    assert str(err.value).startswith(f"{f}: ") and fragment in str(err.value) and "\n" not in str(err.value)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(UserError, match="no such file"):
        read_sysplotter(tmp_path / "none.mat")
    (tmp_path / "junk.mat").write_text("not a mat file")
    with pytest.raises(UserError, match="not a MATLAB .mat file"):
        read_sysplotter(tmp_path / "junk.mat")


def test_simulating_the_imported_file_gives_the_motion_of_the_csv_route(tmp_path, capsys, swimmer):
    g = loop_gait(n=33)
    paths = write_gait(tmp_path, g, {})
    mat = write_sysplotter(tmp_path / "sysplotter.mat", g.t, g.theta)
    t_csv, th_csv = read_gait_csv(paths["csv"])
    t_mat, th_mat = read_shape_samples(mat)
    assert np.array_equal(t_csv, t_mat) and np.max(np.abs(th_csv - th_mat)) < 1e-12
    finals = {}
    for name, f in (("csv", paths["csv"]), ("mat", mat)):
        assert main(["simulate", str(f), "--decoupled", "--json"]) == 0
        finals[name] = np.array(json.loads(capsys.readouterr().out)["final_pose"])
    assert np.allclose(finals["csv"], finals["mat"], rtol=0, atol=1e-8)
    assert abs(finals["mat"][2]) > 0.1  # the loop turns the body
    # sysplotter's own spline through the same samples: the same motion to the interpolation error
    sc = read_sysplotter(mat)
    pose = simulate(swimmer, sc.t, sc.spline(), rtol=1e-10, atol=1e-12)[-1]
    assert np.allclose(pose, finals["mat"], atol=2e-3 * np.abs(finals["mat"]).max())

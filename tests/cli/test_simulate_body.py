"""`gaitopt simulate GAIT` simulates the body the gait was made for (gait.json beside it, the CSV's
header, or the options) and refuses a bare file without body options instead of assuming three links."""

import json

import numpy as np
import pytest

from gaitopt.cli import main
from gaitopt.io.gaitfile import Gait, write_gait
from gaitopt.io.sysplotter import write_sysplotter
from gaitopt.optimal.export import body_metadata, exported_gait
from gaitopt.physics.motion import loop46, simulate
from gaitopt.physics.swimmer import Swimmer

TWO = Swimmer(links=2, hydrodynamics="decoupled")


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def two_link():
    """The paper's loop (4.6) on the decoupled 2-link body: samples and the 2- and 3-link BEM motions."""
    t = np.linspace(0.0, 2.0 * np.pi, 33)
    loop = loop46()
    th = np.array([loop.theta(tk) for tk in t])
    th[-1] = th[0]
    dth = np.array([loop.dtheta(tk) for tk in t])
    return t, th, dth, simulate(TWO, t, th, rtol=1e-9), simulate(TWO.with_(links=3), t, th, rtol=1e-9)


def exported(tmp_path, two_link):
    t, th, dth, poses, _ = two_link
    gait, meta = exported_gait(TWO, t, th, dth, bem=poses)
    return write_gait(tmp_path, gait, {**meta, "source": "test"})


def final_pose(argv, capsys):
    rc, out, err = run([*argv, "--json", "--rtol", "1e-9"], capsys)
    assert rc == 0 and err == "", err
    return json.loads(out)


def test_the_body_comes_from_gait_json(tmp_path, capsys, two_link):
    paths = exported(tmp_path, two_link)
    d = final_pose(["simulate", paths["csv"]], capsys)
    assert d["swimmer"] == {"links": 2, "hydrodynamics": "decoupled"}
    assert d["body"] == body_metadata(TWO)
    np.testing.assert_allclose(d["final_pose"], two_link[3][-1], rtol=1e-7, atol=1e-9)
    # not what the three-link body does with the same shapes
    assert abs(d["final_pose"][2] - two_link[4][-1, 2]) > 1e-2


def test_the_csv_header_and_the_mat_metadata_carry_the_body(tmp_path, capsys, two_link):
    paths = exported(tmp_path, two_link)
    paths["json"].unlink()
    for f in (paths["csv"], paths["mat"]):
        d = final_pose(["simulate", f], capsys)
        assert d["swimmer"]["links"] == 2
        np.testing.assert_allclose(d["final_pose"], two_link[3][-1], rtol=1e-7, atol=1e-9)


def test_options_override_the_file(tmp_path, capsys, two_link):
    paths = exported(tmp_path, two_link)
    d = final_pose(["simulate", paths["csv"], "--links", "3"], capsys)
    assert d["swimmer"] == {"links": 3, "hydrodynamics": "decoupled"}  # the rest from gait.json
    np.testing.assert_allclose(d["final_pose"], two_link[4][-1], rtol=1e-7, atol=1e-9)


def test_a_sysplotter_file_beside_its_gait_json(tmp_path, capsys, two_link):
    paths = exported(tmp_path, two_link)
    f = write_sysplotter(tmp_path / "gait_sysplotter.mat", two_link[0], two_link[1])
    assert final_pose(["simulate", f], capsys)["swimmer"]["links"] == 2
    assert paths["json"].is_file()


def test_a_legacy_gait_json_with_the_problem_swimmer(tmp_path, capsys, two_link):
    t, th, dth, poses, _ = two_link
    paths = write_gait(tmp_path, Gait(t, th, dth, poses), {"problem": {"swimmer": {
        "links": 2, "semi_major": 20.0, "aspect_ratio": 10.0, "hinge_gap": 2.0, "hydrodynamics": "decoupled",
        "clearance": 1.0}}})
    d = final_pose(["simulate", paths["csv"]], capsys)
    assert d["swimmer"]["links"] == 2
    np.testing.assert_allclose(d["final_pose"], poses[-1], rtol=1e-7, atol=1e-9)


def test_no_body_anywhere_is_refused_in_one_line(tmp_path, capsys, two_link):
    t, th = two_link[:2]
    f = tmp_path / "bare.csv"
    f.write_text("t,theta1,theta2\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in np.c_[t, th]) + "\n")
    rc, out, err = run(["simulate", f], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert str(f) in err and "no gait.json" in err and "--links 2 or --links 3" in err
    # a gait.json that holds no body is no better
    (tmp_path / "bare.json").write_text("{}")
    rc, _, err = run(["simulate", f], capsys)
    assert rc == 2 and err.count("\n") == 1 and "holds no body" in err and "--links" in err


@pytest.mark.parametrize("flags, clearance", [
    ({"aspect_ratio": 8.0}, 0.5 * 20.0 / 8.0),  # b changed: the default clearance 0.5 b follows it
    ({"semi_major": 25.0}, 0.5 * 25.0 / 10.0),  # a changed (b = a / 10)
    ({"semi_major": 25.0, "aspect_ratio": 12.5}, 1.0),  # b unchanged
    ({"hinge_gap": 3.0}, 1.0),
])
def test_body_options_over_the_file_recompute_the_default_clearance(tmp_path, two_link, flags, clearance):
    import argparse

    from gaitopt.cli.simulate import body_of

    paths = exported(tmp_path, two_link)
    body = body_of(argparse.Namespace(gait=str(paths["csv"]), **flags), 2)
    assert body.links == 2 and body.hydrodynamics == "decoupled"  # the rest from gait.json
    assert body.clearance == pytest.approx(clearance, rel=1e-15)
    assert all(getattr(body, k) == v for k, v in flags.items())


def test_a_chosen_clearance_in_the_file_is_kept(tmp_path, two_link):
    import argparse

    from gaitopt.cli.simulate import body_of

    t, th, dth, poses, _ = two_link
    gait, meta = exported_gait(TWO.with_(clearance=0.7), t, th, dth, bem=poses)
    paths = write_gait(tmp_path, gait, meta)
    assert body_of(argparse.Namespace(gait=str(paths["csv"]), aspect_ratio=8.0), 2).clearance == 0.7


def test_a_mat_whose_metadata_is_not_json_is_one_line(tmp_path, capsys, two_link):
    from scipy.io import loadmat, savemat

    paths = exported(tmp_path, two_link)
    paths["json"].unlink()
    mat = {k: v for k, v in loadmat(paths["mat"]).items() if not k.startswith("__")}
    savemat(paths["mat"], {**mat, "metadata": "not {json"})
    rc, out, err = run(["simulate", paths["mat"]], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    assert str(paths["mat"]) in err and "'metadata' is not a JSON object" in err

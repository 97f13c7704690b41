"""Exported gaits carry their metadata (body, angle convention, frame, units, which model gave the
poses) in gait.json, the CSV header and gait.mat, both models' poses under clear names, and every
link's pose in gait.npz and gait.mat."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.io import loadmat

from gaitopt.io.gaitfile import Gait, read_csv_metadata, read_gait_csv, read_gait_npz, write_gait

N = 17


@pytest.fixture
def gait():
    t = np.linspace(0.0, 1.0, N)
    theta = np.c_[np.cos(t), np.sin(t)]
    bem = np.c_[t, t**2, -t]
    sur = bem + 1e-3
    links = np.random.default_rng(1).normal(size=(N, 3, 3))
    return Gait(t, theta, -theta, bem, model="bem", other_poses={"surrogate": sur}, link_poses=links)


META = {
    "body": {"links": [{"semi_major": 20.0, "semi_minor": 2.0, "hinge_gap": 2.0, "virtual": v} for v in (False, True, False)],
             "hydrodynamics": "coupled", "frame": "link:2", "angle_convention": "paper (clockwise)", "clearance": 1.0,
             "rho": 1.0},
    "units": {"length": "body", "time": "s", "angle": "rad"},
    "poses": {"primary": "bem"},
}


def test_both_models_poses_are_named_columns(tmp_path, gait):
    paths = write_gait(tmp_path, gait, {**META, "source": "test"})
    text = paths["csv"].read_text().splitlines()
    comments = [line for line in text if line.startswith("#")]
    header = text[len(comments)]
    assert text[: len(comments)] == comments  # the metadata lines come first, then the header
    assert header == "t,theta1,theta2,dtheta1,dtheta2,x_bem,y_bem,beta_bem,x_surrogate,y_surrogate,beta_surrogate"
    data = np.loadtxt(paths["csv"], delimiter=",", skiprows=len(comments) + 1)
    np.testing.assert_array_equal(data[:, 5:8], gait.poses)
    np.testing.assert_array_equal(data[:, 8:11], gait.other_poses["surrogate"])
    t, th = read_gait_csv(paths["csv"])  # the comment lines are skipped
    np.testing.assert_array_equal(th, gait.theta)


def test_the_csv_header_holds_the_metadata(tmp_path, gait):
    paths = write_gait(tmp_path, gait, {**META, "source": "not in the header"})
    assert read_csv_metadata(paths["csv"]) == META
    assert "source" not in paths["csv"].read_text()


def test_json_npz_and_mat_hold_metadata_and_link_poses(tmp_path, gait):
    paths = write_gait(tmp_path, gait, META)
    d = json.loads(paths["json"].read_text())
    assert d["body"] == META["body"] and d["units"]["angle"] == "rad"
    s = d["samples"]
    assert s["poses_model"] == "bem"
    np.testing.assert_array_equal(s["poses"], gait.poses)  # of poses_model; the other model's beside it
    np.testing.assert_array_equal(s["poses_surrogate"], gait.other_poses["surrogate"])
    np.testing.assert_array_equal(s["link_angle"], gait.link_poses[..., 2])
    back = read_gait_npz(paths["npz"])
    assert back.model == "bem" and sorted(back.other_poses) == ["surrogate"]
    np.testing.assert_array_equal(back.link_poses, gait.link_poses)
    with np.load(paths["npz"]) as z:
        assert json.loads(str(z["metadata"])) == META
        assert z["link_x"].shape == (N, 3)
    m = loadmat(paths["mat"])
    for key, want in (("link_x", gait.link_poses[..., 0]), ("link_y", gait.link_poses[..., 1]),
                      ("link_angle", gait.link_poses[..., 2]), ("beta_bem", gait.poses[:, 2:3]),
                      ("x_surrogate", gait.other_poses["surrogate"][:, 0:1])):
        np.testing.assert_array_equal(m[key], want)
    assert "beta" not in m  # no unnamed poses
    body = m["body"][0, 0]
    np.testing.assert_array_equal(body["virtual"], [[0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(body["semi_minor"], [[2.0, 2.0, 2.0]])
    assert str(body["frame"][0]) == "link:2" and str(body["hydrodynamics"][0]) == "coupled"
    assert str(m["units"][0, 0]["angle"][0]) == "rad"
    assert json.loads(str(m["metadata"][0])) == META


def test_more_shape_angles_and_an_unnamed_model(tmp_path):
    t = np.linspace(0.0, 1.0, 5)
    g = Gait(t, np.c_[t, t, t], np.ones((5, 3)), np.zeros((5, 3)))
    paths = write_gait(tmp_path, g, {})
    assert paths["csv"].read_text().splitlines()[0] == "t,theta1,theta2,theta3,dtheta1,dtheta2,dtheta3,x,y,beta"
    assert read_gait_csv(paths["csv"])[1].shape == (5, 3)
    m = loadmat(paths["mat"])
    assert {"alpha3", "dalpha3", "x", "beta"} <= set(m)


def test_bad_pose_sets_are_refused():
    t = np.zeros(3)
    with pytest.raises(ValueError, match="Gait.model"):
        Gait(t, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 3)), model="exact")
    with pytest.raises(ValueError, match=r"other_poses\['bem'\]"):
        Gait(t, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 3)), model="bem", other_poses={"bem": np.zeros((3, 3))})
    with pytest.raises(ValueError, match="link_poses"):
        Gait(t, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 3)), link_poses=np.zeros((3, 3)))

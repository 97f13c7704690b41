"""[swimmer] sections describing N-link chains (gaitopt.optimal.problem.swimmer_from_section)."""

from __future__ import annotations

import numpy as np
import pytest

from gaitopt import Swimmer
from gaitopt.errors import UserError
from gaitopt.optimal.problem import parse_swimmer
from gaitopt.physics.chain import Chain


def test_paper_bodies_stay_swimmers_and_chains_are_built():
    assert isinstance(parse_swimmer({"links": 2}, "p.toml"), Swimmer)
    assert isinstance(parse_swimmer({"links": 3, "frame": "link:2"}, "p.toml"), Swimmer)
    ch = parse_swimmer({"links": 4, "semi_major": [20, 20, 15, 10], "aspect_ratio": [10, 10, 8, 5],
                        "hinge_gap": [2, 2, 1.5], "hydrodynamics": "decoupled", "frame": "link:2"}, "p.toml")
    assert isinstance(ch, Chain) and ch.frame == "link:2" and ch.hydrodynamics == "decoupled"
    assert ch.a == (20.0, 20.0, 15.0, 10.0) and ch.b == (2.0, 2.0, 1.875, 2.0)
    assert [lk.hinge_gap for lk in ch.links[:-1]] == [2.0, 2.0, 1.5]
    eq = parse_swimmer({"links": 5}, "p.toml")
    assert eq == Chain.equal(5) and eq.frame == "link:3"
    mp = parse_swimmer({"frame": "min-perturbation", "frame_box": 2.0}, "p.toml")
    assert isinstance(mp, Chain) and mp.frame_box == 2.0 and mp.n_shape == 2
    v = parse_swimmer({"links": 3, "virtual": [False, True, False], "hydrodynamics": "decoupled"}, "p.toml")
    np.testing.assert_allclose(v.connection([0.3, -0.4]), Chain.paper(2, hydrodynamics="decoupled").connection([0.3, -0.4]))


@pytest.mark.parametrize(("table", "key"), [
    ({"links": 7}, "swimmer.links = 7"),
    ({"links": 4, "semi_major": [20, 20, 15]}, "swimmer.semi_major = "),
    ({"links": 4, "semi_major": [20, 20, -15, 3]}, r"swimmer.semi_major\[3\] = -15"),
    ({"links": 4, "aspect_ratio": [10, 10, 200, 3]}, r"swimmer.aspect_ratio\[3\] = 200"),
    ({"links": 4, "hinge_gap": [2, 0.1, 2]}, r"swimmer.hinge_gap\[2\] = 0.1: .* at every shape"),
    ({"links": 4, "hinge_gap": [2, 2]}, "swimmer.hinge_gap = "),
    ({"links": 4, "virtual": [1, 0, 0, 0]}, "swimmer.virtual = "),
    ({"links": 4, "frame": "link:9"}, "swimmer.frame = 'link:9'"),
    ({"links": 4, "frame": "min-perturbation"}, "swimmer.frame = 'min-perturbation'"),
    ({"links": 5, "clearance": 10}, "swimmer.clearance = 10"),
    ({"links": 2, "semi_major": [20, 20]}, "swimmer.links = 2"),
    ({"frame": "min-perturbation", "frame_box": 5}, "swimmer.frame_box = 5"),
])
def test_bad_chain_sections_give_one_line_errors(table, key):
    with pytest.raises(UserError, match=key) as err:
        parse_swimmer(table, "p.toml")
    assert str(err.value).startswith("p.toml: ") and "\n" not in str(err.value)

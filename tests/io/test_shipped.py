"""The shipped problem files: found as package resources, listed, resolved by name; the package
list of pyproject.toml names every sub-package (it is explicit because problems/ is mapped)."""

import re
from pathlib import Path

import pytest

import gaitopt
from gaitopt.errors import UserError
from gaitopt.io.shipped import package_version, problems_folder, resolve_problem, shipped_problems
from gaitopt.io.toml import read_toml
from gaitopt.optimal.problem import load_problem
from gaitopt.tracking.problem import load_track_problem

ROOT = Path(__file__).resolve().parents[2]


def test_every_file_of_problems_is_shipped_with_its_kind_and_description():
    listed = {p.name: p for p in shipped_problems()}
    on_disk = {f.stem for f in (ROOT / "problems").glob("*.toml")}
    assert set(listed) == on_disk and "rotate_pi4" in listed
    assert listed["rotate_pi4"].kind == "gait" and listed["track_circle"].kind == "track"
    assert listed["rotate_pi4"].description.startswith("closed gait of the paper's 3-link body")
    assert all(p.description for p in listed.values())
    assert (problems_folder() / "track_sharp_turn.csv").is_file()  # the CSV a shipped tracking problem reads


def test_every_shipped_problem_loads_with_its_loader():
    for p in shipped_problems():
        loaded = load_problem(p.path) if p.kind == "gait" else load_track_problem(p.path)
        assert loaded.name == p.name


def test_resolve_prefers_an_existing_path_then_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shipped = resolve_problem("rotate_pi4")
    assert shipped == resolve_problem("rotate_pi4.toml") and shipped.parent == problems_folder()
    (tmp_path / "rotate_pi4.toml").write_text('[target]\nbeta = 0.1\n')  # a local file of the same name wins
    assert resolve_problem("rotate_pi4.toml") == Path("rotate_pi4.toml")
    assert resolve_problem(str(tmp_path / "rotate_pi4.toml")) == tmp_path / "rotate_pi4.toml"


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("rotate_pi5", "close: rotate_pi4"),
        ("sidewise", "close: sideways"),
        ("zzzz", "the shipped ones: gaitopt problems"),
        ("some/dir/rotate_pi4.toml", "name it without a folder: rotate_pi4"),
    ],
)
def test_an_unknown_name_is_one_line_naming_close_names(text, fragment, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError) as err:
        resolve_problem(text)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{text}: no such problem file") and fragment in msg


def test_version_is_the_package_metadata_and_matches_the_source():
    assert package_version() == gaitopt.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", package_version())


def test_pyproject_packages_name_every_subpackage():
    cfg = read_toml(ROOT / "pyproject.toml")["tool"]["setuptools"]
    subpackages = {"gaitopt"} | {f"gaitopt.{d.parent.name}" for d in (ROOT / "gaitopt").glob("*/__init__.py")}
    assert set(cfg["packages"]) == subpackages | {"gaitopt.problems", "gaitopt.data"}  # + the two data folders
    assert "*.npz" in cfg["package-data"]["gaitopt.data"]
    assert cfg["package-dir"] == {"gaitopt.problems": "problems"}
    assert "*.toml" in cfg["package-data"]["gaitopt.problems"]

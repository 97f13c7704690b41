"""Without --out the commands write below gaitopt-out/ of the working directory (git-ignored), never
into the repository's committed results/; results/regenerate.sh names results/ explicitly."""

from __future__ import annotations

import shutil
import subprocess
from importlib import import_module
from pathlib import Path

import pytest

from gaitopt.cli import main
from gaitopt.io.atomic import DEFAULT_OUT, default_output

ROOT = Path(__file__).resolve().parents[2]


class Stop(Exception):
    """Raised by the patched output_folder: the command stops before computing anything."""


@pytest.mark.parametrize("argv,expected", [
    (["solve", "rotate_pi4"], "gaitopt-out/rotate_pi4"),
    (["compare", "rotate_pi4"], "gaitopt-out/compare_rotate_pi4"),
    (["track", "track_circle"], "gaitopt-out/track_circle"),
    (["inspect", "rotate", "--beta", "pi/4", "--decoupled"], "gaitopt-out/inspect_rotate_3link"),
    (["sweep", "rotate_pi4", "--set", "target.beta=0.5,0.6"], "gaitopt-out/sweep_rotate_pi4"),
    (["reproduce", "--quick"], "gaitopt-out/reproduce"),
])
def test_default_output_folders_are_below_gaitopt_out(monkeypatch, argv, expected):
    seen = []
    module = import_module(f"gaitopt.cli.{argv[0]}")

    def record(value, default):
        seen.append(Path(value) if value is not None else Path(default))
        raise Stop

    monkeypatch.setattr(module, "output_folder", record)
    with pytest.raises(Stop):
        main(argv)
    assert seen and seen[0].as_posix() == expected
    assert seen[0].parts[0] != "results"


def test_default_folder_is_ignored_by_git_and_results_are_written_explicitly():
    assert default_output("x").parent == DEFAULT_OUT
    assert "gaitopt-out/" in (ROOT / ".gitignore").read_text().splitlines()
    if shutil.which("git") and (ROOT / ".git").exists():
        res = subprocess.run(["git", "check-ignore", "-q", "gaitopt-out/rotate_pi4/gait.csv"], cwd=ROOT)
        assert res.returncode == 0  # ignored
    script = (ROOT / "results" / "regenerate.sh").read_text()
    for command in ("gaitopt solve", "gaitopt compare", "gaitopt track", "gaitopt reproduce"):
        lines = [line for line in script.splitlines() if command in line]
        assert lines and all("--out" in line and "results" in line for line in lines), command

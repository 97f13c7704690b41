"""Every script of examples/ runs from a foreign folder, checks its own result (its asserts), prints
it, and writes only under $GAITOPT_EXAMPLE_OUT."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: a line each example must print (its result), by script
PRINTS = {
    "curvature_loop.py": r"direct BEM simulation: +beta = 1\.1\d+ rad",
    "solve_and_plot.py": r"clearance: .*PASSED",
    "sweep_rotation.py": r"beta = 1\.20: path cost \d",
    "custom_body.py": r"clearance: .*PASSED",
    "export_matlab.py": r"net motion \(x, y, beta\): exported .* re-imported",
}


def test_every_example_is_listed_here_and_in_the_readme():
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert len(scripts) >= 5 and scripts == sorted(PRINTS)
    index = (EXAMPLES / "README.md").read_text()
    assert all(f"({s})" in index for s in scripts)


@pytest.mark.parametrize("script", sorted(PRINTS))
def test_example_runs_from_any_folder_and_writes_only_its_output(script, tmp_path):
    cwd, out = tmp_path / "cwd", tmp_path / "out"
    cwd.mkdir()
    env = {**os.environ, "MPLBACKEND": "Agg", "GAITOPT_EXAMPLE_OUT": str(out), "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, str(EXAMPLES / script)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert re.search(PRINTS[script], proc.stdout), proc.stdout
    assert not list(cwd.iterdir())  # nothing in the folder it ran from
    written = sorted(p.name for p in out.iterdir())
    assert written and not [n for n in written if n.startswith(".")]  # its files, no temporary left

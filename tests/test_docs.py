"""The README's Python snippet runs as written and prints what its comment says."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_snippet_runs_and_prints_its_comment():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has a Python snippet"
    code = blocks[0]
    expected = re.search(r"print\(.*\)\s*#\s*(.+)$", code, flags=re.M).group(1).strip()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(README), "exec"), {})
    assert out.getvalue().strip() == expected


def test_readme_quick_start_problem_file_is_valid(tmp_path):
    from gaitopt.optimal.problem import load_problem

    toml = re.search(r"```toml\n(.*?)```", README.read_text(), flags=re.S).group(1)
    f = tmp_path / "my_turn.toml"
    f.write_text(toml)
    p = load_problem(f)
    assert p.name == "my_turn" and p.target.beta is not None and p.solver.starts == 2

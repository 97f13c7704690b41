"""`gaitopt problems`, `gaitopt init`, `gaitopt --version`, and shipped problem names accepted
where a problem file is expected."""

import re

import pytest

from gaitopt.cli import main
from gaitopt.cli.init import TEMPLATE, template
from gaitopt.io.shipped import package_version, shipped_problems
from gaitopt.optimal.problem import load_problem


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_problems_lists_one_line_each_with_its_description(capsys):
    rc, out, err = run(["problems"], capsys)
    lines = out.splitlines()
    shipped = shipped_problems()
    assert rc == 0 and err == "" and len(lines) == len(shipped)
    for line, p in zip(lines, shipped):
        assert re.match(rf"{re.escape(p.name)}\s+{p.kind}\s+{re.escape(p.description)}$", line)
    rc, out, _ = run(["problems", "--paths"], capsys)
    assert all(line.endswith(".toml]") for line in out.splitlines())


def test_problems_show_prints_the_file(capsys):
    rc, out, _ = run(["problems", "--show", "sideways"], capsys)
    assert rc == 0 and 'name = "sideways"' in out and "[target]" in out


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"gaitopt {package_version()}"


def test_init_writes_a_template_that_loads_and_refuses_to_overwrite(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc, out, _ = run(["init", "my_turn"], capsys)
    assert rc == 0 and out.strip() == "wrote my_turn.toml; edit it, then: gaitopt solve my_turn.toml"
    p = load_problem(tmp_path / "my_turn.toml")
    assert p.name == "my_turn" and p.objective == "path" and abs(p.target.beta - 0.5235987755982988) < 1e-15
    assert p.target.x is None and p.solver.starts == 4 and p.gait.intervals == 40
    before = (tmp_path / "my_turn.toml").read_text()
    rc, _, err = run(["init", "my_turn.toml"], capsys)
    assert rc == 2 and "my_turn.toml: already exists; not overwritten" in err and len(err.splitlines()) == 1
    assert (tmp_path / "my_turn.toml").read_text() == before
    (tmp_path / "sub").mkdir()
    assert run(["init", "sub/e", "--objective", "energy"], capsys)[0] == 0
    assert load_problem(tmp_path / "sub" / "e.toml").objective == "energy"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["my_turn.toml", "sub"]  # no temporary left


@pytest.mark.parametrize("argv,fragment", [(["init", "bad name"], "letters, digits"),
                                           (["init", "nodir/x"], "does not exist"),
                                           (["init", "x", "--objective", "speed"], "invalid choice")])
def test_init_mistakes_are_one_line(argv, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(argv, capsys)
    assert rc == 2 and fragment in err and len(err.splitlines()) == 1 and not list(tmp_path.iterdir())


def test_every_commented_key_of_the_template_can_be_switched_on(tmp_path):
    text = template("all_on", "torque")
    on, switched = re.subn(r"^# ([a-z_]+ = |\[[a-z_.]+\])", r"\1", text, flags=re.M)  # '# key = v', '# [section]'
    assert switched == 11  # 10 keys and [solver.ipopt]
    f = tmp_path / "all_on.toml"
    f.write_text(on)
    p = load_problem(f)
    assert p.gait.rate_max == 4.0 and p.gait.start == (0.0, 0.0) and p.target.x == 0.0 and p.target.y == 0.0
    assert p.solver.ipopt == {"mu_strategy": "adaptive"} and p.objective == "torque"
    assert "{" not in TEMPLATE.replace("{name}", "").replace("{objective}", "").replace("{file}", "")


def test_commands_accept_a_shipped_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    # each command resolves the name and reads the shipped file: the next check is its own option's
    rc, _, err = run(["solve", "rotate_pi4", "--out", blocker], capsys)
    assert rc == 2 and "--out" in err and "no such problem" not in err
    rc, _, err = run(["track", "track_circle", "--weight", "-1"], capsys)
    assert rc == 2 and err.strip().endswith("--weight -1.0: a number >= 0 is allowed")
    rc, _, err = run(["solve", "rotate_pi5"], capsys)
    assert rc == 2 and "close: rotate_pi4" in err and len(err.splitlines()) == 1

"""IPOPT's vocabulary: return statuses explained, pass-through options rejected with their problem-file key."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gaitopt.errors import UserError
from gaitopt.optimal.ipopt import SUCCESS, check_ipopt_options, explain_status, hsl_available


def test_statuses():
    assert "Solve_Succeeded" in SUCCESS
    assert explain_status("Solved_To_Acceptable_Level") == "converged to a local minimum (acceptable level)"
    assert "solver.max_iter" in explain_status("Maximum_Iterations_Exceeded")
    assert explain_status("Something_Else") == "IPOPT stopped without converging (Something_Else)"


def test_ipopt_options_rejected_with_their_key():
    check_ipopt_options({"mu_strategy": "monotone", "max_iter": 5, "acceptable_tol": 1e-4}, "p.toml")
    for options, key in (({"bogus_option": 1}, "solver.ipopt.bogus_option"),  # unknown name (CasADi)
                         ({"tol": "tight"}, "solver.ipopt.tol"),  # wrong type (CasADi)
                         ({"mu_strategy": "sometimes"}, "solver.ipopt.mu_strategy"),  # bad value (IPOPT)
                         ({"print_level": 99}, "solver.ipopt.print_level")):  # out of range (IPOPT)
        with pytest.raises(UserError) as err:
            check_ipopt_options(options, "p.toml")
        message = str(err.value)
        assert message.startswith(f"p.toml: {key} = ") and "IPOPT rejects it" in message
        assert "\n" not in message


def test_unloadable_hsl_solver_is_a_clean_error():
    # IPOPT's clean-up after failing to load HSL for ma97 crashes the process, so the check must not
    # reach IPOPT: run it in a child process, which would die with a signal if it did
    code = (
        "from gaitopt.errors import UserError\n"
        "from gaitopt.optimal.ipopt import check_ipopt_options\n"
        "try:\n"
        "    check_ipopt_options({'linear_solver': 'ma97', 'hsllib': 'no-such-hsl.so'}, 'p.toml')\n"
        "except UserError as err:\n"
        "    print(err)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("p.toml: solver.ipopt.linear_solver = 'ma97': IPOPT cannot load the HSL library")
    assert hsl_available({"hsllib": "no-such-hsl.so"}) is False

"""IPOPT's banner ("This program contains Ipopt ...") is never printed: not on the terminal, not in
the captured solve log, not in a log file (the tracker's ipopt.log); every transcription builds its
solver through DirectCollocation.build_solver with IPOPT_DEFAULTS ("sb" = "yes")."""

from __future__ import annotations

import subprocess
import sys

from gaitopt.optimal.ipopt import IPOPT_DEFAULTS

# a fresh process: IPOPT prints its banner once per process, at the first solve that does not suppress it
SCRIPT = r"""
import casadi as ca
from gaitopt.optimal.collocation import DirectCollocation
oc = DirectCollocation(2, 2, "legendre", 1.0)
x = ca.MX.sym("x", 2)
oc.build_solver("tiny", {"x": x, "f": ca.sumsqr(x - 1)}, {"print_level": 5, "output_file": LOG, "file_print_level": 5})
out = oc.solve_nlp({"x0": [0.0, 0.0]})
print("STATUS", out["status"])
print("CAPTURED", "Ipopt" in out["log"] and "This program contains Ipopt" in out["log"])
"""


def test_no_banner_anywhere(tmp_path):
    log = tmp_path / "ipopt.log"
    assert IPOPT_DEFAULTS["sb"] == "yes"
    res = subprocess.run([sys.executable, "-c", f"LOG = {str(log)!r}\n" + SCRIPT], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert "STATUS Solve_Succeeded" in res.stdout and "CAPTURED False" in res.stdout
    text = log.read_text()
    assert "EXIT: Optimal Solution Found" in text  # the log is written ...
    for where in (res.stdout, res.stderr, text):
        assert "This program contains Ipopt" not in where  # ... without the banner

"""BLAS threads are limited process-wide (gaitopt.physics.threads): CLI entry points, a BEM call, pool workers."""

import json
import os
import subprocess
import sys

import pytest

from gaitopt.physics import threads

SCRIPT = r"""
import json, multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
import gaitopt.cli                              # every command's module, as `gaitopt ...` loads them
from gaitopt import Swimmer
from gaitopt.physics.threads import blas_threads
Swimmer().connection([-1.5, 1.5])               # a tiny coupled BEM solve in this process
out = {"main": blas_threads()}
if __name__ == "__main__":
    for ctx in ("spawn", "fork"):
        with ProcessPoolExecutor(1, mp_context=mp.get_context(ctx)) as ex:
            out[ctx] = ex.submit(blas_threads).result()
    print(json.dumps(out))
"""


def run_clean(tmp_path, **extra):
    """Run SCRIPT in a fresh interpreter without any thread variable (as a user runs gaitopt)."""
    env = {k: v for k, v in os.environ.items() if k not in (threads.VARIABLE, *threads.BLAS_VARIABLES)}
    env.update(extra)
    script = tmp_path / "probe.py"
    script.write_text(SCRIPT)
    res = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_every_process_runs_one_blas_thread_by_default(tmp_path):
    out = run_clean(tmp_path)
    for where in ("main", "spawn", "fork"):
        assert out[where] and all(n == 1 for n in out[where]), out


def test_explicit_setting_is_honoured(tmp_path):
    # the control: the mechanism does set the count (so the test above would see more than one)
    out = run_clean(tmp_path, GAITOPT_BLAS_THREADS="2")
    for where in ("main", "spawn", "fork"):
        assert all(n == 2 for n in out[where]), out


def test_requested_reads_the_environment():
    assert threads.requested({}) == 1
    assert threads.requested({"GAITOPT_BLAS_THREADS": "3"}) == 3
    assert threads.requested({"GAITOPT_BLAS_THREADS": "auto"}) is None
    assert threads.requested({"OPENBLAS_NUM_THREADS": "4"}) is None  # the user's own BLAS setting stands
    with pytest.warns(UserWarning, match="GAITOPT_BLAS_THREADS"):
        assert threads.requested({"GAITOPT_BLAS_THREADS": "many"}) == 1

"""Process-wide BLAS threads: one thread unless the user asks otherwise, applied when :mod:`gaitopt.physics` is imported.

The BEM solves many small dense systems (a few hundred unknowns); on a small machine a
multithreaded BLAS makes each of them 10-90x slower (docs/benchmarks.md).  Every path that
runs the BEM imports :mod:`gaitopt.physics` (the CLI commands, the library, and the worker
processes of multistart and of table builds, spawned or forked), so :func:`apply` runs there
once per process, through :mod:`threadpoolctl` (which sets the loaded BLAS libraries' thread
counts; a forked worker inherits them).

The user decides first:

* ``GAITOPT_BLAS_THREADS=N`` (an integer >= 1): N BLAS threads;
  ``GAITOPT_BLAS_THREADS=auto``: leave the BLAS libraries as they start (their own default);
* otherwise, if any of ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS``,
  ``BLIS_NUM_THREADS``, ``VECLIB_MAXIMUM_THREADS`` is set, the BLAS libraries already follow it
  and nothing is changed;
* otherwise one thread.

Within a process :func:`threadpoolctl.threadpool_limits` still overrides this locally.
"""

from __future__ import annotations

import os
import warnings

import scipy.linalg  # noqa: F401  (loads scipy's own BLAS, so that the limit reaches it too)
from threadpoolctl import threadpool_info, threadpool_limits

#: the variable through which a user chooses the BLAS threads of gaitopt's processes
VARIABLE = "GAITOPT_BLAS_THREADS"
#: the BLAS libraries' own thread variables; any of them set means the user has chosen
BLAS_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")
#: BLAS threads when the user has not chosen
DEFAULT = 1


def requested(environ=None) -> int | None:
    """The BLAS thread count the environment asks of gaitopt (None: leave the libraries alone).

    An invalid ``GAITOPT_BLAS_THREADS`` gives a one-line warning naming it and the default.

    Examples
    --------
    >>> requested({}), requested({"GAITOPT_BLAS_THREADS": "4"}), requested({"OMP_NUM_THREADS": "2"})
    (1, 4, None)
    >>> requested({"GAITOPT_BLAS_THREADS": "auto", "OMP_NUM_THREADS": "2"}) is None
    True
    """
    env = os.environ if environ is None else environ
    value = env.get(VARIABLE, "").strip()
    if value:
        if value.lower() == "auto":
            return None
        try:
            n = int(value)
        except ValueError:
            n = 0
        if n >= 1:
            return n
        warnings.warn(
            f"{VARIABLE}={value!r} is not an integer >= 1 or 'auto'; using {DEFAULT} BLAS thread", stacklevel=2
        )
        return DEFAULT
    if any(env.get(v, "").strip() for v in BLAS_VARIABLES):
        return None
    return DEFAULT


def apply(environ=None) -> int | None:
    """Limit the loaded BLAS libraries to :func:`requested` threads (process-wide); returns it.

    Examples
    --------
    >>> apply({"GAITOPT_BLAS_THREADS": "auto"}) is None
    True
    """
    n = requested(environ)
    if n is not None:
        threadpool_limits(limits=n, user_api="blas")
    return n


def blas_threads() -> list[int]:
    """Thread counts of the BLAS libraries loaded in this process (for checks and benchmarks).

    Examples
    --------
    >>> all(n >= 1 for n in blas_threads())
    True
    """
    return [int(d["num_threads"]) for d in threadpool_info() if d.get("user_api") == "blas"]

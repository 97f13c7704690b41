"""IPOPT's vocabulary: the options every solve uses, the check of pass-through options, and what its return statuses mean.

Kept apart from the transcriptions so that problem files and results (:mod:`gaitopt.optimal.problem`,
:mod:`gaitopt.optimal.solution`) can use it without loading any transcription code.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
from collections.abc import Mapping

import casadi as ca

from gaitopt.errors import config_error

#: IPOPT return statuses counted as a converged local minimum
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: one-line explanations of IPOPT's other return statuses
STATUS_EXPLAINED = {
    "Infeasible_Problem_Detected": "IPOPT converged to a point of local infeasibility: the target cannot be reached "
    "within the shape bounds and the clearance at this period (try a smaller target, a larger theta_max, or more starts)",
    "Restoration_Failed": "IPOPT's restoration phase failed to find a feasible point: the target is probably "
    "unreachable from these initial loops (try a smaller target or more starts)",
    "Maximum_Iterations_Exceeded": "IPOPT reached solver.max_iter without converging (raise solver.max_iter or add starts)",
    "Maximum_CpuTime_Exceeded": "IPOPT ran out of its CPU-time limit",
    "Maximum_WallTime_Exceeded": "IPOPT ran out of its wall-time limit",
    "Search_Direction_Becomes_Too_Small": "IPOPT's steps became too small before convergence (a badly scaled or degenerate problem)",
    "Diverging_Iterates": "IPOPT's iterates diverged",
    "Error_In_Step_Computation": "IPOPT could not compute a step (singular KKT system)",
    "Invalid_Number_Detected": "IPOPT met NaN or Inf in the problem functions (a shape left the table grid, or with the direct BEM links touched: raise swimmer.clearance or gait.clearance_safety)",
    "User_Requested_Stop": "the solve was interrupted",
    "Not_Enough_Degrees_Of_Freedom": "the problem has more equality constraints than variables",
}

#: IPOPT options every transcription uses (each adds its own, and the problem file's pass-through wins);
#: ``sb`` suppresses IPOPT's banner in every log and printout (solve, track, sweep)
IPOPT_DEFAULTS = {"linear_solver": "mumps", "hessian_approximation": "exact", "sb": "yes"}


def explain_status(status: str) -> str:
    """One line explaining an IPOPT return status.

    Examples
    --------
    >>> explain_status("Solve_Succeeded")
    'converged to a local minimum'
    """
    if status in SUCCESS:
        return "converged to a local minimum" + (" (acceptable level)" if status != "Solve_Succeeded" else "")
    return STATUS_EXPLAINED.get(status, f"IPOPT stopped without converging ({status})")


#: linear solvers IPOPT loads from the HSL library at run time
HSL_SOLVERS = ("ma27", "ma57", "ma77", "ma86", "ma97")


def hsl_available(options: Mapping[str, str | int | float] | None = None) -> bool:
    """Whether IPOPT can load the HSL library (``hsllib``, default ``libhsl.so`` or ``libcoinhsl.so``).

    Examples
    --------
    >>> hsl_available({"hsllib": "no-such-library.so"})
    False
    """
    names = [str(options["hsllib"])] if options and "hsllib" in options else ["libhsl.so", "libcoinhsl.so"]
    for name in names:
        try:
            ctypes.CDLL(name)
        except OSError:
            continue
        return True
    return False


def check_ipopt_options(options: Mapping[str, str | int | float], source: str, prefix: str = "solver.ipopt") -> None:
    """Raise a one-line :class:`~gaitopt.errors.UserError` naming ``prefix.<name>`` for an option IPOPT rejects.

    Each option is tried alone on a one-variable NLP (CasADi rejects unknown names and wrong
    types when it builds the solver, IPOPT rejects bad values when it starts).

    Examples
    --------
    >>> check_ipopt_options({"mu_strategy": "monotone"}, "p.toml")
    >>> check_ipopt_options({"mu_strateg": "monotone"}, "p.toml")
    Traceback (most recent call last):
    ...
    gaitopt.errors.UserError: p.toml: solver.ipopt.mu_strateg = 'monotone': IPOPT rejects it (No such IPOPT option: mu_strateg)
    """
    solver = options.get("linear_solver")
    if solver in HSL_SOLVERS and not hsl_available(options):
        # checked without IPOPT: a solver whose HSL library fails to load can crash IPOPT's clean-up
        raise config_error(source, f"{prefix}.linear_solver", solver,
                           f"IPOPT cannot load the HSL library (libhsl.so or libcoinhsl.so, or {prefix}.hsllib) "
                           "that this solver needs; 'mumps', shipped with CasADi, is always available")
    x = ca.SX.sym("x")
    for name, value in options.items():
        buf = io.StringIO()
        reason = ""
        with contextlib.redirect_stdout(buf):
            try:
                probe = ca.nlpsol("probe", "ipopt", {"x": x, "f": x * x},
                                  {"print_time": False, "ipopt": {"sb": "yes", "print_level": 0, name: value}})
                probe(x0=1.0)
                status = str(probe.stats()["return_status"])
                if status == "Invalid_Option":
                    reason = "an invalid value"
            except RuntimeError as err:
                reason = [line for line in str(err).splitlines() if line.strip()][-1].split(": ", 1)[-1].strip()
                if reason.startswith("Invalid options"):
                    reason = "an invalid value"
        if reason:
            raise config_error(source, f"{prefix}.{name}", value, f"IPOPT rejects it ({reason})")

"""gaitopt: optimal swimming gaits for articulated bodies in a perfect planar fluid.

The public API, in pipeline order (each sub-package imports only the ones above it):

physics -> surrogate -> plotting -> optimal -> inspection, theory, tracking -> reproduce -> cli,
with :mod:`gaitopt.errors` and :mod:`gaitopt.io` as leaf utilities.

``import gaitopt`` is light: a name below is imported from its module on first use, so that
``gaitopt.Swimmer`` does not load CasADi and matplotlib (see ``docs/architecture.md``).

Examples
--------
>>> import gaitopt
>>> gaitopt.Swimmer(hydrodynamics="decoupled").connection([0.0, 0.0]).shape
(3, 2)
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> module that defines it, grouped by pipeline step
_API: dict[str, str] = {
    # -- errors and files ---------------------------------------------------------------------
    "UserError": "gaitopt.errors",
    "Gait": "gaitopt.io.gaitfile",
    "write_gait": "gaitopt.io.gaitfile",
    "read_gait_csv": "gaitopt.io.gaitfile",
    "read_gait_npz": "gaitopt.io.gaitfile",
    "read_sysplotter": "gaitopt.io.sysplotter",
    "write_sysplotter": "gaitopt.io.sysplotter",
    # -- physics: bodies, BEM added mass, connection and curvature, motion --------------------
    "Ellipse": "gaitopt.physics.geometry",
    "added_mass": "gaitopt.physics.bem",
    "isolated_added_mass": "gaitopt.physics.bem",
    "Swimmer": "gaitopt.physics.swimmer",
    "InvalidShapeError": "gaitopt.physics.swimmer",
    "ConnectionModel": "gaitopt.physics.model",
    "ShapePath": "gaitopt.physics.motion",
    "simulate": "gaitopt.physics.motion",
    "loop46": "gaitopt.physics.motion",
    # -- surrogate: connection tables and spline models ----------------------------------------
    "Surrogate": "gaitopt.surrogate.splines",
    "Table": "gaitopt.surrogate.table",
    "build_table": "gaitopt.surrogate.build",
    "get_table": "gaitopt.surrogate.store",
    "surrogate_for": "gaitopt.surrogate.store",
    "sampled_surrogate": "gaitopt.surrogate.sampled",
    # -- plotting ------------------------------------------------------------------------------
    "draw_swimmer": "gaitopt.plotting.body",
    "curvature_map": "gaitopt.plotting.shape_space",
    "gait_figure": "gaitopt.plotting.gait",
    # -- optimal gaits -------------------------------------------------------------------------
    "Problem": "gaitopt.optimal.problem",
    "load_problem": "gaitopt.optimal.problem",
    "solve_problem": "gaitopt.optimal.multistart",
    "Solution": "gaitopt.optimal.solution",
    # -- curvature-inspection gaits ------------------------------------------------------------
    "LoopGait": "gaitopt.inspection.loops",
    "circle_loop": "gaitopt.inspection.loops",
    "enclosed_curvature": "gaitopt.inspection.stokes",
    "circle_rotation_gait": "gaitopt.inspection.design",
    "rotation_gait_from_straight": "gaitopt.inspection.design",
    "sideways_gait": "gaitopt.inspection.design",
    "compare_problem": "gaitopt.inspection.compare",
    # -- theory: Magnus expansion, controllability ---------------------------------------------
    "magnus_coefficients": "gaitopt.theory.magnus",
    "predict_small_loop": "gaitopt.theory.magnus",
    "controllability_map": "gaitopt.theory.controllability",
    # -- trajectory tracking -------------------------------------------------------------------
    "DesiredPath": "gaitopt.tracking.paths",
    "load_track_problem": "gaitopt.tracking.problem",
    "solve_track": "gaitopt.tracking.runner",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module 'gaitopt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))

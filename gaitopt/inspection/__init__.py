"""Curvature-inspection gaits (paper secs. 3, 4.1, 4.5): loops designed from the curvature they enclose, and their comparison with optimal gaits.

Modules, in dependency order: :mod:`~gaitopt.inspection.loops` (the loop families),
:mod:`~gaitopt.inspection.stokes` (enclosed curvature, Theorem 3.1), :mod:`~gaitopt.inspection.design`
(root-found rotation and sideways gaits), :mod:`~gaitopt.inspection.report` (direct-BEM simulation,
exported files, sideways tables) and :mod:`~gaitopt.inspection.compare` (optimal vs inspection gait).
"""

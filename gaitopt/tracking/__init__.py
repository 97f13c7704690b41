"""Trajectory tracking in the plane (paper section 5): follow a desired path with the body's centroid.

Modules, in pipeline order: :mod:`~gaitopt.tracking.paths` (desired paths ``r(t)``),
:mod:`~gaitopt.tracking.family` (the adiabatic gait family, its fit and plan, eqs. 5.1-5.5),
:mod:`~gaitopt.tracking.metrics` (piecewise simulation and tracking errors),
:mod:`~gaitopt.tracking.tracker` (the optimal-control tracker), :mod:`~gaitopt.tracking.problem`
(problem files) and :mod:`~gaitopt.tracking.runner` (both methods, the limits sweep, the output files).
The command is ``gaitopt track`` (:mod:`gaitopt.cli.track`).
"""

"""The spline surrogate of a swimmer's connection, curvature and metric: tables (built, cached, shipped) and small sampled models.

Modules, bottom up: :mod:`~gaitopt.surrogate.splines` (the bicubic splines and the
:class:`~gaitopt.surrogate.splines.Surrogate`), :mod:`~gaitopt.surrogate.distances` (exact and
splined pair distances), :mod:`~gaitopt.surrogate.table` (the table container, key, files),
:mod:`~gaitopt.surrogate.sampling` (parallel BEM samples), :mod:`~gaitopt.surrogate.fill` (smooth
fill), :mod:`~gaitopt.surrogate.build` (building a table), :mod:`~gaitopt.surrogate.store`
(shipped, cached, :func:`~gaitopt.surrogate.store.surrogate_for`), :mod:`~gaitopt.surrogate.accuracy`
(checks against the BEM) and :mod:`~gaitopt.surrogate.sampled` (a small surrogate sampled directly).
"""

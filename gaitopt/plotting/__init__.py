"""Figures of bodies, gaits, curvature maps, animations and the paper report, drawn without pyplot.

Modules: :mod:`~gaitopt.plotting.common` (figure creation, PNG bytes, saving, colour limits),
:mod:`~gaitopt.plotting.body` (the swimmer's links, body paths), :mod:`~gaitopt.plotting.shape_space`
(curvature maps, shape loops), :mod:`~gaitopt.plotting.gait` (the gait figure),
:mod:`~gaitopt.plotting.paper` (the paper report's figures) and :mod:`~gaitopt.plotting.animate`
(tracking animations and figures).  Plotting knows physics objects and arrays only; surrogates and
results are duck-typed.
"""

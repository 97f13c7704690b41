"""Optimal gaits: minimum-effort closed shape loops that achieve a net motion, by direct collocation on the spline surrogate and IPOPT, verified on the direct BEM.

Modules, bottom up: :mod:`~gaitopt.optimal.problem` (TOML problem files -> settings dataclasses),
:mod:`~gaitopt.optimal.objectives` (path, energy and torque costs for numpy and CasADi),
:mod:`~gaitopt.optimal.collocation` (the collocation core shared with the tracker: basis,
continuity, bounds, dynamics, IPOPT options), :mod:`~gaitopt.optimal.trajectory` (sampling the
collocation polynomials), :mod:`~gaitopt.optimal.guesses` (initial loops),
:mod:`~gaitopt.optimal.nlp` (the gait NLP :class:`~gaitopt.optimal.nlp.GaitOCP`),
:mod:`~gaitopt.optimal.solution` (the result: sample, value, verify, export) and
:mod:`~gaitopt.optimal.multistart` (solving from several starts in parallel).
"""

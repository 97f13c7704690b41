"""Theory of small and closed gaits: the Magnus expansion of the net motion, the Lie-algebra controllability test and geometry studies of the curvature.

Modules: :mod:`~gaitopt.theory.magnus` (iterated integrals and the Magnus expansion to third
order), :mod:`~gaitopt.theory.convergence` (its convergence on shrinking loops),
:mod:`~gaitopt.theory.controllability` (bracket spans over the shape space, paper sec. 4.5) and
:mod:`~gaitopt.theory.studies` (how link gap, aspect ratio and link count change the curvature).
"""

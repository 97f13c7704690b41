"""The physics of the swimmer (paper sec. 2): elliptical links in an ideal fluid, their added mass, the local connection, its curvature and the motion it produces.

Modules, bottom up: :mod:`~gaitopt.physics.se2` (SE(2) and se(2), the reconstruction and the
curvature formula), :mod:`~gaitopt.physics.geometry` (ellipses, link poses),
:mod:`~gaitopt.physics.distance` (exact signed ellipse distances, vectorised),
:mod:`~gaitopt.physics.bem` (spectral boundary method for the added mass and its shape
derivatives), :mod:`~gaitopt.physics.nystrom` (an independent Nystrom check of it),
:mod:`~gaitopt.physics.linkage` (the kinematics of an N-link chain),
:mod:`~gaitopt.physics.frames` (body frames: link, centroid, minimum perturbation),
:mod:`~gaitopt.physics.chain` (the :class:`~gaitopt.physics.chain.Chain` of N elliptical links:
inertia, connection, curvature, metric, distances, impulse),
:mod:`~gaitopt.physics.swimmer` (the :class:`~gaitopt.physics.swimmer.Swimmer`, the paper's
bodies as presets of the chain), :mod:`~gaitopt.physics.model` (the
:class:`~gaitopt.physics.model.ConnectionModel` interface every model offers) and
:mod:`~gaitopt.physics.motion` (forward simulation of ``s' = -s A(theta) theta'``) with
:mod:`~gaitopt.physics.reconstruct` (its error-controlled Magnus quadrature).

Importing this package limits the process's BLAS threads (:mod:`~gaitopt.physics.threads`: one
thread unless ``GAITOPT_BLAS_THREADS`` or a BLAS thread variable says otherwise), so every path
that runs the BEM, worker processes included, runs it single-threaded.
"""

from gaitopt.physics import threads

threads.apply()

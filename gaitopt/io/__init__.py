"""Files and terminal output, below all of the physics: atomic writes, gait files, TOML problem files and the progress line.

Modules: :mod:`~gaitopt.io.atomic` (write to a temporary, then rename; whole output sets staged and
swapped in; output locations checked before computing), :mod:`~gaitopt.io.gaitfile`
(gait trajectories as CSV, JSON, NPZ and MATLAB .mat, and reading them back),
:mod:`~gaitopt.io.toml` (reading TOML with one-line errors naming the file and key) and
:mod:`~gaitopt.io.progress` (one progress line on stderr).
"""

"""gaitopt: optimal swimming gaits for articulated bodies in a perfect planar fluid.

Pipeline: geometry -> bem -> connection -> surrogate -> ocp -> gaits/track -> export/plots -> cli.
"""

from gaitopt.errors import UserError
from gaitopt.physics.bem import added_mass, isolated_added_mass
from gaitopt.physics.geometry import Ellipse
from gaitopt.physics.motion import ShapePath, simulate
from gaitopt.physics.swimmer import InvalidShapeError, Swimmer

__version__ = "0.1.0"

__all__ = [
    "Ellipse",
    "InvalidShapeError",
    "ShapePath",
    "Swimmer",
    "UserError",
    "added_mass",
    "isolated_added_mass",
    "simulate",
]

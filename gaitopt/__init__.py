"""gaitopt: optimal swimming gaits for articulated bodies in a perfect planar fluid.

Pipeline: geometry -> bem -> connection -> surrogate -> ocp -> gaits/track -> export/plots -> cli.
"""

from .bem import added_mass, isolated_added_mass
from .connection import InvalidShapeError, Swimmer
from .errors import UserError
from .geometry import Ellipse
from .simulate import ShapePath, simulate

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

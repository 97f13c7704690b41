"""``gaitopt inspect``: curvature-inspection gaits (paper secs. 4.1, 4.5)."""

# TODO(re-layout): move the argparse code of gaitopt.inspection.gaits here (register(sub), run(args)).
from gaitopt.inspection.gaits import register_cli as register  # noqa: F401

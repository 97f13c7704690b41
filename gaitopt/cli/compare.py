"""``gaitopt compare``: the optimal gait against the curvature-inspection gait."""

# TODO(re-layout): move the argparse code of gaitopt.inspection.compare here (register(sub), run(args)).
from gaitopt.inspection.compare import register_cli as register  # noqa: F401

"""``gaitopt track``: follow a planar path (paper sec. 5, and an optimal tracker)."""

# TODO(re-layout): move the argparse code of gaitopt.tracking.track here (register(sub), run(args)).
from gaitopt.tracking.track import register_cli as register  # noqa: F401

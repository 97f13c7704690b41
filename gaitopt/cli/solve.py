"""``gaitopt solve``: an optimal gait for a problem file."""

# TODO(re-layout): move the argparse code of gaitopt.optimal.solution here (register(sub), run(args)).
from gaitopt.optimal.solution import register_cli as register  # noqa: F401

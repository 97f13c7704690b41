"""``gaitopt table``: connection tables (build, info, check)."""

# TODO(re-layout): move the argparse code of gaitopt.surrogate.tables here (register(sub), run(args)).
from gaitopt.surrogate.tables import register_cli as register  # noqa: F401

"""``gaitopt reproduce``: the paper's report (results/REPORT.md)."""

# TODO(re-layout): move the argparse code of gaitopt.reproduce.report here (register(sub), run(args)).
from gaitopt.reproduce.report import register_cli as register  # noqa: F401

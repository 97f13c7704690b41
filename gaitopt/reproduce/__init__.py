"""gaitopt.reproduce.report."""

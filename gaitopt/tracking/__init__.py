"""gaitopt.tracking."""

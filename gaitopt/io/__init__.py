"""gaitopt.io."""

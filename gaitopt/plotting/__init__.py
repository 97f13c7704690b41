"""gaitopt.plotting."""

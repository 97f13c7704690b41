"""gaitopt.optimal."""

"""gaitopt.surrogate.splines."""

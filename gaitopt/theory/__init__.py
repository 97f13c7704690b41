"""gaitopt.theory."""

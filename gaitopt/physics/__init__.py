"""gaitopt.physics."""

"""The shipped problem files, installed as the resource package ``gaitopt.problems`` (see ``gaitopt.io.shipped``)."""

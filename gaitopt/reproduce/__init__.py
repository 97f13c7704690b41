"""The paper report (``gaitopt reproduce``): :func:`gaitopt.reproduce.report.run`, one module per group of paper sections."""

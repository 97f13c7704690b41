"""gaitopt.inspection."""

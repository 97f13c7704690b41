"""User-facing errors: the CLI prints them as one line and exits with status 2."""

from __future__ import annotations


class UserError(Exception):
    """A mistake in the user's input (file, key, value, option).

    The message names what is wrong and what is allowed; the CLI prints it on one line.
    """


def config_error(file: str, key: str, value, allowed: str) -> UserError:
    """A :class:`UserError` naming the file, the key, the offending value and what is allowed."""
    return UserError(f"{file}: {key} = {value!r}: {allowed}")

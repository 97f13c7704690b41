"""User-facing errors: the CLI prints them as one line and exits with status 2.

Every value a message echoes goes through :func:`shown` (a ``repr`` of bounded length, safe for
deeply nested lists), and the CLI prints every message through :func:`one_line` (whitespace
collapsed, at most :data:`MAX_MESSAGE` characters), so no input can turn an error into pages of
text.  The exit statuses are listed in docs/errors.md.
"""

from __future__ import annotations

import reprlib

#: longest echo of a value in an error message (characters)
MAX_SHOWN = 80
#: longest error message the CLI prints (characters)
MAX_MESSAGE = 400

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict, _REPR.maxset = 3, 6, 6, 4, 6
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = MAX_SHOWN


class UserError(Exception):
    """A mistake in the user's input (file, key, value, option).

    The message names what is wrong and what is allowed; the CLI prints it on one line.
    """


def shown(value, limit: int = MAX_SHOWN) -> str:
    """``repr(value)`` shortened to at most ``limit`` characters, for echoing inputs in messages.

    Long lists keep their first items, deep nesting is cut (``[[[...]]]``), long strings keep
    both ends; nothing here can recurse without bound.

    Examples
    --------
    >>> shown([0] * 50000)
    '[0, 0, 0, 0, 0, 0, ...] (50000 items)'
    >>> shown("x" * 200)[:12], len(shown("x" * 200)) <= MAX_SHOWN
    ("'xxxxxxxxxxx", True)
    >>> shown(0.5), shown(None)
    ('0.5', 'None')
    """
    text = _REPR.repr(value)
    if isinstance(value, (list, tuple, dict, set)) and len(value) > 6:
        text += f" ({len(value)} items)"
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


def one_line(message: str, limit: int = MAX_MESSAGE) -> str:
    r"""``message`` on one line, at most ``limit`` characters: each line break (any that
    :meth:`str.splitlines` knows) and the blanks around it become one space, other control
    characters are shown escaped (``\x1b``), and a longer message keeps its start and its end
    (what is allowed) around ``...``.

    Examples
    --------
    >>> one_line("a\n  b"), one_line("x\x1ey"), one_line("esc\x1b[2J")
    ('a b', 'x y', 'esc\\x1b[2J')
    >>> m = one_line("p.toml: key = " + "9" * 1000 + ": a number is allowed"); len(m) <= MAX_MESSAGE, m[-19:]
    (True, 'a number is allowed')
    """
    text = " ".join(part.strip() for part in str(message).splitlines() if part.strip())
    text = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)
    if len(text) > limit:
        tail = min(120, limit // 3)
        text = text[: limit - tail - 5] + " ... " + text[-tail:]
    return text


def config_error(file: str, key: str, value, allowed: str) -> UserError:
    """A :class:`UserError` naming the file, the key, the offending value (:func:`shown`) and what is allowed.

    Examples
    --------
    >>> str(config_error("p.toml", "target.beta", list(range(50000)), "a number is allowed"))
    'p.toml: target.beta = [0, 1, 2, 3, 4, 5, ...] (50000 items): a number is allowed'
    """
    return UserError(f"{file}: {key} = {shown(value)}: {allowed}")

"""What the installed package ships besides its code: the problem files of ``problems/`` and its version.

The repository's top-level ``problems/`` folder is installed as the resource package
``gaitopt.problems`` (``pyproject.toml``: ``package-dir`` and ``package-data``), so
:func:`problems_folder` finds it in a regular install, an editable install and, when
``gaitopt`` is imported from a source checkout that was never installed, in the checkout.
:func:`resolve_problem` is the one place where a command turns its problem argument into a
file: a path that exists wins, else a shipped name, else a one-line error listing close names.
"""

from __future__ import annotations

import difflib
import importlib.metadata
import importlib.resources
from dataclasses import dataclass
from pathlib import Path

import gaitopt
from gaitopt.errors import UserError
from gaitopt.io.toml import read_toml


@dataclass(frozen=True)
class ShippedProblem:
    """One shipped problem file.

    Attributes
    ----------
    name : str
        The file's stem, which is what ``gaitopt solve NAME`` accepts.
    kind : str
        ``"gait"`` (``gaitopt solve``, ``gaitopt compare``) or ``"track"`` (``gaitopt track``: a
        ``[path]`` section).
    description : str
        The file's ``description`` key (``""`` when absent).
    path : Path
        Where the file is.
    """

    name: str
    kind: str
    description: str
    path: Path


def problems_folder() -> Path:
    """The folder of the shipped problem files.

    Examples
    --------
    >>> (problems_folder() / "rotate_pi4.toml").is_file()
    True
    """
    try:
        return Path(str(importlib.resources.files("gaitopt.problems")))
    except ModuleNotFoundError:  # gaitopt imported from a source checkout without installing it
        return Path(__file__).resolve().parents[2] / "problems"


def shipped_problems() -> list[ShippedProblem]:
    """Every shipped problem file, sorted by name (gait problems first, then tracking problems).

    Examples
    --------
    >>> [p.name for p in shipped_problems()][:2]
    ['forward_efficiency', 'rotate_pi2_from_straight']
    """
    out = []
    for f in sorted(problems_folder().glob("*.toml")):
        data = read_toml(f)
        kind = "track" if "path" in data else "gait"
        out.append(ShippedProblem(f.stem, kind, str(data.get("description", "")), f))
    return sorted(out, key=lambda p: (p.kind != "gait", p.name))


def resolve_problem(text: str | Path) -> Path:
    """The problem file a command's argument names: an existing path, else a shipped problem's name.

    A bare name (``rotate_pi4`` or ``rotate_pi4.toml``) that is not a file in the current folder
    is looked up among :func:`shipped_problems`; anything else is a one-line
    :class:`~gaitopt.errors.UserError` that lists the close shipped names.

    Examples
    --------
    >>> resolve_problem("rotate_pi4").name
    'rotate_pi4.toml'
    >>> try:
    ...     resolve_problem("sidways")
    ... except UserError as err:
    ...     print(err)
    sidways: no such problem file, and no shipped problem of that name (close: sideways, sideways_4link, sideways_2link; all: gaitopt problems)
    """
    path = Path(text)
    if path.exists():
        return path
    names = {p.name: p.path for p in shipped_problems()}
    stem = path.name[: -len(".toml")] if path.name.endswith(".toml") else path.name
    if path.parent == Path(".") and stem in names:
        return names[stem]
    if path.parent != Path(".") and stem in names:
        raise UserError(f"{text}: no such problem file (for the shipped problem {stem!r}, name it without a folder: {stem})")
    close = difflib.get_close_matches(stem, list(names), n=3, cutoff=0.5)
    hint = f"close: {', '.join(close)}; all: gaitopt problems" if close else "the shipped ones: gaitopt problems"
    raise UserError(f"{text}: no such problem file, and no shipped problem of that name ({hint})")


def package_version() -> str:
    """The installed package's version (its metadata), else ``gaitopt.__version__`` of the source.

    Examples
    --------
    >>> package_version().count(".") >= 1
    True
    """
    try:
        return importlib.metadata.version("gaitopt")
    except importlib.metadata.PackageNotFoundError:
        return str(getattr(gaitopt, "__version__", "unknown"))

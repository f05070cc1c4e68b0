"""Helpers shared by the subcommands: argument types, output-path checks, extras, wording.

Stdlib only, so that ``hrcdsl check`` stays light. (Not a subcommand: the CLI
registers only the names in ``hrcdsl.cli.COMMANDS``.)
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile
from pathlib import Path

from hrcdsl.errors import UsageError


class MissingExtraError(UsageError):
    """A command needs an optional dependency that is not installed (exit code 2)."""


def require_extra(command: str, extra: str, *modules: str) -> None:
    """Raise :class:`MissingExtraError` if a module of ``pip install 'hrcdsl[extra]'`` is missing.

    Checked with :func:`importlib.util.find_spec`, so nothing is imported.
    The extras are declared in pyproject.toml: ``sim``, ``learn``, ``view``,
    ``study``, ``all`` (and ``dev``).
    """
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise MissingExtraError(
            f"'hrcdsl {command}' needs {', '.join(missing)}, which "
            f"{'is' if len(missing) == 1 else 'are'} not installed; "
            f"install it with: pip install 'hrcdsl[{extra}]'"
        )


def seed(text: str) -> int:
    """Argparse type of ``--seed``: an integer >= 0 (NumPy's generators refuse negatives)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {value}")
    if value >= 2**128:
        raise argparse.ArgumentTypeError("must be below 2**128")
    return value


def check_output_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """``path`` is usable as an output directory (created now), else :class:`UsageError`.

    Called before any work starts, so that a bad path fails in a second, not
    after an hour of simulation.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {p} exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as exc:
        raise UsageError(f"{option} {p}: cannot write there ({exc.strerror or exc})") from None
    return p


def check_output_file(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """``path`` is usable as an output file (its folder created now), else :class:`UsageError`.

    An existing regular file is fine (it will be overwritten); a directory, a
    device or an unwritable folder is not.
    """
    p = Path(path)
    if p.exists() and not p.is_file():
        raise UsageError(f"{option} {p} exists and is not a regular file")
    if p.exists() and not os.access(p, os.W_OK):
        raise UsageError(f"{option} {p}: the file is not writable")
    parent = p.parent if str(p.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise UsageError(
            f"{option} {p}: cannot write into {parent} ({exc.strerror or exc})"
        ) from None
    return p


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 worker"``, ``"3 workers"`` (``many`` for irregular plurals: person → people)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


def show_progress(quiet: bool) -> bool:
    """Progress bars only when asked for and stderr is a terminal (not a log file)."""
    return not quiet and sys.stderr.isatty()

"""The root exception and its data-carrying subclasses.

Every error hrcdsl raises for a user's mistake or a bad environment derives
from :class:`HrcError`; back-end errors (pybullet, Pinocchio, torch) are
caught at the boundary and re-raised as one of these. The CLI turns any
``HrcError`` into a one-line message and exit code 2, never a traceback.
"""

from __future__ import annotations


class HrcError(Exception):
    """Root of every hrcdsl error. ``str(err)`` says what happened and what to do."""


class UsageError(HrcError):
    """A command was called with arguments that cannot work (exit code 2)."""


class ProgramError(HrcError):
    """A task file has errors; carries the diagnostics."""

    def __init__(self, message: str, diagnostics: tuple[object, ...] = ()) -> None:
        super().__init__(message)
        self.diagnostics = diagnostics

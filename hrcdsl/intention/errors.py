"""Errors of the intention package (all :class:`hrcdsl.errors.HrcError`)."""

from __future__ import annotations

from pathlib import Path

from hrcdsl.errors import HrcError


class ModelFileError(HrcError):
    """A saved intention model cannot be used: missing, corrupt, or of the wrong shape.

    ``path`` is the file, ``reason`` says what is wrong with it.
    """

    def __init__(self, path: str | Path, reason: str) -> None:
        super().__init__(f"cannot load intention model '{path}': {reason}")
        self.path = str(path)
        self.reason = reason


class DatasetError(HrcError):
    """A dataset directory or file is malformed; ``path`` and ``reason`` say where and why."""

    def __init__(self, path: str | Path, reason: str) -> None:
        super().__init__(f"bad dataset '{path}': {reason}")
        self.path = str(path)
        self.reason = reason

"""Source spans and diagnostics, shared by the checker, the CLI and the language server.

Lines and columns are 1-based; ``end_column`` is exclusive (the column just
past the last character), as in most compilers' JSON output. Columns count
Unicode code points; the language server converts to its 0-based UTF-16
positions in exactly one place (:mod:`hrcdsl.lsp`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum


class Severity(StrEnum):
    """How bad a diagnostic is."""

    ERROR = "error"
    """The file cannot be compiled or run."""
    WARNING = "warning"
    """The file works but something is probably not what the author meant."""
    NOTE = "note"
    """Extra information attached to another diagnostic."""


@dataclass(frozen=True, slots=True)
class Span:
    """A region of one source file (1-based lines and columns, end exclusive)."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    @staticmethod
    def point(file: str, line: int, column: int) -> Span:
        """A one-character span at ``line:column``."""
        return Span(file, line, column, line, column + 1)


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One finding: a stable ``code`` (e.g. ``E101``), a message saying what to do, a span."""

    code: str
    severity: Severity
    message: str
    span: Span
    notes: tuple[tuple[str, Span | None], ...] = field(default=())

    @property
    def is_error(self) -> bool:
        """True for ``Severity.ERROR``."""
        return self.severity is Severity.ERROR

    def to_json(self) -> dict[str, object]:
        """The JSON object of ``hrcdsl check --format json`` (brief §4)."""
        return {
            "file": self.span.file,
            "line": self.span.line,
            "column": self.span.column,
            "end_line": self.span.end_line,
            "end_column": self.span.end_column,
            "severity": self.severity.value,
            "code": self.code,
            "message": self.message,
        }

"""Collecting diagnostics, with a switch to stay quiet.

The checker sometimes evaluates something only for its value (the type of a
derived predicate before its uses are checked, the constant value of an edge
weight whose type errors :meth:`Reporter.error` has already reported, the
ground key of a term for the symbol index). Inside ``with reporter.quiet():``
such findings are dropped instead of recorded, so nothing is reported twice
and nothing recorded has to be taken back.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Sequence

from hrcdsl.diagnostics import Diagnostic, Severity, Span

_LONG_NUMBER = re.compile(r"\d{25,}")
MAX_DIGITS_SHOWN = 12
"""Digits of a long number a message shows (``123456789012...(300 digits)``)."""


def abbreviate_numbers(msg: str) -> str:
    """``msg`` with every run of 25 or more digits shortened (a 300-digit literal is readable)."""
    if len(msg) < 25:
        return msg
    return _LONG_NUMBER.sub(
        lambda m: f"{m.group()[:MAX_DIGITS_SHOWN]}...({len(m.group())} digits)", msg
    )


class Reporter(contextlib.AbstractContextManager[None]):
    """The diagnostics of one pass, in the order they were found."""

    def __init__(self) -> None:
        self.diags: list[Diagnostic] = []
        self._quiet = 0

    @property
    def is_quiet(self) -> bool:
        """True inside :meth:`quiet` (findings would be dropped: do not compute them)."""
        return self._quiet > 0

    def quiet(self) -> contextlib.AbstractContextManager[None]:
        """``with reporter.quiet():`` drops every finding reported inside the block (nests)."""
        return self

    def __enter__(self) -> None:
        """Enter a :meth:`quiet` block (the reporter is its own reusable block: it runs per
        checked term, and a separate block object pointing back at the reporter would make
        a cycle that only the cyclic GC frees).
        """
        self._quiet += 1

    def __exit__(self, *exc: object) -> None:
        """Leave a :meth:`quiet` block."""
        self._quiet -= 1

    def report(self, diag: Diagnostic) -> None:
        """Record ``diag`` unless quiet (long numbers in its message abbreviated)."""
        if not self._quiet:
            msg = abbreviate_numbers(diag.message)
            if msg != diag.message:
                diag = Diagnostic(diag.code, diag.severity, msg, diag.span, diag.notes)
            self.diags.append(diag)

    def error(
        self, code: str, msg: str, span: Span, notes: Sequence[tuple[str, Span | None]] = ()
    ) -> None:
        """Record an error (unless quiet)."""
        self.report(Diagnostic(code, Severity.ERROR, msg, span, tuple(notes)))

    def warn(
        self, code: str, msg: str, span: Span, notes: Sequence[tuple[str, Span | None]] = ()
    ) -> None:
        """Record a warning (unless quiet)."""
        self.report(Diagnostic(code, Severity.WARNING, msg, span, tuple(notes)))

    @property
    def has_errors(self) -> bool:
        """True when an error was recorded."""
        return any(d.is_error for d in self.diags)

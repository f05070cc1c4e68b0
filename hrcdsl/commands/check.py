"""Check task files and print compiler-style diagnostics.

Parses, checks and compiles each FILE (with its includes) without running
anything. Text output (default) prints one block per problem:

    examples/bad.hrc:3:17: error[E201]: undefined task 'aproach(ID)' ...
        3 | schema(t(ID), [(aproach(ID), true)], done(ID)).
          |                 ^~~~~~~

then a summary line ("2 errors, 1 warning"). ``--format json`` prints a JSON
list of {file, line, column, end_line, end_column, severity, code, message}
(1-based lines and columns, end exclusive).

Exit status: 0 no errors (warnings allowed), 1 errors, 2 usage error (a
FILE that does not exist or cannot be read).

Example:
    hrcdsl check examples/tapping.hrc
    hrcdsl check --format json examples/*.hrc

The diagnostic codes are listed, with causes and fixes, in docs/language.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import TextIO

from hrcdsl.diagnostics import Diagnostic, Severity
from hrcdsl.errors import UsageError


def configure(parser: argparse.ArgumentParser) -> None:
    """Add ``hrcdsl check``'s arguments."""
    parser.add_argument("files", nargs="+", metavar="FILE", help="task files (.hrc) to check")
    parser.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="output format (default: text)",
    )


class _Sources:
    """Source lines for excerpts, read lazily (None when unreadable)."""

    def __init__(self) -> None:
        self._lines: dict[str, list[str] | None] = {}

    def line(self, file: str, n: int) -> str | None:
        if file not in self._lines:
            try:
                with open(file, encoding="utf-8", errors="replace") as fh:
                    self._lines[file] = fh.read().split("\n")
            except OSError:
                self._lines[file] = None
        lines = self._lines[file]
        if lines is None or not 1 <= n <= len(lines):
            return None
        return lines[n - 1].rstrip("\r")


def _clean(s: str) -> str:
    return "".join(ch if ch.isprintable() or ch == "\t" else "\ufffd" for ch in s)


def format_text(d: Diagnostic, sources: _Sources) -> str:
    """One diagnostic as a compiler-style block (header, source line, caret line)."""
    s = d.span
    out = [f"{s.file}:{s.line}:{s.column}: {d.severity.value}[{d.code}]: {d.message}"]
    src = sources.line(s.file, s.line)
    if src is not None and len(src) <= 500:
        src = _clean(src)
        gutter = str(s.line)
        pad = " " * len(gutter)
        col = max(1, min(s.column, len(src) + 1))
        end = s.end_column if s.end_line == s.line else len(src) + 1
        width = max(1, min(end, len(src) + 1) - col)
        lead = "".join("\t" if ch == "\t" else " " for ch in src[: col - 1])
        out.append(f"    {gutter} | {src}")
        out.append(f"    {pad} | {lead}^{'~' * (width - 1)}")
    for text, span in d.notes:
        if span is not None:
            out.append(f"{span.file}:{span.line}:{span.column}: note: {text}")
        else:
            out.append(f"note: {text}")
    return "\n".join(out)


def summary(diags: Sequence[Diagnostic]) -> str:
    """``2 errors, 1 warning``."""
    e = sum(1 for d in diags if d.severity is Severity.ERROR)
    w = sum(1 for d in diags if d.severity is Severity.WARNING)
    return f"{e} error{'s' if e != 1 else ''}, {w} warning{'s' if w != 1 else ''}"


def print_diagnostics(diags: Sequence[object], file: TextIO | None = None) -> None:
    """Print diagnostics as ``hrcdsl check`` does (blocks, then the summary line).

    Used by every command that loads a task file (``run``, ``study``) so a
    load error reads the same everywhere; non-``Diagnostic`` items are skipped.
    """
    out = file if file is not None else sys.stderr
    found = [d for d in diags if isinstance(d, Diagnostic)]
    sources = _Sources()
    for d in found:
        print(format_text(d, sources), file=out)
    print(summary(found), file=out)


def run(args: argparse.Namespace) -> int:
    """Check every file; print diagnostics; 0/1/2 as documented."""
    from hrcdsl.lang import check_file

    files: list[str] = list(args.files)
    for f in files:
        if not os.path.exists(f):
            raise UsageError(f"no such file: {f}")
        if os.path.isdir(f):
            raise UsageError(f"{f} is a directory, not a task file")
    # a terminal that cannot show a character of the source must not crash the check
    reconfigure = getattr(sys.stdout, "reconfigure", None)
    if reconfigure is not None:
        reconfigure(errors="backslashreplace")
    diags: list[Diagnostic] = []
    for f in files:
        diags.extend(check_file(f).diagnostics)
    if args.format == "json":
        json.dump([d.to_json() for d in diags], sys.stdout, indent=2, ensure_ascii=False)
        sys.stdout.write("\n")
    else:
        sources = _Sources()
        for d in diags:
            print(format_text(d, sources))
        print(summary(diags))
    return 1 if any(d.is_error for d in diags) else 0

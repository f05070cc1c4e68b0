r"""The one place where hrcdsl positions become LSP positions and back.

hrcdsl spans (:class:`hrcdsl.diagnostics.Span`) are 1-based, end exclusive,
with lines separated by ``"\n"`` and columns counted in Unicode code points.
LSP positions are 0-based, lines are separated by ``"\n"``, ``"\r\n"`` or
``"\r"`` (and nothing else: not the form feed or ``U+2028`` that
:meth:`str.splitlines` also breaks on), and ``character`` counts code units
of the negotiated encoding: UTF-16 by default (an astral character such as
``"😋"`` is two units), or UTF-8 / UTF-32 when the client offers them.

Every conversion goes through a code-point *offset* into the text:
``(line, column) -> offset -> Position`` and ``Position -> offset ->
(line, column)``, so the two line-break conventions never have to agree.
Out-of-range input is clamped, never an exception: an editor may ask about
a position just past the end of a line or of the file, and a checker may
report an error at end of file.

Example::

    >>> idx = LineIndex("a😋b\n")
    >>> idx.to_lsp(1, 3)            # the "b": code-point column 3
    Position(line=0, character=3)
    >>> idx.from_lsp(Position(0, 3))
    (1, 3)
"""

from __future__ import annotations

import re
from bisect import bisect_right
from typing import Literal

from lsprotocol.types import Position, Range

from hrcdsl.diagnostics import Span

Encoding = Literal["utf-8", "utf-16", "utf-32"]
"""LSP ``PositionEncodingKind`` values the server understands."""

_LSP_BREAK = re.compile(r"\r\n|\r|\n")
_HRC_BREAK = re.compile(r"\n")


def _units(s: str, encoding: Encoding) -> int:
    """Number of ``encoding`` code units in ``s`` (lone surrogates count as one unit)."""
    if encoding == "utf-32" or s.isascii():
        return len(s)
    if encoding == "utf-16":
        return sum(2 if ord(c) > 0xFFFF else 1 for c in s)
    return len(s.encode("utf-8", errors="surrogatepass"))


def _char_units(c: str, encoding: Encoding) -> int:
    if encoding == "utf-32":
        return 1
    cp = ord(c)
    if encoding == "utf-16":
        return 2 if cp > 0xFFFF else 1
    return 1 if cp < 0x80 else 2 if cp < 0x800 else 3 if cp < 0x10000 else 4


class LineIndex:
    """Line tables of one text, for converting positions in both directions.

    Built once per document version (linear in the text length); each
    conversion then costs a binary search plus the length of one line.
    """

    __slots__ = ("_ends", "_hrc_starts", "_lsp_starts", "encoding", "has_cr", "text")

    def __init__(self, text: str, encoding: Encoding = "utf-16") -> None:
        self.text = text
        self.encoding: Encoding = encoding
        self._hrc_starts = [0, *(m.end() for m in _HRC_BREAK.finditer(text))]
        self.has_cr = "\r" in text  # then LSP lines differ from hrcdsl lines
        if self.has_cr:
            starts = [0]
            ends = []
            for m in _LSP_BREAK.finditer(text):
                ends.append(m.start())
                starts.append(m.end())
            ends.append(len(text))
            self._lsp_starts = starts
            self._ends = ends
        else:
            self._lsp_starts = self._hrc_starts
            self._ends = [s - 1 for s in self._hrc_starts[1:]] + [len(text)]

    @property
    def line_count(self) -> int:
        """Number of LSP lines (a text ending in a line break has an empty last line)."""
        return len(self._lsp_starts)

    @property
    def hrc_line_count(self) -> int:
        r"""Number of hrcdsl lines (``"\n"``-separated)."""
        return len(self._hrc_starts)

    def hrc_line(self, line: int) -> str:
        r"""The text of hrcdsl's 1-based line ``line`` (without its ``"\n"``)."""
        starts = self._hrc_starts
        end = starts[line] - 1 if line < len(starts) else len(self.text)
        return self.text[starts[line - 1] : end]

    # --- hrcdsl (1-based, code points, "\n" lines) <-> offset -------------------

    def offset_of(self, line: int, column: int) -> int:
        """Code-point offset of hrcdsl's 1-based ``line:column`` (clamped to the text)."""
        if line < 1:
            return 0
        if line > len(self._hrc_starts):
            return len(self.text)
        start = self._hrc_starts[line - 1]
        end = self._hrc_starts[line] - 1 if line < len(self._hrc_starts) else len(self.text)
        return min(start + max(column, 1) - 1, end)

    def line_column_of(self, offset: int) -> tuple[int, int]:
        """Hrcdsl's 1-based ``(line, column)`` of a code-point offset."""
        offset = min(max(offset, 0), len(self.text))
        i = bisect_right(self._hrc_starts, offset) - 1
        return i + 1, offset - self._hrc_starts[i] + 1

    # --- LSP (0-based, encoding units, \n|\r\n|\r lines) <-> offset --------------

    def lsp_offset(self, position: Position) -> int:
        """Code-point offset of an LSP position (clamped to its line, then to the text)."""
        if position.line < 0:
            return 0
        if position.line >= len(self._lsp_starts):
            return len(self.text)
        start = self._lsp_starts[position.line]
        end = self._ends[position.line]
        want = max(position.character, 0)
        line = self.text[start:end]
        if self.encoding == "utf-32" or line.isascii():
            return start + min(want, len(line))
        units = 0
        for i, c in enumerate(line):
            units += _char_units(c, self.encoding)
            if units > want:
                # ``want`` falls inside or at the start of character i
                return start + i
        return end

    def lsp_position(self, offset: int) -> Position:
        """The LSP position of a code-point offset (inside a CRLF: the line's end)."""
        offset = min(max(offset, 0), len(self.text))
        i = bisect_right(self._lsp_starts, offset) - 1
        start = self._lsp_starts[i]
        stop = min(offset, self._ends[i])
        return Position(line=i, character=_units(self.text[start:stop], self.encoding))

    # --- the conversions the server uses ----------------------------------------

    def to_lsp(self, line: int, column: int) -> Position:
        """LSP position of hrcdsl's 1-based ``line:column``."""
        return self.lsp_position(self.offset_of(line, column))

    def from_lsp(self, position: Position) -> tuple[int, int]:
        """Hrcdsl's 1-based ``(line, column)`` of an LSP position."""
        return self.line_column_of(self.lsp_offset(position))

    def span_to_range(self, span: Span) -> Range:
        """The LSP range of a span (end exclusive in both); an empty span stays empty."""
        start = self.offset_of(span.line, span.column)
        end = max(self.offset_of(span.end_line, span.end_column), start)
        return Range(start=self.lsp_position(start), end=self.lsp_position(end))

    def range_offsets(self, rng: Range) -> tuple[int, int]:
        """Code-point offsets ``(start, end)`` of an LSP range (swapped if reversed)."""
        a, b = self.lsp_offset(rng.start), self.lsp_offset(rng.end)
        return (a, b) if a <= b else (b, a)

    def whole_range(self) -> Range:
        """The range covering the whole text."""
        return Range(start=Position(0, 0), end=self.lsp_position(len(self.text)))

"""The single hrcdsl <-> LSP position conversion (hrcdsl/lsp/positions.py)."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lsprotocol.types import Position, Range, TextDocumentContentChangePartial

from hrcdsl.diagnostics import Span
from hrcdsl.lsp.documents import Document
from hrcdsl.lsp.positions import LineIndex


def test_ascii_is_shifted_by_one():
    idx = LineIndex("robot iiwa\nresource arm\n")
    assert idx.to_lsp(1, 1) == Position(0, 0)
    assert idx.to_lsp(2, 10) == Position(1, 9)
    assert idx.from_lsp(Position(1, 9)) == (2, 10)


def test_bmp_non_ascii_is_one_utf16_unit():
    # "é" and "→" are in the BMP: one code point, one UTF-16 unit, 2 resp. 3 UTF-8 bytes.
    text = "% café → x\nvar y = 1\n"
    idx = LineIndex(text)
    x_col = text.index("x") + 1
    assert idx.to_lsp(1, x_col) == Position(0, 9)
    assert LineIndex(text, "utf-8").to_lsp(1, x_col) == Position(0, 12)
    assert LineIndex(text, "utf-32").to_lsp(1, x_col) == Position(0, 9)


def test_astral_character_is_two_utf16_units():
    text = "% 😋 ok\ntarget t at (0, 0, 0) radius 1 % 🤖🤖 end"
    idx = LineIndex(text)
    # line 1: "ok" is code-point column 5, UTF-16 character 5 (the emoji takes 2 units)
    assert idx.to_lsp(1, 5) == Position(0, 5)
    assert idx.from_lsp(Position(0, 5)) == (1, 5)
    line2 = text.split("\n")[1]
    col = line2.index("end") + 1
    assert idx.to_lsp(2, col) == Position(1, col - 1 + 2)
    assert idx.from_lsp(Position(1, col - 1 + 2)) == (2, col)
    # inside a surrogate pair rounds down to the character that contains it
    assert idx.from_lsp(Position(0, 3)) == (1, 3)
    assert LineIndex(text, "utf-8").to_lsp(1, 5) == Position(0, 7)
    assert LineIndex(text, "utf-32").to_lsp(1, 5) == Position(0, 4)


def test_span_to_range_is_end_exclusive_on_both_sides():
    idx = LineIndex("a😋bc\n")
    span = Span("f.hrc", 1, 3, 1, 5)  # "bc"
    assert idx.span_to_range(span) == Range(Position(0, 3), Position(0, 5))


def test_crlf_and_lone_cr_lines():
    # hrcdsl counts lines by "\n"; LSP also breaks on "\r\n" and a lone "\r".
    text = "a\r\nb\rc\nd"
    idx = LineIndex(text)
    assert idx.line_count == 4
    assert idx.to_lsp(2, 1) == Position(1, 0)  # "b"
    assert idx.to_lsp(2, 3) == Position(2, 0)  # "c": same hrcdsl line, next LSP line
    assert idx.to_lsp(3, 1) == Position(3, 0)  # "d"
    assert idx.from_lsp(Position(2, 0)) == (2, 3)
    # end of line 1 (just before "\r\n") and past it both clamp to the line end
    assert idx.lsp_offset(Position(0, 1)) == 1
    assert idx.lsp_offset(Position(0, 99)) == 1


def test_form_feed_and_line_separator_are_not_line_breaks():
    text = "a\x0cb\u2028c\nd"
    idx = LineIndex(text)
    assert idx.line_count == 2
    assert idx.to_lsp(1, 5) == Position(0, 4)
    assert idx.to_lsp(2, 1) == Position(1, 0)


def test_out_of_range_is_clamped():
    idx = LineIndex("ab\ncd")
    assert idx.to_lsp(9, 9) == Position(1, 2)
    assert idx.to_lsp(1, 99) == Position(0, 2)
    assert idx.to_lsp(0, 0) == Position(0, 0)
    assert idx.from_lsp(Position(7, 0)) == (2, 3)
    assert idx.span_to_range(Span("f", 2, 3, 2, 2)) == Range(Position(1, 2), Position(1, 2))
    assert LineIndex("").to_lsp(1, 1) == Position(0, 0)


def test_lone_surrogate_does_not_raise():
    text = "x\ud800y"
    assert LineIndex(text, "utf-8").to_lsp(1, 3) == Position(0, 4)
    assert LineIndex(text).to_lsp(1, 3) == Position(0, 2)


def _doc(text):
    return Document(uri="file:///t.hrc", path="/t.hrc", version=1, text=text)


def test_incremental_edit_after_astral_character():
    doc = _doc("var x = 1 % 😋 y\n")
    # replace "y" (UTF-16 character 15) by "z"
    doc.apply([TextDocumentContentChangePartial(Range(Position(0, 15), Position(0, 16)), "z")], 2)
    assert doc.text == "var x = 1 % 😋 z\n"
    assert doc.version == 2


def test_incremental_edits_apply_in_order_and_at_end_of_file():
    doc = _doc("ab\ncd")
    doc.apply(
        [
            TextDocumentContentChangePartial(Range(Position(0, 1), Position(1, 1)), "X"),
            TextDocumentContentChangePartial(Range(Position(9, 0), Position(9, 0)), "!"),
        ],
        3,
    )
    assert doc.text == "aXd!"


@pytest.mark.parametrize("encoding", ["utf-8", "utf-16", "utf-32"])
@settings(deadline=None, max_examples=60)
@given(
    text=st.text(alphabet=st.sampled_from(list("ab \n\r\t😋é\x0c")), max_size=40), data=st.data()
)
def test_round_trip_every_offset(encoding, text, data):
    idx = LineIndex(text, encoding)
    off = data.draw(st.integers(0, len(text)))
    line, col = idx.line_column_of(off)
    assert idx.offset_of(line, col) == off
    pos = idx.lsp_position(off)
    back = idx.lsp_offset(pos)
    # only an offset between "\r" and "\n" of a CRLF cannot be expressed in LSP
    if not (0 < off < len(text) and text[off - 1] == "\r" and text[off] == "\n"):
        assert back == off

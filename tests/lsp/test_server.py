"""End-to-end: ``python -m hrcdsl.cli lsp`` as a subprocess, driven over stdio by a real client.

One server serves the whole module (see ``conftest.py``); each test uses its
own document URIs. The last test shuts the server down.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest
from lsprotocol import types as lsp

from hrcdsl.lsp.positions import LineIndex

GOOD = """\
robot iiwa
resource arm
target hole(1) at (0.5, 0.0, 0.2) radius 0.02
var done = false
schema(main,
       [(approach, not done), (work, reached(hole(1)))],
       done).
behavior approach reach hole(1) on arm
behavior work tap hole(1) on arm then done := true
"""
BAD = GOOD.replace("(approach,", "(aproach,")


def _uri(tmp_path: Path, name: str) -> str:
    return (tmp_path / name).as_uri()


def _pos(text: str, needle: str, nth: int = 0, delta: int = 0) -> lsp.Position:
    """0-based position of the ``nth`` ``needle`` (+ ``delta`` characters); ASCII text only."""
    off = -1
    for _ in range(nth + 1):
        off = text.index(needle, off + 1)
    off += delta
    line = text.count("\n", 0, off)
    return lsp.Position(line, off - (text.rfind("\n", 0, off) + 1))


def _doc(uri: str) -> lsp.TextDocumentIdentifier:
    return lsp.TextDocumentIdentifier(uri=uri)


def test_initialize_advertises_the_features(session):
    caps = session.init.capabilities
    sync = caps.text_document_sync
    assert sync.change == lsp.TextDocumentSyncKind.Incremental
    assert sync.open_close and sync.save
    assert caps.hover_provider and caps.definition_provider and caps.references_provider
    assert caps.completion_provider is not None and caps.document_symbol_provider
    assert session.init.server_info.name == "hrcdsl"


def test_errors_then_incremental_fix_clears_them(session, tmp_path):
    uri = _uri(tmp_path, "edit.hrc")
    diags = session.open(uri, BAD)
    assert [(d.code, d.severity, d.source) for d in diags] == [
        ("E201", lsp.DiagnosticSeverity.Error, "hrcdsl")
    ]
    start = _pos(BAD, "aproach")
    assert diags[0].range == lsp.Range(start, lsp.Position(start.line, start.character + 7))
    assert "did you mean 'approach'" in diags[0].message
    # type the missing "p": an incremental insert of one character
    insert = lsp.Position(start.line, start.character + 2)
    fixed = session.change(
        uri, 2, [lsp.TextDocumentContentChangePartial(lsp.Range(insert, insert), "p")]
    )
    assert fixed == []


def test_diagnostics_match_hrcdsl_check(session, tmp_path):
    """Same codes, messages and ranges as ``hrcdsl check --format json`` (converted once)."""
    text = (
        "% Grüße 😋 from a non-ASCII comment\n"
        + BAD.replace("on arm then", "on arms then")
        + 'include "missing 🤖.hrc"\n'
    )
    path = tmp_path / "same.hrc"
    path.write_text(text, encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "check", "--format", "json", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 1, out.stderr
    expected = json.loads(out.stdout)
    assert len(expected) >= 3
    diags = session.open(path.as_uri(), text)
    idx = LineIndex(text)
    got = []
    for d in diags:
        sl, sc = idx.from_lsp(d.range.start)
        el, ec = idx.from_lsp(d.range.end)
        got.append((d.code, d.message, sl, sc, el, ec))
    want = [
        (e["code"], e["message"], e["line"], e["column"], e["end_line"], e["end_column"])
        for e in expected
    ]
    assert got == want
    # the include's range ends after the astral character: 2 UTF-16 units for one code point
    inc = next(d for d in diags if d.code == "E401")
    line = text.split("\n")[inc.range.start.line]
    assert inc.range.end.character == len(line) + 1


def test_hover_definition_references(session, tmp_path):
    uri = _uri(tmp_path, "nav.hrc")
    assert session.open(uri, GOOD) == []
    use = _pos(GOOD, "approach", 0, delta=3)  # inside the use in the schema
    decl = _pos(GOOD, "approach", 1)  # the behavior's name

    hover = session.request("text_document_hover", lsp.HoverParams(_doc(uri), use))
    assert hover is not None
    assert "behavior approach: reach hole(1) on arm" in hover.contents.value
    assert hover.range.start == _pos(GOOD, "approach", 0)

    hover = session.request(
        "text_document_hover", lsp.HoverParams(_doc(uri), _pos(GOOD, "hole(1)", 0, 1))
    )
    assert "target hole(1) at (0.5, 0.0, 0.2) m, radius 0.02 m" in hover.contents.value

    hover = session.request(
        "text_document_hover", lsp.HoverParams(_doc(uri), _pos(GOOD, "not done", 0, 5))
    )
    assert "var done = false" in hover.contents.value and "bool" in hover.contents.value

    hover = session.request(
        "text_document_hover", lsp.HoverParams(_doc(uri), _pos(GOOD, "main", 0, 1))
    )
    assert "schema main" in hover.contents.value
    assert "approach released by not done" in hover.contents.value
    assert "postcondition: done" in hover.contents.value

    locs = session.request("text_document_definition", lsp.DefinitionParams(_doc(uri), use))
    assert [(loc.uri, loc.range.start) for loc in locs] == [(uri, decl)]

    refs = session.request(
        "text_document_references",
        lsp.ReferenceParams(
            context=lsp.ReferenceContext(include_declaration=True),
            text_document=_doc(uri),
            position=decl,
        ),
    )
    assert sorted((r.range.start.line, r.range.start.character) for r in refs) == sorted(
        [(decl.line, decl.character), (use.line, use.character - 3)]
    )
    refs = session.request(
        "text_document_references",
        lsp.ReferenceParams(
            context=lsp.ReferenceContext(include_declaration=False),
            text_document=_doc(uri),
            position=decl,
        ),
    )
    assert [r.range.start for r in refs] == [_pos(GOOD, "approach", 0)]

    # whitespace: nothing to show, and no error
    nothing = session.request(
        "text_document_hover", lsp.HoverParams(_doc(uri), lsp.Position(4, 12))
    )
    assert nothing is None


def test_completion_offers_declared_names_and_keywords(session, tmp_path):
    uri = _uri(tmp_path, "complete.hrc")
    session.open(uri, GOOD)
    res = session.request(
        "text_document_completion", lsp.CompletionParams(_doc(uri), lsp.Position(9, 0))
    )
    labels = {i.label: i for i in res.items}
    for name in ("approach", "work", "main", "hole", "done", "arm"):
        assert name in labels
    for kw in ("schema", "behavior", "target", "include", "reach", "reached", "not", "proactive"):
        assert kw in labels
    assert labels["approach"].kind == lsp.CompletionItemKind.Function
    assert labels["schema"].kind == lsp.CompletionItemKind.Keyword


def test_document_symbols_outline(session, tmp_path):
    uri = _uri(tmp_path, "outline.hrc")
    session.open(uri, GOOD)
    syms = session.request("text_document_document_symbol", lsp.DocumentSymbolParams(_doc(uri)))
    assert [(s.name, s.detail) for s in syms] == [
        ("arm", "resource"),
        ("hole(1)", "target"),
        ("done", "variable"),
        ("main", "schema"),
        ("approach", "behavior"),
        ("work", "behavior"),
    ]
    main = syms[3]
    assert main.range.start == lsp.Position(4, 0) and main.range.end == lsp.Position(6, 13)
    assert main.selection_range == lsp.Range(lsp.Position(4, 7), lsp.Position(4, 11))


def test_include_error_on_the_include_line_from_an_open_buffer(session, tmp_path):
    (tmp_path / "lib").mkdir()
    lib_path = tmp_path / "lib" / "behaviors.hrc"
    lib_path.write_text("behavior work tap hole(1) on arm then done := true\n", encoding="utf-8")
    main_text = GOOD.replace("behavior work tap hole(1) on arm then done := true\n", "")
    main_text += 'include "lib/behaviors.hrc"\n'
    main_uri = _uri(tmp_path, "main.hrc")
    assert session.open(main_uri, main_text) == []  # the library on disk is fine

    # the library is opened and broken in the editor (not saved): main follows the buffer
    lib_uri = lib_path.as_uri()
    n = len(session.published[main_uri])
    lib_diags = session.open(lib_uri, "behavior work tap hole(1) on arm then\n")
    # the library is checked through main, which includes it: its own syntax error, and no
    # "no schema" (E104) nor undefined 'hole'/'arm'/'done' as a check of it alone would report
    assert [(d.code, d.range.start) for d in lib_diags] == [("E100", lsp.Position(0, 33))]
    diags = session.wait_next(main_uri, n)
    assert len(diags) == 1
    d = diags[0]
    assert d.code == "E100"
    assert d.message.startswith("in included file lib/behaviors.hrc:1:34: unexpected end of file")
    inc_line = main_text.split("\n").index('include "lib/behaviors.hrc"')
    assert d.range == lsp.Range(lsp.Position(inc_line, 0), lsp.Position(inc_line, 27))
    assert d.related_information[0].location.uri == lib_uri

    # definition of a name declared in the library jumps into it
    locs = session.request(
        "text_document_definition",
        lsp.DefinitionParams(_doc(main_uri), _pos(main_text, "(work,", 0, 2)),
    )
    assert locs == []  # 'work' is not declared while the library is broken

    # fixing the library buffer re-checks main
    n = len(session.published[main_uri])
    end = lsp.Position(0, len("behavior work tap hole(1) on arm then"))
    session.change(
        lib_uri, 2, [lsp.TextDocumentContentChangePartial(lsp.Range(end, end), " done := true")]
    )
    assert session.wait_next(main_uri, n) == []
    assert session.wait_diagnostics(lib_uri, 2) == []
    # hover in the library resolves in main's context (the target is declared in main)
    hover = session.request(
        "text_document_hover", lsp.HoverParams(_doc(lib_uri), lsp.Position(0, 19))
    )
    assert "target hole(1) at (0.5, 0.0, 0.2) m" in hover.contents.value
    locs = session.request(
        "text_document_definition",
        lsp.DefinitionParams(_doc(main_uri), _pos(main_text, "(work,", 0, 2)),
    )
    assert [(loc.uri, loc.range.start) for loc in locs] == [(lib_uri, lsp.Position(0, 9))]


def test_an_unsaved_untitled_buffer_is_checked(session):
    diags = session.open("untitled:Untitled-1", BAD)
    assert [d.code for d in diags] == ["E201"]


def test_a_library_opened_alone_is_checked_alone(session, tmp_path):
    uri = _uri(tmp_path, "lonely.hrc")
    diags = session.open(uri, "behavior monitorWp monitor\n")
    assert [d.code for d in diags] == ["E104"]  # as 'hrcdsl check lonely.hrc' says


def test_garbage_never_crashes_the_server(session, tmp_path):
    rng = random.Random(7)
    texts = [
        "".join(chr(rng.randrange(0, 0x250)) for _ in range(3000)),  # control chars, NUL
        bytes(rng.randrange(256) for _ in range(5000)).decode("latin-1"),
        "schema(tapping,\n  [(tappingTask(1), true), (tappingTask(2",  # half-typed
        "schema(" * 3000,  # deep
        "\ufeff😋\u2028\x0c\r\r\n" * 200,
        "behavior " + "x" * 200_000,  # a huge line
    ]
    for i, text in enumerate(texts):
        uri = _uri(tmp_path, f"garbage{i}.hrc")
        diags = session.open(uri, text)
        assert all(d.source == "hrcdsl" and d.code != "internal" for d in diags)
        for pos in (lsp.Position(0, 0), lsp.Position(1, 5), lsp.Position(10**6, 10**6)):
            session.request("text_document_hover", lsp.HoverParams(_doc(uri), pos))
            session.request("text_document_definition", lsp.DefinitionParams(_doc(uri), pos))
            session.request("text_document_completion", lsp.CompletionParams(_doc(uri), pos))
        # an edit whose range lies outside the document is clamped, not fatal
        far = lsp.Range(lsp.Position(10**6, 3), lsp.Position(10**6 + 1, 0))
        session.change(uri, 2, [lsp.TextDocumentContentChangePartial(far, "\x00")])
    # requests about documents that were never opened answer "nothing"
    ghost = _doc(_uri(tmp_path, "never-opened.hrc"))
    assert (
        session.request("text_document_hover", lsp.HoverParams(ghost, lsp.Position(0, 0))) is None
    )
    assert session.request("text_document_document_symbol", lsp.DocumentSymbolParams(ghost)) == []
    assert session.alive


def test_a_huge_file_keeps_the_server_responsive(session, tmp_path):
    block = "".join(
        f"target t{i} at (0.5, 0.0, 0.2) radius 0.02\nvar v{i} = false\n" for i in range(6000)
    )
    uri = _uri(tmp_path, "huge.hrc")
    session.notify(
        "text_document_did_open",
        lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(uri, "hrc", 1, block)),
    )
    # while the big file is being checked, other requests are answered
    other = _uri(tmp_path, "small.hrc")
    res = session.request(
        "text_document_completion", lsp.CompletionParams(_doc(other), lsp.Position(0, 0))
    )
    assert any(i.label == "schema" for i in res.items)
    diags = session.wait_diagnostics(uri, 1, timeout=120)
    assert any(d.code == "E104" for d in diags)  # no schema


def test_save_rechecks_with_the_saved_text(session, tmp_path):
    uri = _uri(tmp_path, "saving.hrc")
    assert session.open(uri, BAD)
    n = len(session.published[uri])
    session.notify("text_document_did_save", lsp.DidSaveTextDocumentParams(_doc(uri), text=GOOD))
    assert session.wait_next(uri, n) == []


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--debounce", "-5"], "--debounce must be >= 0 milliseconds, got -5.0"),
        (["--log-file", "/nonexistent-dir/x.log"], "cannot open log file '/nonexistent-dir/x.log'"),
    ],
)
def test_bad_command_line_is_a_one_line_error(args, message):
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "lsp", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        stdin=subprocess.DEVNULL,
    )
    assert out.returncode == 2
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith(f"hrcdsl lsp: error: {message}")


def test_stdin_closed_without_shutdown_exits_with_1():
    out = subprocess.run(
        [sys.executable, "-m", "hrcdsl.cli", "lsp"],
        capture_output=True,
        timeout=120,
        check=False,
        stdin=subprocess.DEVNULL,
    )
    assert out.returncode == 1
    assert out.stdout == b""  # nothing but protocol messages ever goes to stdout


def test_close_clears_diagnostics(session, tmp_path):
    uri = _uri(tmp_path, "closing.hrc")
    assert session.open(uri, BAD)
    n = len(session.published[uri])
    session.notify("text_document_did_close", lsp.DidCloseTextDocumentParams(_doc(uri)))
    assert session.wait_next(uri, n) == []


def test_shutdown_and_exit(session):
    assert session.close() == 0
    assert not session.alive


def test_exit_is_prompt_even_during_a_long_check(new_session, tmp_path):
    """A check still running on a huge file does not keep the process alive after exit."""
    s = new_session(tmp_path / "server.log")
    # a check of half a minute or more (about 30 s of CPU on the 2-core development machine)
    huge = "".join(f"var v{i} = false\n" for i in range(400_000))
    s.notify(
        "text_document_did_open",
        lsp.DidOpenTextDocumentParams(
            lsp.TextDocumentItem(_uri(tmp_path, "huge.hrc"), "hrc", 1, huge)
        ),
    )
    s.request("text_document_hover", lsp.HoverParams(_doc("file:///x.hrc"), lsp.Position(0, 0)))
    t0 = time.monotonic()
    assert s.close() == 0
    assert time.monotonic() - t0 < 20


def test_utf8_positions_when_the_client_offers_them(new_session, tmp_path):
    caps = lsp.ClientCapabilities(
        general=lsp.GeneralClientCapabilities(
            position_encodings=[lsp.PositionEncodingKind.Utf8, lsp.PositionEncodingKind.Utf16]
        )
    )
    s = new_session(tmp_path / "server.log", capabilities=caps)
    assert s.init.capabilities.position_encoding == lsp.PositionEncodingKind.Utf8
    text = GOOD + 'include "é😋.hrc"\n'
    (d,) = s.open(_uri(tmp_path, "utf8.hrc"), text)
    assert d.code == "E401"
    line = text.split("\n")[d.range.end.line]
    assert d.range.end.character == len(line.encode("utf-8"))  # bytes, not code points
    # an edit in UTF-8 units: replace the include by nothing
    fixed = s.change(
        _uri(tmp_path, "utf8.hrc"),
        2,
        [lsp.TextDocumentContentChangePartial(d.range, "")],
    )
    assert fixed == []
    assert s.close() == 0

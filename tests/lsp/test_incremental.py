"""Re-checking after an edit: the parse cache and the lazily built symbol index."""

from lsprotocol import types as lsp

from hrcdsl.lang import ParseCache
from hrcdsl.lsp import analysis
from hrcdsl.lsp.server import build_server

PATH = "/tmp/incremental.hrc"
BLOCKS = 30
PROGRAM = "\n".join(
    [
        "resource arm",
        "var tool = tap",
        *(
            line
            for i in range(BLOCKS)
            for line in (
                f"target t{i} at (0.5, 0.0, 0.2) radius 0.02",
                f"var done{i} = false",
                f"schema(task{i},",
                f"       [(go{i}, tool == tap and not done{i}),",
                f"        (work{i}, reached(t{i}))],",
                f"       done{i}).",
                f"behavior go{i} reach t{i} on arm",
                f"behavior work{i} tap t{i} on arm then done{i} := true",
            )
        ),
        "schema(main, [" + ", ".join(f"(task{i}, true)" for i in range(BLOCKS)) + "], true).",
        "",
    ]
)


def _an(text, cache=None, version=1):
    return analysis.analyze("file://" + PATH, PATH, version, text, {}, cache=cache)


def _published(an):
    return [(d.range, d.message, d.code) for d in analysis.diagnostics(an)]


def test_edits_with_the_cache_publish_what_a_fresh_check_publishes():
    cache = ParseCache()
    assert _published(_an(PROGRAM, cache)) == _published(_an(PROGRAM)) == []
    edits = [
        PROGRAM.replace("[(go7,", "[(go7x,"),  # E201, one declaration changed
        PROGRAM.replace("[(go7,", "[(go7 ,"),  # back to valid (spacing only)
        PROGRAM.replace("behavior go9 reach", "behavior go9 rech"),  # a syntax error
        PROGRAM.replace("done3).", "done3)"),  # unterminated schema
        PROGRAM,
    ]
    for version, text in enumerate(edits, start=2):
        before = cache.misses
        cached = _an(text, cache, version)
        assert _published(cached) == _published(_an(text)), text[:0] + str(version)
        if version == 2:
            assert cache.misses - before == 1  # only the edited schema was parsed again
    assert _published(_an(edits[0], cache))[0][2] == "E201"


def test_diagnostics_do_not_build_the_symbol_index():
    an = _an(PROGRAM.replace("[(go7,", "[(go7x,"), ParseCache())
    analysis.diagnostics(an)
    assert an.result is not None
    assert "symbols" not in an.result.__dict__  # not built yet
    lines = PROGRAM.split("\n")
    row = next(i for i, s in enumerate(lines) if s.startswith("behavior go3 "))
    hov = analysis.hover(an, lsp.Position(row, 10))
    assert hov is not None
    index = an.result.symbols
    assert "symbols" in an.result.__dict__
    analysis.definition(an, lsp.Position(row, 10))
    assert an.result.symbols is index  # built once per check, then reused
    view = analysis.view_as(an, "file:///tmp/lib.hrc", "/tmp/lib.hrc", 1)
    assert view.result is an.result


def test_the_server_keeps_one_parse_cache_and_drops_a_closed_file():
    server = build_server()
    assert isinstance(server.parse_cache, ParseCache)
    server.parse_cache.parse(PROGRAM, PATH)
    assert PATH in server.parse_cache._files
    server.parse_cache.clear(PATH)
    assert PATH not in server.parse_cache._files


def test_converted_diagnostics_are_reused_only_where_they_come_out_the_same():
    broken = PROGRAM.replace("(go", "(og")  # one E201 per block
    texts = [
        broken,
        broken.replace("[(og7,", "[(og7x,"),  # one diagnostic changes
        broken.replace("[(og7,", "[(og7 ,"),
        broken.replace("schema(task3,", "\nschema(task3,"),  # every line below moves
        broken.replace("schema(task3,", "\nschema(task3, "),
        broken.replace("[(og5,", "[(og5, 'é😋' ,").replace("[(og9,", "[😋(og9,"),
        broken.replace("\n", "\r\n"),  # LSP lines differ from hrcdsl lines: converted anew
        broken,
    ]
    cache = ParseCache()
    converted = None
    for version, text in enumerate(texts, start=1):
        an = _an(text, cache, version)
        if converted is None:
            converted = analysis.Converted(an)
        before = dict(converted.by_diag)
        got = analysis.diagnostics(an, converted)
        assert got == analysis.diagnostics(_an(text)), version
        kept = [d for d in got if any(d is x for x in before.values())]
        if version in (2, 3, 5):
            assert len(kept) >= len(got) - 2  # only the edited block's converted anew
        if version == 7:
            assert not kept


def test_an_equal_diagnostic_on_a_changed_line_is_converted_anew():
    # the same span (code points) on a line whose UTF-16 units before it changed, and
    # one past the end of a line that got longer (clamped before, not now)
    from hrcdsl.diagnostics import Diagnostic, Severity, Span
    from hrcdsl.lang import CheckResult

    span = Span(PATH, 1, 4, 1, 7)
    tail = Span(PATH, 2, 3, 2, 9)
    diags = tuple(Diagnostic("E201", Severity.ERROR, "x", s) for s in (span, tail))

    def an(text):
        result = CheckResult(diags, None, {})
        return analysis.Analysis("file://" + PATH, PATH, 1, "utf-16", result, {PATH: text}, {})

    old, new = an("ab xyz\nq\n"), an("😋b xyz\nqrstuvwxyz\n")
    converted = analysis.Converted(old)
    analysis.diagnostics(old, converted)
    assert analysis.diagnostics(new, converted) == analysis.diagnostics(new)
    assert analysis.diagnostics(new, converted)[0].range.start.character == 4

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

"""The fast LALR driver and the per-declaration parse cache give exactly lark's results.

``hrcdsl.lang.parser`` drives lark's parse tables with its own loop
(``hrcdsl.lang.lalr.FastParser``) and falls back to lark itself on any error; a
``ParseCache`` re-parses only the declarations an edit touched. Both must
be invisible: the same declarations, with the same spans, and the same
diagnostics as a plain parse.
"""

import dataclasses
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcdsl.diagnostics import Span
from hrcdsl.lang import ParseCache, check_source
from hrcdsl.lang.parser import _fast, _parser, parse
from hrcdsl.lang.printer import print_module
from tests.lang.test_properties import modules, mutated

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted((ROOT / "examples").rglob("*.hrc"))
BIG = "\n".join(
    [
        "resource arm",
        "var tool = tap",
        *(
            line
            for i in range(40)
            for line in (
                f"target t{i} at (0.5, {i / 100:.2f}, 0.2) radius 0.02",
                f"var done{i} = false",
                f"schema(task{i},",
                f"       [(go{i}, tool == tap and not done{i}),",
                f"        (work{i}, reached(t{i}))],",
                f"       done{i}).",
                f"behavior go{i} reach t{i} on arm",
                f"behavior work{i} tap t{i} on arm then done{i} := true",
            )
        ),
        "schema(main, [" + ", ".join(f"(task{i}, true)" for i in range(40)) + "], true).",
        "",
    ]
)


def dump(x: object) -> object:
    """Every field of an AST, spans included (node equality ignores spans)."""
    if isinstance(x, Span):
        return (x.file, x.line, x.column, x.end_line, x.end_column)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x).__name__, *(dump(getattr(x, f.name)) for f in dataclasses.fields(x)))
    if isinstance(x, tuple | list):
        return [dump(v) for v in x]
    return x


def lark_items(text: str) -> object:
    """The declarations as lark's own LALR loop builds them (no error expected)."""
    lark, _, builder = _parser()
    builder.file, builder.depth = "t.hrc", {}
    return dump(lark.parse(text))


def fast_items(text: str) -> object:
    _, _, builder = _parser()
    builder.file, builder.depth = "t.hrc", {}
    return dump(_fast().parse(text, 0, len(text)))


def full(text: str, file: str = "t.hrc") -> object:
    module, diags = parse(text, file)
    return dump(module), diags


def test_a_word_where_no_name_fits_starts_with_a_keyword():
    # lark's contextual lexer: after a complete declaration `vartapped` is `var tapped`
    module, diags = parse("resource arm\nvartapped(1..2) = false\n")
    assert not diags
    assert module is not None and module.items[1].name.name == "tapped"


def test_cache_gives_the_same_parse_and_reparses_only_the_edited_declaration():
    cache = ParseCache()
    assert full(BIG) == (dump(cache.parse(BIG, "t.hrc")[0]), [])
    first_misses = cache.misses
    edited = BIG.replace("[(go7,", "[(go7x,")
    before = cache.misses
    assert dump(cache.parse(edited, "t.hrc")[0]) == full(edited)[0]
    assert cache.misses - before == 1  # only the schema of block 7
    assert cache.hits >= first_misses - 1
    # a line inserted before it moves every later chunk: those are parsed again
    shifted = "% a comment\n" + edited
    assert dump(cache.parse(shifted, "t.hrc")[0]) == full(shifted)[0]
    deleted = shifted.replace("       done3).\n", "       done3).", 1)  # a line less
    assert dump(cache.parse(deleted, "t.hrc")[0]) == full(deleted)[0]


def test_cache_with_syntax_errors_gives_exactly_the_plain_diagnostics():
    cache = ParseCache()
    cache.parse(BIG, "t.hrc")
    broken = BIG.replace("[(go7,", "[(go7 x,").replace("behavior go9 reach", "behavior go9 rech")
    assert dump(cache.parse(broken, "t.hrc")[0]) == full(broken)[0]
    assert cache.parse(broken, "t.hrc")[1] == full(broken)[1]
    assert len(full(broken)[1]) == 2
    fixed = BIG
    before = cache.misses
    assert dump(cache.parse(fixed, "t.hrc")[0]) == full(fixed)[0]
    assert cache.misses - before == 2  # the two declarations that were broken


def test_cache_when_a_line_inside_a_declaration_starts_with_a_declaration_word():
    # `mode` starts a line but is a name inside the expression: the chunk alone
    # does not parse, so the whole text is parsed as without a cache
    text = "var mode = false\nschema(s, [(b,\nmode)], true).\nbehavior b monitor\n"
    cache = ParseCache()
    assert dump(cache.parse(text, "t.hrc")[0]) == full(text)[0]
    assert cache.parse(text, "t.hrc")[1] == full(text)[1] == []


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(modules.map(print_module), mutated()), st.data())
def test_cache_after_a_random_line_edit_equals_a_plain_parse(text, data):
    """A line replaced, inserted or deleted: the same declarations and spans, the same errors."""
    cache = ParseCache()
    assert (dump(cache.parse(text, "t.hrc")[0]), cache.parse(text, "t.hrc")[1]) == full(text)
    lines = text.split("\n")
    i = data.draw(st.integers(0, len(lines) - 1))
    new = data.draw(st.sampled_from(["", "var x = 1", "  tool == tap", "%c", lines[i] + ")"]))
    how = data.draw(st.sampled_from(["replace", "insert", "delete"]))
    if how == "replace":
        lines[i] = new
    elif how == "insert":  # every later declaration moves one line down
        lines.insert(i, new)
    else:
        del lines[i]
    edited = "\n".join(lines)
    got = cache.parse(edited, "t.hrc")
    assert (dump(got[0]), got[1]) == full(edited)


def test_check_source_with_a_cache_reports_exactly_what_it_reports_without():
    cache = ParseCache()
    for path in sorted((ROOT / "examples" / "errors").glob("*.hrc")):
        rel = path.relative_to(ROOT).as_posix()
        text = path.read_bytes().decode("utf-8", "replace")
        plain = check_source(text, rel)
        for _ in range(2):  # cold, then every chunk from the cache
            cached = check_source(text, rel, cache=cache)
            assert cached.diagnostics == plain.diagnostics, rel
            assert cached.ok == plain.ok


def test_cache_keeps_only_the_latest_parse_of_each_file():
    cache = ParseCache()
    cache.parse(BIG, "a.hrc")
    cache.parse("resource arm\n", "a.hrc")
    cache.parse("resource arm\n", "b.hrc")
    assert sum(len(v) for v in cache._files.values()) == 2
    cache.clear("a.hrc")
    assert set(cache._files) == {"b.hrc"}
    cache.clear()
    assert not cache._files

"""The direct (recursive-descent) fast path builds exactly what lark's LALR parse builds.

``hrcdsl.lang.direct.parse_prefix`` takes declarations before the LALR driver
and leaves it every declaration it does not take. It must be invisible: the
same declarations with the same spans, the same diagnostics, whatever the
text. The oracle is the parse with the direct path switched off (the LALR
driver, itself compared with lark's own loop in ``test_lalr.py``) and lark's
own parse.
"""

import contextlib
import re
import sys
from collections.abc import Iterator
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hrcdsl.lang.parser as parser_mod
from hrcdsl.lang import direct
from hrcdsl.lang.parser import _fast_parse, _parser, parse
from hrcdsl.lang.printer import print_module
from tests.lang.test_fast_parser import BIG, dump, lark_items
from tests.lang.test_properties import EXAMPLES, modules, mutated

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted((ROOT / "examples").rglob("*.hrc"))
sys.path.insert(0, str(ROOT / "bench"))
from compile import program  # noqa: E402  (bench/compile.py: the benchmark's program)


@contextlib.contextmanager
def lalr_only() -> Iterator[None]:
    """The parser with the direct path switched off (it takes no declaration)."""
    real = parser_mod.parse_prefix
    parser_mod.parse_prefix = lambda text, pos, end, line, file: ([], pos, line)
    try:
        yield
    finally:
        parser_mod.parse_prefix = real


def direct_items(text: str) -> object:
    _, _, builder = _parser()
    builder.file, builder.depth = "t.hrc", {}
    return dump(_fast_parse(text, 0, len(text)))


def taken(text: str) -> tuple[int, int | None]:
    """How many declarations the direct path takes, and where it stops (None: the end)."""
    items, rest, _ = direct.parse_prefix(text, 0, len(text), 1, "t.hrc")
    return len(items), rest


def same_as_lalr(text: str) -> None:
    got = parse(text, "t.hrc")
    with lalr_only():
        want = parse(text, "t.hrc")
    assert (dump(got[0]), got[1]) == (dump(want[0]), want[1]), text


def test_direct_path_builds_what_lark_builds_on_every_example():
    for path in SOURCES:
        text = path.read_bytes().decode("utf-8", "replace")
        same_as_lalr(text)
        if not parse(text)[1]:
            assert direct_items(text) == lark_items(text), path
    for text in (BIG, program(40)):
        assert direct_items(text) == lark_items(text)


def test_direct_path_takes_the_whole_benchmark_and_the_examples_but_plugin_behaviors():
    assert taken(program(100))[1] is None
    assert taken(BIG)[1] is None
    for path in SOURCES:
        text = path.read_bytes().decode("utf-8", "replace")
        if parse(text)[1]:
            continue
        _, rest = taken(text)
        assert rest is None or re.match(r"behavior\s+\w+(\([^)]*\))?\s+(?!reach|tap|hold|follow"
                                        r"|monitor)[a-z]", text[rest:]), (path, text[rest:][:80])


def test_a_declaration_left_to_the_lalr_parser_and_the_ones_after_it():
    text = (
        "resource arm\nvar held = false\n"
        "behavior pick grasp(cup, 0.08) on arm then held := true\n"
        "schema(main, [(pick, not held)], held).\n"
    )
    assert taken(text) == (2, text.index("behavior"))
    assert direct_items(text) == lark_items(text)
    same_as_lalr(text)


def test_depth_limit_and_deep_parentheses_are_the_lalr_parsers():
    assert direct.MAX_DEPTH == parser_mod.MAX_DEPTH
    deep = "param p = " + "-" * 70 + "1\n"
    same_as_lalr(deep)
    assert parse(deep)[1][0].code == "E102"
    chain = "param p = " + " + ".join(["1"] * 70) + "\n"
    same_as_lalr(chain)
    ok = "param p = " + " + ".join(["1"] * 60) + "\n"
    assert taken(ok) == (1, None)
    parens = "param p = " + "(" * 400 + "1" + ")" * 400 + "\nvar x = true\n"
    same_as_lalr(parens)


def test_comments_strings_and_blanks_around_tokens():
    text = (
        "% head comment\n\n  robot \"r%x.urdf\" % trailing\nresource arm,%c\n hand\r\n"
        "var\tdone(0..2)=false%x\nparam p=1e3 % c\n"
        "schema(s,[ % inside\n (b , p>1,0.5)],done(0)).\n"
        "behavior b reach t on arm %c\n  until done(1) then done(0):=true,done(1):=false\n"
        "target t at (0.5, -0.1, 0.2) radius 0.02 area 2\n"
    )
    same_as_lalr(text)
    assert direct_items(text) == lark_items(text)
    assert taken(text)[1] is None


# Words that lark's contextual lexer reads differently in different states: keywords, words
# that start with a keyword (`android` after an operand is `and roid`), primitives, names.
WORDS = [
    "and", "or", "not", "all", "any", "true", "false", "in", "on", "until", "then", "at",
    "radius", "area", "for", "schema", "behavior", "var", "define", "param", "target",
    "resource", "mode", "robot", "balance", "include", "plugin", "root", "reach", "tap",
    "hold", "follow", "monitor", "android", "order", "inside", "tapped", "reached", "onion",
    "thenx", "schemas", "vartool", "atom", "notx", "allx", "anyone", "truex", "forx", "x",
    "done", "go",
]
PIECES = [*WORDS, "X", "I", "_K", "0", "1.5", "2e3", '"f.hrc"', "(", ")", "[", "]", ",", ".",
          ":", "=", ":=", "==", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", "..", "\n",
          "% c\n", " "]


@st.composite
def keyword_programs(draw: st.DrawFn) -> str:
    """A valid printed program whose names are replaced by keyword-like words, then edited."""
    text = print_module(draw(modules))
    names = sorted(set(re.findall(r"\b[a-z][A-Za-z0-9_]*\b", text)))
    for name in draw(st.lists(st.sampled_from(names), max_size=4, unique=True)) if names else []:
        word = draw(st.sampled_from(WORDS))
        text = re.sub(rf"\b{re.escape(name)}\b", word, text)
    for _ in range(draw(st.integers(0, 2))):
        i = draw(st.integers(0, len(text)))
        text = text[:i] + draw(st.sampled_from(PIECES)) + text[i:]
    return text


def test_spans_across_blank_and_comment_lines_and_after_a_recovered_error():
    # the line cursor skips several lines at once, and the parse after the error starts at an
    # offset inside the text (parse_prefix(text, pos, ...) with pos > 0)
    body = (
        "schema(s,\n\n  [ % c\n%c2\n\n (b,\n  p\n  >\n 1)],\n\n\n done(0)\n )\n.\n"
        "behavior b reach t on arm\n\n\n until done(1)   then done(0)\n:=\ntrue\n"
    )
    text = "param p = 1\nschema(x, [(, true)], true).\n" + body * 3 + "var done(0..1) = false\n"
    same_as_lalr(text)
    module, diags = parse(text, "t.hrc")
    assert [d.code for d in diags] == ["E100"] and module is not None
    assert len(module.items) == 8
    clean = "param p = 1\n" + body * 2
    assert taken(clean) == (5, None)
    assert direct_items(clean) == lark_items(clean)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(keyword_programs())
def test_direct_path_equals_lalr_on_programs_with_keyword_like_words(text):
    same_as_lalr(text)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(PIECES), max_size=40).map(" ".join))
def test_direct_path_equals_lalr_on_token_soup(text):
    same_as_lalr(text)
    same_as_lalr("schema(s, [(b, " + text + ")], true).\n")
    same_as_lalr("var v = " + text + "\n")


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(modules.map(print_module))
def test_direct_path_builds_what_lark_builds_on_random_programs(text):
    assert direct_items(text) == lark_items(text)
    assert taken(text)[1] is None


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(mutated(), st.sampled_from(EXAMPLES)))
def test_direct_path_equals_lalr_on_edited_examples(text):
    same_as_lalr(text)


HAZARDS = [
    # `not`, `all`, `any` are names where lark's state does not accept them
    "var v = a == not b\n", "var v = a == not\n", "var v = a + not\n", "var v = - not\n",
    "var v = a and all\n", "var v = a and all X in 1..2: b\n", "var v = not all X in 1..2: b\n",
    "var v = (all X in 1..2: b) and c\n", "var v = any X in all Y in 1..2: Y..3: X\n",
    "var v = for X in 1..2: b\n", "var v = for\n", "var v = a or any\n",
    # words that lark splits into a keyword and a name, or reads as keywords
    "var v = a android\n", "var v = a order\n", "var v = a notb\n", "var v = a inside\n",
    "var v = tap and reach or schema == target\n", "var v = true == truex\n",
    "var v = a == b == c\n", "var v = all X in 1..2: a == b == c\n",
    "var x = a\nvartapped = false\n", "var x = a\nandvar = 1\n", "var x = a\norb = 1\n",
    "behavior b reach tap on arm\n", "behavior b reach target\n", "behavior b reach on arm\n",
    "behavior b monitor until x then y := 1\n", "behavior b monitor thenx y := 1\n",
    "behavior b reach t onarm\n", "behavior b reach t on schema\n", "behavior b tap all\n",
    "behavior b(I) hold t(I) on a, b until x(I) then y(I) := 1, z := not x(I)\n",
    "behavior b reach t until x on arm\n", "behavior b reachx t\n", "behavior reach reach reach\n",
    "schema(s, [fort X in 1..2: (b, true)], true).\n",
    "schema(s, [for X inx 1..2: (b, true)], true).\n",
    "schema(s, [for X in 1..2: (b(X), true, 2)], all Y in 1..2: d(Y)).\n",
    "schema(s, [], true).\n", "schema(s, [(b, true),], true).\n", "schema(s, [(b, true)], true)\n",
    "schema(schema, [(target, tap)], behavior).\n",
    "target t at (1, 2, 3) radius 1 areax\n", "target t at(1,2,3) radius 1 area 2 + 3\n",
    "target t(1) att (1, 2, 3) radius 1\n", "target t at (1, 2, 3) radiusx 1\n",
    "resource arm, schema\n", "resource arm,\n", "mode on\n", "mode\n", "robot tap\n",
    "robot \"a.urdf\"\n", "include \"x.hrc\"\n", "plugin \"m\"\n", "plugin m\n", "root main(1)\n",
    "var x(1..2, 3) = 0\n", "var x() = 0\n", "define d(X, Y) = X + Y\n", "define d(x) = 1\n",
    "param p = 1e5x\n", "param p = 12abc\n", "param p = 1.5.5\n", "param p = .5\n",
    "var v = a\u00a0and b\n", "var v = a\vb\n", "param p = \"s\"\n", "param p = \"open\n",
    "var v = (a\n", "var v = f()\n", "var v = f(a,)\n", "balance 0.5 0.5\n", "balance\n",
    "var v = a !b\n", "var v = a && b\n", "var v = a\x00\n", "\x00", "", "  \n% only\n",
    "var v = --a * -b - -c / d\n", "var v = not not a == -b + c * d and e or f\n",
]


def test_direct_path_equals_lalr_where_the_contextual_reading_matters():
    for text in HAZARDS:
        same_as_lalr(text)
        if not parse(text)[1]:
            assert direct_items(text) == lark_items(text), text
    # a name where lark reads a name: the direct path takes these itself
    for text in ("var v = tap and reach or schema == target\n", "behavior b reach tap on arm\n",
                 "schema(schema, [(target, tap)], behavior).\n"):
        assert taken(text) == (1, None), text


def test_direct_path_equals_lalr_on_seed_imports():
    from hrcdsl.lang.seed import import_seed, parse_behavior_map

    seeds = sorted((ROOT / "examples" / "seed").glob("*.pl"))
    assert seeds
    for pl in seeds:
        toml = pl.with_suffix(".toml")
        bmap = parse_behavior_map(toml.read_text(), toml.name) if toml.exists() else None
        text = import_seed(pl.read_text(), pl.name, bmap).text
        same_as_lalr(text)
        assert direct_items(text) == lark_items(text)


def test_a_task_on_the_line_after_its_parenthesis():
    """The task of an entry (read without term() when it has no arguments) on another line."""
    text = (
        "schema(s, [(\n  b, true), (\n\n% c\n    c(1), true), (d\n, true)], done).\n"
        "var done = false\n"
    )
    same_as_lalr(text)
    assert direct_items(text) == lark_items(text)
    assert taken(text)[1] is None

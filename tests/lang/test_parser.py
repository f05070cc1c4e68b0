from pathlib import Path

import pytest

from hrcdsl.diagnostics import Span
from hrcdsl.lang import ast, check_source
from hrcdsl.lang.parser import MAX_DEPTH, MAX_FILE_CHARS, describe_expected, parse

LITERAL = (Path(__file__).parent / "data" / "brief_literal.hrc").read_text()


def test_brief_literal_parses():
    m, diags = parse(LITERAL, "t.hrc")
    assert diags == []
    kinds = [type(d).__name__ for d in m.items]
    assert kinds == [
        "RobotDecl",
        "BalanceDecl",
        "ModeDecl",
        "ParamDecl",
        "TargetDecl",
        "ResourceDecl",
        "VarDecl",
        "VarDecl",
        "DefineDecl",
        "SchemaDecl",
        "SchemaDecl",
        "BehaviorDecl",
        "BehaviorDecl",
        "BehaviorDecl",
        "IncludeDecl",
    ]
    b = m.items[12]
    assert isinstance(b, ast.BehaviorDecl)
    assert b.primitive == "tap" and b.resources[0].name == "arm"
    assert b.effects[0] == ast.Effect(ast.Call("tapped", (ast.Var("ID"),)), ast.Bool(True))
    var_tool = m.items[6]
    assert var_tool.initial == ast.Call("tap")  # 'tap' is an atom inside an expression


def test_spans_are_one_based_end_exclusive():
    m, _ = parse("schema(main, [(go, true)], done).\n", "f.hrc")
    s = m.items[0]
    assert s.span == Span("f.hrc", 1, 1, 1, 34)
    assert s.head.name_span == Span("f.hrc", 1, 8, 1, 12)
    sub = s.entries[0]
    assert sub.span == Span("f.hrc", 1, 15, 1, 25)
    assert sub.task.span == Span("f.hrc", 1, 16, 1, 18)


def test_precedence_and_quantifier_extent():
    m, _ = parse("define d = not a or b and c == 1 + 2 * 3\n", "f")
    body = m.items[0].body
    assert isinstance(body, ast.BoolOp) and body.op == "or"
    assert isinstance(body.operands[0], ast.Not)
    right = body.operands[1]
    assert isinstance(right, ast.BoolOp) and right.op == "and"
    cmp = right.operands[1]
    assert isinstance(cmp, ast.Compare)
    assert cmp.right == ast.Arith("+", ast.Num(1), ast.Arith("*", ast.Num(2), ast.Num(3)))
    m, _ = parse("define q = all I in 1..3: p(I) and r\n", "f")
    q = m.items[0].body
    assert isinstance(q, ast.Quant) and isinstance(q.body, ast.BoolOp)  # body extends right


def test_weights_foreach_until_then():
    src = (
        "schema(s, [(a, true, 0.8), for I in 1..3: (b(I), x(I))], true).\n"
        "behavior b(I) hold t on arm until done then x(I) := false, n := 2\n"
        "behavior f follow on arm\n"
    )
    m, diags = parse(src, "f")
    assert diags == []
    s = m.items[0]
    assert s.entries[0].weight == ast.Num(0.8)
    assert isinstance(s.entries[1], ast.ForEach) and s.entries[1].var.name == "I"
    b = m.items[1]
    assert b.until == ast.Call("done") and len(b.effects) == 2
    assert m.items[2].target is None


def test_ranges_do_not_lex_as_floats():
    m, diags = parse("var x(1..5) = 1.5\n", "f")
    assert diags == []
    assert m.items[0].indices[0] == ast.Range(ast.Num(1), ast.Num(5))
    assert m.items[0].initial == ast.Num(1.5)


@pytest.mark.parametrize(
    ("src", "message"),
    [
        ("schema(a, [(b, true) (c, true)], d).", "unexpected '('; expected ',' or ']'"),
        ("schema(a, [(b, true)], d)\n", "unexpected end of file; expected '.'"),
        ("target x at (1, 2) radius 3\n", "unexpected ')'; expected ','"),
        ("var y = \n", "unexpected end of file; expected an expression"),
        ("behavior b jump x\n", "expected a motion primitive (reach, tap, hold, follow, monitor)"),
        ("schema(a, [(b, x ==)], d).", "unexpected ')'; expected an expression"),
        ("banana\n", "unexpected name 'banana'; expected a declaration"),
        ("var x = 1 #\n", "unexpected character '#'"),
    ],
)
def test_syntax_messages_name_what_was_expected(src, message):
    _, diags = parse(src, "f")
    assert diags, src
    assert diags[0].code == "E100"
    assert message in diags[0].message
    assert "Token(" not in diags[0].message and "$END" not in diags[0].message


def test_several_syntax_errors_are_reported_and_good_items_kept():
    src = (
        "var a = true\n"
        "schema(s, [(b, true) (c, true)], a).\n"
        "var ok = 1\n"
        "target t at (1, 2) radius 1\n"
        "behavior b monitor\n"
    )
    m, diags = parse(src, "f")
    assert [d.span.line for d in diags] == [2, 4]
    names = [type(d).__name__ for d in m.items]
    assert names == ["VarDecl", "VarDecl", "BehaviorDecl"]


def test_describe_expected_words():
    names = {"RPAR": "')'", "COMMA": "','"}
    assert describe_expected({"RPAR", "COMMA"}, names) == "')' or ','"


def test_deep_nesting_is_a_diagnostic():
    deep = "not " * (MAX_DEPTH + 10) + "x"
    _, diags = parse(f"var x = false\nschema(s, [(b, {deep})], x).\n", "f")
    assert [d.code for d in diags] == ["E102"]
    chain = " + ".join(["1"] * 200)
    _, diags = parse(f"param p = {chain}\n", "f")
    assert [d.code for d in diags] == ["E102"]
    # parentheses alone do not nest the tree
    parens = "(" * 500 + "x" + ")" * 500
    _, diags = parse(f"define d = {parens}\n", "f")
    assert diags == []


def test_huge_input_is_a_diagnostic():
    m, diags = parse("%" * (MAX_FILE_CHARS + 1), "f")
    assert m is None and diags[0].code == "E103"


def test_empty_file_is_no_schema():
    r = check_source("", "empty.hrc")
    assert [d.code for d in r.diagnostics] == ["E104"]
    r = check_source("% only a comment\n\n", "c.hrc")
    assert [d.code for d in r.diagnostics] == ["E104"]


def test_binary_and_control_characters():
    r = check_source("\x00\x01\x02schema", "bin.hrc")
    assert r.diagnostics and r.diagnostics[0].code == "E100"
    assert "\\x00" in r.diagnostics[0].message


def test_keywords_are_contextual():
    src = (
        "var tool = reach\n"
        "var mode2 = monitor\n"
        "schema(tap(1), [(hold, tool == reach)], mode2 == monitor).\n"
        "behavior hold monitor\n"
    )
    r = check_source(src, "k.hrc")
    assert r.ok, r.diagnostics

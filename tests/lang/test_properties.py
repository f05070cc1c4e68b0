"""Property tests: printer round-trip, and robustness on arbitrary input."""

from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcdsl.lang import ast, check_file, check_source
from hrcdsl.lang.parser import KEYWORDS as PARSER_KEYWORDS
from hrcdsl.lang.parser import parse
from hrcdsl.lang.printer import print_module
from hrcdsl.ltm import PRIMITIVES

ROOT = Path(__file__).resolve().parents[2]
KEYWORDS = set(PARSER_KEYWORDS) | {p.value for p in PRIMITIVES}
"""Every reserved word: no generated name may be one."""

names = st.from_regex(r"[a-z][a-zA-Z0-9_]{0,6}", fullmatch=True).filter(lambda s: s not in KEYWORDS)
varnames = st.from_regex(r"[A-Z][A-Z0-9_]{0,3}", fullmatch=True)
nums = st.one_of(
    st.integers(min_value=0, max_value=10**6),
    st.floats(min_value=0, max_value=1e6, allow_nan=False, allow_infinity=False),
)


def exprs():
    leaves = st.one_of(
        nums.map(ast.Num),
        st.booleans().map(ast.Bool),
        varnames.map(ast.Var),
        names.map(lambda n: ast.Call(n)),
    )

    def extend(sub):
        rng = st.builds(ast.Range, sub, sub)
        return st.one_of(
            st.builds(ast.Call, names, st.lists(sub, min_size=1, max_size=3).map(tuple)),
            st.builds(ast.Not, sub),
            st.builds(
                ast.BoolOp,
                st.sampled_from(["and", "or"]),
                st.lists(sub, min_size=2, max_size=3).map(tuple),
            ),
            st.builds(ast.Compare, st.sampled_from(["==", "!=", "<", "<=", ">", ">="]), sub, sub),
            st.builds(ast.Arith, st.sampled_from(["+", "-", "*", "/"]), sub, sub),
            st.builds(ast.Neg, sub),
            st.builds(ast.Quant, st.sampled_from(["all", "any"]), varnames, rng, sub),
        )

    return st.recursive(leaves, extend, max_leaves=12)


E = exprs()
calls = st.builds(ast.Call, names, st.lists(E, max_size=2).map(tuple))
idents = names.map(ast.Ident)
subtasks = st.builds(ast.Subtask, calls, E, st.one_of(st.none(), E))
entries = st.one_of(
    subtasks, st.builds(ast.ForEach, varnames.map(ast.Ident), st.builds(ast.Range, E, E), subtasks)
)
decls = st.one_of(
    st.builds(ast.RobotDecl, idents),
    st.builds(ast.BalanceDecl, E),
    st.builds(ast.ModeDecl, idents),
    st.builds(ast.ParamDecl, idents, E),
    st.builds(ast.TargetDecl, calls, st.tuples(E, E, E), E, st.one_of(st.none(), E)),
    st.builds(ast.ResourceDecl, st.lists(idents, min_size=1, max_size=3).map(tuple)),
    st.builds(
        ast.VarDecl,
        idents,
        st.lists(st.one_of(st.builds(ast.Range, E, E), E), max_size=2).map(tuple),
        E,
    ),
    st.builds(ast.DefineDecl, idents, st.lists(varnames.map(ast.Ident), max_size=2).map(tuple), E),
    st.builds(ast.SchemaDecl, calls, st.lists(entries, max_size=3).map(tuple), E),
    st.builds(
        ast.BehaviorDecl,
        calls,
        st.sampled_from(["reach", "tap", "hold", "follow", "monitor"]),
        st.one_of(st.none(), calls),
        st.lists(idents, max_size=2).map(tuple),
        st.one_of(st.none(), E),
        st.lists(st.builds(ast.Effect, calls, E), max_size=2).map(tuple),
    ),
    st.builds(ast.IncludeDecl, st.from_regex(r"[a-z/._]{1,12}", fullmatch=True)),
    st.builds(ast.RootDecl, calls),
)
modules = st.builds(ast.Module, st.just("gen.hrc"), st.lists(decls, max_size=6).map(tuple))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(modules)
def test_print_parse_round_trip(m):
    text = print_module(m)
    parsed, diags = parse(text, "gen.hrc")
    assert diags == [], text
    assert parsed == m, text
    assert print_module(parsed) == text


EXAMPLES = [p.read_text() for p in sorted((ROOT / "examples").glob("*.hrc"))]
EXAMPLES = [
    *EXAMPLES,
    *(p.read_text(errors="replace") for p in sorted((ROOT / "examples/errors").glob("*.hrc"))[:8]),
]


@st.composite
def mutated(draw):
    text = draw(st.sampled_from(EXAMPLES))
    for _ in range(draw(st.integers(1, 4))):
        if not text:
            break
        i = draw(st.integers(0, len(text) - 1))
        op = draw(st.sampled_from(["delete", "insert", "replace", "duplicate"]))
        piece = draw(st.sampled_from([*'()[],.:=%"-0aZ \n', "schema", "..", ":=", "all"]))
        if op == "delete":
            j = draw(st.integers(i, min(len(text), i + 20)))
            text = text[:i] + text[j:]
        elif op == "insert":
            text = text[:i] + piece + text[i:]
        elif op == "replace":
            text = text[:i] + piece + text[i + 1 :]
        else:
            j = draw(st.integers(i, min(len(text), i + 80)))
            text = text[:j] + text[i:j] + text[j:]
    return text


def _no_crash(text):
    r = check_source(text, "examples/m.hrc", read=lambda p: (ROOT / p).read_text())
    assert isinstance(r.diagnostics, tuple)
    for d in r.diagnostics:
        assert d.span.line >= 1 and d.span.column >= 1
        assert d.code[0] in "EW" and d.message
    return r


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_programs_only_give_diagnostics(text):
    r = _no_crash(text)
    assert r.ok == (r.program is not None)


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=300))
def test_random_text_only_gives_diagnostics(text):
    _no_crash(text)


@settings(max_examples=50, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_only_give_diagnostics(tmp_path_factory, data):
    f = tmp_path_factory.mktemp("b") / "x.hrc"
    f.write_bytes(data)
    r = check_file(f)
    assert not r.ok or r.program is not None


def _reference_parser():
    import importlib.resources

    from lark import Lark

    text = (importlib.resources.files("hrcdsl") / "grammar" / "hrc.lark").read_text()
    return Lark(text, parser="lalr", lexer="contextual")


REFERENCE = _reference_parser()


def _lark_accepts(text):
    from lark.exceptions import UnexpectedInput

    try:
        REFERENCE.parse(text)
    except UnexpectedInput:
        return False
    return True


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(modules.map(print_module), mutated()))
def test_our_lexer_accepts_exactly_what_larks_contextual_lexer_does(text):
    _, diags = parse(text, "x.hrc")
    ours = not any(d.code == "E100" for d in diags)
    if any(d.code in ("E102", "E103") for d in diags):
        return  # our depth/size limits, not syntax
    assert ours == _lark_accepts(text), text


def test_lexer_patterns_match_the_grammar():
    # hrcdsl.lang.lalr.ContextualLexer hard-codes these regular-expression terminals
    pats = {t.name: t.pattern.value for t in REFERENCE.terminals if t.pattern.type == "re"}
    assert set(pats) == {"WS", "NAME", "VAR", "NUMBER", "STRING", "COMMENT"}
    assert pats["NAME"] == "[a-z][A-Za-z0-9_]*"
    assert pats["VAR"] == "[A-Z_][A-Za-z0-9_]*"
    assert pats["NUMBER"] == r"[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?"
    assert pats["COMMENT"] in ("%[^\n]*", r"%[^\n]*")
    assert pats["STRING"] in ('"[^"\n]*"', r'"[^"\n]*"')

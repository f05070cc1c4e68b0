"""Pins of the lark behaviour that ``hrcdsl.lang.lalr`` (the fast LALR driver) relies on.

The driver reads lark's parse table and rule callbacks and drives them with its
own loop and lexer. If a lark release renames or reshapes any of these, one of
the tests below fails (instead of the parser silently misbehaving); the
identical-results tests compare the driver with lark's own loop on every
example and on hypothesis-generated programs.
"""

import re
from pathlib import Path

import lark
from hypothesis import HealthCheck, given, settings
from lark.lexer import Lexer
from lark.parse_tree_builder import ExpandSingleChild
from lark.parsers.lalr_analysis import Reduce, Shift

from hrcdsl.lang.lalr import LARK_SERIES, ContextualLexer, FastParser
from hrcdsl.lang.parser import _fast, _parser, parse
from hrcdsl.lang.printer import print_module
from tests.lang.test_fast_parser import BIG, fast_items, lark_items
from tests.lang.test_properties import modules

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted((ROOT / "examples").rglob("*.hrc"))


def test_lark_version_is_the_series_the_driver_was_written_for():
    major = int(lark.__version__.split(".")[0])
    assert major in LARK_SERIES, lark.__version__
    pyproject = (ROOT / "pyproject.toml").read_text("utf-8")
    assert re.search(r'"lark>=1\.\d+,<2"', pyproject), "the dependency pin must keep lark 1.x"


def test_the_lalr_parser_object_and_its_table_have_the_names_used():
    lk, _, _ = _parser()
    inner = lk.parser.parser.parser
    table = inner.parse_table
    assert isinstance(table.start_states["start"], int)
    assert isinstance(table.end_states["start"], int)
    assert isinstance(table.states, dict) and table.states
    kinds = set()
    for acts in table.states.values():
        for sym, (action, arg) in acts.items():
            assert isinstance(sym, str)
            kinds.add(action)
            if action is Shift:
                assert isinstance(arg, int)
            else:
                assert action is Reduce
                assert isinstance(arg.expansion, list | tuple)
                assert isinstance(arg.origin.name, str)
                assert arg in inner.callbacks
    assert kinds == {Shift, Reduce}
    # a `?rule` with one child reduces through lark's pass-through callback
    assert any(isinstance(cb, ExpandSingleChild) for cb in inner.callbacks.values())


def test_custom_lexer_interface_and_lexer_conf():
    assert issubclass(ContextualLexer, Lexer)
    assert ContextualLexer.__future_interface__ == 2
    lk, _, _ = _parser()
    terms = {t.name: t for t in lk.lexer_conf.terminals}
    assert terms["SCHEMA"].pattern.type == "str" and terms["SCHEMA"].pattern.value == "schema"
    assert terms["NAME"].pattern.type == "re"
    # the contextual lexer really is called with lark's parser state (it resolves keywords)
    module, diags = parse("var tap = false\nschema(s, [(b, tap)], tap).\nbehavior b tap t on a\n")
    assert not diags and module is not None
    assert module.items[0].name.name == "tap" and module.items[2].primitive == "tap"


def test_tokens_accept_their_fields_being_set():
    tok = str.__new__(lark.Token, "x")
    tok.type, tok.value, tok.start_pos, tok.end_pos = "NAME", "x", 0, 1
    tok.line = tok.end_line = 1
    tok.column, tok.end_column = 1, 2
    assert (tok.type, str(tok), tok.line, tok.end_column) == ("NAME", "x", 1, 2)


def test_the_driver_is_built_from_lark_tables():
    fp = _fast()
    assert isinstance(fp, FastParser)
    lk, _, _ = _parser()
    assert len(fp.actions) == max(lk.parser.parser.parser.parse_table.states) + 1


def test_fast_driver_builds_what_lark_builds_on_every_example():
    for path in SOURCES:
        text = path.read_bytes().decode("utf-8", "replace")
        if not parse(text)[1]:  # syntax errors go through lark itself anyway
            assert fast_items(text) == lark_items(text), path
    assert fast_items(BIG) == lark_items(BIG)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(modules.map(print_module))
def test_fast_driver_builds_what_lark_builds_on_random_programs(text):
    assert fast_items(text) == lark_items(text)

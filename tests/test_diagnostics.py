"""The Span contract: a named tuple that behaves as the frozen dataclass it replaced.

The parser builds spans with ``tuple.__new__`` (no Python frame per span); these tests
pin what the rest of the toolchain relies on: the constructor, field names, ``repr``,
equality, hashing, pickling, immutability, and that generic AST walkers do not take a
span for a tuple of child nodes.
"""

from __future__ import annotations

import copy
import dataclasses
import pickle

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrcdsl.diagnostics import Diagnostic, Severity, Span, fast_maker
from hrcdsl.lang import ast, builder, check_source
from hrcdsl.lang.parser import parse

FIELDS = ("file", "line", "column", "end_line", "end_column")

spans = st.builds(
    Span,
    st.text(max_size=12),
    st.integers(1, 10**6),
    st.integers(1, 10**4),
    st.integers(1, 10**6),
    st.integers(1, 10**4),
)


@given(spans)
def test_a_span_keeps_its_fields_and_prints_as_the_dataclass_did(sp: Span) -> None:
    values = tuple(getattr(sp, name) for name in FIELDS)
    assert tuple(sp) == values
    assert Span(*values) == sp
    assert Span(**dict(zip(FIELDS, values, strict=True))) == sp
    assert repr(sp) == "Span(" + ", ".join(
        f"{n}={v!r}" for n, v in zip(FIELDS, values, strict=True)
    ) + ")"
    assert str(sp) == repr(sp)


@given(spans)
def test_hash_equality_and_pickling_are_those_of_the_field_tuple(sp: Span) -> None:
    # the frozen dataclass hashed hash((file, line, column, end_line, end_column)):
    # sets and dicts of spans keep their order from before the change
    assert hash(sp) == hash(tuple(sp))
    fast = tuple.__new__(Span, tuple(sp))  # how the parser builds them
    assert type(fast) is Span and fast == sp and hash(fast) == hash(sp)
    for again in (pickle.loads(pickle.dumps(sp)), copy.copy(sp), copy.deepcopy(sp)):
        assert type(again) is Span and again == sp


@given(spans, st.integers(0, 4))
def test_spans_differing_in_one_field_differ(sp: Span, i: int) -> None:
    other: list[object] = list(sp)
    other[i] = sp.file + "x" if i == 0 else int(sp[i]) + 1
    changed = Span(*other)  # type: ignore[arg-type]
    assert changed != sp
    assert not changed == sp  # noqa: SIM201 - __eq__ itself, not only __ne__


def test_a_span_is_immutable_and_point_is_one_character() -> None:
    sp = Span.point("f.hrc", 3, 7)
    assert sp == Span("f.hrc", 3, 7, 3, 8)
    with pytest.raises(AttributeError):
        sp.line = 4  # type: ignore[misc]
    assert not hasattr(sp, "__dict__")


def test_every_span_the_direct_parser_builds_is_a_span_of_ints() -> None:
    text = (
        "resource arm\nvar done(0..3) = false\ntarget t at (0.5, 0, 0.2) radius 0.02\n"
        "define near(T) = distance(T) < 0.1\n"
        "schema(s, [(go(1), not done(1) and near(t)), for I in 2..3: (go(I), true, 0.5)],"
        " done(1)).\nbehavior go(I) reach t on arm then done(I) := true\n"
    )
    module, diags = parse(text, "p.hrc")
    assert module is not None and not diags
    seen = 0

    def walk(x: object) -> None:
        nonlocal seen
        if isinstance(x, Span):  # before the tuple test: a span is no tuple of children
            assert type(x) is Span and x.file == "p.hrc"
            assert all(type(v) is int for v in tuple(x)[1:])
            assert (x.line, x.column) <= (x.end_line, x.end_column)
            seen += 1
        elif isinstance(x, tuple):
            for y in x:
                walk(y)
        elif dataclasses.is_dataclass(x) and not isinstance(x, type):
            for f in dataclasses.fields(x):
                walk(getattr(x, f.name))

    walk(module)
    assert seen > 60


def test_the_builder_stamps_spans_without_walking_into_them() -> None:
    # builder._stamp walks tuples and dataclasses; a span must stay a span
    site = Span("site.py", 9, 1, 9, 5)
    call = ast.Call("go", (ast.Num(1),))
    stamped = builder._stamp(call, site)
    assert stamped.span == site and type(stamped.span) is Span
    assert stamped.args[0].span == site
    kept = ast.Call("go", (), Span("a.hrc", 1, 1, 1, 3), Span("a.hrc", 1, 1, 1, 3))
    assert builder._stamp(kept, site).span is kept.span  # set spans are kept
    assert builder._stamp(site, Span("x", 1, 1, 1, 1)) is site


def test_diagnostics_still_sort_by_file_line_column_and_print_their_json() -> None:
    result = check_source(
        "schema(b, [(nope, true)], true).\nschema(a, [(zip, true)], true).\n", "s.hrc"
    )
    codes = [(d.span.line, d.span.column, d.code) for d in result.diagnostics]
    assert codes == sorted(codes) and len(codes) >= 2
    d = Diagnostic("E999", Severity.ERROR, "m", Span("f", 1, 2, 1, 3))
    assert d.to_json() == {
        "file": "f", "line": 1, "column": 2, "end_line": 1, "end_column": 3,
        "severity": "error", "code": "E999", "message": "m",
    }


_NODE_CLASSES = [
    c for c in vars(ast).values()
    if isinstance(c, type) and dataclasses.is_dataclass(c) and c.__module__ == ast.__name__
]


@pytest.mark.parametrize("cls", _NODE_CLASSES, ids=lambda c: c.__name__)
def test_fast_maker_builds_the_same_frozen_node(cls: type) -> None:
    """``fast_maker(C)(...)`` is a ``C`` with the same fields as ``C(...)``, still frozen."""
    make = fast_maker(cls)
    assert make is not cls  # every AST node class is twinned (the parser relies on it)
    span = Span("f.hrc", 2, 3, 2, 9)
    args = [span if f.name.endswith("span") else f"v{i}"
            for i, f in enumerate(dataclasses.fields(cls))]
    fast, slow = make(*args), cls(*args)
    assert type(fast) is cls
    assert fast == slow and hash(fast) == hash(slow) and repr(fast) == repr(slow)
    assert all(getattr(fast, f.name) is getattr(slow, f.name) for f in dataclasses.fields(cls))
    assert pickle.loads(pickle.dumps(fast)) == slow
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.span = span
    defaults = [f for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING]
    if defaults:  # the defaults are the class's own
        short = args[: len(args) - len(defaults)]
        assert all(getattr(make(*short), f.name) is getattr(cls(*short), f.name) for f in defaults)


def test_fast_maker_leaves_a_class_it_cannot_twin() -> None:
    """A class with a ``__post_init__`` (or no slots, or a base class) keeps its own constructor."""

    @dataclasses.dataclass(frozen=True, slots=True)
    class Checked:
        x: int

        def __post_init__(self) -> None:
            if self.x < 0:
                raise ValueError("negative")

    @dataclasses.dataclass(frozen=True)
    class Plain:
        x: int

    assert fast_maker(Checked) is Checked and fast_maker(Plain) is Plain

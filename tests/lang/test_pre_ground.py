"""The conditions the checker's type walk grounds (``Checker.pre_ground``) are exactly what
the library's own grounding builds: the same instances, reads, parameters and diagnostics."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcdsl.lang import check_source
from hrcdsl.lang.checker import Checker
from hrcdsl.lang.compiler import CompiledLibrary, expand
from hrcdsl.lang.loader import load_program

DECLS = """\
param p = 2
param q = 0.5
var flag = false
var n = 0
var tool = tap
var done(0..3) = false
target t(0) at (0.5, 0, 0.2) radius 0.02
target t(1) at (0.5, 0.1, 0.2) radius 0.02
target home at (0.4, 0.1, 0.2) radius 0.02
define near(T) = distance(T) < q
define far(T) = not near(T)
define busy = any K in 0..2: inside(t(K))
define big = n > p
define first = done(0)
resource arm
behavior b(I) monitor until done(I)
behavior g reach home on arm
"""

BOOL_LEAVES = [
    "flag", "true", "false", "done(0)", "done(3)", "done(4)", "done(-1)", "big", "busy",
    "first", "near(t(0))", "far(home)", "near(t(5))", "reached(t(0))", "inside(home)",
    "reached(t(3))", "tool == tap", "tool != cup", "all K in 0..3: done(K)",
]
NUM_LEAVES = ["n", "p", "q", "1", "2.5", "0", "distance(t(1))", "distance(home)"]


def _num() -> st.SearchStrategy[str]:
    leaves = st.sampled_from(NUM_LEAVES)
    return st.recursive(
        leaves,
        lambda inner: st.one_of(
            st.tuples(inner, st.sampled_from(["+", "-", "*", "/"]), inner).map(
                lambda t: f"({t[0]} {t[1]} {t[2]})"
            ),
            inner.map(lambda x: f"-({x})"),
        ),
        max_leaves=4,
    )


def _cond() -> st.SearchStrategy[str]:
    leaves = st.one_of(
        st.sampled_from(BOOL_LEAVES),
        st.tuples(_num(), st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), _num()).map(
            lambda t: f"{t[0]} {t[1]} {t[2]}"
        ),
    )
    return st.recursive(
        leaves,
        lambda inner: st.one_of(
            inner.map(lambda x: f"not ({x})"),
            st.tuples(inner, st.sampled_from(["and", "or"]), inner).map(
                lambda t: f"({t[0]} {t[1]} {t[2]})"
            ),
        ),
        max_leaves=6,
    )


def _program(c1: str, c2: str, c3: str, param_head: bool) -> str:
    head = "s(X)" if param_head else "s"
    root = "root s(1)\n" if param_head else ""
    return (
        DECLS
        + root
        + f"schema({head}, [(b(0), {c1}), (g, {c2})], {c3}).\n"
        + f"schema(s2, [(b(1), {c1})], {c2}).\n"
    )


def _both(text: str) -> tuple[object, object] | None:
    """The expansion with the checker's ground conditions and without them."""
    loaded = load_program(text, "p.hrc", None)
    checker = Checker(loaded.order)
    checker.run()
    if checker.has_errors or checker.root_term is None:
        return None
    out = []
    for pre in (checker.pre_ground, {}):
        lib = CompiledLibrary(checker.t)
        lib.pre_ground = pre
        usage, diags = expand(lib, checker.root_term)
        out.append((usage, diags, dict(lib._ground), set(lib.used_params)))
    return out[0], out[1]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_cond(), _cond(), _cond(), st.booleans())
def test_pre_ground_conditions_are_what_grounding_builds(c1, c2, c3, param_head):
    both = _both(_program(c1, c2, c3, param_head))
    if both is None:
        return
    with_pre, without = both
    assert with_pre == without


def test_the_pre_ground_path_is_taken_for_conditions_without_variables():
    text = DECLS + "schema(s, [(b(0), flag and not big), (g, near(t(0)) or p > 1)], done(0)).\n"
    loaded = load_program(text, "p.hrc", None)
    checker = Checker(loaded.order)
    checker.run()
    assert not checker.has_errors
    srcs = {type(pg.src).__name__ for pg in checker.pre_ground.values()}
    # the three conditions of s, and b's completion has a variable: not grounded early
    assert len(checker.pre_ground) == 3, srcs
    releaser = next(pg for pg in checker.pre_ground.values() if "near(t(0))" in pg.reads)
    assert releaser.params == ("p",)
    assert releaser.derived[0][0] == "near(t(0))"
    r = check_source(text, "p.hrc")
    assert r.ok
    inst = r.program.instantiate(r.program.root)
    assert [st.releaser.text for st in inst.subtasks] == [
        "flag and not big", "near(t(0)) or p > 1"]
    assert str(inst.subtasks[1].releaser.expr) == (
        "Or(operands=(Ref(key='near(t(0))', type='bool'), Compare(op='>', "
        "left=Const(value=2.0), right=Const(value=1))))"
    )


def test_a_ground_error_in_a_pre_ground_condition_is_reported_as_before():
    # near(t(5)) names an undeclared target inside the define: the ground check's E202
    text = DECLS + "schema(s, [(b(0), near(t(5)))], done(0)).\n"
    r = check_source(text, "p.hrc")
    codes = [d.code for d in r.diagnostics if d.is_error]
    assert codes == ["E202"]
    both = _both(text)
    assert both is not None and both[0] == both[1]

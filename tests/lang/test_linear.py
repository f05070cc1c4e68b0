"""Issue 14, item 4: checking and compiling grow linearly with the program.

What used to grow faster than the input, each pinned here: the clauses of one task
(the shadowing check and the first-match rule scanned every earlier clause), the
objects of a check (reference cycles left its whole data to the cyclic GC), and the
compiled conditions (one ``compile()`` per condition instead of per shape).
"""

import gc
import time

from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.lang import check_module, check_source
from hrcdsl.lang.parser import parse
from hrcdsl.lang.printer import print_expr, render, template
from hrcdsl.lang.tables import ClauseIndex, Hole, PTerm, match, subsumes
from hrcdsl.ltm import And, Compare, Condition, Const, Not, Ref, Term, Value
from tests.lang.test_properties import E

# --- the clause index: the same clause as a scan in source order ----------------------

consts = st.one_of(st.integers(-2, 3), st.sampled_from(["a", "b"]))
patterns = st.recursive(
    st.one_of(consts, st.sampled_from([Hole("X"), Hole("_")])),
    lambda inner: st.builds(PTerm, st.sampled_from(["g", "h"]), st.tuples(inner)),
    max_leaves=3,
)
values = st.recursive(
    consts, lambda inner: st.builds(Term, st.sampled_from(["g", "h"]), st.tuples(inner)),
    max_leaves=3,
)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(patterns, patterns), max_size=12), st.tuples(values, values),
       st.tuples(patterns, patterns))
def test_the_index_finds_the_first_clause_a_scan_finds(heads, term_args, head):
    index = ClauseIndex()
    for k, pats in enumerate(heads):
        index.add(pats, k)  # type: ignore[arg-type]
    # the compiler's first-match rule
    scan = next((k for k, pats in enumerate(heads) if match(pats, term_args, {})), None)
    got = next((index.clauses[p] for p in index.candidates(term_args[0])
                if match(index.patterns[p], term_args, {})), None)
    assert got == scan
    # the checker's shadowing rule: the first earlier head that subsumes this one
    scan_s = next((k for k, pats in enumerate(heads) if subsumes(pats, head)), None)
    got_s = next((index.clauses[p] for p in index.candidates(head[0])
                  if subsumes(index.patterns[p], head)), None)
    assert got_s == scan_s


def _facts(n: int) -> str:
    """``n`` one-line clauses of one task, ``s(0)`` .. ``s(n-1)``, all listed by the root."""
    lines = [f"var done(0..{n - 1}) = false",
             f"schema(top, [for I in 0..{n - 1}: (s(I), true)], true)."]
    lines += [f"schema(s({i}), [(b({i}), not done({i}))], done({i}))." for i in range(n)]
    lines.append("behavior b(I) monitor until done(I)")
    return "\n".join(lines) + "\n"


def test_the_clauses_of_one_task_cost_linear_time():
    def cpu(n: int) -> float:
        text = _facts(n)
        t0 = time.process_time()
        r = check_source(text, "facts.hrc")
        spent = time.process_time() - t0
        assert r.ok and r.program is not None, r.diagnostics[:3]
        inst = r.program.instantiate(Term("s", (n - 1,)))
        assert inst.postcondition is not None and inst.postcondition.text == f"done({n - 1})"
        return spent

    cpu(200)  # warm up
    small, large = min(cpu(400) for _ in range(2)), min(cpu(4000) for _ in range(2))
    # linear: x10; quadratic (the scan per clause) was x40 and more
    assert large < 20 * small + 0.5, (small, large)


# --- no reference cycles: a check's objects are freed when the result goes -------------


def test_a_check_leaves_no_cyclic_garbage():
    """After the parse (the parser's own scratch is its business): checker, expansion,
    warnings and instantiation."""
    src = (_facts(30) + "root top\nparam near_m = 0.1\ntarget t at (0.4, 0, 0.2) radius 0.02\n"
           "define near(T) = distance(T) < near_m\n"
           "schema(other(K), [(b(K), near(t))], done(K)).\n"  # W602: unreachable
           "schema(bad, [(aproach, true)], done(0)).\n")
    broken, _ = parse(src, "c.hrc")
    clean, _ = parse(src.replace("schema(bad", "% schema(bad"), "c.hrc")
    check_module(broken)
    gc.collect()
    was = gc.get_debug()
    gc.set_debug(gc.DEBUG_SAVEALL)
    try:
        r = check_module(broken)
        assert r.diagnostics  # E201 and warnings: the reporting paths ran
        r = check_module(clean)
        assert r.program is not None
        r.program.instantiate(Term("top"))
        del r
        gc.collect()
        left = [type(o).__name__ for o in gc.garbage]
    finally:
        gc.set_debug(was)
        gc.garbage.clear()
    assert left == [], left[:20]


# --- conditions of one shape share one code object -----------------------------------


def test_conditions_of_one_shape_share_code_and_keep_their_own_keys():
    def cond(i: int) -> Condition:
        e = And((Compare("==", Ref("tool", "atom"), Const("tap")),
                 Not(Ref(f"done({i})", "bool"))))
        return Condition(e, f"tool == tap and not done({i})")

    a, b = cond(1), cond(2)
    assert a.evaluate.__code__ is b.evaluate.__code__
    w: dict[str, Value] = {"tool": "tap", "done(1)": True, "done(2)": False}
    assert a.evaluate(w) is False and b.evaluate(w) is True
    assert a.deps == {"tool", "done(1)"} and b.deps == {"tool", "done(2)"}
    # a key read twice is one placeholder; another constant is another shape
    twice = Condition(And((Ref("x", "bool"), Ref("x", "bool"))), "x and x")
    assert twice.evaluate({"x": True}) is True and twice.evaluate({"x": False}) is False
    other = Condition(Compare("==", Ref("tool", "atom"), Const("hold")), "tool == hold")
    assert other.evaluate({"tool": "hold"}) is True and other.evaluate({"tool": "tap"}) is False


# --- condition texts from one template per source expression -------------------------

gvals = st.one_of(st.integers(-5, 5), st.sampled_from(["a", "tap"]),
                  st.builds(Term, st.just("hole"), st.tuples(st.integers(0, 3))))


@settings(max_examples=300, deadline=None)
@given(E, st.dictionaries(st.sampled_from(["A", "B", "I", "X", "K"]), gvals, max_size=4))
def test_a_template_renders_what_print_expr_prints(e, env):
    assert render(template(e), env) == print_expr(e, env)

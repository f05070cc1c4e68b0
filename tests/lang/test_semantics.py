"""Hypothesis: a compiled condition means what its source says.

Random releasers over declared variables, parameters, quantifiers and
arithmetic are compiled by the real pipeline (parse -> check -> ground ->
Python function) and compared with a direct reference interpretation of
the AST over random worlds.
"""

from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.lang import ast, check_source
from hrcdsl.ltm import Term

DECLS = """
param k = 2
var flag(1..3) = false
var n(1..3) = 0
var tool = tap
"""


def _bool_exprs():
    idx = st.one_of(st.integers(1, 3).map(ast.Num), st.just(ast.Var("I")))
    num_leaf = st.one_of(
        st.integers(0, 5).map(ast.Num),
        st.just(ast.Call("k")),
        idx.map(lambda i: ast.Call("n", (i,))),
    )
    nums = st.recursive(
        num_leaf,
        lambda s: st.builds(ast.Arith, st.sampled_from(["+", "-", "*"]), s, s),
        max_leaves=3,
    )
    leaves = st.one_of(
        st.booleans().map(ast.Bool),
        idx.map(lambda i: ast.Call("flag", (i,))),
        st.builds(ast.Compare, st.sampled_from(["==", "!=", "<", "<=", ">", ">="]), nums, nums),
        st.sampled_from(["tap", "drill"]).map(
            lambda a: ast.Compare("==", ast.Call("tool"), ast.Call(a))
        ),
    )
    return st.recursive(
        leaves,
        lambda s: st.one_of(
            st.builds(ast.Not, s),
            st.builds(ast.BoolOp, st.sampled_from(["and", "or"]), st.tuples(s, s)),
        ),
        max_leaves=6,
    )


def ref_eval(e, world, env):
    if isinstance(e, ast.Num | ast.Bool):
        return e.value
    if isinstance(e, ast.Var):
        return env[e.name]
    if isinstance(e, ast.Call):
        if e.name == "k":
            return 2.0
        if e.name == "tool":
            return world["tool"]
        if e.name in ("flag", "n"):
            i = ref_eval(e.args[0], world, env)
            return world[f"{e.name}({i})"]
        return e.name
    if isinstance(e, ast.Not):
        return not ref_eval(e.operand, world, env)
    if isinstance(e, ast.BoolOp):
        vals = [ref_eval(o, world, env) for o in e.operands]
        return all(vals) if e.op == "and" else any(vals)
    if isinstance(e, ast.Compare):
        a, b = ref_eval(e.left, world, env), ref_eval(e.right, world, env)
        return {"==": a == b, "!=": a != b, "<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[
            e.op
        ]
    if isinstance(e, ast.Arith):
        a, b = ref_eval(e.left, world, env), ref_eval(e.right, world, env)
        return {"+": a + b, "-": a - b, "*": a * b}[e.op]
    if isinstance(e, ast.Quant):
        vals = [ref_eval(e.body, world, {**env, e.var: i}) for i in range(1, 4)]
        return all(vals) if e.kind == "all" else any(vals)
    raise AssertionError(e)


worlds = st.fixed_dictionaries(
    {
        **{f"flag({i})": st.booleans() for i in range(1, 4)},
        **{f"n({i})": st.integers(-3, 6) for i in range(1, 4)},
        "tool": st.sampled_from(["tap", "drill"]),
    }
)


@settings(max_examples=150, deadline=None)
@given(_bool_exprs(), st.sampled_from(["all", "any"]), st.lists(worlds, min_size=1, max_size=4))
def test_compiled_releaser_matches_reference(body, kind, ws):
    from hrcdsl.lang.printer import print_expr

    q = ast.Quant(kind, "I", ast.Range(ast.Num(1), ast.Num(3)), body)
    src = (
        DECLS
        + f"schema(main, [(b, {print_expr(q)}), (c(2), true)], true).\n"
        + "schema(c(I), [(b, "
        + print_expr(body)
        + ")], true).\nbehavior b monitor\n"
    )
    r = check_source(src, "sem.hrc")
    assert r.program is not None, (src, r.diagnostics)
    main = r.program.instantiate(Term("main"))
    inner = r.program.instantiate(Term("c", (2,)))
    for w in ws:
        assert main.subtasks[0].releaser.evaluate(w) == ref_eval(q, w, {})
        assert inner.subtasks[0].releaser.evaluate(w) == ref_eval(body, w, {"I": 2})

"""The seams between checker and compiler: one symbol table, one resolve(), graphs, reporter."""

import ast as pyast
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from hrcdsl.diagnostics import Span
from hrcdsl.lang import ast, check_source
from hrcdsl.lang.graphs import cyclic_components, topological_order
from hrcdsl.lang.report import Reporter
from hrcdsl.lang.tables import Resolution, Tables, resolve
from hrcdsl.lang.visitor import NodeVisitor

ROOT = Path(__file__).resolve().parents[2]
SP = Span("t.hrc", 1, 1, 1, 2)


def test_compiler_imports_nothing_from_the_checker():
    tree = pyast.parse((ROOT / "hrcdsl" / "lang" / "compiler.py").read_text("utf-8"))
    imported = {n.module for n in pyast.walk(tree) if isinstance(n, pyast.ImportFrom) and n.module}
    assert "hrcdsl.lang.checker" not in imported
    assert "hrcdsl.lang.tables" in imported


def test_resolve_order_parameter_variable_define_builtin_atom():
    t = Tables()
    assert resolve(t, "reached", 1) is Resolution.BUILTIN
    assert resolve(t, "x", 0) is Resolution.ATOM
    assert resolve(t, "x", 2) is Resolution.UNKNOWN
    t.defines[("x", 0)] = ast.DefineDecl(ast.Ident("x"), (), ast.Bool(True))
    assert resolve(t, "x", 0) is Resolution.DERIVED
    t.var_types[("x", 0)] = "bool"
    assert resolve(t, "x", 0) is Resolution.VARIABLE
    t.params["x"] = 1.0
    assert resolve(t, "x", 0) is Resolution.PARAM
    assert resolve(t, "x", 1) is Resolution.UNKNOWN  # a parameter takes no arguments
    t.var_types[("reached", 1)] = "number"
    assert resolve(t, "reached", 1) is Resolution.VARIABLE


def test_checker_and_compiler_agree_on_a_parameter_shadowing_an_atom():
    # 'slow' is a parameter, so 'speed == slow' compares numbers in both phases
    src = (
        "param slow = 2\nvar speed = 0\nvar done = false\n"
        "schema(s, [(b, speed == slow)], done).\nbehavior b monitor until done\n"
    )
    r = check_source(src)
    assert r.ok, r.diagnostics
    inst = r.program.library.instantiate(r.program.root)
    rel = inst.subtasks[0].releaser
    assert rel.evaluate({"speed": 2}) is True
    assert rel.evaluate({"speed": 0}) is False


def test_reporter_quiet_drops_findings_and_nests():
    rep = Reporter()
    rep.error("E1", "a", SP)
    with rep.quiet():
        rep.error("E2", "b", SP)
        with rep.quiet():
            rep.warn("W1", "c", SP)
        rep.warn("W2", "d", SP)
    rep.warn("W3", "e", SP)
    assert [d.code for d in rep.diags] == ["E1", "W3"]
    assert rep.has_errors


def test_visitor_dispatches_on_the_node_class_with_a_prefix():
    class V(NodeVisitor):
        def visit_Num(self, n, k):
            return ("num", n.value * k)

        def check_Num(self, n):
            return "checked"

        def generic_visit(self, node, *args):
            return "other"

    v = V()
    assert v.visit(ast.Num(3), 2) == ("num", 6)
    assert v.dispatch("check_", ast.Num(1)) == "checked"
    assert v.visit(ast.Bool(True), 1) == "other"
    assert NodeVisitor().visit(ast.Num(1)) is None


graphs = st.dictionaries(st.integers(0, 12), st.lists(st.integers(0, 12), max_size=4), max_size=13)


def _reach(edges, a, b):
    seen, todo = set(), [a]
    while todo:
        x = todo.pop()
        for y in edges.get(x, []):
            if y == b:
                return True
            if y not in seen:
                seen.add(y)
                todo.append(y)
    return False


@given(graphs)
def test_cyclic_components_are_exactly_the_nodes_on_cycles(edges):
    nodes = sorted(set(edges) | {y for ys in edges.values() for y in ys})
    comps = cyclic_components(nodes, lambda k: edges.get(k, []))
    on_cycle = {n for c in comps for n in c}
    assert on_cycle == {n for n in nodes if _reach(edges, n, n)}
    for c in comps:
        assert all(_reach(edges, a, b) for a in c for b in c)


@given(graphs)
def test_topological_order_puts_dependencies_first_when_acyclic(edges):
    nodes = sorted(set(edges) | {y for ys in edges.values() for y in ys})
    order = topological_order(nodes, lambda k: edges.get(k, []))
    assert sorted(order) == nodes
    if not cyclic_components(nodes, lambda k: edges.get(k, [])):
        pos = {n: i for i, n in enumerate(order)}
        assert all(pos[d] < pos[n] for n in nodes for d in edges.get(n, []))

"""The array program (issue 14): equal to the incremental evaluator and to the reference.

Random programs — quantifier-like conjunctions/disjunctions, numeric and atom
comparisons, arithmetic, derived predicates over derived predicates, robot
facts, shared resources on several levels of nested tasks, effects, latched
primitives, dynamic allocation and removal — run through random world
sequences in every regime; at every tick every node's released / enabled /
accomplished / activation, every winner and the drive must agree, and (without
effects, latches or allocation) equal the independent recomputation of
``exec_support.reference``.
"""

from __future__ import annotations

import contextlib
import os
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcdsl.executive import Executive, ExecutiveError, ScriptedIntention
from hrcdsl.executive.arrays import Codes, ExprProgram, NotVectorisable
from hrcdsl.executive.programs import ProgramBuilder, T, cond, generated_program, var
from hrcdsl.ltm import And, Arith, Compare, Condition, Const, Expr, Not, Or, Program
from tests.executive.exec_support import obs, reference

SETTINGS = settings(
    max_examples=int(os.environ.get("HRCDSL_ARRAYS_EXAMPLES", "40")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
N_T = 3
ATOMS = ("a", "b", "c")


def leaves() -> st.SearchStrategy[Expr]:
    num = st.sampled_from([var("n0", "number"), var("n1", "number"), var("distance(p1)", "number")])
    const = st.sampled_from([Const(0), Const(1), Const(0.4), Const(2), Const(-1)])
    return st.one_of(
        st.sampled_from([var(f"x{i}") for i in range(3)]),
        st.sampled_from([var(f"reached(p{j})") for j in range(N_T)]),
        st.sampled_from([var(f"inside(p{j})") for j in range(N_T)]),
        st.sampled_from([var("near"), var("far"), Const(True), Const(False)]),
        st.builds(
            Compare, st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), num, const
        ),
        st.builds(
            Compare,
            st.sampled_from(["<", ">="]),
            st.builds(Arith, st.sampled_from(["+", "-", "*", "/"]), num, st.one_of(num, const)),
            const,
        ),
        st.builds(
            Compare,
            st.sampled_from(["==", "!="]),
            st.just(var("m", "atom")),
            st.sampled_from([Const(a) for a in ATOMS]),
        ),
    )


@st.composite
def exprs(draw: st.DrawFn, depth: int = 2) -> Expr:
    if depth == 0:
        return draw(leaves())
    kind = draw(st.sampled_from(["leaf", "leaf", "not", "and", "or"]))
    if kind == "leaf":
        return draw(leaves())
    if kind == "not":
        return Not(draw(exprs(depth=depth - 1)))
    # a quantifier expands to a conjunction / disjunction over its instances
    ops = tuple(draw(st.lists(exprs(depth=depth - 1), min_size=0, max_size=4)))
    return And(ops) if kind == "and" else Or(ops)


@st.composite
def programs(draw: st.DrawFn, effects: bool) -> Program:
    b = ProgramBuilder(T("root"))
    res = [f"r{i}" for i in range(draw(st.integers(1, 3)))]
    for r in res:
        b.resource(r)
    for j in range(N_T):
        pos = draw(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
        b.target(T(f"p{j}"), pos, 0.1, 0.3)
    for i in range(3):
        b.variable(f"x{i}", "bool", draw(st.booleans()))
    b.variable("n0", "number", 0)
    b.variable("n1", "number", 1.5)
    b.variable("m", "atom", "a")
    b.define("near", cond(Or((var("reached(p0)"), var("x0")))))
    more = draw(exprs(depth=1))
    more = Const(True) if "far" in cond(more).deps else more  # no cycle
    b.define("far", cond(And((Not(var("near")), more))))  # derived over derived
    counter = [0]

    def task(depth: int) -> T:
        counter[0] += 1
        term = T("n", counter[0])
        if depth > 0 and (depth >= 3 or draw(st.booleans())):
            prim = draw(st.sampled_from(["reach", "reach", "tap", "hold", "follow", "monitor"]))
            target = None if prim in ("follow", "monitor") else T(f"p{draw(st.integers(0, 2))}")
            needs = (
                []
                if prim == "monitor"
                else draw(st.lists(st.sampled_from(res), min_size=1, max_size=2, unique=True))
            )
            completion = draw(st.one_of(st.none(), exprs(depth=1).map(cond)))
            eff: list[tuple[str, object]] = []
            if effects and draw(st.booleans()):
                eff = [
                    draw(
                        st.one_of(
                            st.tuples(st.sampled_from(["x0", "x1", "x2"]), st.booleans()),
                            st.tuples(st.just("n0"), st.sampled_from([0, 1, 3])),
                            st.tuples(st.just("m"), st.sampled_from(ATOMS)),
                        )
                    )
                ]
            b.behavior(term, prim, target, needs, completion, eff)  # type: ignore[arg-type]
            return term
        subs = []
        for _ in range(draw(st.integers(1, 4))):
            child = task(depth + 1)
            subs.append((child, cond(draw(exprs())), draw(st.sampled_from([1.0, 0.5, 2.0]))))
        b.schema(term, subs, draw(st.one_of(st.none(), exprs(depth=1).map(cond))))
        return term

    b.schema(T("root"), [(task(0), cond(True)), (task(1), cond(draw(exprs())))], None)
    return b.build(
        balance=draw(st.sampled_from([0.0, 0.4, 1.0])), params={"lambda": 0.3, "d_max": 1.0}
    )


@st.composite
def steps(draw: st.DrawFn) -> dict[str, object]:
    return {
        "vars": {
            **{f"x{i}": draw(st.booleans()) for i in range(3)},
            "n0": draw(st.sampled_from([0, 1, 2, 0.5, -1])),
            "n1": draw(st.sampled_from([0, 1.5, 3])),
            "m": draw(st.sampled_from(ATOMS)),
        },
        "ee": np.array(draw(st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3))),
        "sh": {f"p{j}": draw(st.floats(0.0, 1.0)) for j in range(N_T)},
        "done": draw(st.lists(st.integers(0, 40), max_size=2)),
        "alloc": draw(st.sampled_from([None, None, None, "add", "remove"])),
    }


def _snapshot(ex: Executive, d) -> tuple:
    nodes = tuple(
        (v.id, v.released, v.enabled, v.accomplished, v.ancestor_accomplished, v.competing, v.mu)
        for v in ex.views()
    )
    drive = None if d.drive is None else (d.drive.node, d.drive.primitive, d.drive.target)
    # not ex.world: reading it brings a lagging world up to date, which would hide a
    # tick that used it stale (the worlds are compared once, after the last tick)
    return (nodes, dict(d.winners), drive, d.candidates, d.accomplished)


def _executives(program: Program, sh: dict[str, float]) -> list[Executive]:
    src = {k: [(0.0, v)] for k, v in sh.items()}
    return [
        Executive(program, intention=ScriptedIntention(src), regime="incremental"),
        Executive(program, intention=ScriptedIntention(src), regime="arrays"),
        # auto switching between the two every few changes
        Executive(program, intention=ScriptedIntention(src), crossover=3),
    ]


@SETTINGS
@given(data=st.data())
def test_array_program_equals_reference_at_every_tick(data) -> None:
    program = data.draw(programs(effects=False))
    seq = data.draw(st.lists(steps(), min_size=1, max_size=5))
    exes = _executives(program, seq[0]["sh"])
    for k, s in enumerate(seq):
        snaps = []
        for ex in exes:
            for key, v in s["vars"].items():
                ex.set_variable(key, v)
            d = ex.tick(obs(k, s["ee"]))
            snaps.append((ex, d))
        ref_nodes, ref_mu, ref_win = reference(
            program, s["vars"], s["ee"], seq[0]["sh"], program.balance, d_max=1.0, lam=0.3
        )
        for ex, d in snaps:
            assert dict(d.winners) == ref_win
            for v in ex.views():
                rn = ref_nodes[v.id]
                assert (v.released, v.enabled, v.accomplished, v.ancestor_accomplished) == (
                    rn.rel,
                    rn.enabled,
                    rn.done,
                    rn.anc_done,
                ), v.id
                if v.id in ref_mu:
                    assert v.mu == pytest.approx(ref_mu[v.id], abs=1e-12), v.id


def _run_regimes(program: Program, seq: list[dict[str, Any]]) -> None:
    """Every regime ticks ``seq`` (with its allocations and removals); all must agree.

    Released / enabled are also checked against ``exec_support.reference``, but only
    for the program's *own* nodes: the ids of its tree that no removal has touched.
    A removed node allocated again under the same id (``allocate`` under the root)
    is a new WM node whose releaser is ``true`` (docs/executive.md), not the
    schema's releaser the reference evaluates.
    """
    exes = _executives(program, seq[0]["sh"])
    own = set(exes[0].node_ids())
    for k, s in enumerate(seq):
        ids = exes[0].node_ids()
        if s["alloc"] == "add":
            # a copy of some task under the root (or under another abstract task)
            views = exes[0].views()
            sub = views[-1].term
            parent = next((v.id for v in views if v.spec is None and v.parent is not None), None)
            for ex in exes:
                for where in (None, parent):
                    with contextlib.suppress(ExecutiveError):  # e.g. already allocated there
                        ex.allocate(sub, where)
        elif s["alloc"] == "remove" and len(ids) > 2:
            victim = ids[-1]
            for ex in exes:
                ex.remove(victim)
            own = {i for i in own if i != victim and not i.startswith(victim + "/")}
        ids = exes[0].node_ids()
        done = frozenset(ids[i % len(ids)] for i in s["done"])
        snaps = []
        newly = []
        for ex in exes:
            for key, v in s["vars"].items():
                ex.set_variable(key, v)
            d = ex.tick(obs(k, s["ee"], primitive_done=done))
            snaps.append(_snapshot(ex, d))
            newly.append(set(d.newly_accomplished))
        assert snaps[1] == snaps[0]
        assert snaps[2] == snaps[0]
        assert newly[1] == newly[0] and newly[2] == newly[0]
        # released / enabled of every own node recomputed from scratch (exec_support.reference)
        # from the variables after this tick's effects; the incremental regime's world
        # never lags, and the others' was not read, so a stale one is not repaired here
        variables = {key: exes[0].world[key] for key in program.variables}
        ref_nodes, _, _ = reference(
            program, variables, s["ee"], seq[0]["sh"], program.balance, d_max=1.0, lam=0.3
        )
        for ex in exes:
            for v in ex.views():
                if v.id in own:
                    rn = ref_nodes[v.id]
                    assert (v.released, v.enabled) == (rn.rel, rn.enabled), v.id
    worlds = [dict(ex.world) for ex in exes]
    assert worlds[1] == worlds[0] and worlds[2] == worlds[0]


@SETTINGS
@given(data=st.data())
def test_regimes_agree_with_effects_latches_and_allocation(data) -> None:
    program = data.draw(programs(effects=True))
    seq = data.draw(st.lists(steps(), min_size=2, max_size=6))
    _run_regimes(program, seq)


def test_removed_node_allocated_again_is_a_new_node() -> None:
    """Regression (hypothesis' stored example): ``root/n(4)`` (releaser ``x0``) is
    removed, then ``allocate(n(4))`` puts a new node under the same id with releaser
    ``true``. All regimes released it; the property compared it with the program's
    ``root/n(4)`` (x0 false: not released) because the ids match."""
    b = ProgramBuilder(T("root"))
    b.resource("r0")
    b.target(T("p0"), [0.0, 0.0, 0.0], 0.1, 0.3)
    for i in range(3):
        b.variable(f"x{i}", "bool", False)
    b.variable("n0", "number", 0)
    b.variable("n1", "number", 1.5)
    b.variable("m", "atom", "a")
    b.behavior(T("n", 2), "follow", None, ["r0"], None)
    b.behavior(T("n", 3), "reach", T("p0"), ["r0"], None)
    b.behavior(T("n", 4), "reach", T("p0"), ["r0"], None)
    b.schema(T("n", 1), [(T("n", 2), cond(var("x0"))), (T("n", 3), cond(True))], None)
    b.schema(T("root"), [(T("n", 1), cond(True)), (T("n", 4), cond(var("x0")))], None)
    program = b.build(balance=0.0, params={"lambda": 0.3, "d_max": 1.0})
    world = {"x0": False, "x1": False, "x2": False, "n0": 0, "n1": 0, "m": "a"}
    step = {"vars": world, "ee": np.zeros(3), "sh": {"p0": 0.0}, "done": []}
    # add: root/n(1)/n(4) (root/n(4) exists); remove root/n(4); add: root/n(4) again
    seq = [step | {"alloc": a} for a in ("add", "remove", "add")]
    _run_regimes(program, seq)
    for ex in _executives(program, {"p0": 0.0}):
        ex.remove("root/n(4)")
        assert ex.allocate(T("n", 4)) == "root/n(4)"
        ex.tick(obs(0.0, np.zeros(3)))
        v = ex.view("root/n(4)")
        assert v.releaser.text == "true" and v.released and v.enabled
        assert ex.view("root/n(1)/n(2)").enabled is False  # x0 is false


def test_auto_switches_regime_by_the_number_of_changed_inputs() -> None:
    k = 300
    ex = Executive(generated_program(k))
    assert 0 < ex.crossover < k
    ex.set_variable("v(0)", False)
    ex.tick(obs(0.0, [0.0, 0.0, 0.1]))
    assert not ex.last_tick_bulk  # one changed input: incremental
    for j in range(k):
        ex.set_variable(f"v({j})", j % 2 == 0)
    ex.tick(obs(0.0, [0.0, 0.0, 0.1]))
    assert ex.last_tick_bulk  # every input changed: the array program
    assert ex.view("root/task(1)/act(1)").enabled is False
    assert ex.world["v(1)"] is False


def test_array_program_size_does_not_grow_with_nodes() -> None:
    def steps_of(k: int) -> int:
        codes = Codes()
        kinds = {f"x{i}": "bool" for i in range(k)} | {f"d{i}": "number" for i in range(k)}
        ap = ExprProgram(kinds, {}, codes)
        for i in range(k):  # one releaser shape per node: x_i and d_i < 0.5 or not x_{i+1}
            ap.slot(
                Condition(
                    Or(
                        (
                            And((var(f"x{i}"), Compare("<", var(f"d{i}", "number"), Const(0.5)))),
                            Not(var(f"x{(i + 1) % k}")),
                        )
                    ),
                    "",
                )
            )
        ap.finish()
        return ap.n_steps

    assert steps_of(10) == steps_of(1000) == 4  # compare, not, and, or: one op each


def test_expressions_without_a_numeric_value_stay_incremental() -> None:
    ap = ExprProgram({"m": "atom", "n": "number"}, {}, Codes())
    for bad in (
        Compare("<", var("m", "atom"), Const("a")),
        And((var("n", "number"), Const(True))),
        Not(var("m", "atom")),
        Arith("+", var("m", "atom"), Const(1)),
    ):
        with pytest.raises(NotVectorisable):
            ap.expr(bad)
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.variable("n", "number", 2)
    b.behavior(T("act"), "monitor", None, [], None)
    b.schema(T("root"), [(T("act"), cond(And((var("n", "number"), Const(True)))))], None)
    program = b.build()
    ex = Executive(program)  # auto: falls back to the incremental evaluator
    ex.tick(obs(0.0, [0.0, 0.0, 0.0]))
    assert not ex.last_tick_bulk and ex.view("root/act").enabled
    with pytest.raises(ExecutiveError, match="regime 'arrays'"):
        Executive(program, regime="arrays")
    with pytest.raises(ExecutiveError, match="unknown regime"):
        Executive(program, regime="fast")


def test_incremental_tick_after_an_array_tick_sees_derived_changes() -> None:
    """Regression: ``auto`` ran the array program (world dict left stale), then a
    single changed variable made the next tick incremental. The stale derived
    predicates were brought up to date from the *new* variables before the
    incremental evaluator compared them, so ``near`` looked unchanged and the
    behavior it releases stayed disabled."""
    b = ProgramBuilder(T("root"))
    b.resource("r0")
    b.target(T("p0"), [0.4, 0.4, 0.4], 0.1, 0.3)
    for i in range(3):
        b.variable(f"x{i}", "bool", False)
    b.define("near", cond(Or((var("reached(p0)"), var("x0")))))
    b.behavior(T("act"), "reach", T("p0"), ["r0"], None)
    b.schema(T("root"), [(T("act"), cond(var("near")))], None)
    program = b.build()
    auto = Executive(program, crossover=3)
    inc = Executive(program, regime="incremental")
    ee = [0.0, 0.0, 0.0]
    seq = [
        {"x0": True, "x1": True, "x2": True},  # three changes: array program
        {"x0": False, "x1": True, "x2": True},  # one change: incremental
        {"x0": True, "x1": False, "x2": False},  # three changes: array program
        {"x0": False, "x1": False, "x2": False},  # one change: incremental
    ]
    for k, world in enumerate(seq):
        for ex in (auto, inc):
            for key, v in world.items():
                ex.set_variable(key, v)
            ex.tick(obs(k, ee))
        assert auto.last_tick_bulk == (k % 2 == 0)
        # (reading ``world`` here would bring it up to date and hide the bug)
        assert auto.view("root/act").enabled == inc.view("root/act").enabled == world["x0"], k
    assert auto.world["near"] is inc.world["near"] is False

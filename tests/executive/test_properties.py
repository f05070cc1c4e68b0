"""Property-based tests of the contention semantics (issue 3, item 8) over random programs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrcdsl.executive import Executive, ScriptedIntention
from hrcdsl.executive.programs import ProgramBuilder, T, cond, var
from hrcdsl.ltm import And, Expr, Not, Or, Program
from tests.executive.exec_support import obs, params_of, reference

SETTINGS = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
N_VARS = 4


@st.composite
def exprs(draw, depth=2) -> Expr:
    leaf = st.one_of(
        st.sampled_from([var(f"x{i}") for i in range(N_VARS)]),
        st.sampled_from([var("reached(p0)"), var("inside(p1)"), var("near")]),
    )
    if depth == 0:
        return draw(leaf)
    kind = draw(st.sampled_from(["leaf", "leaf", "not", "and", "or"]))
    if kind == "leaf":
        return draw(leaf)
    if kind == "not":
        return Not(draw(exprs(depth=depth - 1)))
    ops = tuple(draw(st.lists(exprs(depth=depth - 1), min_size=1, max_size=3)))
    return And(ops) if kind == "and" else Or(ops)


@st.composite
def programs(draw) -> tuple[Program, list[list[int]]]:
    """A random WM: abstract tasks with random releasers, behaviors on 1-3 resources."""
    b = ProgramBuilder(T("root"))
    n_res = draw(st.integers(1, 3))
    res = [f"r{i}" for i in range(n_res)]
    for r in res:
        b.resource(r)
    n_t = draw(st.integers(2, 5))
    for j in range(n_t):
        pos = draw(st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3))
        b.target(T(f"p{j}"), pos, 0.05, 0.15)
    for i in range(N_VARS):
        b.variable(f"x{i}", "bool", False)
    b.define("near", cond(Or((var("reached(p0)"), var("x0")))))
    counter = [0]
    orders: list[list[int]] = []

    def task(depth: int) -> T:
        counter[0] += 1
        term = T("n", counter[0])
        is_beh = depth >= 3 or draw(st.booleans())
        if is_beh and depth > 0:
            prim = draw(st.sampled_from(["reach", "reach", "hold", "follow", "monitor"]))
            j = draw(st.integers(0, n_t - 1))
            target = None if prim in ("follow", "monitor") else T(f"p{j}")
            needs = (
                []
                if prim == "monitor"
                else draw(st.lists(st.sampled_from(res), min_size=1, max_size=2, unique=True))
            )
            completion = draw(st.one_of(st.none(), exprs(depth=1).map(cond)))
            b.behavior(term, prim, target, needs, completion)
            return term
        k = draw(st.integers(1, 4))
        subs = []
        for _ in range(k):
            child = task(depth + 1)
            # a third of the releasers are `true`: enough behaviors compete with targets
            rel = draw(st.one_of(st.just(cond(True)), exprs().map(cond), exprs().map(cond)))
            # a few exact values keep ties between equal-weight siblings frequent
            wgt = draw(st.one_of(st.sampled_from([1.0, 0.5, 2.0]), st.floats(0.0, 2.5)))
            subs.append((child, rel, wgt))
        post = draw(st.one_of(st.none(), exprs(depth=1).map(cond)))
        b.schema(term, subs, post)
        return term

    root_sub = task(0)
    b.schema(T("root"), [(root_sub, cond(True))], None)
    # every parameter of Eqs. 1-5 varies: m_h, λ, d_MAX (and the weights above)
    # (hypothesis draws the interval ends 0 and 1 often by itself)
    m_h = draw(st.floats(0.0, 1.0))
    lam = draw(st.floats(0.0, 0.9, exclude_max=True))
    d_max = draw(st.floats(0.3, 2.0))
    return b.build(balance=m_h, params={"lambda": lam, "d_max": d_max}), orders


@st.composite
def worlds(draw, program: Program):
    vals = {f"x{i}": draw(st.booleans()) for i in range(N_VARS)}
    ee = np.array(draw(st.lists(st.floats(-0.7, 0.7), min_size=3, max_size=3)))
    sh = {k: draw(st.floats(0.0, 1.0)) for k in program.targets}
    return vals, ee, sh


def _run(program: Program, vals, ee, sh, **kw):
    src = ScriptedIntention({k: [(0.0, v)] for k, v in sh.items()})
    ex = Executive(program, intention=src, **kw)
    for k, v in vals.items():
        ex.set_variable(k, v)
    d = ex.tick(obs(0.0, ee))
    return ex, d


def _behaviors(ex):
    return [v for v in ex.views() if v.spec is not None]


@SETTINGS
@given(data=st.data())
def test_contention_invariants(data):
    program, _ = data.draw(programs())
    vals, ee, sh = data.draw(worlds(program))
    ex, d = _run(program, vals, ee, sh)
    views = {v.id: v for v in ex.views()}
    # every node's μ, flags and every winner equal the independent recomputation
    ref_nodes, ref_mu, ref_win = reference(
        program, vals, ee, sh, program.balance, **params_of(program)
    )
    assert set(ref_nodes) == set(views)
    for nid, rn in ref_nodes.items():
        v = views[nid]
        assert v.enabled == rn.enabled, nid
        assert v.accomplished == rn.done, nid
        assert v.t == pytest.approx(rn.t)
        if nid in ref_mu:
            assert v.mu == pytest.approx(ref_mu[nid], abs=1e-12), nid
    assert dict(d.winners) == ref_win
    for r, w in d.winners.items():
        comps = ex.competitors(r)
        if w is None:
            continue
        wv = views[w]
        # a winner is enabled, not accomplished, in no accomplished subtree, needs r
        assert wv.enabled and not wv.accomplished and not wv.ancestor_accomplished
        assert r in wv.spec.resources and w in comps
        # ... and has the maximal activation among its resource's competitors
        assert all(wv.mu >= views[c].mu for c in comps)
        # a multi-resource winner holds every resource it needs
        assert all(d.winners[q] == w for q in wv.spec.resources)
    # no resource has two winners: each behavior id appears only for resources it needs
    for r, w in d.winners.items():
        assert w is None or r in views[w].spec.resources
    # enabled only if every ancestor is
    for v in views.values():
        if v.enabled and v.parent is not None:
            assert views[v.parent].enabled
    assert all(math.isfinite(v.mu) for v in views.values())


@SETTINGS
@given(data=st.data())
def test_human_score_irrelevant_at_m_h_0_and_distance_at_m_h_1(data):
    program, _ = data.draw(programs())
    vals, ee, sh = data.draw(worlds(program))
    sh2 = {k: data.draw(st.floats(0.0, 1.0)) for k in program.targets}
    _, d1 = _run(program, vals, ee, sh, balance=0.0)
    _, d2 = _run(program, vals, ee, sh2, balance=0.0)
    assert dict(d1.winners) == dict(d2.winners)
    # m_h = 1: the planned-path lengths d(i) cannot change any winner
    pl1 = {k: data.draw(st.floats(0.0, 2.0)) for k in program.targets}
    pl2 = {k: data.draw(st.floats(0.0, 2.0)) for k in program.targets}
    outs = []
    for pl in (pl1, pl2):
        ex = Executive(
            program,
            balance=1.0,
            intention=ScriptedIntention({k: [(0.0, v)] for k, v in sh.items()}),
        )
        for k, v in vals.items():
            ex.set_variable(k, v)
        outs.append(dict(ex.tick(obs(0.0, ee, path_lengths=pl)).winners))
    assert outs[0] == outs[1]


@SETTINGS
@given(data=st.data())
def test_raising_own_score_never_loses(data):
    program, _ = data.draw(programs())
    vals, ee, sh = data.draw(worlds(program))
    ex, d = _run(program, vals, ee, sh)
    for r, w in d.winners.items():
        if w is None:
            continue
        tgt = ex.view(w).spec.target
        if tgt is None:
            continue
        key = str(tgt)
        up = dict(sh)
        up[key] = data.draw(st.floats(sh[key], 1.0))
        _, d2 = _run(program, vals, ee, up)
        assert d2.winners[r] == w


def _permuted(program: Program, rng: np.random.Generator) -> Program:
    """The same program with every schema's subtask list in another declaration order."""
    from dataclasses import replace

    lib = program.library
    inst = dict(lib.instances)  # type: ignore[attr-defined]
    for term, ti in inst.items():
        if ti.subtasks:
            order = rng.permutation(len(ti.subtasks))
            inst[term] = replace(ti, subtasks=tuple(ti.subtasks[i] for i in order))
    return replace(program, library=replace(lib, instances=inst))


@SETTINGS
@given(data=st.data(), seed=st.integers(0, 2**16))
def test_declaration_order_independent_except_ties(data, seed):
    program, _ = data.draw(programs())
    vals, ee, sh = data.draw(worlds(program))
    ex1, d1 = _run(program, vals, ee, sh)
    ex2, d2 = _run(_permuted(program, np.random.default_rng(seed)), vals, ee, sh)
    v1 = {v.id: v for v in ex1.views()}
    v2 = {v.id: v for v in ex2.views()}
    assert set(v1) == set(v2)
    for nid in v1:
        assert (v1[nid].enabled, v1[nid].accomplished) == (v2[nid].enabled, v2[nid].accomplished)
        assert v1[nid].mu == pytest.approx(v2[nid].mu, abs=1e-12)
    for r in d1.winners:
        comps = ex1.competitors(r)
        mus = sorted((v1[c].mu for c in comps), reverse=True)
        tie = len(mus) > 1 and mus[0] == mus[1]
        if not tie and not any(
            len(v1[c].spec.resources) > 1 for c in comps
        ):  # ties (and a multi-resource leader's ties elsewhere) follow allocation order
            assert d1.winners[r] == d2.winners[r]


@SETTINGS
@given(data=st.data())
def test_incremental_equals_from_scratch_and_traces_repeat(data):
    """A sequence of world changes through one executive equals fresh evaluations."""
    program, _ = data.draw(programs())
    steps = data.draw(st.lists(worlds(program), min_size=2, max_size=5))

    def run_sequence():
        ex = Executive(program)
        recs = []
        for k, (vals, ee, _) in enumerate(steps):
            for key, v in vals.items():
                ex.set_variable(key, v)
            d = ex.tick(obs(k, ee))
            recs.append((dict(d.winners), json.dumps(ex.record(), sort_keys=True)))
        return ex, recs

    ex, recs = run_sequence()
    _, recs2 = run_sequence()
    assert recs == recs2  # same inputs, same trace
    vals, ee, _ = steps[-1]
    ref_nodes, _, ref_win = reference(
        program, vals, ee, {}, program.balance, **params_of(program)
    )
    # behaviors without completion latch only on primitive_done, which never comes here,
    # so the incremental state must equal the from-scratch one
    for nid, rn in ref_nodes.items():
        v = ex.view(nid)
        assert (v.enabled, v.accomplished, v.ancestor_accomplished) == (
            rn.enabled,
            rn.done,
            rn.anc_done,
        ), nid
    assert recs[-1][0] == ref_win

"""Eqs. 1-5 and the tie rule of Eq. 2 worked by hand, at parameters other than the defaults.

Every expected number below is computed by hand in the comments, with
``d_MAX = 1.2`` m (the shipped iiwa's value) and ``λ = 0.3``, so that a bug
that is invisible at ``d_MAX = 1`` (``a = 1 − d``) or at ``λ = 0.5`` (dividing
by ``λ`` instead of ``1 − λ``) changes a number here. These tests are
deterministic (no hypothesis).
"""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hrcdsl.executive import Executive, ScriptedIntention
from hrcdsl.executive.programs import ProgramBuilder, T, cond
from hrcdsl.ltm import Program
from tests.executive.exec_support import obs

D_MAX = 1.2
LAM = 0.3
G1, G2 = "root/goto(1)", "root/goto(2)"


def _two_targets(*, balance: float, d_max: float = D_MAX, lam: float = LAM) -> Program:
    """Two reach behaviors on one resource: goto(1) (weight 1) to p(1) = (0.6, 0, 0),
    goto(2) (weight 0.5) to p(2) = (0, 0.3, 0); never accomplished."""
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.target(T("p", 1), (0.6, 0.0, 0.0), 0.001, 0.002)
    b.target(T("p", 2), (0.0, 0.3, 0.0), 0.001, 0.002)
    b.behavior(T("goto", 1), "reach", T("p", 1), ["arm"], cond(False))
    b.behavior(T("goto", 2), "reach", T("p", 2), ["arm"], cond(False))
    b.schema(
        T("root"), [(T("goto", 1), cond(True), 1.0), (T("goto", 2), cond(True), 0.5)], cond(False)
    )
    return b.build(balance=balance, params={"lambda": lam, "d_max": d_max})


# tick: (end effector, path lengths, s_h(p1), s_h(p2)) ->
#       (a1, a2, h1, h2, μ1, μ2, winner); m_h = 0.4, m_a = 0.6, t1 = 1, t2 = 0.5
TABLE = [
    # ee at the origin: d1 = 0.6, d2 = 0.3
    #   a1 = (1.2 - 0.6)/1.2 = 1/2, a2 = (1.2 - 0.3)/1.2 = 3/4
    #   h1 = (0.65 - 0.3)/0.7 = 1/2, h2 = max(0, 0.3 - 0.3)/0.7 = 0
    #   μ1 = 1 + 0.4·1/2 + 0.6·1/2 = 1.5, μ2 = 0.5 + 0 + 0.6·3/4 = 0.95
    ((0.0, 0.0, 0.0), None, 0.65, 0.3, (1 / 2, 3 / 4, 1 / 2, 0.0, 1.5, 0.95, G1)),
    # ee at (0.4, 0, 0): d1 = 0.2, d2 = 0.5 (3-4-5 triangle)
    #   a1 = 1.0/1.2 = 5/6, a2 = 0.7/1.2 = 7/12
    #   h1 = (0.3 - 0.3)/0.7 = 0 (s_h below λ clips), h2 = (1 - 0.3)/0.7 = 1
    #   μ1 = 1 + 0 + 0.6·5/6 = 1.5, μ2 = 0.5 + 0.4·1 + 0.6·7/12 = 1.25
    ((0.4, 0.0, 0.0), None, 0.1, 1.0, (5 / 6, 7 / 12, 0.0, 1.0, 1.5, 1.25, G1)),
    # planned paths d1 = 1.5 > d_MAX (a1 = 0), d2 = 0.24: a2 = 0.96/1.2 = 4/5
    #   h1 = (0.72 - 0.3)/0.7 = 3/5, h2 = (0.86 - 0.3)/0.7 = 4/5
    #   μ1 = 1 + 0.4·3/5 = 1.24, μ2 = 0.5 + 0.4·4/5 + 0.6·4/5 = 1.3  -> goto(2) wins
    ((0.0, 0.0, 0.0), {"p(1)": 1.5, "p(2)": 0.24}, 0.72, 0.86,
     (0.0, 4 / 5, 3 / 5, 4 / 5, 1.24, 1.3, G2)),
    # exactly at d_MAX: d1 = 1.2 -> a1 = 0; d2 = 0 -> a2 = 1; s_h = λ and s_h = 1
    #   μ1 = 1 + 0 + 0 = 1, μ2 = 0.5 + 0.4·1 + 0.6·1 = 1.5
    ((0.0, 0.0, 0.0), {"p(1)": 1.2, "p(2)": 0.0}, 0.3, 1.0,
     (0.0, 1.0, 0.0, 1.0, 1.0, 1.5, G2)),
]


def test_tick_table_d_max_1_2_lambda_0_3():
    sched: dict[int, tuple[float, float]] = {k: (row[2], row[3]) for k, row in enumerate(TABLE)}
    src = ScriptedIntention(
        {
            "p(1)": lambda t: sched[round(t)][0],
            "p(2)": lambda t: sched[round(t)][1],
        }
    )
    ex = Executive(_two_targets(balance=0.4), intention=src)
    for k, (ee, pl, _, _, (a1, a2, h1, h2, mu1, mu2, win)) in enumerate(TABLE):
        d = ex.tick(obs(k, ee, path_lengths=pl))
        v1, v2 = ex.view(G1), ex.view(G2)
        got = (v1.a, v2.a, v1.h, v2.h, v1.mu, v2.mu)
        assert got == pytest.approx((a1, a2, h1, h2, mu1, mu2), abs=1e-12), f"tick {k}"
        assert d.winners["arm"] == win, f"tick {k}"
        rec = ex.record()["nodes"]
        assert rec[G1]["mu"] == pytest.approx(mu1) and rec[G2]["mu"] == pytest.approx(mu2)


def test_d_max_comes_from_the_program_and_the_argument_overrides_it():
    # ee at the origin, d1 = 0.6: a1 = (d_MAX - 0.6)/d_MAX
    for d_max, a1 in ((1.2, 0.5), (0.8, 0.25), (2.0, 0.7), (0.3, 0.0)):
        ex = Executive(_two_targets(balance=0.0, d_max=d_max))
        ex.tick(obs(0, (0, 0, 0)))
        assert ex.view(G1).a == pytest.approx(a1), d_max
        assert ex.view(G1).mu == pytest.approx(1.0 + a1), d_max
    ex = Executive(_two_targets(balance=0.0, d_max=1.2), d_max=0.75)
    ex.tick(obs(0, (0, 0, 0)))
    assert ex.view(G1).a == pytest.approx(0.15 / 0.75)


def test_lambda_comes_from_the_program():
    # s_h = 0.65: h = (0.65 - λ)/(1 - λ)
    for lam, h in ((0.0, 0.65), (0.3, 0.5), (0.5, 0.3), (0.6, 0.125), (0.65, 0.0), (0.8, 0.0)):
        src = ScriptedIntention({"p(1)": [(0.0, 0.65)]})
        ex = Executive(_two_targets(balance=1.0, lam=lam), intention=src)
        ex.tick(obs(0, (0, 0, 0)))
        assert ex.view(G1).h == pytest.approx(h, abs=1e-12), lam
        assert ex.view(G1).mu == pytest.approx(1.0 + h, abs=1e-12), lam


def _tie_program(order: tuple[int, int], resources: tuple[str, ...]) -> Program:
    """Two behaviors of equal μ (same weight, equidistant targets) on ``resources``."""
    b = ProgramBuilder(T("root"))
    for r in resources:
        b.resource(r)
    b.target(T("p", 1), (0.3, 0.0, 0.0), 0.001, 0.002)
    b.target(T("p", 2), (0.0, 0.3, 0.0), 0.001, 0.002)
    for i in (1, 2):
        b.behavior(T("go", i), "reach", T("p", i), [resources[0]], cond(False))
    b.behavior(T("watch"), "hold", T("p", 1), list(resources[1:]) or [resources[0]], cond(False))
    subs = [(T("go", i), cond(True), 1.0) for i in order]
    # the third behavior only matters with two resources: it takes the second one and,
    # with weight 0.1, never beats the tied pair on the first
    subs.append((T("watch"), cond(True), 0.1))
    b.schema(T("root"), subs, cond(False))
    return b.build(balance=0.3, params={"lambda": 0.3, "d_max": 1.2})


@pytest.mark.parametrize("resources", [("arm",), ("arm", "gripper")], ids=["one", "two"])
@pytest.mark.parametrize("hysteresis", [0.0, 0.05])
def test_tie_goes_to_the_earliest_allocated_behavior(resources, hysteresis):
    for order in ((1, 2), (2, 1)):
        src = ScriptedIntention({"p(1)": [(0.0, 0.6)], "p(2)": [(0.0, 0.6)]})
        ex = Executive(_tie_program(order, resources), intention=src, hysteresis=hysteresis)
        d = ex.tick(obs(0, (0, 0, 0)))
        first, second = (f"root/go({i})" for i in order)
        assert ex.view(first).mu == ex.view(second).mu  # an exact tie
        assert d.winners["arm"] == first, order
        # the tie persists: the earliest allocated keeps winning tick after tick
        d = ex.tick(obs(1, (0, 0, 0)))
        assert d.winners["arm"] == first, order


# --- Eqs. 3-5 on one behavior, boundary cases pinned with @example ----------


def _one(lam: float, d_max: float, m_h: float, w: float, d: float, s: float) -> Executive:
    b = ProgramBuilder(T("root"))
    b.resource("arm")
    b.target(T("p"), (1.0, 0.0, 0.0), 0.0, 0.0)
    b.behavior(T("go"), "reach", T("p"), ["arm"], cond(False))
    b.schema(T("root"), [(T("go"), cond(True), w)], cond(False))
    prog = b.build(balance=m_h, params={"lambda": lam, "d_max": d_max})
    ex = Executive(prog, intention=ScriptedIntention({"p": [(0.0, s)]}))
    ex.tick(obs(0, (0, 0, 0), path_lengths={"p": d}))
    return ex


@settings(max_examples=60, deadline=None)
@given(
    lam=st.floats(0.0, 0.9),
    d_max=st.floats(0.3, 2.0),
    m_h=st.floats(0.0, 1.0),
    w=st.floats(0.0, 3.0),
    d=st.floats(0.0, 3.0),
    s=st.floats(0.0, 1.0),
)
@example(lam=0.0, d_max=1.2, m_h=0.5, w=1.0, d=0.0, s=0.0)  # λ = 0: h = s_h
@example(lam=0.3, d_max=1.2, m_h=0.5, w=1.0, d=1.2, s=0.3)  # d = d_MAX, s_h = λ: a = h = 0
@example(lam=0.3, d_max=1.2, m_h=0.5, w=1.0, d=1.2000001, s=0.2999999)  # just beyond both
@example(lam=0.3, d_max=0.3, m_h=1.0, w=1.0, d=0.0, s=1.0)  # m_h = 1, s_h = 1: h = 1
@example(lam=0.9, d_max=2.0, m_h=0.0, w=0.0, d=2.0, s=1.0)  # m_h = 0, weight 0
@example(lam=0.3, d_max=1.2, m_h=0.4, w=2.0, d=0.6, s=0.65)
def test_activation_is_eqs_1_3_4_5(lam, d_max, m_h, w, d, s):
    v = _one(lam, d_max, m_h, w, d, s).view("root/go")
    a = max(0.0, (d_max - d) / d_max)  # Eq. 4
    h = max(0.0, s - lam) / (1.0 - lam)  # Eq. 5
    assert v.t == pytest.approx(w)  # Eq. 1: t = w · μ_root, μ_root = 1
    assert v.a == pytest.approx(a, abs=1e-9)
    assert v.h == pytest.approx(h, abs=1e-9)
    assert v.mu == pytest.approx(w + m_h * h + (1.0 - m_h) * a, abs=1e-9)  # Eqs. 1, 3
    assert 0.0 <= v.a <= 1.0 and 0.0 <= v.h <= 1.0 + 1e-12
    assert math.isfinite(v.mu)

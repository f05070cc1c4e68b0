"""Contention (Eq. 2) as a pure function, against the equation and the documented rules."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.executive.contention import Contenders, contend
from hrcdsl.executive.gating import GuidanceLatch, drive_candidate, mode_allows
from hrcdsl.ltm import Mode, Primitive

RES = ("arm", "gripper", "base")


@st.composite
def arenas(draw: st.DrawFn):
    """Behaviors with few distinct μ values (so ties happen), needing 0-3 resources."""
    n_res = draw(st.integers(1, 3))
    resources = RES[:n_res]
    n = draw(st.integers(0, 12))
    needs = [
        tuple(draw(st.lists(st.sampled_from(resources), max_size=3))) for _ in range(n)
    ]
    mu = np.array([draw(st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0])) for _ in range(n)])
    competing = np.array([draw(st.booleans()) and bool(needs[b]) for b in range(n)], bool)
    return resources, needs, mu, competing


def equation(resources, needs, mu, competing):
    """Eq. 2 written out: argmax per resource, first allocated on ties, all-or-nothing."""
    leader = {}
    for r in resources:
        cands = [b for b in range(len(needs)) if competing[b] and r in needs[b]]
        if cands:
            best = max(mu[b] for b in cands)
            leader[r] = min(b for b in cands if mu[b] == best)
    return {r: b for r, b in leader.items() if all(leader.get(q) == b for q in needs[b])}


@settings(max_examples=300, deadline=None)
@given(arenas())
def test_contend_is_eq2(arena) -> None:
    resources, needs, mu, competing = arena
    layout = Contenders.build(resources, needs)
    got = contend(layout, mu, competing)
    assert got == equation(resources, needs, mu, competing)
    for r, b in got.items():  # a winner competes, needs r, and has the maximal μ for r
        assert competing[b] and r in needs[b]
        rivals = [c for c in layout.members[r].tolist() if competing[c]]
        assert mu[b] == max(mu[c] for c in rivals)
        assert all(mu[c] < mu[b] for c in rivals if c < b)  # ties: the earliest allocated


@settings(max_examples=200, deadline=None)
@given(arenas(), st.sampled_from([0.25, 0.5, 1.0]), st.data())
def test_hysteresis_keeps_the_incumbent_within_the_margin(arena, delta, data) -> None:
    resources, needs, mu, competing = arena
    layout = Contenders.build(resources, needs)
    prev = {}
    for r in resources:
        m = layout.members[r].tolist()
        if m and data.draw(st.booleans()):
            prev[r] = data.draw(st.sampled_from(m))
    got = contend(layout, mu, competing, previous=prev, hysteresis=delta)
    plain = equation(resources, needs, mu, competing)
    single = all(len(set(n)) <= 1 for n in needs)
    for r in resources:
        inc = prev.get(r, -1)
        rivals = [c for c in layout.members[r].tolist() if competing[c]]
        if not single or not rivals:
            continue
        best = max(mu[c] for c in rivals)
        if inc >= 0 and competing[inc] and mu[inc] + delta >= best:
            assert got.get(r) == inc
        else:
            assert got.get(r) == plain.get(r)


def test_single_resource_fast_path_matches_general_path() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(1, 30))
        needs = [("arm",) if rng.random() < 0.8 else () for _ in range(n)]
        mu = rng.integers(0, 4, n).astype(float)
        comp = np.array([bool(needs[b]) and rng.random() < 0.7 for b in range(n)])
        layout = Contenders.build(("arm",), needs)
        assert layout.single
        assert contend(layout, mu, comp) == contend(layout, mu, comp, single=False)


def test_multi_resource_leader_of_one_only_leaves_it_unheld() -> None:
    layout = Contenders.build(("arm", "gripper"), [("arm", "gripper"), ("gripper",)])
    got = contend(layout, np.array([2.0, 3.0]), np.array([True, True]))
    assert got == {"gripper": 1}  # behavior 0 leads arm but not gripper: arm has no winner


def test_drive_candidate_and_mode_gating() -> None:
    prims = [Primitive.MONITOR, Primitive.REACH, Primitive.FOLLOW]
    mu = np.array([5.0, 1.0, 2.0])
    assert drive_candidate({"arm": 0}, ("arm",), prims, mu) == -1
    assert drive_candidate({"a": 1, "b": 2}, ("a", "b"), prims, mu) == 2
    assert drive_candidate({"a": 1, "b": 0}, ("a", "b"), prims, mu) == 1
    never = lambda: pytest_fail()  # noqa: E731 - must not be asked outside guided reach
    assert mode_allows(Mode.PROACTIVE, Primitive.REACH, inside=False, guided=never)
    assert mode_allows(Mode.PASSIVE, Primitive.FOLLOW, inside=False, guided=never)
    assert not mode_allows(Mode.PASSIVE, Primitive.TAP, inside=False, guided=never)
    assert mode_allows(Mode.PASSIVE, Primitive.TAP, inside=True, guided=never)
    assert mode_allows(Mode.GUIDED, Primitive.TAP, inside=False, guided=never)
    assert not mode_allows(Mode.GUIDED, Primitive.REACH, inside=True, guided=lambda: False)


def pytest_fail() -> bool:
    raise AssertionError("guidance asked outside guided mode's reach")


def test_guidance_latch_force_held_then_latched_until_reset() -> None:
    g = GuidanceLatch(force=3.0, duration=0.25)
    push, rest = np.array([0.0, 4.0, 0.0]), np.zeros(3)
    assert not g.update(0.0, push, 0.0)
    assert not g.update(0.2, push, 0.0)
    assert g.update(0.3, push, 0.0)
    assert g.update(0.4, rest, 0.0)  # latched
    g.reset()
    assert not g.update(0.5, rest, 0.0)
    assert g.update(0.6, rest, 0.1)  # a positive human influence is guidance too

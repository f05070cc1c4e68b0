"""The simulated operator: determinism, pushing, saturation, letting the robot do it, order."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.errors import HrcError
from hrcdsl.sim.operator import OperatorParams, OperatorState, SimulatedOperator, resolve_order

TARGETS = {"a": np.array([0.4, 0.0, 0.0]), "b": np.array([0.4, 0.3, 0.0])}
DT = 1e-3


def point_mass_run(op, mass=5.0, damping=25.0, t_end=12.0):
    """Admittance-like point mass pushed by the operator; taps when the person waits at a target."""
    x, v, t, impulse, tapped = np.zeros(3), np.zeros(3), 0.0, 0.0, []
    forces = []
    for k in range(round(t_end / DT)):
        t = k * DT
        f = op.force(t, x, v)
        forces.append(f)
        impulse += float(np.linalg.norm(f)) * DT
        v = v + (f - damping * v) / mass * DT
        x = x + v * DT
        if op.target and np.linalg.norm(x - TARGETS[op.target]) < 0.02:
            tapped.append((op.target, t))
            op.notify_accomplished(op.target, t)
        if op.done:
            break
    return tapped, impulse, np.array(forces)


def test_brings_a_passive_mass_to_each_target_in_order_in_person_like_time():
    tapped, impulse, _ = point_mass_run(SimulatedOperator(TARGETS, ["a", "b"], seed=1))
    assert [k for k, _ in tapped] == ["a", "b"]
    t_a = tapped[0][1]
    assert 2.0 < t_a < 4.5  # ≈ 3 s per 0.4 m plus reaction delay
    assert 5.0 < impulse < 60.0


def test_same_seed_same_forces_other_seed_other_noise():
    _, i1, f1 = point_mass_run(SimulatedOperator(TARGETS, ["a", "b"], seed=5))
    _, i2, f2 = point_mass_run(SimulatedOperator(TARGETS, ["a", "b"], seed=5))
    _, _, f3 = point_mass_run(SimulatedOperator(TARGETS, ["a", "b"], seed=6))
    np.testing.assert_array_equal(f1, f2)
    assert i1 == i2
    n = min(len(f1), len(f3))
    assert not np.array_equal(f1[:n], f3[:n])


def test_waits_the_reaction_delay_then_pushes_toward_its_target():
    p = OperatorParams(reaction_delay=0.2, noise_std=0.0)
    op = SimulatedOperator(TARGETS, ["b"], params=p, seed=0)
    x, v = np.array([0.4, 0.0, 0.0]), np.zeros(3)
    assert np.all(op.force(0.0, x, v) == 0)
    assert np.all(op.force(0.17, x, v) == 0)  # 200 ms ± 20 ms
    assert op.state is OperatorState.REACTING
    op.force(0.25, x, v)  # the hand plan starts once the delay is over
    assert op.state is OperatorState.PUSHING
    f = op.force(1.5, x, v)  # mid-plan, end effector left behind
    assert op.state is OperatorState.PUSHING
    u = (TARGETS["b"] - x) / np.linalg.norm(TARGETS["b"] - x)
    assert float(f @ u) / np.linalg.norm(f) > 0.99
    assert np.linalg.norm(f) > 5.0


def test_force_saturates_at_max_force():
    p = OperatorParams(max_force=60.0, noise_std=2.0)
    op = SimulatedOperator({"far": np.array([1.0, 0.0, 0.0])}, ["far"], params=p, seed=0)
    x, v = np.zeros(3), np.zeros(3)
    norms = [np.linalg.norm(op.force(t, x, v)) for t in np.arange(0.0, 12.0, 0.01)]
    assert max(norms) == pytest.approx(60.0)
    assert norms[-1] == pytest.approx(60.0)  # held 1 m off a finished plan: 300 N/m·1 m > 60 N


def test_stops_pushing_while_the_robot_heads_its_way_and_resumes_when_it_turns_away():
    p = OperatorParams(noise_std=0.0)
    op = SimulatedOperator(TARGETS, ["a"], params=p, seed=0)
    x = np.zeros(3)
    toward = np.array([0.15, 0.0, 0.0])  # 0.15 m/s straight at the target
    op.force(0.0, x, np.zeros(3))
    for t in np.arange(0.0, 1.0, DT):  # robot moves on its own toward the target
        x = x + toward * DT
        f = op.force(t, x, toward)
    assert op.state is OperatorState.RELEASED
    assert np.all(f == 0)
    away = np.array([0.0, 0.15, 0.0])  # now it turns 90° away
    pushes = []
    for t in np.arange(1.0, 2.0, DT):
        x = x + away * DT
        pushes.append(op.force(t, x, away))
    first = next(i for i, f in enumerate(pushes) if np.any(f != 0))
    assert 0.13 <= first * DT <= 0.27  # the reaction delay before re-planning
    u = (TARGETS["a"] - x) / np.linalg.norm(TARGETS["a"] - x)
    assert float(pushes[-1] @ u) > 0


def test_lets_go_once_the_robot_drives_to_its_target_on_its_own_but_not_elsewhere():
    p = OperatorParams(noise_std=0.0, confirm_time=0.15)
    x, v = np.zeros(3), np.zeros(3)

    def pushing_operator():
        op = SimulatedOperator(TARGETS, ["a"], params=p, seed=0)
        op.force(0.0, x, v)
        op.force(0.3, x, v)
        assert op.state is OperatorState.PUSHING
        return op

    toward = np.array([0.1, 0.0, 0.0])
    op = pushing_operator()
    for t in np.arange(0.3, 1.0, DT):  # heading its way, but driving to the other target
        f = op.force(t, x, toward, robot_goal=TARGETS["b"])
    assert op.state is OperatorState.PUSHING and np.linalg.norm(f) > 0
    op = pushing_operator()
    released_at = None
    for t in np.arange(0.3, 1.0, DT):
        f = op.force(t, x, toward, robot_goal=TARGETS["a"])
        if released_at is None and op.state is OperatorState.RELEASED:
            released_at = t
    assert released_at is not None and released_at == pytest.approx(0.45, abs=2 * DT)
    assert np.all(f == 0)


def test_keeps_pushing_a_robot_it_moves_itself():
    """Motion the person causes is not 'heading on its own': no stop-and-go in passive mode."""
    _, _, forces = point_mass_run(SimulatedOperator(TARGETS, ["a"], params=OperatorParams(
        noise_std=0.0), seed=2), t_end=2.0)
    norms = np.linalg.norm(forces, axis=1)
    start = int(np.argmax(norms > 0))
    assert np.all(norms[start + 5 : start + 1500] > 0)


def test_lets_go_while_the_robot_taps():
    op = SimulatedOperator(TARGETS, ["a"], params=OperatorParams(noise_std=0.0), seed=0)
    x, v = np.zeros(3), np.zeros(3)
    op.force(0.0, x, v)
    op.force(0.25, x, v)
    assert np.linalg.norm(op.force(1.5, x, v)) > 0
    assert np.all(op.force(1.501, x, v, robot_tapping=True) == 0)
    assert op.state is OperatorState.RELEASED


def test_advances_only_when_its_own_target_is_accomplished():
    op = SimulatedOperator(TARGETS, ["a", "b"], seed=0)
    op.notify_accomplished("a", 1.0)
    assert op.target == "b" and op.state is OperatorState.REACTING
    op.notify_accomplished("a", 2.0)  # not the person's target: no change
    assert op.target == "b"
    op.notify_accomplished("b", 3.0)
    assert op.done and op.target is None
    assert np.all(op.force(4.0, np.zeros(3), np.zeros(3)) == 0)


KEYS = ["hole(1)", "hole(2)", "hole(3)", "hole(4)", "hole(5)"]


def test_resolve_order_indices_keys_and_default():
    assert resolve_order("1,3,5,2,4", KEYS) == ("hole(1)", "hole(3)", "hole(5)", "hole(2)",
                                                 "hole(4)")
    assert resolve_order("hole(2), hole(1)", KEYS) == ("hole(2)", "hole(1)")
    assert resolve_order([3, "hole(1)"], KEYS) == ("hole(3)", "hole(1)")
    default = resolve_order(None, KEYS, seed=4)
    assert sorted(default) == sorted(KEYS)
    assert default == resolve_order(None, KEYS, seed=4)


@pytest.mark.parametrize(
    ("spec", "match"),
    [("1,9", "out of range"), ("hole(7)", "unknown target"), ("", "empty"),
     ("0", "out of range")],
)
def test_resolve_order_errors(spec, match):
    with pytest.raises(HrcError, match=match):
        resolve_order(spec, KEYS)


def test_bad_params_are_refused():
    with pytest.raises(HrcError, match="stiffness"):
        OperatorParams(stiffness=-1.0)
    with pytest.raises(HrcError, match="heading"):
        OperatorParams(heading_on=0.5, heading_off=0.9)
    with pytest.raises(HrcError, match="unknown"):
        SimulatedOperator(TARGETS, ["zzz"])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_sampled_people_are_in_the_literature_ranges(seed):
    p = OperatorParams.sample(np.random.default_rng(seed))
    assert 200 <= p.stiffness <= 400 and 10 <= p.damping <= 20
    assert 0.15 <= p.reaction_delay <= 0.25 and 50 <= p.max_force <= 70
    assert 2.5 <= p.plan_time <= 3.5
    assert p == OperatorParams.sample(np.random.default_rng(seed))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(0, 20),
)
def test_force_is_always_finite_and_bounded(xs, vs, t):
    op = SimulatedOperator(TARGETS, ["a", "b"], seed=1)
    f = op.force(t, np.array(xs), np.array(vs))
    assert np.all(np.isfinite(f)) and np.linalg.norm(f) <= op.params.max_force + 1e-9
    assert not math.isnan(float(np.sum(f)))


def test_a_target_tapped_out_of_order_is_skipped_not_pushed_toward_forever():
    targets = {**TARGETS, "c": np.array([0.4, -0.3, 0.0])}
    op = SimulatedOperator(targets, ["a", "b", "c"], seed=1)
    assert op.target == "a"
    op.notify_accomplished("b", 1.0)  # the robot tapped b before the person wanted it
    assert op.target == "a"
    op.notify_accomplished("a", 2.0)
    assert op.target == "c"
    op.notify_accomplished("c", 3.0)
    assert op.done


def test_a_new_hand_plan_starts_at_the_moving_end_effector_and_ends_at_rest_on_the_target():
    """The hand holds the end effector, so a plan starts from its position *and velocity*."""
    p = OperatorParams(noise_std=0.0, reaction_delay=0.2, plan_time=3.0)
    op = SimulatedOperator(TARGETS, ["b"], params=p, seed=0)
    v = np.array([0.12, 0.0, 0.0])  # the robot drives along +x, away from b's direction
    x = np.zeros(3)
    forces, states = [], []
    for t in np.arange(0.0, 1.0, DT):
        forces.append(op.force(t, x, v, robot_goal=TARGETS["a"]))
        states.append(op.state)
        x = x + v * DT
    start = states.index(OperatorState.PUSHING)  # the call that started the plan
    assert 0.17 <= start * DT <= 0.23  # after the reaction delay
    assert np.linalg.norm(forces[start]) < 1e-9  # no jolt: hand and robot move together
    f = forces[start + 600]  # 0.6 s into the plan it pushes towards b, not back against v
    u = TARGETS["b"] / np.linalg.norm(TARGETS["b"])
    assert np.linalg.norm(f) > 2.0 and float(f @ u) > 0.7 * np.linalg.norm(f)
    assert float(f @ v) >= 0.0
    # the quintic meets its boundary conditions: at the plan's end the hand rests on b
    t_end = op._plan_t0 + op._plan_T
    x_off = TARGETS["b"] + np.array([0.05, 0.0, 0.0])  # the robot held 5 cm off b
    f = op.force(t_end + 0.5, x_off, np.zeros(3), robot_goal=None)
    np.testing.assert_allclose(f, p.stiffness * (TARGETS["b"] - x_off), atol=1e-9)


def test_the_quintic_profiles_meet_their_boundary_conditions():
    from hrcdsl.sim.operator import _minjerk

    assert _minjerk(0.0) == (0.0, 0.0, 0.0, 1.0)
    assert _minjerk(1.0) == (1.0, 0.0, 0.0, 0.0)
    h = 1e-6
    for tau in np.linspace(0.05, 0.95, 7):
        s, ds, q, dq = _minjerk(tau)
        s2, _, q2, _ = _minjerk(tau + h)
        assert (s2 - s) / h == pytest.approx(ds, abs=1e-4)
        assert (q2 - q) / h == pytest.approx(dq, abs=1e-4)


def test_a_robot_heading_their_way_to_another_target_is_not_left_alone():
    """The person sees where the robot drives: heading roughly their way is not enough."""
    p = OperatorParams(noise_std=0.0, reaction_delay=0.2)
    near_a = np.array([0.4, 0.05, 0.0])  # another target 7° off a, seen from the origin
    toward = np.array([0.1, 0.0, 0.0])
    for goal, want in ((TARGETS["a"], OperatorState.RELEASED), (near_a, OperatorState.PUSHING)):
        op = SimulatedOperator(TARGETS, ["a"], params=p, seed=0)
        x = np.zeros(3)
        for t in np.arange(0.0, 0.5, DT):
            op.force(t, x, toward, robot_goal=goal)
            x = x + toward * DT
        assert op.state is want, goal
    # once let go, a robot that switches to the other target gets corrected again
    op = SimulatedOperator(TARGETS, ["a"], params=p, seed=0)
    x = np.zeros(3)
    for t in np.arange(0.0, 0.5, DT):
        op.force(t, x, toward, robot_goal=TARGETS["a"])
        x = x + toward * DT
    assert op.state is OperatorState.RELEASED
    for t in np.arange(0.5, 1.0, DT):
        op.force(t, x, toward, robot_goal=near_a)
        x = x + toward * DT
    assert op.state is OperatorState.PUSHING


def test_an_order_may_visit_a_target_again():
    """A pick-and-place person: object, basket, object, basket (each finish counts once)."""
    keys = ["object(1)", "object(2)", "basket"]
    order = resolve_order("1,3,2,3", keys)
    assert order == ("object(1)", "basket", "object(2)", "basket")
    targets = {"object(1)": np.zeros(3), "object(2)": np.ones(3), "basket": np.full(3, 2.0)}
    op = SimulatedOperator(targets, order, seed=0)
    seen = []
    for i, key in enumerate(["object(1)", "basket", "object(2)", "basket"]):
        seen.append(op.target)
        op.notify_accomplished(key, float(i))
    assert seen == list(order) and op.done
    # a basket finished out of order is credited to the next basket entry only
    op = SimulatedOperator(targets, order, seed=0)
    op.notify_accomplished("basket", 0.0)  # too early: remembered
    op.notify_accomplished("object(1)", 1.0)  # the person's first: skips the credited basket
    assert op.target == "object(2)"
    op.notify_accomplished("object(2)", 2.0)
    assert op.target == "basket" and not op.done
    op.notify_accomplished("basket", 3.0)
    assert op.done

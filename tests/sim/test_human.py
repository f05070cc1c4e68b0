"""The motor-control operator (hrcdsl.sim.human): Fitts, minimum jerk, reaction times, yields."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.errors import HrcError
from hrcdsl.executive import Drive
from hrcdsl.ltm import Primitive
from hrcdsl.runner import YIELD_COS, YIELD_FORCE, YIELD_TIME, YieldGuard
from hrcdsl.sim.human import (
    EFFECTIVE_WIDTH,
    MINJERK_PEAK_RATIO,
    HumanParams,
    MotorOperator,
    fitts_id,
    fitts_time,
    make_operator,
    minjerk_duration,
    reaction_time,
)
from hrcdsl.sim.operator import OperatorParams, SimulatedOperator, _minjerk

DT = 1e-3
TARGETS = {"a": np.array([0.5, 0.25, 0.2]), "b": np.array([0.5, -0.25, 0.2])}


# --- the laws ------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(st.floats(0.05, 1.0), st.floats(0.005, 0.05), st.floats(0.0, 0.5), st.floats(0.05, 8.0))
def test_fitts_time_is_linear_in_the_index_of_difficulty(d, w, a, b):
    assert fitts_id(d, w) == pytest.approx(max(0.0, math.log2(2 * d / w)))
    assert fitts_time(d, w, a, b) == pytest.approx(a + b * fitts_id(d, w))
    if 2 * d > w:  # doubling the distance (or halving the width) adds one bit: b seconds
        assert fitts_time(2 * d, w, a, b) - fitts_time(d, w, a, b) == pytest.approx(b)
        assert fitts_time(d, w / 2, a, b) - fitts_time(d, w, a, b) == pytest.approx(b)


def test_fitts_id_of_a_movement_that_starts_inside_the_target_is_zero():
    assert fitts_id(0.01, 0.04) == 0.0 and fitts_id(0.0, 0.04) == 0.0
    assert fitts_id(0.27, 0.04) == pytest.approx(math.log2(13.5))
    with pytest.raises(HrcError, match="width"):
        fitts_id(0.1, 0.0)


def test_minimum_jerk_peak_speed_is_1_875_times_the_mean_speed():
    taus = np.linspace(0.0, 1.0, 100001)
    peak = max(_minjerk(float(t))[1] for t in taus)  # ds/dτ: speed × T / D
    assert peak == pytest.approx(1.875, abs=1e-6) == MINJERK_PEAK_RATIO
    assert _minjerk(0.5)[1] == pytest.approx(1.875)  # at mid-movement


def test_a_movement_is_as_slow_as_fitts_says_but_never_faster_than_the_peak_speed():
    # far and coarse: the peak speed binds; near and precise: Fitts binds
    assert minjerk_duration(0.5, 0.5, 0.0, 0.1, 0.2) == pytest.approx(1.875 * 0.5 / 0.2)
    assert minjerk_duration(0.2, 0.004, 0.1, 2.0, 0.2) == pytest.approx(0.1 + 2.0 * math.log2(100))


def test_reaction_times_are_deterministic_by_seed_with_the_given_mean_and_spread():
    draw = [reaction_time(np.random.default_rng(7), 0.25, 0.25) for _ in range(3)]
    assert draw[0] == draw[1] == draw[2]
    rng = np.random.default_rng(1)
    rts = np.array([reaction_time(rng, 0.25, 0.25) for _ in range(20000)])
    assert rts.min() > 0
    assert rts.mean() == pytest.approx(0.25, rel=0.02)
    assert rts.std() / rts.mean() == pytest.approx(0.25, rel=0.05)
    assert np.median(rts) < rts.mean()  # right-skewed, as measured reaction times are
    other = np.array([reaction_time(np.random.default_rng(2), 0.25, 0.25) for _ in range(5)])
    assert not np.array_equal(other, rts[:5])
    assert reaction_time(rng, 0.3, 0.0) == 0.3


def test_people_are_sampled_deterministically_within_their_ranges():
    a = [HumanParams.sample(np.random.default_rng(s)) for s in range(200)]
    assert a[:5] == [HumanParams.sample(np.random.default_rng(s)) for s in range(5)]
    rts = np.array([p.reaction_delay for p in a])
    assert rts.min() >= 0.15 and rts.max() <= 0.40 and 0.22 < rts.mean() < 0.28
    for p in a:
        assert p.plan_time == pytest.approx(fitts_time(0.4, 0.04, p.fitts_a, p.fitts_b))
        assert 0.12 <= p.peak_speed <= 0.25  # below the robots' 0.25 m/s Cartesian limit


def test_bad_motor_parameters_are_refused():
    with pytest.raises(HrcError, match="fitts_b"):
        HumanParams(fitts_b=-1.0)
    with pytest.raises(HrcError, match="peak_speed"):
        HumanParams(peak_speed=0.0)
    for duty in (0.0, -0.1, 1.5, math.nan):
        with pytest.raises(HrcError, match="homing_duty"):
            HumanParams(homing_duty=duty)
    with pytest.raises(HrcError, match="correction_period"):
        HumanParams(correction_period=0.0)


def test_make_operator_picks_the_model_from_the_parameters():
    assert type(make_operator(TARGETS, ["a"], OperatorParams(), 0, {})) is SimulatedOperator
    assert type(make_operator(TARGETS, ["a"], HumanParams(), 0, {})) is MotorOperator


# --- the person in a closed loop with an admittance ------------------------------------


def admittance_run(op, x0, mass=5.0, damping=25.0, t_end=60.0, radius=0.02):
    """A point-mass admittance (the robots' 5 kg, 25 N·s/m) pushed by ``op`` until it taps."""
    x, v = np.array(x0, dtype=float), np.zeros(3)
    for k in range(round(t_end / DT)):
        t = k * DT
        f = op.force(t, x, v)
        v = v + (f - damping * v) / mass * DT
        x = x + v * DT
        if op.target and np.linalg.norm(x - TARGETS[op.target]) < radius:
            op.notify_accomplished(op.target, t)
            return t
    return math.inf


def deadband_run(op, x0, deadband=1.5, t_end=40.0, radius=0.02):
    """As :func:`admittance_run` through the robots' 1.5 N force deadband; (tap time, forces)."""
    x, v = np.array(x0, dtype=float), np.zeros(3)
    forces = []
    for k in range(round(t_end / DT)):
        t = k * DT
        f = op.force(t, x, v)
        forces.append(f)
        n = float(np.linalg.norm(f))
        fe = f * (max(n - deadband, 0.0) / n) if n > 0 else f
        v = v + (fe - 25.0 * v) / 5.0 * DT
        x = x + v * DT
        if np.linalg.norm(x - TARGETS["a"]) < radius:
            return t, np.array(forces)
    return math.inf, np.array(forces)


def test_homing_in_is_intermittent_and_takes_fitts_time_with_less_effort():
    """Pushes for ``homing_duty`` of every correction cycle, looks (no force) for the rest.

    The plan's clock stops while the person looks, so the tool still arrives in
    Fitts' time; the effort against the deadband is paid only while pushing.
    """
    x0 = TARGETS["a"] - np.array([0.039, 0.0, 0.0])  # within the homing zone: all homing-in
    runs = {}
    for duty in (1.0, 0.6):
        p = HumanParams(noise_std=0.0, reaction_cv=0.0, fitts_b=5.0, homing_duty=duty)
        op = MotorOperator(TARGETS, ["a"], p, seed=2, radii={"a": 0.02})
        op._scatter = lambda: np.zeros(3)  # aim at the centre
        runs[duty] = (deadband_run(op, x0), p)
    (t1, f1), _ = runs[1.0]
    (t6, f6), p6 = runs[0.6]
    assert math.isfinite(t1) and math.isfinite(t6)
    assert abs(t6 - t1) < 0.1 * t1  # the same Fitts time, pauses included
    start = round(p6.reaction_delay / DT) + 2
    cycle = round(p6.correction_period / DT)
    n = (round(t6 / DT) - start) // cycle
    assert n >= 2
    zero = np.linalg.norm(f6[start:start + n * cycle], axis=1) == 0.0
    per_cycle = zero.reshape(n, cycle).mean(axis=1)
    assert np.allclose(per_cycle, 1 - p6.homing_duty, atol=0.01), per_cycle
    assert not np.any(np.linalg.norm(f1[start:round(t1 / DT) - 1], axis=1) == 0.0)
    effort = {d: float(np.linalg.norm(f, axis=1).sum() * DT) for d, f in ((1.0, f1), (0.6, f6))}
    assert effort[0.6] < 0.8 * effort[1.0], effort


def test_positioning_time_grows_with_the_index_of_difficulty_as_fitts_law_says():
    p = HumanParams(noise_std=0.0, reaction_cv=0.0, fitts_b=2.0)
    times = {}
    for d in (0.05, 0.1, 0.2, 0.4):
        op = MotorOperator(TARGETS, ["a"], p, seed=3, radii={"a": 0.02})
        times[d] = admittance_run(op, TARGETS["a"] - np.array([d, 0.0, 0.0]))
    for d, t in times.items():  # the tool enters the radius before the movement ends at rest
        assert t <= p.reaction_delay + fitts_time(d, 0.04, p.fitts_a, p.fitts_b) + 0.5, d
    ts = [times[d] for d in (0.05, 0.1, 0.2, 0.4)]
    assert ts == sorted(ts) and ts[-1] - ts[0] > 2.0  # 3 bits more, 2 s/bit


def test_a_robot_that_brought_the_tool_close_leaves_the_person_little_to_do():
    p = HumanParams(noise_std=0.0, reaction_cv=0.0)
    far = admittance_run(MotorOperator(TARGETS, ["a"], p, seed=1, radii={"a": 0.02}),
                         TARGETS["a"] - np.array([0.3, 0.0, 0.0]))
    near = admittance_run(MotorOperator(TARGETS, ["a"], p, seed=1, radii={"a": 0.02}),
                          TARGETS["a"] - np.array([0.025, 0.0, 0.0]))
    assert near < 1.5 and 3 * near < far


def test_a_missed_positioning_is_corrected_after_a_reaction_time():
    p = HumanParams(noise_std=0.0, reaction_cv=0.0)
    op = MotorOperator(TARGETS, ["a"], p, seed=0, radii={"a": 0.02})
    op._scatter = lambda: np.array([-1.0, 0.0, 0.0]) * (0.05 * EFFECTIVE_WIDTH / 0.04)  # short
    t = admittance_run(op, TARGETS["a"] - np.array([0.2, 0.0, 0.0]), t_end=3 * p.plan_time)
    assert op.corrections >= 1 and math.isinf(t)  # always aiming 5 cm short: it keeps correcting


def test_the_same_seed_gives_the_same_person_and_another_seed_another():
    p = HumanParams()
    f = []
    for seed in (4, 4, 5):
        op = MotorOperator(TARGETS, ["a", "b"], p, seed=seed, radii={"a": 0.02, "b": 0.02})
        f.append(admittance_run(op, [0.55, 0.0, 0.35]))
    assert f[0] == f[1] != f[2]


# --- never held against the robot beyond the documented bound -----------------------


def robot_fight(order_seed, wrong_speed, stiffness, t_end=3.0):
    """A robot that drives at ``wrong_speed`` m/s to the wrong hole, the person wanting the other.

    Returns the longest time (s) the person's force was ≥ YIELD_FORCE at more than 60° from
    the robot's heading while the robot kept driving (YieldGuard filtering every 10 ms), and
    how often the robot yielded.
    """
    p = HumanParams(stiffness=stiffness, noise_std=0.3)
    op = MotorOperator(TARGETS, ["a"], p, seed=order_seed, radii={"a": 0.02, "b": 0.02})
    guard = YieldGuard(YIELD_FORCE, YIELD_TIME)
    drive = Drive("tapping/approach(b)", Primitive.REACH, "b", TARGETS["b"])
    x, v, xd = np.array([0.5, 0.0, 0.2]), np.zeros(3), np.array([0.5, 0.0, 0.2])
    active: Drive | None = drive
    f = np.zeros(3)
    longest, since = 0.0, None
    for k in range(round(t_end / DT)):
        t = k * DT
        if k % 10 == 0:
            active = guard.filter(t, drive, f, x, TARGETS["b"])
        goal = TARGETS["b"] if active is not None else None
        f = op.force(t, x, v, robot_goal=goal)
        fa = np.zeros(3)
        if active is not None:  # Eq. 7-like tracking of a reference moving to the wrong hole
            u = TARGETS["b"] - xd
            n = np.linalg.norm(u)
            vd = wrong_speed * u / n if n > 1e-3 else np.zeros(3)
            xd = xd + vd * DT
            fa = 400.0 * (xd - x) + 40.0 * (vd - v)
        else:
            xd = x.copy()
        v = v + (f + fa - 25.0 * v) / 5.0 * DT
        x = x + v * DT
        u = TARGETS["b"] - x
        fn = np.linalg.norm(f)
        against = (active is not None and fn >= YIELD_FORCE
                   and float(f @ u) < YIELD_COS * fn * np.linalg.norm(u))
        if against:
            since = t if since is None else since
            longest = max(longest, t - since)
        else:
            since = None
        if op.done or np.linalg.norm(x - TARGETS["a"]) < 0.02:
            break
    return longest, guard.count


def test_the_person_pushes_against_a_robot_going_the_wrong_way_and_it_yields():
    longest, yields = robot_fight(0, 0.12, 300.0)
    assert yields >= 1 and longest > 0.4  # a real fight, cut short by the guard


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 1000), st.floats(0.05, 0.25), st.floats(150.0, 600.0))
def test_the_person_never_holds_the_yield_bound_against_the_robot_longer_than_documented(
        seed, speed, stiffness):
    # the bound is YIELD_TIME plus the guard's sampling: it sees the force once per executive
    # period (10 ms), and the 1 kHz force measured here may cross the bound up to a period
    # before the sample the guard sees does (two periods in all)
    longest, _ = robot_fight(seed, speed, stiffness)
    assert longest <= YIELD_TIME + 0.02


def test_the_guard_measures_the_longest_push_held_against_the_robot():
    guard = YieldGuard(YIELD_FORCE, YIELD_TIME)
    drive = Drive("approach(b)", Primitive.REACH, "b", TARGETS["b"])
    x = np.array([0.5, 0.0, 0.2])
    back = 12.0 * (x - TARGETS["b"]) / np.linalg.norm(x - TARGETS["b"])
    for k in range(31):  # 0.3 s against it, then let go
        assert guard.filter(k * 0.01, drive, back, x, TARGETS["b"]) is drive
    guard.filter(0.31, drive, np.zeros(3), x, TARGETS["b"])
    assert guard.longest == pytest.approx(0.3)
    k = 100
    while guard.filter(k * 0.01, drive, back, x, TARGETS["b"]) is not None:
        k += 1
    assert guard.longest == pytest.approx(YIELD_TIME) and guard.count == 1

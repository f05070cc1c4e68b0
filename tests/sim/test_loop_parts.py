"""The closed loop's pieces, one job each: drive tracker, stop latch, hand, tally, trace."""

import io
import json

import numpy as np
import pytest

from hrcdsl.control.primitives import PrimitiveRunner
from hrcdsl.control.safety import Event
from hrcdsl.control.trajectory import TargetPaths
from hrcdsl.executive import Drive
from hrcdsl.executive.programs import tapping_program
from hrcdsl.ltm import Primitive
from hrcdsl.runner import (
    DriveTracker,
    OperatorHand,
    RunHeader,
    StopLatch,
    Tally,
    TraceWriter,
)

PROGRAM = tapping_program()
TARGETS = {k: np.asarray(t.position, dtype=float) for k, t in PROGRAM.targets.items()}
X0 = np.array([0.55, -0.25, 0.35])


def _tracker():
    paths = TargetPaths(TARGETS, 5)
    paths.update(X0)
    return DriveTracker(PROGRAM, paths, PrimitiveRunner(speed=0.12), 0.12), paths


def _drive(i, prim=Primitive.REACH, node=None):
    key = f"hole({i})"
    return Drive(node or f"n{i}", prim, key, TARGETS[key])


def test_a_new_drive_starts_a_primitive_and_becomes_the_targets_path():
    tr, paths = _tracker()
    assert tr.reference(0.0) is None  # nothing driven: fully compliant
    wrong = tr.follow(_drive(2), 0.0, X0, operator_target="hole(2)")
    assert not wrong and tr.target == "hole(2)" and tr.primitive == Primitive.REACH
    x_d, _ = tr.reference(0.0)
    assert x_d == pytest.approx(X0)
    assert paths.polylines["hole(2)"][0] == pytest.approx(X0)
    assert tr.goal() == pytest.approx(TARGETS["hole(2)"])


def test_a_drive_elsewhere_than_the_persons_target_is_a_wrong_approach():
    tr, _ = _tracker()
    assert tr.follow(_drive(1), 0.0, X0, operator_target="hole(4)")
    assert not tr.follow(_drive(1), 0.01, X0, operator_target="hole(4)")  # same drive: counted once


def test_a_finished_reach_is_reported_until_the_drive_changes():
    tr, _ = _tracker()
    goal = TARGETS["hole(3)"]
    tr.follow(_drive(3), 0.0, X0, None)
    assert tr.done_nodes == frozenset()
    tr.follow(_drive(3), 60.0, goal, None)  # long after the path's end
    assert tr.done_nodes == {"n3"}
    tr.follow(_drive(4), 60.01, goal, None)
    assert tr.done_nodes == frozenset()


def test_no_drive_or_follow_stops_the_primitive():
    tr, _ = _tracker()
    tr.follow(_drive(1), 0.0, X0, None)
    tr.follow(None, 0.01, X0, None)
    assert tr.reference(0.01) is None and tr.target is None
    tr.follow(Drive("f", Primitive.FOLLOW, None, None), 0.02, X0, None)
    assert tr.reference(0.02) is None


def test_tap_at_the_persons_target():
    tr, _ = _tracker()
    tr.follow(_drive(5, Primitive.TAP), 0.0, X0, None)
    assert tr.taps("hole(5)") and not tr.taps("hole(1)") and not tr.taps(None)


def test_halt_drops_the_primitive_and_the_next_tick_restarts_it():
    tr, _ = _tracker()
    tr.follow(_drive(1), 0.0, X0, None)
    tr.halt()
    assert tr.reference(0.1) is None and tr.goal() is None
    tr.follow(_drive(1), 0.2, X0, None)
    assert tr.reference(0.2) is not None


def test_the_stop_latch_clears_after_a_quiet_spell():
    latch = StopLatch(clear_force=2.0, clear_time=1.0)
    quiet, loud = np.array([0.5, 0.0, 0.0]), np.array([5.0, 0.0, 0.0])
    assert not latch.should_clear(0.0, quiet)
    assert not latch.should_clear(0.9, quiet)
    assert not latch.should_clear(0.95, loud)  # a push restarts the spell
    assert not latch.should_clear(1.0, quiet)
    assert not latch.should_clear(1.99, np.array([np.nan, 0.0, 0.0]))  # unreadable: not quiet
    assert not latch.should_clear(2.0, quiet)
    assert latch.should_clear(3.0, quiet)
    assert latch.quiet_since is None


class _Injector:
    def __init__(self):
        self.applied = []

    def apply_external_force(self, force):
        self.applied.append(np.array(force))


def test_the_hand_integrates_effort_and_drops_a_non_finite_force():
    inj = _Injector()
    hand = OperatorHand(inj, dt=0.001)
    hand.apply(np.array([3.0, 4.0, 0.0]))
    assert hand.effort == pytest.approx(0.005) and not hand.sensor_bad
    hand.apply(np.array([np.nan, 0.0, 0.0]))
    assert hand.sensor_bad and inj.applied[-1] == pytest.approx(np.zeros(3))
    assert hand.effort == pytest.approx(0.005)
    OperatorHand(None, 0.001).apply(np.ones(3))  # a real robot: nothing to apply


def test_the_tally_builds_the_run_result():
    tally = Tally()
    tally.finish("n1", "hole(1)")
    tally.event(Event(0.5, "protective_stop", "stopped"))
    tally.event(Event(0.7, "fault", "nan"))
    tally.event(Event(0.8, "speed_limit", "slow"))
    tally.ticks, tally.wrong = 7, 1
    header = RunHeader("guided", 0.4, "none", "iiwa", ("hole(1)", "hole(2)"))
    r = tally.result(header, accomplished=False, sim_time=2.0, effort=1.5, wall_time=1.0)
    assert r.order == ("hole(1)",) and r.operator_order == ("hole(1)", "hole(2)")
    assert (r.protective_stops, r.faults, r.wrong_approaches, r.ticks) == (1, 1, 1, 7)
    assert len(r.events) == 3 and r.mode == "guided" and r.realtime_factor == 2.0
    assert not r.in_operator_order
    assert "n1" in tally.finished_nodes


def test_the_trace_writer_adds_the_robot_side():
    fh = io.StringIO()
    TraceWriter(fh).write({"tick": 3, "s": frozenset({"a"})}, np.array([0.1234567, 0.0, 1.0]),
                          np.array([0.123456, 0.0, 0.0]))
    rec = json.loads(fh.getvalue())
    assert rec == {"tick": 3, "s": ["a"], "ee_position": [0.123457, 0.0, 1.0],
                   "human_force": [0.1235, 0.0, 0.0]}


def _guarded(guard, t, drive, f, x=X0, goal=None):
    goal = TARGETS["hole(1)"] if goal is None else goal
    return guard.filter(t, drive, np.asarray(f, dtype=float), x, goal)


def test_a_sustained_push_against_the_robot_makes_it_yield_then_let_go_resumes():
    from hrcdsl.runner import YieldGuard

    guard = YieldGuard(force=10.0, time=0.5)
    d = _drive(1)
    away = -(TARGETS["hole(1)"] - X0)
    away = 12.0 * away / np.linalg.norm(away)  # 12 N straight back
    t = 0.0
    while t < 0.49:
        assert _guarded(guard, t, d, away) is d
        t += 0.01
    assert _guarded(guard, 0.5, d, away) is None and guard.yielding and guard.count == 1
    assert guard.events[-1].kind == "yield"
    assert _guarded(guard, 0.6, d, np.zeros(3)) is None  # let go: still yielding for 0.3 s
    assert _guarded(guard, 0.85, d, np.zeros(3)) is None
    assert _guarded(guard, 0.9, d, np.zeros(3)) is d and not guard.yielding
    assert guard.events[-1].kind == "yield_end" and "let go" in guard.events[-1].message


def test_a_push_along_the_robots_motion_or_a_weak_one_never_yields():
    from hrcdsl.runner import YieldGuard

    guard = YieldGuard(force=10.0, time=0.5)
    d = _drive(1)
    along = 30.0 * (TARGETS["hole(1)"] - X0) / np.linalg.norm(TARGETS["hole(1)"] - X0)
    for k in range(200):
        assert _guarded(guard, k * 0.01, d, along) is d
        assert _guarded(guard, k * 0.01 + 0.005, d, [0.0, 0.0, 9.0]) is d  # sideways, 9 N
    assert guard.count == 0


def test_a_yield_ends_when_the_executive_drives_another_behavior():
    from hrcdsl.runner import YieldGuard

    guard = YieldGuard(force=10.0, time=0.0)
    assert _guarded(guard, 0.0, _drive(1), [0.0, 0.0, 20.0]) is None
    other = _drive(4, node="n4")
    assert _guarded(guard, 0.01, other, [0.0, 0.0, 20.0]) is other
    assert not guard.yielding and "now drives n4" in guard.events[-1].message

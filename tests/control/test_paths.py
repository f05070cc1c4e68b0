"""Kept target paths (Eq. 4's d(i)) and the reference's time warp along the robot's path."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.control.trajectory import MinJerkPath, ReferenceWarp, TargetPaths


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(0.1, 5.0))
def test_time_at_inverts_the_time_law(s, duration):
    p = MinJerkPath((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), duration=duration)
    assert p.profile(p.time_at(s))[0] == pytest.approx(s, abs=1e-4)


def test_time_at_clamps_outside_the_unit_interval():
    p = MinJerkPath((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), duration=2.0)
    assert p.time_at(-0.5) == 0.0 and p.time_at(1.5) == 2.0


def _paths():
    goals = {"a": np.array([0.5, 0.0, 0.3]), "b": np.array([0.5, 0.2, 0.3])}
    return TargetPaths(goals, n_points=5)


def test_paths_are_planned_from_the_first_position_and_kept():
    tp = _paths()
    x0 = np.array([0.3, 0.0, 0.3])
    d = tp.update(x0)
    assert d == pytest.approx({"a": 0.2, "b": float(np.hypot(0.2, 0.2))})
    assert tp.polylines["a"].shape == (5, 3)
    # 5 cm sideways off the kept path to a, half-way along: 5 cm back plus 10 cm to go
    d = tp.update(np.array([0.4, 0.05, 0.3]))
    assert d["a"] == pytest.approx(0.05 + 0.1)


def test_clear_replans_from_where_the_end_effector_is():
    tp = _paths()
    tp.update(np.array([0.3, 0.0, 0.3]))
    tp.clear()
    assert tp.polylines == {}
    assert tp.update(np.array([0.5, 0.1, 0.3])) == pytest.approx({"a": 0.1, "b": 0.1})


def test_set_keeps_the_robots_own_path():
    tp = _paths()
    tp.update(np.array([0.3, 0.0, 0.3]))
    tp.set("b", MinJerkPath((0.5, 0.0, 0.3), (0.5, 0.2, 0.3)))
    assert tp.update(np.array([0.5, 0.05, 0.3]))["b"] == pytest.approx(0.15)


def _warp():
    path = MinJerkPath((0.0, 0.0, 0.0), (0.2, 0.0, 0.0), duration=2.0)
    return path, ReferenceWarp(path, t0=0.0, lead=0.03)


def test_a_push_ahead_makes_the_reference_skip_to_the_hand():
    path, w = _warp()
    w.update(0.5, np.array([0.15, 0.0, 0.0]))  # reference is at ~10 % of the path
    assert not w.waiting
    assert path.sample(0.5 + w.advance)[0][0] == pytest.approx(0.15, abs=1e-3)


def test_a_hand_holding_back_makes_the_reference_wait_just_ahead():
    path, w = _warp()
    w.update(1.5, np.array([0.02, 0.0, 0.0]))  # reference at ~90 %, hand at 10 %
    assert w.waiting
    assert path.sample(1.5 + w.advance)[0][0] == pytest.approx(0.05, abs=1e-3)


def test_near_the_reference_nothing_is_warped():
    path, w = _warp()
    x_ref = path.sample(1.0)[0]
    w.update(1.0, x_ref - np.array([0.01, 0.0, 0.0]))
    assert w.advance == 0.0 and not w.waiting


def test_without_a_path_nothing_is_warped():
    w = ReferenceWarp()
    w.update(1.0, np.zeros(3))
    assert w.advance == 0.0 and not w.waiting

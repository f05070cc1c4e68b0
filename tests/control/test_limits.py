"""Limits on what is actually sent, and a protective stop a dip cannot fool (issue 15).

Every test runs the controller on the real pybullet arm (tests/control/limits_support.py)
and checks each tick's command with its own arithmetic against the robot file's limits:
joint position, velocity and acceleration, the end-effector speed that the command
implies (FK of consecutive commands) and the workspace. The measured pybullet state is
held to the tracking tolerances documented in docs/control.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.control.limits_support import DT, closed_loop, robot, violations

TRACK_POS = 0.005  # m: ‖FK(q_measured) − FK(q_cmd)‖ (docs/control.md)
TRACK_SPEED = 1.25  # × cartesian_speed_limit: the measured end-effector speed
TRACK_JOINT = 1.25  # × dq_max: the measured joint speeds


def measured_ok(rec) -> list[str]:
    cfg = rec.cfg
    xm = np.array(rec.x_meas)
    xc = np.array(rec.x_cmd)
    bad = []
    err = np.linalg.norm(xm[1:] - xc[:-1], axis=1)  # the command of tick k, measured at k+1
    if err.max() > TRACK_POS:
        bad.append(f"tracking error {err.max() * 1000:.2f} mm")
    speed = np.linalg.norm(np.diff(xm, axis=0), axis=1) / DT
    if speed.max() > TRACK_SPEED * cfg.cartesian_speed_limit:
        bad.append(f"measured EE speed {speed.max():.3f} m/s")
    qd = np.abs(np.diff(np.array(rec.q_meas), axis=0)) / DT
    if np.any(qd > TRACK_JOINT * np.asarray(cfg.dq_max)):
        bad.append(f"measured joint speed {qd.max():.3f} rad/s")
    return bad


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    name=st.sampled_from(["iiwa", "panda", "ur5"]),
    target=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.1, 1.3)),
    seed=st.integers(0, 2**31 - 1),
    scale=st.floats(0.0, 45.0),
)
def test_no_command_exceeds_a_limit_for_any_target_or_push(name, target, seed, scale):
    rng = np.random.default_rng(seed)
    pushes = [rng.normal(size=3) * scale / math.sqrt(3) for _ in range(8)]
    cfg, _ = robot(name)
    rec = closed_loop(name, lambda t: pushes[int(t / 0.15) % 8], 1200, target=np.array(target))
    assert violations(rec, cfg.home_q) == []
    assert measured_ok(rec) == []


def test_a_target_near_full_reach_stays_within_every_limit():
    # issue 15: 0.85 m/s implied by the joint step, 0.61 m/s measured, joint 6 at 3.02 rad/s
    cfg, _ = robot("iiwa")
    rec = closed_loop("iiwa", lambda t: np.zeros(3), 8000, target=np.array([0.0, 0.84, 0.60]))
    assert violations(rec, cfg.home_q) == []
    assert measured_ok(rec) == []
    # it was driven out to near full stretch (0.874 m from the shoulder)
    assert np.linalg.norm(rec.x_meas[-1] - [0.0, 0.84, 0.60]) < 0.03


def test_a_45_N_push_down_keeps_the_flange_above_the_floor():
    cfg, _ = robot("iiwa")
    rec = closed_loop("iiwa", lambda t: np.array([0.0, 0.0, -45.0]), 4000, scene=True)
    z = np.array(rec.x_meas)[:, 2]
    floor = cfg.workspace.box_min[2]
    assert z[-1] < floor + cfg.tracking_margin + 0.002  # it did get pushed to the floor
    assert z.min() >= floor
    assert rec.stop_tick is None and violations(rec, cfg.home_q) == []


# ---------------------------------------------------------------- the protective stop


def dipping(t):  # 80 N with a 1 ms dip to 0 every 100 ms (issue 15: moved 195 mm before)
    return np.array([0.0, 80.0 if round(t * 1000) % 100 != 99 else 0.0, 0.0])


def ramping(t):  # 0 → 120 N over 2 s
    return np.array([0.0, 60.0 * t, 0.0])


def oscillating(t):  # ±80 N at 5 Hz: its mean magnitude is 80·2/π ≈ 51 N
    return np.array([0.0, 80.0 * math.sin(2 * math.pi * 5 * t), 0.0])


def impulsive(t):  # a 300 N blow for 4 ms
    return np.array([0.0, 300.0 if 0.2 <= t < 0.204 else 0.0, 0.0])


@pytest.mark.parametrize(
    ("push", "start", "max_time", "max_dist"),
    [
        # (time from the push's start, s; flange travel from then to rest, m)
        (dipping, 0.0, 0.070, 0.020),  # mean 79 N: 5 N·s after 63 ms
        (ramping, 0.0, 0.90, 0.20),  # the 100 ms mean reaches 50 N at 0.88 s
        (oscillating, 0.0, 0.60, 0.12),
        (impulsive, 0.2, 0.003, 0.002),  # the 5 ms mean passes 100 N within 2 ticks
    ],
    ids=lambda v: getattr(v, "__name__", None),
)
def test_each_push_is_stopped_in_the_documented_time_and_distance(push, start, max_time,
                                                                  max_dist):
    cfg, _ = robot("iiwa")
    rec = closed_loop("iiwa", push, 1500)
    assert rec.stop_tick is not None, "no protective stop"
    t_stop = rec.stop_tick * DT - start
    k0 = round(start / DT)
    xm = np.array(rec.x_meas)
    dist = float(np.linalg.norm(xm[-1] - xm[k0]))  # at rest, held, at the end
    assert 0 <= t_stop <= max_time
    assert dist <= max_dist
    assert float(np.linalg.norm(xm[-1] - xm[-50])) < 1e-4  # it is at rest
    assert violations(rec, cfg.home_q) == []
    print(f"{push.__name__}: stop after {t_stop * 1000:.0f} ms, {dist * 1000:.1f} mm")


def test_pushes_below_the_limits_do_not_stop():
    rec = closed_loop("iiwa", lambda t: np.array([0.0, 40.0 if t % 0.1 < 0.09 else 95.0, 0.0]),
                      1000)
    assert rec.stop_tick is None

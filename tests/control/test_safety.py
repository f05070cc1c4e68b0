"""Every safety limit trips, and the robot never receives a command outside the limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.control.controller import CartesianController, ControlOutput
from hrcdsl.control.errors import ControlConfigError
from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.primitives import PrimitiveRunner
from hrcdsl.control.robot import load_robot
from hrcdsl.control.safety import SafetyMonitor

DT = 1e-3
CFG = load_robot("iiwa")
KIN = Kinematics(CFG)


def make() -> CartesianController:
    ctl = CartesianController(CFG, KIN, DT)
    ctl.reset(CFG.home_q)
    return ctl


def run(ctl: CartesianController, force, n: int, t0: float = 0.0, reference=None,
        q=None) -> list[ControlOutput]:
    """Closed loop with a perfect position-controlled robot (q = q_cmd)."""
    outs = []
    q = ctl.q_cmd.copy() if q is None else q
    dq = np.zeros(CFG.nq)
    f = np.asarray(force, dtype=np.float64)
    for k in range(n):
        out = ctl.step(t0 + k * DT, q, dq, f, reference)
        outs.append(out)
        q, dq = out.q_cmd, out.dq_cmd
    return outs


def kinds(outs: list[ControlOutput]) -> list[str]:
    return [e.kind for o in outs for e in o.events]


def assert_within_limits(outs: list[ControlOutput], q0: np.ndarray) -> None:
    prev = q0
    for o in outs:
        assert np.all(np.isfinite(o.q_cmd)) and np.all(np.isfinite(o.dq_cmd))
        assert np.all(o.q_cmd >= CFG.q_min) and np.all(o.q_cmd <= CFG.q_max)
        assert np.all(np.abs(o.q_cmd - prev) <= CFG.dq_max * DT + 1e-12)
        assert np.linalg.norm(o.v_cmd) <= CFG.cartesian_speed_limit + 1e-9
        prev = o.q_cmd


# ---------------------------------------------------------------- NaN / inf guards


@pytest.mark.parametrize("what", ["f_ext", "q", "dq", "x_d", "v_d"])
def test_non_finite_input_holds_the_last_safe_command_and_reports_a_fault(what: str) -> None:
    ctl = make()
    run(ctl, [5.0, 0.0, 0.0], 200)  # get moving
    q_safe = ctl.q_cmd.copy()
    q = q_safe.copy()
    dq = np.zeros(CFG.nq)
    f = np.array([5.0, 0.0, 0.0])
    x_d, v_d = KIN.fk(q), np.zeros(3)
    bad = {"f_ext": f, "q": q, "dq": dq, "x_d": x_d, "v_d": v_d}[what]
    bad[1] = np.nan if what != "dq" else np.inf
    out = ctl.step(0.2, q, dq, f, (x_d, v_d))
    assert out.held and not out.stopped
    assert [e.kind for e in out.events] == ["fault"]
    assert what in out.events[0].message
    assert np.array_equal(out.q_cmd, q_safe) and np.all(out.dq_cmd == 0.0)
    assert np.all(np.isfinite(out.x_cmd)) and np.all(np.isfinite(ctl.admittance.v))
    # The fault is reported once while it lasts, and the loop resumes when it clears.
    assert ctl.step(0.201, q, dq, f, (x_d, v_d)).events == ()
    good = ctl.step(0.202, q_safe, np.zeros(CFG.nq), np.zeros(3), None)
    assert not good.held and good.events == ()
    assert ctl.safety.faults == 2


def test_wrong_shapes_are_clear_errors() -> None:
    ctl = make()
    q, dq = CFG.home_q.copy(), np.zeros(CFG.nq)
    with pytest.raises(ControlConfigError, match="f_ext"):
        ctl.step(0.0, q, dq, np.zeros(2), None)
    with pytest.raises(ControlConfigError, match="q and dq"):
        ctl.step(0.0, q[:3], dq, np.zeros(3), None)
    with pytest.raises(ControlConfigError, match="reference"):
        ctl.step(0.0, q, dq, np.zeros(3), (np.zeros(2), np.zeros(3)))
    with pytest.raises(ControlConfigError, match="finite joint angles"):
        ctl.reset(np.full(CFG.nq, np.nan))
    # A (6,) wrench is accepted: its force part is used.
    assert not ctl.step(0.0, q, dq, np.zeros(6), None).held


# ---------------------------------------------------------------- protective stop


def test_mean_force_above_limit_over_100_ms_triggers_a_latched_protective_stop() -> None:
    ctl = make()
    outs = run(ctl, [60.0, 0.0, 0.0], 150)
    stop_at = [e.t for o in outs for e in o.events if e.kind == "protective_stop"]
    assert len(stop_at) == 1
    # the sliding 100 ms mean (zeros before the push) first exceeds 50 N at the 84th tick
    assert stop_at[0] == pytest.approx(0.083, abs=1e-9)
    msg = next(e.message for e in outs[83].events if e.kind == "protective_stop")
    assert "mean human force 50.4 N over the last 0.1 s > 50 N" in msg
    held = [o for o in outs if o.held]
    assert len(held) == 67 and all(o.stopped for o in held)
    q_stop = held[0].q_cmd
    # Latched: the force is gone, the robot still holds.
    after = run(ctl, [0.0, 0.0, 0.0], 50, t0=0.15)
    assert all(o.held and np.array_equal(o.q_cmd, q_stop) for o in after)
    assert ctl.stopped and ctl.safety.stops == 1
    ev = ctl.reset_stop(0.2, q_stop)
    assert ev.kind == "reset" and not ctl.stopped
    resumed = run(ctl, [10.0, 0.0, 0.0], 50, t0=0.2)
    assert not any(o.held for o in resumed)


def test_force_spikes_shorter_than_100_ms_do_not_stop() -> None:
    ctl = make()
    for k in range(5):
        run(ctl, [70.0, 0.0, 0.0], 60, t0=k * 0.2)
        run(ctl, [0.0, 0.0, 0.0], 40, t0=k * 0.2 + 0.06)
    assert not ctl.stopped
    outs = run(ctl, [0.0, 49.0, 0.0], 300, t0=1.0)  # just under the limit, for long
    assert not ctl.stopped and "protective_stop" not in kinds(outs)


# ---------------------------------------------------------------- Cartesian limits


def test_cartesian_speed_limit() -> None:
    ctl = make()
    outs = run(ctl, [0.0, 45.0, 0.0], 800)  # 45 N / 25 N·s/m would be 1.8 m/s
    speeds = [np.linalg.norm(o.v_cmd) for o in outs]
    assert max(speeds) == pytest.approx(CFG.cartesian_speed_limit)
    assert kinds(outs).count("speed_limit") == 1
    assert_within_limits(outs, CFG.home_q)


def test_workspace_box_floor() -> None:
    ctl = make()
    x0 = ctl.admittance.x.copy()
    outs = run(ctl, [0.0, 0.0, -20.0], 4000)  # push the flange down into the table
    z = [o.x_cmd[2] for o in outs]
    floor = CFG.workspace.box_min[2] + CFG.tracking_margin  # the command keeps the margin
    assert min(z) >= floor - 1e-12
    assert z[-1] == pytest.approx(floor)
    assert outs[-1].v_cmd[2] == 0.0
    assert "workspace_limit" in kinds(outs)
    assert x0[2] > CFG.workspace.box_min[2] + 0.2
    # The arm really is there (the IK followed the clamped command).
    assert floor - 1e-9 <= KIN.fk(outs[-1].q_cmd)[2] <= floor + 2e-3


def test_workspace_reach_sphere_and_box_in_the_monitor() -> None:
    mon = SafetyMonitor(CFG, DT)
    x = np.array([0.8, 0.8, 0.36])  # inside the box corner, outside the 0.88 m sphere
    v = np.array([0.1, 0.1, 0.0])
    assert mon.limit_workspace(0.0, x, v)
    assert np.linalg.norm(x - CFG.workspace.center) == pytest.approx(CFG.workspace.reach)
    assert abs(v @ (x - CFG.workspace.center)) < 1e-12  # outward velocity removed
    assert [e.kind for e in mon.drain()] == ["workspace_limit"]
    x = np.array([0.5, 0.0, 2.0])
    v = np.array([0.0, 0.0, 0.2])
    assert mon.limit_workspace(0.0, x, v) and x[2] <= CFG.workspace.box_max[2]
    x = np.array([0.5, 0.0, 0.3])
    assert not mon.limit_workspace(0.1, x, np.zeros(3))
    assert mon.drain() == ()


# ---------------------------------------------------------------- joint limits


def test_joint_limit_monitor_clamps_position_and_step() -> None:
    mon = SafetyMonitor(CFG, DT)
    q_prev = np.array(CFG.q_max) - 1e-4
    q_cmd = q_prev + 0.1  # beyond the limit and a far too big step
    assert mon.limit_joints(0.0, q_cmd, q_prev)
    assert np.all(q_cmd <= CFG.q_max)
    assert np.all(np.abs(q_cmd - q_prev) <= CFG.dq_max * DT + 1e-15)
    ev = mon.drain()
    assert [e.kind for e in ev] == ["joint_limit"] and "lbr_iiwa_joint_1" in ev[0].message
    q_cmd = np.array(CFG.home_q) + 5.0
    mon.limit_joints(0.0, q_cmd, np.array(CFG.home_q))
    assert np.allclose(q_cmd, CFG.home_q + CFG.dq_max * DT)


def test_joint_limit_trips_in_the_closed_loop() -> None:
    cfg = dataclasses.replace(CFG, q_max=np.where(np.arange(7) == 0, 0.05, CFG.q_max))
    ctl = CartesianController(cfg, KIN, DT)
    ctl.reset(CFG.home_q)
    outs = run(ctl, [0.0, 20.0, 0.0], 1500)  # +y turns joint 1 positive
    assert max(o.q_cmd[0] for o in outs) <= 0.05
    assert outs[-1].q_cmd[0] == pytest.approx(0.05)
    assert "joint_limit" in kinds(outs)
    # The pinned joint leaves the arm unable to follow the push: the commanded point is
    # held within the controller's lag limit (1 cm) of what the joints reach, and said so.
    assert "reach_limit" in kinds(outs)
    assert all(np.linalg.norm(KIN.fk(o.q_cmd) - o.x_cmd) <= 0.0105 for o in outs[-200:])


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    scale=st.floats(0.0, 48.0),
)
def test_no_command_ever_violates_a_limit(seed: int, scale: float) -> None:
    rng = np.random.default_rng(seed)
    ctl = make()
    q = ctl.q_cmd.copy()
    dq = np.zeros(CFG.nq)
    pr = PrimitiveRunner()
    x0 = KIN.fk(q)
    pr.start("reach", x0 + rng.uniform(-0.6, 0.6, 3), x0, 0.0)
    outs = []
    force = rng.normal(size=3) * scale / np.sqrt(3)
    for k in range(600):
        if k % 100 == 0:
            force = rng.normal(size=3) * scale / np.sqrt(3)
        out = ctl.step(k * DT, q, dq, force, pr.reference(k * DT))
        outs.append(out)
        q, dq = out.q_cmd, out.dq_cmd
        if ctl.stopped:
            break
    assert_within_limits(outs, CFG.home_q)

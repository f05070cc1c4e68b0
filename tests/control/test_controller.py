"""One control tick end to end: filter, Eq. 7, admittance, IK, on iiwa, panda and ur5."""

from __future__ import annotations

import numpy as np
import pytest

from hrcdsl.control.controller import CartesianController
from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.primitives import PrimitiveRunner
from hrcdsl.control.robot import load_robot

DT = 1e-3


def make(name: str = "iiwa") -> tuple[CartesianController, Kinematics]:
    cfg = load_robot(name)
    kin = Kinematics(cfg)
    ctl = CartesianController(cfg, kin, DT)
    ctl.reset(cfg.home_q)
    return ctl, kin


def loop(ctl, kin, n, force=(0.0, 0.0, 0.0), runner: PrimitiveRunner | None = None, t0=0.0):
    q = ctl.q_cmd.copy()
    dq = np.zeros(kin.nq)
    f = np.asarray(force, dtype=np.float64)
    out = None
    for k in range(n):
        t = t0 + k * DT
        ref = runner.reference(t) if runner is not None else None
        out = ctl.step(t, q, dq, f, ref)
        q, dq = out.q_cmd, out.dq_cmd
    return out


@pytest.mark.parametrize("name", ["iiwa", "panda", "ur5"])
def test_constant_force_moves_the_arm_at_f_over_d(name: str) -> None:
    ctl, kin = make(name)
    cfg = ctl.cfg
    f = np.array([0.0, 5.0, 0.0])
    x0 = kin.fk(cfg.home_q)
    out = loop(ctl, kin, 1500, f)
    f_h = (5.0 - cfg.force_deadband)  # after the filter has settled, minus the deadband
    assert out.v_cmd[1] == pytest.approx(f_h / cfg.D[1], rel=1e-3)
    assert np.allclose(out.f_h, [0.0, f_h, 0.0], atol=1e-6)
    assert np.allclose(out.f_a, 0.0)  # no reference: no autonomous force
    # The joints follow: the FK of the command is the commanded point (mm), orientation held.
    x, R = kin.fk_pose(out.q_cmd)
    assert np.linalg.norm(x - out.x_cmd) < 1e-3
    assert np.allclose(R, kin.home_rotation, atol=1e-2)
    assert x[1] - x0[1] > 0.2 * f_h / cfg.D[1]


def test_force_below_the_deadband_does_not_move_the_arm() -> None:
    ctl, kin = make()
    out = loop(ctl, kin, 500, (1.0, -0.5, 0.5))
    assert np.allclose(out.v_cmd, 0.0) and np.allclose(out.q_cmd, ctl.cfg.home_q)


def test_force_filter_is_exponential_with_alpha_per_tick() -> None:
    ctl, _ = make()
    q = ctl.q_cmd.copy()
    out = ctl.step(0.0, q, np.zeros(7), np.array([40.0, 0.0, 0.0]), None)
    # One tick: α·40 N = 2 N filtered, minus the 1.5 N deadband.
    assert out.f_h[0] == pytest.approx(ctl.cfg.force_alpha * 40.0 - ctl.cfg.force_deadband)


def test_eq7_force_in_the_step_uses_the_admittance_state() -> None:
    ctl, _ = make()
    x_c = ctl.admittance.x.copy()
    x_d = x_c + np.array([0.01, 0.0, -0.02])
    v_d = np.array([0.05, 0.0, 0.0])
    out = ctl.step(0.0, ctl.q_cmd.copy(), np.zeros(7), np.zeros(3), (x_d, v_d))
    assert np.allclose(out.f_a, ctl.cfg.Kp * (x_d - x_c) + ctl.cfg.Kd * v_d)


@pytest.mark.parametrize("name", ["iiwa", "panda", "ur5"])
def test_tap_primitive_closed_loop_reaches_the_hole_and_comes_back(name: str) -> None:
    ctl, kin = make(name)
    target = kin.fk(ctl.cfg.home_q) + np.array([0.05, -0.15, -0.1])
    pr = PrimitiveRunner()
    pr.start("tap", target, kin.fk(ctl.q_cmd), 0.0)
    q = ctl.q_cmd.copy()
    dq = np.zeros(kin.nq)
    z_min = np.inf
    t = 0.0
    for k in range(int((pr.end_time + 1.0) / DT)):
        t = k * DT
        out = ctl.step(t, q, dq, np.zeros(3), pr.reference(t))
        q, dq = out.q_cmd, out.dq_cmd
        z_min = min(z_min, kin.fk(q)[2]) if k % 10 == 0 else z_min
        if pr.done(t, kin.fk(q)):
            break
    assert pr.done(t, kin.fk(q))
    assert z_min == pytest.approx(target[2] - 0.03, abs=3e-3)
    assert np.linalg.norm(kin.fk(q) - target) < 0.01


def test_same_inputs_give_the_same_commands() -> None:
    def trace() -> np.ndarray:
        ctl, _ = make()
        rng = np.random.default_rng(5)
        q = ctl.q_cmd.copy()
        dq = np.zeros(7)
        rows = []
        for k in range(300):
            out = ctl.step(k * DT, q, dq, rng.normal(size=3) * 10, None)
            q, dq = out.q_cmd, out.dq_cmd
            rows.append(q)
        return np.array(rows)

    assert np.array_equal(trace(), trace())


def test_step_without_reset_synchronises_with_the_measured_joints() -> None:
    cfg = load_robot("iiwa")
    kin = Kinematics(cfg)
    ctl = CartesianController(cfg, kin, DT)
    q = np.array(cfg.home_q) + 0.05
    out = ctl.step(0.0, q, np.zeros(7), np.zeros(3), None)
    assert np.allclose(out.q_cmd, q, atol=1e-4)  # only the slow posture pull moves it
    assert np.allclose(out.x_cmd, kin.fk(q), atol=1e-6)


def test_controller_admittance_is_the_admittance_class() -> None:
    """The float-unrolled tick integrates exactly what Admittance.step integrates."""
    from hrcdsl.control.admittance import Admittance
    from hrcdsl.control.shared import shared_force

    ctl, _ = make()
    cfg = ctl.cfg
    ref_adm = Admittance(cfg.M, cfg.D, cfg.K, DT, ctl.admittance.x.copy())
    rng = np.random.default_rng(2)
    q = ctl.q_cmd.copy()
    dq = np.zeros(7)
    goal = ref_adm.x + np.array([0.05, -0.05, -0.05])
    for k in range(400):
        f = rng.normal(size=3) * 4.0
        x_d, v_d = goal, np.zeros(3)
        out = ctl.step(k * DT, q, dq, f, (x_d, v_d))
        f_a = shared_force(ctl.Kp, ctl.Kd, x_d, v_d, ref_adm.x, ref_adm.v)
        assert np.allclose(out.f_a, f_a, atol=1e-9)
        ref_adm.step(out.f_h + f_a)
        assert np.allclose(out.x_cmd, ref_adm.x, atol=1e-12)
        assert np.allclose(out.v_cmd, ref_adm.v, atol=1e-12)
        q, dq = out.q_cmd, out.dq_cmd
    assert not out.q_cmd.flags.writeable

"""Kinematics against pybullet's own forward kinematics, finite differences, and IK."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.control.errors import Unreachable
from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.robot import RobotConfig, load_robot

ROBOTS = ["iiwa", "panda", "ur5"]


def _random_q(cfg: RobotConfig, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(cfg.q_min, -np.pi)
    hi = np.minimum(cfg.q_max, np.pi)
    return rng.uniform(lo, hi)


@pytest.fixture(scope="module")
def kins() -> dict[str, Kinematics]:
    return {name: Kinematics(load_robot(name)) for name in ROBOTS}


@pytest.mark.parametrize("name", ROBOTS)
def test_fk_matches_pybullet_on_random_configurations(name: str, kins) -> None:
    kin = kins[name]
    cfg = kin.cfg
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(cfg.urdf_path), useFixedBase=True,
                           flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        joints, ee_link = {}, None
        for j in range(pb.getNumJoints(body, physicsClientId=client)):
            info = pb.getJointInfo(body, j, physicsClientId=client)
            joints[info[1].decode()] = j
            if info[12].decode() == cfg.ee_frame:
                ee_link = j
        assert ee_link is not None
        for jname, value in cfg.locked_joints:
            pb.resetJointState(body, joints[jname], value, physicsClientId=client)
        rng = np.random.default_rng(7)
        worst = 0.0
        for _ in range(50):
            q = _random_q(cfg, rng)
            for jname, value in zip(cfg.joint_names, q, strict=True):
                pb.resetJointState(body, joints[jname], float(value), physicsClientId=client)
            state = pb.getLinkState(body, ee_link, computeForwardKinematics=True,
                                    physicsClientId=client)
            pos_pb = np.array(state[4])  # URDF link frame, not the COM
            rot_pb = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            pos, rot = kin.fk_pose(q)
            worst = max(worst, float(np.linalg.norm(pos - pos_pb)))
            assert np.allclose(rot, rot_pb, atol=1e-5)
        assert worst < 1e-3, f"{name}: worst FK mismatch {worst * 1000:.4f} mm"
        assert worst < 1e-6  # in practice the two agree to numerical precision
    finally:
        pb.disconnect(client)


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobian_matches_finite_differences(name: str, kins) -> None:
    kin = kins[name]
    rng = np.random.default_rng(3)
    eps = 1e-6
    for _ in range(10):
        q = _random_q(kin.cfg, rng)
        J = kin.jacobian(q)
        assert J.shape == (6, kin.nq)
        x0, R0 = kin.fk_pose(q)
        for i in range(kin.nq):
            dq = np.zeros(kin.nq)
            dq[i] = eps
            x1, R1 = kin.fk_pose(q + dq)
            assert np.allclose((x1 - x0) / eps, J[:3, i], atol=1e-5)
            # Angular rows: R1 R0ᵀ ≈ I + [ω]× ε in world axes.
            W = (R1 @ R0.T - np.eye(3)) / eps
            omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
            assert np.allclose(omega, J[3:, i], atol=1e-5)


def test_fk_jacobian_agrees_with_fk_and_jacobian(iiwa_kin) -> None:
    q = np.array([0.3, 0.2, -0.4, -1.2, 0.5, 0.9, -0.3])
    x, _, J = iiwa_kin.fk_jacobian(q)
    assert np.allclose(x, iiwa_kin.fk(q))
    assert np.allclose(J, iiwa_kin.jacobian(q))


@pytest.mark.parametrize("name", ROBOTS)
def test_ik_converges_to_reachable_points(name: str, kins) -> None:
    kin = kins[name]
    rng = np.random.default_rng(11)
    home_x = kin.fk(kin.cfg.home_q)
    for _ in range(6):
        target = home_x + rng.uniform(-0.15, 0.15, size=3)
        q = kin.solve_ik(target, kin.cfg.home_q)
        assert np.linalg.norm(kin.fk(q) - target) <= 1e-4
        assert np.all(q >= kin.cfg.q_min) and np.all(q <= kin.cfg.q_max)


def test_ik_keeps_the_tool_orientation(iiwa_kin) -> None:
    target = np.array([0.5, -0.2, 0.25])
    q = iiwa_kin.solve_ik(target)
    _, R = iiwa_kin.fk_pose(q)
    assert np.allclose(R, iiwa_kin.home_rotation, atol=1e-2)


@pytest.mark.parametrize("target", [(2.0, 0.0, 0.5), (0.0, 0.0, 2.5), (0.3, 1.5, 0.2)])
def test_ik_raises_unreachable_for_far_targets(target, iiwa_kin) -> None:
    with pytest.raises(Unreachable) as err:
        iiwa_kin.solve_ik(np.array(target), max_iter=100)
    assert err.value.distance > 0.1
    assert err.value.target == target
    assert "out of the iiwa arm's reach" in str(err.value)
    assert not iiwa_kin.reachable(target)


def test_ik_rejects_nan_target(iiwa_kin) -> None:
    with pytest.raises(Unreachable):
        iiwa_kin.solve_ik(np.array([np.nan, 0.0, 0.3]))


def test_reachable_is_the_workspace_test(iiwa_kin) -> None:
    assert iiwa_kin.reachable((0.55, -0.25, 0.2))
    assert not iiwa_kin.reachable((0.55, -0.25, 0.0))  # below the box floor
    assert not iiwa_kin.reachable((np.nan, 0.0, 0.3))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    jump=st.floats(0.0, 1.0),
)
def test_ik_step_respects_velocity_and_position_limits(seed: int, jump: float) -> None:
    kin = _KIN
    cfg = kin.cfg
    rng = np.random.default_rng(seed)
    # Start anywhere, including exactly at a limit, and ask for a far point.
    q = rng.uniform(cfg.q_min, cfg.q_max)
    q[rng.integers(cfg.nq)] = cfg.q_max[0] if rng.random() < 0.5 else cfg.q_min[0]
    q = np.clip(q, cfg.q_min, cfg.q_max)
    target = kin.fk(q) + jump * rng.normal(size=3)
    dt = 1e-3
    q_next = kin.ik_step(q, target, dt=dt)
    assert np.all(np.abs(q_next - q) <= cfg.dq_max * dt + 1e-12)
    assert np.all(q_next >= cfg.q_min) and np.all(q_next <= cfg.q_max)
    assert np.all(np.isfinite(q_next))


_KIN = Kinematics(load_robot("iiwa"))


def test_ik_step_tracks_a_small_motion_in_one_tick(iiwa_kin) -> None:
    q = np.array(iiwa_kin.cfg.home_q)
    x = iiwa_kin.fk(q)
    target = x + np.array([2e-4, -1e-4, 1e-4])  # 0.25 mm: one tick at 0.25 m/s
    q1 = iiwa_kin.ik_step(q, target, dt=1e-3)
    assert np.linalg.norm(iiwa_kin.fk(q1) - target) < 2e-5


def test_ik_step_near_a_joint_limit_uses_the_other_joints(iiwa_kin) -> None:
    cfg = iiwa_kin.cfg
    q = np.array(cfg.home_q)
    q[3] = cfg.q_min[3]  # elbow at its limit
    x = iiwa_kin.fk(q)
    J = iiwa_kin.jacobian(q)
    # Ask for the motion that joint 4 alone would produce toward its limit.
    target = x - 2e-4 * J[:3, 3] / np.linalg.norm(J[:3, 3])
    q1 = iiwa_kin.ik_step(q, target, dt=1e-3, R_des=iiwa_kin.fk_pose(q)[1])
    assert q1[3] == cfg.q_min[3]
    assert np.linalg.norm(iiwa_kin.fk(q1) - target) < np.linalg.norm(x - target)


def test_ik_step_is_the_weighted_damped_least_squares_solution(iiwa_kin) -> None:
    """dq minimises ‖W(J dq − e)‖² + λ²‖dq − z‖² (z the posture step), W = diag(1,1,1,w,w,w)."""
    kin = iiwa_kin
    cfg = kin.cfg
    q = np.array(cfg.home_q) + np.array([0.05, -0.03, 0.02, 0.04, -0.02, 0.03, 0.01])
    x, R = kin.fk_pose(q)
    J = kin.jacobian(q)
    x_des = x + np.array([1e-4, -5e-5, 8e-5])
    dt = 1e-3
    dq = kin.ik_step(q, x_des, dt=dt) - q
    from pinocchio import log3

    rot = log3(kin.home_rotation @ R.T)
    cap = 1.0 * dt
    rot = rot * min(1.0, cap / np.linalg.norm(rot))
    e = np.concatenate([x_des - x, rot])
    w = cfg.orientation_weight
    W = np.diag([1, 1, 1, w, w, w])
    z = cfg.posture_gain * dt * (cfg.home_q - q)
    lam = cfg.ik_damping
    # Stack the least-squares problem in u = dq − z.
    A = np.vstack([W @ J, lam * np.eye(7)])
    b = np.concatenate([W @ (e - J @ z), np.zeros(7)])
    u = np.linalg.lstsq(A, b, rcond=None)[0]
    assert np.allclose(dq, z + u, atol=1e-12)

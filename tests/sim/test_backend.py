"""The pybullet back end: sensor read-back, stepping rate, GUI guard, isolation, close."""

from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from hrcdsl.errors import HrcError
from hrcdsl.sim.backend import Backend, ForceInjector
from hrcdsl.sim.pybullet_backend import IDEAL_SENSOR, BackendError, PybulletBackend, SensorModel

URDF = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"
EE = "lbr_iiwa_link_7"
TAU = [320, 320, 176, 176, 110, 40, 40]
Q0 = [0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]


@pytest.fixture
def backend():
    b = PybulletBackend(URDF, EE, tau_max=TAU, q0=Q0, sensor=SensorModel(noise_force=0.2), seed=3)
    yield b
    b.close()


def test_implements_the_protocols(backend):
    assert isinstance(backend, Backend)
    assert isinstance(backend, ForceInjector)
    assert backend.n_joints == 7
    np.testing.assert_allclose(backend.joint_state().q, Q0, atol=1e-12)


def test_applied_force_is_read_back_within_noise(backend):
    f = np.array([12.0, -5.0, 3.0])
    backend.apply_external_force(f)
    readings = []
    for _ in range(400):
        backend.command(np.array(Q0), np.zeros(7))
        backend.step()
        readings.append(backend.wrench())
    r = np.array(readings)
    assert np.all(np.abs(r[:, :3] - f) < 5 * 0.2)  # every sample within 5 sigma
    np.testing.assert_allclose(r[:, :3].mean(axis=0), f, atol=0.05)
    assert r[:, :3].std(axis=0) == pytest.approx([0.2] * 3, rel=0.25)
    assert np.all(np.abs(r[:, 3:]) < 0.1)


def test_sensor_bias_and_latency():
    s = SensorModel(noise_force=0.0, noise_torque=0.0, bias_force=(1.0, 0.0, -2.0), latency_steps=5)
    with PybulletBackend(URDF, EE, tau_max=TAU, q0=Q0, sensor=s) as b:
        b.step()
        b.apply_external_force(np.array([10.0, 0.0, 0.0]))
        seen = []
        for _ in range(8):
            b.step()
            seen.append(b.wrench()[0])
        # five steps of latency: the push shows on the sixth step after it began
        np.testing.assert_allclose(seen, [1, 1, 1, 1, 1, 11, 11, 11])
        np.testing.assert_allclose(b.wrench()[:3], [11.0, 0.0, -2.0])


def test_noise_is_seeded():
    def readings(seed):
        with PybulletBackend(URDF, EE, tau_max=TAU, q0=Q0, seed=seed) as b:
            out = []
            for _ in range(20):
                b.step()
                out.append(b.wrench())
            return np.array(out)

    np.testing.assert_array_equal(readings(7), readings(7))
    assert not np.array_equal(readings(7), readings(8))


def test_the_push_moves_the_ee_only_as_far_as_the_position_servo_lets_it(backend):
    x0 = backend.ee_position()
    backend.apply_external_force(np.array([30.0, 0.0, 0.0]))
    for _ in range(300):
        backend.command(np.array(Q0), np.zeros(7))
        backend.step()
    assert np.linalg.norm(backend.ee_position() - x0) < 0.02  # stiff position servo


@pytest.mark.parametrize("dt", [1e-3, 2e-3])
def test_stepping_rate_follows_dt(dt):
    """A joint-1 ramp at 1 rad/s tracked for 0.5 s of simulated time ends near +0.5 rad."""
    with PybulletBackend(URDF, EE, tau_max=TAU, q0=Q0, dt=dt, sensor=IDEAL_SENSOR) as b:
        n = round(0.5 / dt)
        for k in range(n):
            q = np.array(Q0)
            q[0] += (k + 1) * dt * 1.0
            dq = np.zeros(7)
            dq[0] = 1.0
            b.command(q, dq)
            b.step()
        assert b.time == pytest.approx(0.5)
        assert b.joint_state().q[0] == pytest.approx(0.5, abs=0.02)
        assert b.joint_state().dq[0] == pytest.approx(1.0, abs=0.1)


def test_gui_without_display_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(BackendError, match="DISPLAY"):
        PybulletBackend(URDF, EE, gui=True)


def test_instances_are_isolated_and_close_is_final():
    a = PybulletBackend(URDF, EE, tau_max=TAU, q0=Q0)
    b = PybulletBackend(URDF, EE, tau_max=TAU, q0=[0.0] * 7)
    try:
        assert a.client_id != b.client_id
        for _ in range(10):
            a.step()
        assert a.time == pytest.approx(0.01) and b.time == 0.0
        np.testing.assert_allclose(b.joint_state().q, 0.0, atol=1e-9)
    finally:
        a.close()
    with pytest.raises(BackendError, match="closed"):
        a.joint_state()
    with pytest.raises(BackendError):
        a.step()
    a.close()  # idempotent
    b.step()  # the other instance still works
    b.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"urdf_path": "/nonexistent/robot.urdf"}, "not found"),
        ({"ee_link": "tool0"}, "lbr_iiwa_link_7"),
        ({"dt": 0.0}, "dt"),
        ({"tau_max": [1.0, 2.0]}, "tau_max"),
        ({"q0": [0.0, float("nan"), 0, 0, 0, 0, 0]}, "q0"),
    ],
)
def test_bad_construction_is_an_hrc_error(kwargs, match):
    args = {"urdf_path": URDF, "ee_link": EE, "tau_max": TAU, **kwargs}
    with pytest.raises(HrcError, match=match):
        PybulletBackend(**args)


def test_non_finite_commands_and_forces_are_refused(backend):
    with pytest.raises(BackendError, match="non-finite"):
        backend.command(np.array([np.nan] * 7), np.zeros(7))
    with pytest.raises(BackendError, match="finite"):
        backend.apply_external_force(np.array([np.inf, 0.0, 0.0]))
    with pytest.raises(BackendError, match="7"):
        backend.command(np.zeros(3), np.zeros(3))


def test_named_joints_and_locked_fingers_on_the_panda():
    from hrcdsl.control.robot import load_robot

    cfg = load_robot("panda")
    with PybulletBackend(cfg.urdf_path, cfg.ee_frame, tau_max=cfg.tau_max, q0=cfg.home_q,
                         joint_names=cfg.joint_names, locked_joints=cfg.locked_joints) as b:
        assert b.n_joints == len(cfg.joint_names) == 7
        for _ in range(50):
            b.command(np.array(cfg.home_q), np.zeros(7))
            b.step()
        np.testing.assert_allclose(b.joint_state().q, cfg.home_q, atol=5e-3)
    with pytest.raises(BackendError, match="no movable joints"):
        PybulletBackend(cfg.urdf_path, cfg.ee_frame, joint_names=["elbow_of_nobody"])

"""Minimum-jerk paths, admittance dynamics, Eq. 7 and the motion primitives."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrcdsl.control.admittance import Admittance
from hrcdsl.control.errors import ControlConfigError
from hrcdsl.control.primitives import PrimitiveRunner, TapSettings
from hrcdsl.control.shared import SharedController, shared_force
from hrcdsl.control.trajectory import PEAK_TO_MEAN, MinJerkPath, path_length
from hrcdsl.errors import HrcError

coord = st.floats(-1.0, 1.0, allow_nan=False)
point = st.tuples(coord, coord, coord)

# ---------------------------------------------------------------- trajectory


@settings(max_examples=60, deadline=None)
@given(a=point, b=point, speed=st.floats(0.05, 0.3))
def test_min_jerk_endpoints_velocity_and_length(a, b, speed) -> None:
    path = MinJerkPath(a, b, speed=speed, peak_speed=None)
    assert path.length == pytest.approx(path_length(a, b))
    assert path.length == pytest.approx(float(np.linalg.norm(np.subtract(b, a))))
    x0, v0 = path.sample(0.0)
    x1, v1 = path.sample(path.duration)
    assert np.allclose(x0, a) and np.allclose(x1, b)
    assert np.allclose(v0, 0.0) and np.allclose(v1, 0.0)
    if path.length > 1e-6:
        assert path.duration == pytest.approx(path.length / speed)
        xm, vm = path.sample(path.duration / 2)
        assert np.allclose(xm, (np.array(a) + np.array(b)) / 2)
        assert np.linalg.norm(vm) == pytest.approx(PEAK_TO_MEAN * speed)


def test_min_jerk_velocity_is_the_derivative_and_accel_is_zero_at_the_ends() -> None:
    path = MinJerkPath((0.5, -0.2, 0.3), (0.3, 0.2, 0.25), duration=2.0)
    h = 1e-6
    for t in np.linspace(0.01, 1.99, 25):
        xp, _ = path.sample(t + h)
        xm, _ = path.sample(t - h)
        _, v = path.sample(t)
        assert np.allclose((xp - xm) / (2 * h), v, atol=1e-6)
    for t in (0.0, 2.0):
        _, va = path.sample(t + 1e-5)
        _, vb = path.sample(t - 1e-5)
        assert np.linalg.norm(va - vb) / 2e-5 < 1e-3


def test_min_jerk_peak_speed_is_capped_and_holds_outside_its_time() -> None:
    path = MinJerkPath((0, 0, 0), (0.6, 0, 0))  # speed 0.15 would peak at 0.28 m/s
    speeds = [np.linalg.norm(path.sample(t)[1]) for t in np.linspace(0, path.duration, 501)]
    assert max(speeds) <= 0.225 + 1e-9
    assert np.allclose(path.sample(-1.0)[0], 0.0)
    assert np.allclose(path.sample(path.duration + 5)[0], [0.6, 0, 0])


def test_min_jerk_points_and_closest() -> None:
    path = MinJerkPath((0, 0, 0), (0.4, 0, 0))
    pts = path.points(5)
    assert pts.shape == (5, 3) and np.allclose(pts[:, 0], [0, 0.1, 0.2, 0.3, 0.4])
    p, s = path.closest((0.1, 0.3, -0.2))
    assert np.allclose(p, [0.1, 0, 0]) and s == pytest.approx(0.1)
    p, s = path.closest((-1.0, 0, 0))
    assert np.allclose(p, 0.0) and s == 0.0
    p, s = path.closest((9.0, 0, 0))
    assert np.allclose(p, [0.4, 0, 0]) and s == pytest.approx(0.4)
    with pytest.raises(ValueError):
        path.points(1)


def test_zero_length_path_and_bad_inputs() -> None:
    path = MinJerkPath((0.1, 0.2, 0.3), (0.1, 0.2, 0.3))
    assert path.length == 0.0 and path.duration == 0.0
    assert np.allclose(path.sample(0.5)[0], (0.1, 0.2, 0.3))
    assert path.closest((1, 1, 1))[1] == 0.0
    for bad in [((np.nan, 0, 0), (0, 0, 0)), ((0, 0), (0, 0, 0))]:
        with pytest.raises(HrcError):
            MinJerkPath(*bad)
    with pytest.raises(ControlConfigError):
        MinJerkPath((0, 0, 0), (1, 0, 0), speed=0.0)
    with pytest.raises(ControlConfigError):
        MinJerkPath((0, 0, 0), (1, 0, 0), duration=0.0)


# ---------------------------------------------------------------- admittance


def test_admittance_constant_force_reaches_steady_velocity_f_over_d() -> None:
    M, D, dt = 5.0, 25.0, 1e-3
    adm = Admittance(M, D, 0.0, dt, (0.5, 0.0, 0.3))
    f = np.array([10.0, -5.0, 2.0])
    tau = M / D
    for _ in range(round(tau / dt)):
        adm.step(f)
    # After one time constant: 1 − e⁻¹ of the steady velocity (discretisation ≲ 0.5 %).
    assert np.allclose(adm.v, (1 - np.exp(-1)) * f / D, rtol=5e-3)
    for _ in range(int(10 * tau / dt)):
        x, v = adm.step(f)
    assert np.allclose(v, f / D, rtol=1e-4)
    x_before = x.copy()
    adm.step(f)
    assert np.allclose(adm.x - x_before, dt * f / D, rtol=1e-4)


def test_admittance_diagonal_gains_and_spring_equilibrium() -> None:
    adm = Admittance([5.0, 5.0, 10.0], [25.0, 50.0, 25.0], [100.0, 100.0, 100.0], 1e-3,
                     (0.0, 0.0, 0.0))
    f = np.array([10.0, 10.0, 10.0])
    for _ in range(20000):
        adm.step(f)
    assert np.allclose(adm.x, f / 100.0, atol=1e-6)  # K x = f at rest
    assert np.allclose(adm.v, 0.0, atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(
    M=st.floats(0.5, 20.0), D=st.floats(0.0, 80.0), K=st.floats(0.0, 2000.0),
    v0=point, dx=point,
)
def test_admittance_is_passive_energy_never_grows_without_input(M, D, K, v0, dx) -> None:
    dt = 1e-3
    adm = Admittance(M, D, K, dt, (0.0, 0.0, 0.0))
    adm.reset(np.array(dx) * 0.1, np.array(v0))
    zero = np.zeros(3)
    # Semi-implicit Euler conserves the modified energy E − ½·dt·vᵀK(x − x_eq) exactly
    # when D = 0; with damping it can only decrease.
    def modified() -> float:
        return adm.energy() - 0.5 * dt * float(adm.K @ (adm.v * (adm.x - adm.x_eq)))
    e0 = modified()
    for _ in range(600):
        adm.step(zero)
        assert modified() <= e0 * (1 + 1e-9) + 1e-15
    if D > 1e-3 and e0 > 1e-9:
        assert modified() < e0
    if K == 0.0:
        assert adm.energy() <= 0.5 * M * float(np.dot(v0, v0)) + 1e-12


def test_admittance_rejects_bad_gains() -> None:
    with pytest.raises(ControlConfigError, match="M > 0"):
        Admittance(0.0, 25.0, 0.0, 1e-3, (0, 0, 0))
    with pytest.raises(ControlConfigError, match="unstable"):
        Admittance(0.01, 25.0, 0.0, 1e-3, (0, 0, 0))  # dt·D/M = 2.5
    with pytest.raises(ControlConfigError, match="finite"):
        Admittance(np.nan, 25.0, 0.0, 1e-3, (0, 0, 0))
    with pytest.raises(ControlConfigError, match="dt"):
        Admittance(5.0, 25.0, 0.0, 0.0, (0, 0, 0))


# ---------------------------------------------------------------- Eq. 7


def test_eq7_against_hand_computation() -> None:
    Kp, Kd = np.full(3, 200.0), np.full(3, 40.0)
    f = shared_force(Kp, Kd, np.array([0.5, 0.1, 0.3]), np.array([0.1, 0.0, -0.05]),
                     np.array([0.48, 0.12, 0.3]), np.array([0.05, 0.01, 0.0]))
    # 200·(0.02, −0.02, 0) + 40·(0.05, −0.01, −0.05) = (4 + 2, −4 − 0.4, −2)
    assert np.allclose(f, [6.0, -4.4, -2.0])


def test_shared_controller_follows_the_path_and_stops() -> None:
    sc = SharedController(200.0, 40.0)
    assert np.allclose(sc.force(0.0, np.zeros(3), np.zeros(3)), 0.0)  # no target: no force
    path = MinJerkPath((0, 0, 0), (0.3, 0, 0), duration=2.0)
    sc.start(path, t0=10.0)
    x_d, v_d = path.sample(1.0)
    x_c, v_c = np.array([0.1, 0.01, 0.0]), np.array([0.1, 0.0, 0.0])
    assert np.allclose(sc.force(11.0, x_c, v_c), 200 * (x_d - x_c) + 40 * (v_d - v_c))
    assert not sc.done(11.0) and sc.done(12.0)
    sc.stop()
    assert np.allclose(sc.force(11.0, x_c, v_c), 0.0) and sc.reference(11.0) is None
    with pytest.raises(ControlConfigError):
        SharedController(-1.0, 40.0)


def test_shared_force_drives_the_admittance_to_the_goal() -> None:
    """Eq. 7 + admittance (M 5, D 25, Kp 200, Kd 40) tracks a min-jerk path to its goal."""
    dt = 1e-3
    adm = Admittance(5.0, 25.0, 0.0, dt, (0.5, 0.0, 0.3))
    sc = SharedController(200.0, 40.0)
    goal = np.array([0.6, -0.2, 0.2])
    path = MinJerkPath(adm.x.copy(), goal)
    sc.start(path, 0.0)
    worst = 0.0
    for k in range(int((path.duration + 2.0) / dt)):
        t = k * dt
        x_d, _ = path.sample(t)
        worst = max(worst, float(np.linalg.norm(adm.x - x_d)))
        adm.step(sc.force(t, adm.x, adm.v))
    assert np.linalg.norm(adm.x - goal) < 1e-3
    assert worst < 0.03  # tracking error along the way (m)


# ---------------------------------------------------------------- primitives


def _run(runner: PrimitiveRunner, t_end: float, dt: float = 0.01):
    out = []
    for k in range(int(t_end / dt) + 1):
        out.append(runner.reference(k * dt))
    return out


def test_reach_primitive_ends_at_the_target() -> None:
    pr = PrimitiveRunner()
    target = np.array([0.55, -0.25, 0.2])
    pr.start("reach", target, (0.55, 0.0, 0.35), t=1.0)
    assert not pr.done(1.0)
    x_end, v_end = pr.reference(pr.end_time + 0.1)
    assert np.allclose(x_end, target) and np.allclose(v_end, 0.0)
    assert pr.done(pr.end_time)
    assert pr.done(pr.end_time, x_now=target + 0.005)
    assert not pr.done(pr.end_time, x_now=target + 0.05)


def test_tap_goes_down_depth_and_back() -> None:
    pr = PrimitiveRunner(tap=TapSettings(depth=0.03))
    target = np.array([0.55, -0.25, 0.2])
    pr.start("tap", target, target + np.array([0.0, 0.0, 0.05]), t=0.0)
    refs = _run(pr, pr.end_time + 0.5)
    zs = np.array([r[0][2] for r in refs])
    assert zs.min() == pytest.approx(0.17, abs=1e-9)
    assert zs[-1] == pytest.approx(0.2)
    assert all(np.allclose(r[0][:2], target[:2]) for r in refs)
    assert not pr.done(pr.end_time - 0.01) and pr.done(pr.end_time)


def test_hold_and_follow() -> None:
    pr = PrimitiveRunner()
    pr.start("hold", (0.5, 0.0, 0.3), (0.4, 0.0, 0.3), t=0.0)
    x, v = pr.reference(3.0)
    assert np.allclose(x, (0.5, 0.0, 0.3)) and np.allclose(v, 0.0)
    assert not pr.done(100.0)
    pr.start("follow", (0.5, 0.0, 0.3), (0.4, 0.0, 0.3), t=0.0)
    assert pr.reference(1.0) is None and not pr.done(100.0)
    pr.stop()
    assert pr.reference(1.0) is None


def test_unknown_primitive_and_bad_target() -> None:
    pr = PrimitiveRunner()
    with pytest.raises(ControlConfigError, match="unknown motion primitive 'jump'"):
        pr.start("jump", (0, 0, 0), (0, 0, 0), 0.0)
    with pytest.raises(ControlConfigError, match="target"):
        pr.start("reach", (np.inf, 0, 0), (0, 0, 0), 0.0)

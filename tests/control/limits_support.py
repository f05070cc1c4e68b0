"""A closed loop on the real pybullet back end with an independent record of every tick.

Used by the post-IK limit and stop tests: the controller runs at 1 kHz on the
pybullet arm, a scripted push ``force(t)`` (N, world) acts on the flange, and
each tick's command and measured state are recorded so the tests can check
them against the robot file's limits with their own arithmetic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hrcdsl.control.controller import CartesianController
from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.primitives import PrimitiveRunner
from hrcdsl.control.robot import RobotConfig, load_robot

DT = 1e-3
_CACHE: dict[str, tuple[RobotConfig, Kinematics]] = {}


def robot(name: str) -> tuple[RobotConfig, Kinematics]:
    if name not in _CACHE:
        cfg = load_robot(name)
        _CACHE[name] = (cfg, Kinematics(cfg))
    return _CACHE[name]


@dataclass
class Record:
    """Per tick: commanded joints, measured joints, FK of both (m), events, held flags."""

    cfg: RobotConfig
    q_cmd: list[np.ndarray] = field(default_factory=list)
    q_meas: list[np.ndarray] = field(default_factory=list)
    x_cmd: list[np.ndarray] = field(default_factory=list)
    x_meas: list[np.ndarray] = field(default_factory=list)
    events: list[tuple[str, ...]] = field(default_factory=list)
    held: list[bool] = field(default_factory=list)
    active: list[frozenset[str]] = field(default_factory=list)
    qd_meas: list[np.ndarray] = field(default_factory=list)
    wrench: list[np.ndarray] = field(default_factory=list)
    stop_tick: int | None = None

    def kinds(self) -> list[str]:
        return [k for ev in self.events for k in ev]


def closed_loop(name: str, force: Callable[[float], np.ndarray], n: int,
                target: np.ndarray | None = None, sensor_noise: float = 0.0,
                scene: bool = False) -> Record:
    """``n`` ticks of controller + pybullet; ``target`` (m) is reached with Eq. 7 if given."""
    from hrcdsl.sim.pybullet_backend import PybulletBackend, SensorModel

    cfg, kin = robot(name)
    rec = Record(cfg)
    with PybulletBackend(cfg.urdf_path, cfg.ee_frame, tau_max=cfg.tau_max, q0=cfg.home_q,
                         dt=DT, sensor=SensorModel(noise_force=sensor_noise),
                         joint_names=cfg.joint_names, locked_joints=cfg.locked_joints) as pb:
        if scene:
            from hrcdsl.sim.scene import build_scene

            build_scene(pb.client_id, {})
        ctl = CartesianController(cfg, kin, DT)
        js = pb.joint_state()
        ctl.reset(js.q)
        pr = PrimitiveRunner()
        if target is not None:
            pr.start("reach", np.asarray(target, dtype=float), kin.fk(js.q), 0.0)
        for k in range(n):
            t = k * DT
            f = np.asarray(force(t), dtype=float)
            pb.apply_external_force(f)
            js = pb.joint_state()
            w = pb.wrench()
            out = ctl.step(t, js.q, js.dq, w, pr.reference(t) if target is not None else None)
            pb.command(out.q_cmd, out.dq_cmd)
            pb.step()
            rec.q_cmd.append(np.array(out.q_cmd))
            rec.q_meas.append(np.array(js.q))
            rec.x_cmd.append(kin.fk(out.q_cmd))
            rec.x_meas.append(kin.fk(js.q))
            rec.events.append(tuple(e.kind for e in out.events))
            rec.held.append(out.held)
            rec.active.append(ctl.safety.active)
            rec.qd_meas.append(np.array(js.dq))
            rec.wrench.append(np.array(w))
            if out.stopped and rec.stop_tick is None:
                rec.stop_tick = k
    return rec


def violations(rec: Record, q0: np.ndarray) -> list[str]:
    """Every tick whose command breaks a limit of the robot file (own arithmetic)."""
    from hrcdsl.robotmodel import robot_info

    cfg = rec.cfg
    ws = robot_info(cfg.name).workspace
    assert ws is not None
    floor = ws.box_min[2] + cfg.tracking_margin
    v_max, dq_max = cfg.cartesian_speed_limit, np.asarray(cfg.dq_max)
    ddq = np.asarray(cfg.ddq_max)
    bad: list[str] = []
    prev_q, prev_step = q0, np.zeros(cfg.nq)
    _, kin = robot(cfg.name)
    prev_x = kin.fk(q0)
    for k, (q, x) in enumerate(zip(rec.q_cmd, rec.x_cmd, strict=True)):
        step = q - prev_q
        if np.any(np.abs(step) > dq_max * DT + 1e-12):
            bad.append(f"tick {k}: joint speed {np.abs(step).max() / DT:.3f} rad/s")
        if np.any(q < cfg.q_min) or np.any(q > cfg.q_max):
            bad.append(f"tick {k}: joint position limit")
        speed = float(np.linalg.norm(x - prev_x)) / DT
        if speed > v_max + 1e-6:
            bad.append(f"tick {k}: EE speed of the command {speed:.4f} m/s")
        if ws.excess(tuple(x)) > 1e-9 or x[2] < floor - 1e-9:
            bad.append(f"tick {k}: command outside the workspace at {np.round(x, 4)}")
        acc_ok = np.all(np.abs(step - prev_step) <= ddq * DT * DT + 1e-12)
        if not acc_ok and not rec.held[k] and "accel_limit" not in rec.active[k]:
            bad.append(f"tick {k}: joint acceleration "
                       f"{np.abs(step - prev_step).max() / DT / DT:.2f} rad/s² unreported")
        prev_q, prev_step, prev_x = q, (np.zeros(cfg.nq) if rec.held[k] else step), x
    return bad


def trace_v2(rec: Record, every: int = 10) -> list[dict]:
    """The record as trace v2 tick objects (docs/trace.md), one per ``every`` control ticks."""
    out = []
    pending: list[dict] = []
    for k in range(len(rec.q_cmd)):
        pending += [{"kind": e, "cause": ""} for e in rec.events[k]]
        if k % every:
            continue
        out.append({
            "tick": len(out) + 1, "t": round(k * DT, 6),
            "q": rec.q_meas[k].tolist(), "qd": rec.qd_meas[k].tolist(),
            "q_cmd": rec.q_cmd[k].tolist(),
            "ee_pose": [*rec.x_meas[k].tolist(), 0.0, 0.0, 0.0, 1.0],
            "wrench_raw": rec.wrench[k].tolist(), "events": pending,
        })
        pending = []
    return out

"""The closed loop: executive + intention at 100 Hz, control + physics at 1 kHz.

:func:`run` executes a compiled :class:`~hrcdsl.ltm.Program` on a robot back
end (pybullet by default) with the simulated operator
(:mod:`hrcdsl.sim.operator`) pushing the end effector. Each control period
``dt = 1/control_rate`` (default 1 ms):

1. read the joint state and the F/T wrench from the back end;
2. every ``control_rate/executive_rate`` periods (default every 10th) run an
   executive tick (below);
3. sample the running primitive's reference ``(x_d, ẋ_d)`` (``None`` when no
   target wins: fully compliant) and step the
   :class:`~hrcdsl.control.controller.CartesianController` (force filter →
   Eq. 7 → admittance → limits → IK) and command the joints;
4. ask the operator for its hand force at the commanded end-effector motion,
   apply it to the end-effector link, add ``‖F_h‖·dt`` to the effort, step
   physics.

**Executive tick.** The :class:`~hrcdsl.executive.Observation` holds the
end-effector position and velocity from the Pinocchio kinematics of the
measured joints (``ẋ = J_v(q) q̇``), the controller's filtered human force
(N), and for every target a planned path with its length. Paths are
:class:`~hrcdsl.control.trajectory.MinJerkPath` straight lines planned from
the end-effector position when a target first needs one and again after
each accomplishment; they are kept between ticks, so Eq. 4 and the geometric
source see how far the hand pulls the end effector off them (the default
LSTM judges the push against the path from where the end effector is now,
:mod:`hrcdsl.intention.online`). A target's
``d(i)`` for Eq. 4 is the length still to go along its kept path: the
distance from the end effector to the path's closest point plus the rest of
the path from there. When the robot starts driving to a target, that
target's path becomes the robot's own planned path. The decision's
``drive`` becomes a primitive (:class:`~hrcdsl.control.primitives.PrimitiveRunner`)
started from the commanded end-effector position whenever the driven node,
primitive or target changes; a finished ``tap`` (or ``reach``) is reported
back in ``primitive_done``.

**Protective stop.** When the controller latches a protective stop (human
force above the robot's ``force_limit`` for ``force_limit_time``) the
primitive is dropped and the robot holds still; the stop clears by itself
once the measured force has stayed below ``stop_clear_force`` (N) for
``stop_clear_time`` (s) — the operator has let go — after which the
controller re-synchronises with the measured joints and the executive's
current drive is started afresh. A non-finite operator force is treated as
a sensor failure: nothing is applied, the sensor reads NaN, the controller
holds the last safe command and reports a ``fault``.

Everything is seeded (operator, sensor noise), so a run is deterministic per
:attr:`RunConfig.seed`.
"""

from __future__ import annotations

import json
import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
import numpy.typing as npt

from hrcdsl.errors import HrcError, UsageError
from hrcdsl.ltm import MODES, Mode, Primitive, Program
from hrcdsl.sim.operator import (
    OperatorParams,
    SimulatedOperator,
    order_from_visits,
    resolve_order,
)

if TYPE_CHECKING:
    from hrcdsl.control.kinematics import Kinematics
    from hrcdsl.control.robot import RobotConfig
    from hrcdsl.control.trajectory import MinJerkPath
    from hrcdsl.sim.backend import Backend

Vec = npt.NDArray[np.float64]
IntentionChoice = Literal["lstm", "geometric", "none"]


@dataclass(frozen=True)
class RunConfig:
    """How to run a program (SI units).

    ``mode``/``balance`` (``m_h`` ∈ [0, 1]) override the program's when set;
    ``robot`` a packaged name, robot TOML or URDF (default: the program's
    ``robot``, else ``iiwa``) with ``ee_frame`` for a bare URDF;
    ``operator`` the operator's target order (``"1,3,5,2,4"`` or keys; default
    a permutation drawn from ``seed``) and ``operator_params`` the person;
    ``duration`` simulated seconds before giving up; ``control_rate`` and
    ``executive_rate`` in Hz; ``intention`` ``lstm``, ``geometric``, ``none``
    or ``None`` (lstm, see :func:`make_intention`);
    ``sensor_noise`` std of the simulated F/T force noise (N); ``gui`` opens
    pybullet's window and paces the run to real time; ``trace`` a JSONL path;
    ``hysteresis`` the executive's bonus for the current winner (keeps a
    target once the operator lets go of a robot heading there);
    ``stop_clear_force`` (N) and ``stop_clear_time`` (s) clear a protective
    stop; ``path_points`` the polyline size of each planned path;
    ``reach_speed`` mean speed (m/s) of the robot's planned paths.
    """

    mode: Mode | None = None
    balance: float | None = None
    robot: str | None = None
    ee_frame: str | None = None
    operator: str | tuple[str, ...] | None = None
    operator_params: OperatorParams = field(default_factory=OperatorParams)
    seed: int = 0
    duration: float = 150.0
    control_rate: float = 1000.0
    executive_rate: float = 100.0
    intention: IntentionChoice | None = None
    sensor_noise: float = 0.2
    gui: bool = False
    trace: str | None = None
    hysteresis: float = 0.1
    stop_clear_force: float = 2.0
    stop_clear_time: float = 1.0
    path_points: int = 20
    reach_speed: float = 0.12

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise UsageError(f"--duration must be > 0 s, got {self.duration:g}")
        if self.mode is not None:
            if self.mode not in MODES:
                raise UsageError(
                    f"--mode must be one of {', '.join(MODES)}, got {str(self.mode)!r}")
            object.__setattr__(self, "mode", Mode(self.mode))
        if self.balance is not None and not (0.0 <= self.balance <= 1.0):
            raise UsageError(f"--balance is m_h and must lie in [0, 1], got {self.balance:g}")
        for name, rate in (("control_rate", self.control_rate),
                           ("executive_rate", self.executive_rate)):
            if not (math.isfinite(rate) and rate > 0):
                raise UsageError(f"{name} must be > 0 Hz, got {rate:g}")
        ratio = self.control_rate / self.executive_rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise UsageError("control_rate must be a whole multiple of executive_rate")
        if self.intention not in (None, "lstm", "geometric", "none"):
            raise UsageError(f"--intention must be lstm, geometric or none, got {self.intention!r}")
        if not (self.sensor_noise >= 0):
            raise UsageError("sensor_noise must be >= 0 N")
        if self.path_points < 2:
            raise UsageError("path_points must be >= 2")


@dataclass(frozen=True)
class RunResult:
    """What a run achieved.

    ``accomplished`` the root task was accomplished; ``order`` targets in the
    order their behaviors were accomplished; ``operator_order`` the order the
    operator wanted; ``execution_time`` s until the root was accomplished
    (else the simulated time run); ``effort`` the operator's ∫‖F_h‖dt in N·s;
    ``protective_stops`` and ``faults`` (non-finite inputs held) counts;
    ``wrong_approaches`` drives started toward a target other than the
    operator's current one; ``ticks`` executive ticks; ``mode``, ``balance``,
    ``intention`` what actually ran; ``wall_time`` s of real time;
    ``events`` the safety events as text.
    """

    accomplished: bool
    order: tuple[str, ...]
    operator_order: tuple[str, ...]
    execution_time: float
    effort: float
    protective_stops: int
    faults: int
    wrong_approaches: int
    ticks: int
    sim_time: float
    wall_time: float
    mode: str
    balance: float
    intention: str
    robot: str
    events: tuple[str, ...] = ()

    @property
    def in_operator_order(self) -> bool:
        """True when the targets were accomplished exactly in the operator's order."""
        return self.order == self.operator_order

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf


class OperatorLike(Protocol):
    """What the runner needs from an operator model (see :class:`SimulatedOperator`)."""

    @property
    def target(self) -> str | None:
        """The target the person wants next."""
        ...

    def force(self, t: float, x: Vec, v: Vec, robot_tapping: bool = False,
              robot_goal: Vec | None = None) -> Vec:
        """Hand force (3,) in N."""
        ...

    def notify_accomplished(self, key: str, t: float) -> None:
        """A target was accomplished at ``t`` s."""
        ...


Progress = Callable[[float, int], None]
"""Progress callback: ``(simulated time s, targets accomplished)``."""


def make_intention(choice: IntentionChoice | None) -> tuple[Any, str]:
    """The intention source for ``choice`` and its name.

    ``None`` is ``lstm``: the shipped LSTM (:func:`~hrcdsl.intention.load_default_source`,
    one batched network state per candidate target, docs/intention.md);
    ``geometric`` is the learning-free :class:`~hrcdsl.intention.GeometricIntention`,
    ``none`` no intention source (accessibility only). A missing or corrupt
    model file is a clear :class:`HrcError`.
    """
    if choice == "none":
        return None, "none"
    if choice == "geometric":
        from hrcdsl.intention import GeometricIntention

        return GeometricIntention(), "geometric"
    from hrcdsl.intention import load_default_source

    return load_default_source(), "lstm"


class _Paths:
    """The kept planned path per target and Eq. 4's remaining length ``d(i)``.

    Paths are straight, so the remaining length from ``x`` is computed for all
    targets at once: the distance to the closest path point plus the rest of
    the path beyond it.
    """

    def __init__(self, targets: Mapping[str, Vec], n_points: int) -> None:
        self.keys = list(targets)
        self.goals = np.array([targets[k] for k in self.keys], dtype=float).reshape(-1, 3)
        self.n = n_points
        self.polylines: dict[str, Vec] = {}
        self._start = np.zeros_like(self.goals)
        self._dir = np.zeros_like(self.goals)
        self._len = np.zeros(len(self.keys))
        self._have = np.zeros(len(self.keys), dtype=bool)

    def clear(self) -> None:
        """Forget every path (after an accomplishment): re-planned at the next update."""
        self.polylines.clear()
        self._have[:] = False

    def set(self, key: str, path: MinJerkPath) -> None:
        """Keep ``path`` as the planned path of target ``key``."""
        i = self.keys.index(key)
        self._start[i] = path.start
        self._dir[i] = path.direction
        self._len[i] = path.length
        self._have[i] = True
        self.polylines[key] = path.points(self.n)

    def update(self, x: Vec) -> dict[str, float]:
        """Plan the missing paths from ``x`` (m); ``d(i)`` (m) per target key."""
        if not self._have.all():
            from hrcdsl.control.trajectory import MinJerkPath

            for i in np.flatnonzero(~self._have).tolist():
                self.set(self.keys[i], MinJerkPath(x, self.goals[i]))
        s = np.einsum("ij,ij->i", x - self._start, self._dir)
        np.minimum(np.maximum(s, 0.0, out=s), self._len, out=s)  # np.clip, without its overhead
        off = x - (self._start + s[:, None] * self._dir)
        d = np.sqrt(np.einsum("ij,ij->i", off, off)) + (self._len - s)
        return dict(zip(self.keys, d.tolist(), strict=True))


class _Warp:
    """Time scaling of a primitive's reach segment along the robot's planned path.

    The reference ``x_d(t)`` of Eq. 7 is sampled at ``t + advance``. If the
    operator pushes the end effector further along the path than the
    reference has got, the reference skips ahead to the end effector's
    projection; if the operator holds it back, the reference waits at most
    ``lead`` (m) ahead of the projection (and its velocity ``ẋ_d`` is zeroed
    while it waits). So Eq. 7 constrains the robot *to* the path without
    pulling against the hand *along* it; sideways deviations are still pulled
    back. The min-jerk time law is inverted on a grid.
    """

    _TAU = np.linspace(0.0, 1.0, 401)
    _S = _TAU**3 * (10.0 - 15.0 * _TAU + 6.0 * _TAU**2)

    def __init__(self, path: MinJerkPath | None = None, t0: float = 0.0,
                 lead: float = 0.03) -> None:
        self.path = path
        self.t0 = t0
        self.lead = lead
        self.advance = 0.0
        self.waiting = False

    def update(self, t: float, x: Vec) -> None:
        """Re-time the reference at time ``t`` (s) for the admittance position ``x`` (m)."""
        p = self.path
        self.waiting = False
        if p is None or p.length <= 0.0 or p.duration <= 0.0:
            return
        local = t + self.advance - self.t0
        if local >= p.duration:
            return
        _, s_proj = p.closest(x)
        frac = s_proj / p.length
        s_ref = p.profile(local)[0]
        lead = self.lead / p.length
        if frac > s_ref:
            want = frac
        elif s_ref > frac + lead:
            want = frac + lead
            self.waiting = True
        else:
            return
        tau = float(np.interp(want, self._S, self._TAU))
        self.advance = tau * p.duration - (t - self.t0)


def run(
    program: Program,
    config: RunConfig | None = None,
    *,
    backend: Backend | None = None,
    operator: OperatorLike | None = None,
    intention: Any = None,
    progress: Progress | None = None,
) -> RunResult:
    """Run ``program`` to accomplishment or ``config.duration``; see the module docstring.

    ``backend`` defaults to a :class:`~hrcdsl.sim.pybullet_backend.PybulletBackend`
    with the program's scene; ``operator`` to a :class:`SimulatedOperator`
    following ``config.operator``; ``intention`` overrides ``config.intention``
    with a ready ``IntentionSource``. Raises :class:`HrcError` for bad input.
    """
    cfg = config or RunConfig()
    from hrcdsl.control.kinematics import Kinematics
    from hrcdsl.control.robot import load_robot
    from hrcdsl.executive import Executive

    robot_name = cfg.robot or program.robot or "iiwa"
    rcfg = load_robot(robot_name, cfg.ee_frame)
    kin = Kinematics(rcfg)
    dt = 1.0 / cfg.control_rate
    every = round(cfg.control_rate / cfg.executive_rate)
    targets = {k: np.asarray(t.position, dtype=float) for k, t in program.targets.items()}
    if not targets:
        raise HrcError("the program declares no targets: nothing for the robot to do")
    for key, why in rcfg.workspace.unreachable_targets({k: tuple(p) for k, p in targets.items()}):
        pos = targets[key]
        if why is not None:
            raise HrcError(
                f"target {key} at ({', '.join(f'{c:.3f}' for c in pos)}) m {why} "
                f"({rcfg.name}); move it within reach"
            )
    if intention is not None:
        source, intention_name = intention, type(intention).__name__
    else:
        source, intention_name = make_intention(cfg.intention)
    mode: str = cfg.mode or program.mode
    balance = cfg.balance if cfg.balance is not None else program.balance
    executive = Executive(program, balance=balance, mode=cfg.mode, intention=source,
                          hysteresis=cfg.hysteresis, d_max=rcfg.workspace.d_max)
    if cfg.operator is not None:
        order = resolve_order(cfg.operator, list(targets), seed=cfg.seed)
        check_order(executive, order)
    else:
        order = default_order(executive, list(targets), cfg.seed)
    if operator is None:
        operator = SimulatedOperator(
            targets, order, cfg.operator_params, seed=cfg.seed,
            radii={k: t.radius for k, t in program.targets.items()},
        )

    own_backend = backend is None
    if backend is None:
        from hrcdsl.sim.pybullet_backend import PybulletBackend, SensorModel
        from hrcdsl.sim.scene import build_scene

        pb = PybulletBackend(
            rcfg.urdf_path, rcfg.ee_frame, tau_max=rcfg.tau_max, q0=rcfg.home_q, dt=dt,
            gui=cfg.gui, sensor=SensorModel(noise_force=cfg.sensor_noise), seed=cfg.seed,
            joint_names=rcfg.joint_names, locked_joints=rcfg.locked_joints,
        )
        build_scene(pb.client_id, program.targets)
        backend = pb
    if abs(backend.dt - dt) > 1e-12:
        raise HrcError(f"the back end steps at {backend.dt} s but the control period is {dt} s")
    injector = backend if hasattr(backend, "apply_external_force") else None

    trace_fh: IO[str] | None = None
    try:
        if cfg.trace:
            try:
                trace_fh = open(cfg.trace, "w", encoding="utf-8")  # noqa: SIM115
            except OSError as exc:
                raise UsageError(f"cannot write the trace {cfg.trace}: {exc}") from None
        return _loop(program, cfg, rcfg.name, mode, balance, intention_name, order, backend,
                     injector, operator, executive, kin, rcfg, targets, dt, every,
                     trace_fh, progress)
    finally:
        if trace_fh is not None:
            trace_fh.close()
        if own_backend:
            backend.close()


def _loop(program: Program, cfg: RunConfig, robot_name: str, mode: str, balance: float,
          intention_name: str, order: tuple[str, ...], backend: Backend, injector: Any,
          operator: OperatorLike, executive: Any, kin: Kinematics, rcfg: RobotConfig,
          targets: Mapping[str, Vec], dt: float, every: int, trace_fh: IO[str] | None,
          progress: Progress | None) -> RunResult:
    from hrcdsl.control.controller import CartesianController
    from hrcdsl.control.primitives import PrimitiveRunner, TapSettings
    from hrcdsl.control.trajectory import MinJerkPath
    from hrcdsl.executive import Observation

    wall0 = _time.perf_counter()
    controller = CartesianController(rcfg, kin, dt)
    prim = PrimitiveRunner(speed=cfg.reach_speed)
    js = backend.joint_state()
    controller.reset(js.q)
    paths = _Paths(targets, cfg.path_points)
    n_steps = round(cfg.duration / dt)
    nan3 = np.full(3, np.nan)
    zero3 = np.zeros(3)

    effort = 0.0
    accomplished_order: list[str] = []
    events: list[str] = []
    drive_key: tuple[str, str, str | None] | None = None
    drive_target: str | None = None
    drive_primitive: Primitive | None = None
    done_nodes: frozenset[str] = frozenset()
    finished_nodes: set[str] = set()
    wrong = 0
    ticks = 0
    faults = 0
    stops = 0
    quiet_since: float | None = None
    finished_at: float | None = None
    x_cmd = kin.fk(js.q)
    v_cmd = np.zeros(3)
    f_h_filt = np.zeros(3)  # the observation's human force: the controller's filtered f_h (N)
    last_progress = -1.0
    pace = cfg.gui
    sensor_bad = False
    warp = _Warp()
    # Bound once: these run every control period (1 kHz).
    read_joints, read_wrench = backend.joint_state, backend.wrench
    send_command, step_physics = backend.command, backend.step
    control_step, hand_force = controller.step, operator.force
    safety = controller.safety

    for k in range(n_steps):
        t = k * dt
        js = read_joints()
        wrench = read_wrench()
        f_meas = nan3 if sensor_bad else wrench[:3]

        if k % every == 0:
            x_ee, _, J = kin.fk_jacobian(js.q)
            x_ee = np.array(x_ee)
            v_ee = np.asarray(J[:3] @ js.dq, dtype=float)
            lengths = paths.update(x_ee)
            obs = Observation(
                time=t, ee_position=x_ee, ee_velocity=v_ee, human_force=f_h_filt.copy(),
                path_lengths=lengths, paths=dict(paths.polylines), primitive_done=done_nodes,
            )
            decision = executive.tick(obs)
            ticks += 1
            newly = _finished_targets(executive, decision, finished_nodes)
            for key in newly:
                accomplished_order.append(key)
                operator.notify_accomplished(key, t)
            if newly:
                paths.clear()
            if trace_fh is not None:
                rec = dict(executive.record())
                rec["ee_position"] = [round(float(c), 6) for c in x_ee]
                rec["human_force"] = [round(float(c), 4) for c in f_h_filt]
                trace_fh.write(json.dumps(rec, default=_json_default) + "\n")
            if _root_accomplished(decision):
                finished_at = t
                break
            drive = decision.drive
            if controller.stopped:
                drive = None
            new_key = None if drive is None else (str(drive.node), str(drive.primitive),
                                                   None if drive.target is None
                                                   else str(drive.target))
            if new_key != drive_key:
                drive_key = new_key
                done_nodes = frozenset()
                if drive is None or not drive.primitive.moves:
                    prim.stop()
                    drive_target = drive_primitive = None
                else:
                    drive_primitive = Primitive(drive.primitive)
                    drive_target = None if drive.target is None else str(drive.target)
                    if drive_primitive == Primitive.FOLLOW or drive.position is None:
                        prim.stop()
                    else:
                        start = controller.admittance.x.copy()
                        goal = np.asarray(drive.position, dtype=float)
                        if drive_primitive == Primitive.TAP:
                            prim.tap = TapSettings(depth=_tap_depth(program, drive_target))
                        prim.start(drive_primitive, goal, start, t)
                        reach = MinJerkPath(start, goal, speed=cfg.reach_speed)
                        warp = _Warp(reach if drive_primitive.plans_path else None, t)
                        if drive_target is not None and drive_target in targets:
                            paths.set(drive_target, reach)
                        if (drive_target is not None and operator.target is not None
                                and drive_target != operator.target
                                and drive_primitive.plans_path):
                            wrong += 1
            elif (drive is not None and drive_primitive is not None and drive_primitive.plans_path
                  and prim.done(t + warp.advance)):
                done_nodes = frozenset({str(drive.node)})
            if drive_key is not None:
                warp.update(t, controller.admittance.x)
            if progress is not None and t - last_progress >= 0.5:
                last_progress = t
                progress(t, len(accomplished_order))

        ref = prim.reference(t + warp.advance) if drive_key is not None else None
        if ref is not None and warp.waiting:
            ref = (ref[0], zero3)
        out = control_step(t, js.q, js.dq, f_meas, ref)
        for ev in out.events:
            events.append(str(ev))
            if ev.kind == "fault":
                faults += 1
            elif ev.kind == "protective_stop":
                stops += 1
                prim.stop()
                drive_key = None
        if not out.held:
            x_cmd, v_cmd = out.x_cmd, out.v_cmd
            f_h_filt = out.f_h
        else:
            f_h_filt = zero3
        send_command(out.q_cmd, out.dq_cmd)

        if safety.stopped:
            mag = float(np.linalg.norm(f_meas)) if np.all(np.isfinite(f_meas)) else math.inf
            if mag < cfg.stop_clear_force:
                quiet_since = t if quiet_since is None else quiet_since
                if t - quiet_since >= cfg.stop_clear_time:
                    ev = controller.reset_stop(t, backend.joint_state().q)
                    events.append(str(ev))
                    quiet_since = None
                    drive_key = None  # the next tick restarts the executive's drive
            else:
                quiet_since = None

        driving = ref is not None and not out.held
        tapping = (driving and drive_primitive == Primitive.TAP and drive_target is not None
                   and drive_target == operator.target)
        f_h = hand_force(t, x_cmd, v_cmd, tapping, prim.goal() if driving else None)
        if injector is not None:
            f2 = float(f_h @ f_h)
            if math.isfinite(f2):
                injector.apply_external_force(f_h)
                effort += math.sqrt(f2) * dt
                sensor_bad = False
            else:
                injector.apply_external_force(zero3)
                sensor_bad = True
        step_physics()
        if pace:
            lag = (k + 1) * dt - (_time.perf_counter() - wall0)
            if lag > 0:
                _time.sleep(lag)

    sim_time = finished_at if finished_at is not None else n_steps * dt
    if progress is not None:
        progress(sim_time, len(accomplished_order))
    return RunResult(
        accomplished=finished_at is not None,
        order=tuple(accomplished_order),
        operator_order=order,
        execution_time=sim_time,
        effort=effort,
        protective_stops=stops,
        faults=faults,
        wrong_approaches=wrong,
        ticks=ticks,
        sim_time=sim_time,
        wall_time=_time.perf_counter() - wall0,
        mode=mode,
        balance=float(balance),
        intention=intention_name,
        robot=robot_name,
        events=tuple(events),
    )


def _finished_targets(executive: Any, decision: Any, seen: set[str]) -> list[str]:
    """Targets finished this tick, as the operator sees them (in the run's order).

    A target is finished when a ``reach`` or ``tap`` behavior on it was
    accomplished this tick and no sibling behavior on the same target is still
    open (not accomplished, no accomplished ancestor): in the tapping task the
    hole is finished by its tap, not by the approach that reached it; a
    ``visit(ID)`` that only reaches its waypoint finishes it; a pick-and-place
    finishes the object with the grasp and the basket with the drop. A
    behavior inside a task accomplished on an earlier tick does not count (a
    finished pick's ``carry`` reached again). Each behavior finishes its
    target once per run (``seen`` collects them: a
    ``reach`` is accomplished again whenever the robot comes back).
    """
    ids = [str(n) for n in decision.newly_accomplished]
    if not ids:  # most ticks
        return []
    out: list[str] = []
    newly = set(ids)
    for nid in ids:
        if nid in seen:
            continue
        view = executive.view(nid)
        spec = view.spec
        if spec is None or spec.target is None or not spec.primitive.finishes_target:
            continue
        if _in_finished_task(executive, view, newly):
            continue  # a reach of a task finished earlier, reached again
        key = str(spec.target)
        if key in out:
            continue
        if view.parent is not None:
            siblings = (executive.view(c) for c in executive.view(view.parent).children)
            if any(
                s.id != view.id and s.spec is not None and s.spec.target is not None
                and str(s.spec.target) == key and not s.accomplished
                and not s.ancestor_accomplished
                for s in siblings
            ):
                continue
        seen.add(view.id)
        out.append(key)
    return out


def visit_groups(executive: Any) -> list[tuple[str, ...]] | None:
    """The tasks' tap targets, when some target is tapped by several tasks; else ``None``.

    One tuple per task (WM node) holding ``tap`` behaviors, its tap targets in
    listed order: ``pick_two.hrc`` gives ``(object(1), basket)`` and
    ``(object(2), basket)``; ``tapping.hrc`` (each hole tapped once) ``None``.
    """
    groups: dict[str, list[str]] = {}
    for v in executive.views():
        spec = v.spec
        if spec is not None and spec.primitive == Primitive.TAP and spec.target is not None \
                and v.parent is not None:
            groups.setdefault(v.parent, []).append(str(spec.target))
    flat = [k for g in groups.values() for k in g]
    if len(flat) == len(set(flat)):
        return None
    return [tuple(g) for g in groups.values()]


def default_order(executive: Any, keys: Sequence[str], seed: int) -> tuple[str, ...]:
    """The simulated operator's order when none is given, drawn from ``seed``.

    A permutation of the targets (:func:`~hrcdsl.sim.operator.resolve_order`)
    when every target is tapped by at most one behavior (the tapping task).
    When some target is tapped by several — a basket that every
    pick-and-place drops into — the person takes the tasks holding ``tap``
    behaviors in a random order and visits each task's tap targets in its
    listed order (object, basket, other object, basket; :func:`visit_groups`).
    """
    visits = visit_groups(executive)
    if visits is None:
        return resolve_order(None, keys, seed=seed)
    return order_from_visits(visits, np.random.default_rng(seed))


def check_order(executive: Any, order: Sequence[str]) -> None:
    """Refuse an operator order that lists a target more often than the task can finish it.

    A target can be finished once per task that holds a ``reach`` or ``tap``
    behavior on it (see :func:`_finished_targets`): a hole once, the basket of
    ``pick_two.hrc`` once per object. Raises :class:`UsageError`.
    """
    tasks: dict[str, set[str]] = {}
    for v in executive.views():
        spec = v.spec
        if spec is not None and spec.target is not None and spec.primitive.finishes_target:
            tasks.setdefault(str(spec.target), set()).add(str(v.parent))
    for key in dict.fromkeys(order):
        n, cap = order.count(key), len(tasks.get(key, ()))
        if n > cap:
            times = "once" if cap == 1 else f"{cap} times"
            what = (f"finishes it {times}" if cap else "has no reach or tap behavior on it")
            raise UsageError(f"--operator lists {key} {n} times, but the task {what}")


def _in_finished_task(executive: Any, view: Any, newly: set[str]) -> bool:
    """Whether an ancestor of ``view`` was accomplished before this tick."""
    parent = view.parent
    while parent is not None:
        pv = executive.view(parent)
        if pv.accomplished and pv.id not in newly:
            return True
        parent = pv.parent
    return False


def _tap_depth(program: Program, target: str | None) -> float:
    """Tap depth (m): 3 cm, but at most 75 % of the target's radius.

    The tool then stays within ``reached(target)`` while it is in the hole, so
    a tap behavior released by ``reached(...)`` is not cut off mid-tap.
    """
    t = program.targets.get(target) if target is not None else None
    return 0.03 if t is None else min(0.03, 0.75 * float(t.radius))


def _root_accomplished(decision: Any) -> bool:
    acc = getattr(decision, "accomplished", False)
    return bool(acc) if isinstance(acc, bool) else False


def _json_default(o: object) -> object:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.floating | np.integer):
        return o.item()
    if isinstance(o, frozenset | set | tuple):
        return list(o)
    return str(o)


def summary_lines(result: RunResult) -> list[str]:
    """The human-readable summary of ``result`` (one item per line)."""
    status = "accomplished" if result.accomplished else "NOT accomplished"
    ok = "in the operator's order" if result.in_operator_order else "NOT in the operator's order"
    lines = [
        f"task {status} in {result.execution_time:.2f} s simulated "
        f"({result.mode} mode, m_h = {result.balance:g}, intention: {result.intention}, "
        f"robot: {result.robot})",
        f"targets accomplished: {', '.join(result.order) or '(none)'} ({ok})",
        f"operator's order:     {', '.join(result.operator_order)}",
        f"operator effort:      {result.effort:.2f} N·s",
        f"protective stops:     {result.protective_stops}",
        f"wrong-target approaches: {result.wrong_approaches}",
        f"faults held:          {result.faults}",
        f"real-time factor:     {result.realtime_factor:.1f}x ({result.ticks} executive ticks)",
    ]
    return lines

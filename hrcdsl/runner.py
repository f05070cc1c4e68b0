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

**Never fight the person (yield).** In every mode and with every intention
source, when the filtered human force is at least ``yield_force`` (N,
default :data:`YIELD_FORCE` = 10 N) and points more than 60° away from the
robot's own motion (toward its running primitive's goal) for
``yield_time`` (s, default :data:`YIELD_TIME` = 0.5 s), the robot *yields*:
it stops driving its reference and stays fully compliant (admittance only)
while the executive keeps ticking. It yields until the person lets go (the
force stays below :data:`YIELD_RELEASE_FORCE` = 2 N for
:data:`YIELD_RELEASE_TIME` = 0.3 s; the executive's drive then starts
afresh) or the estimate agrees with them (the executive's drive changes to
another behavior, which the robot then drives). So a person never holds
more than ``yield_force`` against the robot's motion for longer than
``yield_time`` plus one executive period. Each yield and its end are events
(``yield``/``yield_end``) in the summary and the trace (a ``yielding`` field
on the ticks while the robot yields).

Everything is seeded (operator, sensor noise), so a run is deterministic per
:attr:`RunConfig.seed`.

**Pieces.** :class:`ClosedLoop` runs the periods and ticks over
:class:`LoopParts`: a :class:`DriveTracker` (the executive's drive → the
running primitive, its :class:`~hrcdsl.control.trajectory.ReferenceWarp` and
``primitive_done``), a :class:`StopLatch` (when a protective stop may clear),
an :class:`OperatorHand` (applies the hand force, integrates the effort), a
:class:`TraceWriter` (one JSON line per tick) and a :class:`Tally` (counts,
builds the :class:`RunResult`). Which targets a tick finished, the operator
order's feasibility and the default order's visit groups are questions about
the task, answered by :mod:`hrcdsl.executive.structure`; the default order
itself is :func:`hrcdsl.sim.operator.default_order`.
"""

from __future__ import annotations

import json
import math
import time as _time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import IO, TYPE_CHECKING, Protocol, cast

import numpy as np
import numpy.typing as npt

from hrcdsl.control.primitives import PrimitiveRunner, TapSettings
from hrcdsl.control.trajectory import MinJerkPath, ReferenceWarp, TargetPaths
from hrcdsl.errors import HrcError, UsageError
from hrcdsl.executive import Decision, Drive, Executive, IntentionSource, Observation
from hrcdsl.executive.orders import dry_run, feasible_order
from hrcdsl.executive.structure import (
    check_order,
    finished_targets,
    index,
    visit_groups,
    why_robot,
    why_unfinished,
)
from hrcdsl.intention.sources import IntentionPluginError
from hrcdsl.ltm import MODES, Mode, PluginPrimitive, Primitive, Program
from hrcdsl.plugins.host import PluginFault, PluginHost, RobotState
from hrcdsl.sim.human import make_operator
from hrcdsl.sim.operator import OperatorParams, default_order, resolve_order

if TYPE_CHECKING:
    from hrcdsl.control.controller import CartesianController, ControlOutput
    from hrcdsl.control.kinematics import Kinematics
    from hrcdsl.control.robot import RobotConfig
    from hrcdsl.control.safety import Event
    from hrcdsl.sim.backend import Backend, ForceInjector, JointState
    from hrcdsl.sim.objects import SceneSpec

Vec = npt.NDArray[np.float64]
IntentionChoice = str
"""An ``--intention`` name: ``lstm``, ``geometric``, ``none`` or a plugin's.

See :mod:`hrcdsl.intention.sources`.
"""

YIELD_FORCE = 10.0
"""N: a push this strong against the robot's motion, held :data:`YIELD_TIME`, makes it yield.

Well above the guided mode's hand-guidance threshold (3 N) and incidental
contact, well below the 50 N protective stop of the packaged robots.
"""
YIELD_TIME = 0.5
"""s: how long the push must be held before the robot yields (the bound on fighting)."""
YIELD_COS = 0.5
"""A push is *against* the robot's motion when its cosine with the robot's heading is below this."""
YIELD_RELEASE_FORCE = 2.0
"""N: the person has let go once the force stays below this for :data:`YIELD_RELEASE_TIME`."""
YIELD_RELEASE_TIME = 0.3
"""s: see :data:`YIELD_RELEASE_FORCE`."""


@dataclass(frozen=True)
class RunConfig:
    """How to run a program (SI units).

    ``mode``/``balance`` (``m_h`` ∈ [0, 1]) override the program's when set;
    ``robot`` a packaged name, robot TOML or URDF (default: the program's
    ``robot``, else ``iiwa``) with ``ee_frame`` for a bare URDF;
    ``operator`` the operator's target order (``"1,3,5,2,4"`` or keys; default
    a permutation drawn from ``seed``) and ``operator_params`` the person;
    ``duration`` simulated seconds before giving up; ``control_rate`` and
    ``executive_rate`` in Hz; ``intention`` ``lstm``, ``geometric``, ``none``,
    an intention plugin's name or ``None`` (lstm, see :func:`make_intention`);
    ``model`` a model file for it (``None``: the shipped LSTM);
    ``sensor_noise`` std of the simulated F/T force noise (N); ``gui`` opens
    pybullet's window and paces the run to real time; ``trace`` a JSONL path;
    ``hysteresis`` the executive's bonus for the current winner (keeps a
    target once the operator lets go of a robot heading there);
    ``stop_clear_force`` (N) and ``stop_clear_time`` (s) clear a protective
    stop; ``path_points`` the polyline size of each planned path;
    ``reach_speed`` mean speed (m/s) of the robot's planned paths;
    ``yield_force`` (N) and ``yield_time`` (s) when the robot yields to a
    push against its motion (module docstring; ``yield_force=inf`` never).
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
    yield_force: float = YIELD_FORCE
    yield_time: float = YIELD_TIME
    model: str | None = None
    plugin_budget: float | None = None
    """CPU seconds any plugin call may take, 10× that blocked (``None``: each plugin's own;
    plugins.md)."""
    scene: str | None = None
    """The scene file of real objects (docs/gripper.md); ``None``: ``NAME.scene.toml`` beside
    the task file ``NAME.hrc`` when there is one; ``""``: no objects."""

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
        if self.intention is not None or self.model is not None:
            from hrcdsl.intention.sources import check_choice

            check_choice(self.intention, self.model)
        if not (self.sensor_noise >= 0):
            raise UsageError("sensor_noise must be >= 0 N")
        if self.path_points < 2:
            raise UsageError("path_points must be >= 2")
        if not (self.yield_force > 0 and self.yield_time >= 0 and math.isfinite(self.yield_time)):
            raise UsageError("yield_force must be > 0 N and yield_time a finite time >= 0 s")
        if self.plugin_budget is not None and not (
                math.isfinite(self.plugin_budget) and self.plugin_budget > 0):
            raise UsageError(f"--plugin-budget must be > 0 s, got {self.plugin_budget:g}")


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
    ``longest_push`` (s) the longest the person held a push of at least
    ``yield_force`` against the robot's motion while it kept driving (at
    most ``yield_time`` plus an executive period: the yield bound);
    ``events`` the safety and yield events as text; ``yields`` how often
    the robot yielded to a push against its motion, ``yielding_at_end``
    whether it still did when the run ended; ``why`` the reasons a run
    that was not accomplished was not, from the executive's state at the
    end (the unmet postcondition, the releaser that blocks, the contention
    lost, the target never reached, the yield that never ended).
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
    yields: int = 0
    yielding_at_end: bool = False
    why: tuple[str, ...] = ()
    plugin_fault: str | None = None
    """Why a plugin stopped the run (docs/plugins.md), ``None``: none did."""
    longest_push: float = 0.0
    scene: str = ""
    """The scene file whose objects the run had (docs/gripper.md), ``""``: none."""
    objects: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    """Each scene object's centre (m) when the run ended, in the scene file's order."""

    @property
    def in_operator_order(self) -> bool:
        """True when the targets were accomplished exactly in the operator's order."""
        return self.order == self.operator_order

    @property
    def follows_operator_order(self) -> bool:
        """True when the targets accomplished so far are the start of the operator's order."""
        return self.order == self.operator_order[:len(self.order)]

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


class TickSink(Protocol):
    """Receives the trace's header and tick records as dicts (``hrcdsl.view`` records them).

    Without a trace file the records it gets are *slim*: per node only
    ``released``, ``enabled``, ``accomplished``, ``mu``, ``a`` and ``s_h``, and
    of the robot side only ``q``, ``events`` and ``intention_p``
    (``docs/trace.md``), so recording costs the loop little.
    """

    def header(self, head: Mapping[str, object]) -> None:
        """The trace header (:func:`trace_header`)."""
        ...

    def tick(self, record: Mapping[str, object]) -> None:
        """One tick record."""
        ...
"""Progress callback: ``(simulated time s, targets accomplished)``."""


def make_intention(choice: IntentionChoice | None,
                   model: str | None = None) -> tuple[IntentionSource | None, str]:
    """The intention source for ``choice`` reading ``model``, and its name.

    ``None`` is ``lstm``: the shipped LSTM (:func:`~hrcdsl.intention.load_default_source`,
    one batched network state per candidate target, docs/intention.md), or
    the network in ``model``; ``geometric`` is the learning-free
    :class:`~hrcdsl.intention.GeometricIntention`, ``none`` no intention
    source (accessibility only); any other name an intention plugin
    (:mod:`hrcdsl.intention.sources`). An unknown name, or a missing, corrupt
    or mis-shaped model file, is a clear :class:`HrcError` (exit 2).
    """
    from hrcdsl.intention.sources import make_source

    made = make_source(choice, model)
    return made.source, made.name


@dataclass(frozen=True)
class RunHeader:
    """What ran: ``mode``, ``balance`` (``m_h``), intention and robot names, operator's order."""

    mode: str
    balance: float
    intention: str
    robot: str
    operator_order: tuple[str, ...]
    robot_source: str = ""
    """What named the robot (a packaged name or a robot file path; ``""``: ``robot``)."""


class DriveTracker:
    """Turns the executive's ``drive`` into the running motion primitive.

    A primitive (:class:`~hrcdsl.control.primitives.PrimitiveRunner`) is
    started from the admittance position whenever the driven node, primitive
    or target changes; a path-planning primitive (``reach``, ``tap``) gets a
    :class:`~hrcdsl.control.trajectory.ReferenceWarp` and its path becomes
    the target's kept path in ``paths``. Once it has finished,
    :attr:`done_nodes` reports the node back to the executive
    (``primitive_done``) until the drive changes. ``reach_speed`` (m/s) is
    the mean speed of the planned paths.
    """

    def __init__(self, program: Program, paths: TargetPaths, prim: PrimitiveRunner,
                 reach_speed: float) -> None:
        self._program = program
        self._paths = paths
        self._targets = frozenset(paths.keys)
        self._prim = prim
        self._speed = reach_speed
        self._zero = np.zeros(3)
        self.key: tuple[str, str, str | None] | None = None
        """The drive being executed (node, primitive, target); ``None``: none."""
        self.target: str | None = None
        self.primitive: Primitive | None = None
        self.plugin = False
        """Whether the executed drive is a plugin primitive (it sets its own reference)."""
        self.done_nodes: frozenset[str] = frozenset()
        self.warp = ReferenceWarp()

    def follow(self, drive: Drive | None, t: float, x: Vec, operator_target: str | None) -> bool:
        """Execute ``drive`` at tick time ``t`` (s) from the admittance position ``x`` (m).

        Returns whether a path-planning drive toward a target other than
        ``operator_target`` (the person's) was started: a wrong approach.
        """
        key = None if drive is None else (str(drive.node), str(drive.primitive),
                                          None if drive.target is None else str(drive.target))
        wrong = False
        if key != self.key:
            self.key = key
            self.done_nodes = frozenset()
            wrong = self._start(drive, t, x, operator_target)
        elif (drive is not None and self.primitive is not None and self.primitive.plans_path
              and self._prim.done(t + self.warp.advance)):
            self.done_nodes = frozenset({str(drive.node)})
        if self.key is not None:
            self.warp.update(t, x)
        return wrong

    def _start(self, drive: Drive | None, t: float, x: Vec, operator_target: str | None) -> bool:
        prim = self._prim
        self.plugin = False
        if drive is None or not drive.primitive.moves:
            prim.stop()
            self.target = self.primitive = None
            return False
        self.target = target = None if drive.target is None else str(drive.target)
        if isinstance(drive.primitive, PluginPrimitive):  # its own reference (plugins.host)
            prim.stop()
            self.primitive = None
            self.plugin = drive.primitive.finishes_target
            return False
        self.primitive = primitive = Primitive(drive.primitive)
        if primitive == Primitive.FOLLOW or drive.position is None:
            prim.stop()
            return False
        start = x.copy()
        goal = np.asarray(drive.position, dtype=float)
        if primitive == Primitive.TAP:
            prim.tap = TapSettings(depth=_tap_depth(self._program, target))
        prim.start(primitive, goal, start, t)
        reach = MinJerkPath(start, goal, speed=self._speed)
        self.warp = ReferenceWarp(reach if primitive.plans_path else None, t)
        if target is not None and target in self._targets:
            self._paths.set(target, reach)
        return (target is not None and operator_target is not None
                and target != operator_target and primitive.plans_path)

    def halt(self) -> None:
        """Drop the primitive (a protective stop); the next tick restarts the drive."""
        self._prim.stop()
        self.key = None

    def invalidate(self) -> None:
        """Forget the executed drive (a stop cleared): the next tick starts it afresh."""
        self.key = None

    def reference(self, t: float) -> tuple[Vec, Vec] | None:
        """``(x_d, ẋ_d)`` (m, m/s) at control time ``t`` (s); ``None``: fully compliant."""
        if self.key is None:
            return None
        ref = self._prim.reference(t + self.warp.advance)
        if ref is not None and self.warp.waiting:
            return ref[0], self._zero
        return ref

    def taps(self, target: str | None) -> bool:
        """Whether the executed primitive works at ``target`` on its own.

        A tap there, or a plugin primitive that finishes ``target`` (a grasp):
        the person lets go meanwhile.
        """
        return ((self.primitive == Primitive.TAP or self.plugin) and self.target is not None
                and self.target == target)

    def goal(self) -> Vec | None:
        """Where the running primitive goes (m), ``None`` when none runs."""
        return self._prim.goal()


class StopLatch:
    """When a latched protective stop may clear.

    It may once the measured force stayed below ``clear_force`` (N) for
    ``clear_time`` (s): the operator has let go.
    """

    def __init__(self, clear_force: float, clear_time: float) -> None:
        self.clear_force = clear_force
        self.clear_time = clear_time
        self.quiet_since: float | None = None

    def should_clear(self, t: float, f_meas: Vec) -> bool:
        """Feed the measured force ``f_meas`` (N) at ``t`` (s) while stopped; True: clear now.

        A non-finite reading counts as a large force (not quiet).
        """
        mag = float(np.linalg.norm(f_meas)) if np.all(np.isfinite(f_meas)) else math.inf
        if mag >= self.clear_force:
            self.quiet_since = None
            return False
        if self.quiet_since is None:
            self.quiet_since = t
        if t - self.quiet_since >= self.clear_time:
            self.quiet_since = None
            return True
        return False


class YieldGuard:
    """Whether the robot must yield to the person: never fight a sustained push (module docstring).

    :meth:`filter` is called once per executive tick with the executive's
    drive and returns the drive the robot should execute: ``None`` while it
    yields. ``force`` (N) held at a cosine below ``cos`` with the robot's
    heading for ``time`` (s) starts a yield; it ends when the force stays
    below ``release_force`` (N) for ``release_time`` (s) or the executive
    drives another behavior. :attr:`events` collects ``yield``/``yield_end``
    events for the caller to drain.
    """

    def __init__(self, force: float = YIELD_FORCE, time: float = YIELD_TIME,
                 cos: float = YIELD_COS, release_force: float = YIELD_RELEASE_FORCE,
                 release_time: float = YIELD_RELEASE_TIME) -> None:
        self.force, self.time, self.cos = force, time, cos
        self.release_force, self.release_time = release_force, release_time
        self.node: str | None = None
        """The behavior the robot yielded from (``None``: not yielding)."""
        self.target: str | None = None
        self.since: float | None = None
        self.quiet_since: float | None = None
        self.count = 0
        self.longest = 0.0
        """s: the longest a push against the robot's motion was held while it kept driving."""
        self.events: list[Event] = []

    @property
    def yielding(self) -> bool:
        """Whether the robot yields now."""
        return self.node is not None

    def filter(self, t: float, drive: Drive | None, f_h: Vec, x: Vec,
               goal: Vec | None) -> Drive | None:
        """The drive to execute at ``t`` (s) given the filtered human force ``f_h`` (N).

        ``x`` is the end effector (m), ``goal`` where the running primitive
        goes (m; ``None`` when the robot does not drive).
        """
        f = math.sqrt(float(f_h @ f_h))
        if self.node is not None:
            return self._while_yielding(t, drive, f)
        if drive is None or goal is None or f < self.force:
            self.since = None
            return drive
        u = goal - x
        dist = math.sqrt(float(u @ u))
        if dist < 1e-3 or float(f_h @ u) >= self.cos * f * dist:
            self.since = None
            return drive
        if self.since is None:
            self.since = t
        self.longest = max(self.longest, t - self.since)
        if t - self.since < self.time:
            return drive
        self.node, self.target = drive.node, drive.target
        self.since = self.quiet_since = None
        self.count += 1
        self.events.append(_event(
            t, "yield", f"{f:.1f} N against the robot's motion toward {drive.target or 'its goal'} "
            f"for {self.time:g} s: robot stops driving {_short(drive.node)} and stays compliant"))
        return None

    def _while_yielding(self, t: float, drive: Drive | None, f: float) -> Drive | None:
        if drive is None or drive.node != self.node:
            what = "nothing" if drive is None else f"{_short(drive.node)}"
            self._end(t, f"the executive now drives {what}")
            return drive
        if f >= self.release_force:
            self.quiet_since = None
            return None
        if self.quiet_since is None:
            self.quiet_since = t
        if t - self.quiet_since < self.release_time:
            return None
        self._end(t, f"the person let go (below {self.release_force:g} N for "
                     f"{self.release_time:g} s); driving {_short(drive.node)} again")
        return drive

    def _end(self, t: float, why: str) -> None:
        self.events.append(_event(t, "yield_end", why))
        self.node = self.target = None
        self.quiet_since = None


def _event(t: float, kind: str, message: str) -> Event:
    from hrcdsl.control.safety import Event

    return Event(t, kind, message)


def _short(node_id: str) -> str:
    return node_id.rsplit("/", 1)[-1]


class OperatorHand:
    """Applies the operator's hand force to the end effector; integrates the effort ∫‖F_h‖dt (N·s).

    A non-finite force is a sensor failure: nothing is applied and
    :attr:`sensor_bad` tells the loop to read the sensor as NaN. Without an
    ``injector`` (a real robot) nothing is applied or counted.
    """

    def __init__(self, injector: ForceInjector | None, dt: float) -> None:
        self._injector = injector
        self._dt = dt
        self._zero = np.zeros(3)
        self.effort = 0.0
        self.sensor_bad = False

    def apply(self, f_h: Vec) -> None:
        """Apply ``f_h`` (3,) N for the coming control period."""
        injector = self._injector
        if injector is None:
            return
        f2 = float(f_h @ f_h)
        if math.isfinite(f2):
            injector.apply_external_force(f_h)
            self.effort += math.sqrt(f2) * self._dt
            self.sensor_bad = False
        else:
            injector.apply_external_force(self._zero)
            self.sensor_bad = True


class Tally:
    """Counts what a run did and builds its :class:`RunResult`."""

    def __init__(self) -> None:
        self.order: list[str] = []
        self.events: list[str] = []
        self.faults = 0
        self.stops = 0
        self.wrong = 0
        self.ticks = 0
        self.finished_nodes: set[str] = set()

    def finish(self, node: str, key: str) -> None:
        """Behavior ``node`` finished target ``key``."""
        self.finished_nodes.add(node)
        self.order.append(key)

    def event(self, ev: Event) -> None:
        """Record a safety event (faults and protective stops are counted)."""
        self.events.append(str(ev))
        if ev.kind == "fault":
            self.faults += 1
        elif ev.kind == "protective_stop":
            self.stops += 1

    def result(self, header: RunHeader, *, accomplished: bool, sim_time: float, effort: float,
               wall_time: float, yields: int = 0, yielding_at_end: bool = False,
               why: tuple[str, ...] = (), plugin_fault: str | None = None,
               longest_push: float = 0.0) -> RunResult:
        """The run's :class:`RunResult`."""
        return RunResult(
            accomplished=accomplished, order=tuple(self.order),
            operator_order=header.operator_order, execution_time=sim_time, effort=effort,
            protective_stops=self.stops, faults=self.faults, wrong_approaches=self.wrong,
            ticks=self.ticks, sim_time=sim_time, wall_time=wall_time, mode=header.mode,
            balance=float(header.balance), intention=header.intention, robot=header.robot,
            events=tuple(self.events), yields=yields, yielding_at_end=yielding_at_end, why=why,
            plugin_fault=plugin_fault,
            longest_push=longest_push,
        )


class TraceWriter:
    """Writes a trace (``docs/trace.md``): a header line, then one JSON line per executive tick.

    Each tick line is the executive's record plus the robot side. ``header``
    (see :func:`trace_header`) is written first when given. Events reported
    through :meth:`event` go into the next tick line's ``events``.
    """

    def __init__(self, fh: IO[str] | None, header: Mapping[str, object] | None = None,
                 sink: TickSink | None = None) -> None:
        self._fh = fh
        self.sink = sink
        self.full = fh is not None
        """Whether the records are full ones (a trace file is written), not a sink's slim ones."""
        self.events: list[dict[str, object]] = []
        if header is not None:
            if fh is not None:
                fh.write(json.dumps(dict(header), default=_json_default) + "\n")
            if sink is not None:
                sink.header(header)

    def event(self, t: float, kind: str, cause: str) -> None:
        """An event at ``t`` (s) of ``kind`` (stop, fault, limit, yield, accomplished, …)."""
        self.events.append({"t": round(float(t), 4), "kind": kind, "cause": cause})

    def write(self, record: Mapping[str, object], ee_position: Vec, human_force: Vec,
              yielding: str | None = None, robot: Mapping[str, object] | None = None) -> None:
        """``record`` (``Executive.record()``), ``ee_position`` (m), the ``human_force`` (N).

        ``yielding`` (the behavior the robot yields from) is written only
        while the robot yields; ``robot`` holds the v2 robot-side fields
        (``t``, ``q``, ``qd``, …); the pending events are written and cleared.
        """
        rec = self.build(record, ee_position, human_force, yielding, robot)
        if self._fh is not None:
            self._fh.write(json.dumps(rec, default=_json_default) + "\n")
        if self.sink is not None:
            self.sink.tick(rec)

    def build(self, record: Mapping[str, object], ee_position: Vec, human_force: Vec,
              yielding: str | None = None,
              robot: Mapping[str, object] | None = None) -> dict[str, object]:
        """The tick line :meth:`write` writes, as a dict (drains the pending events)."""
        rec = dict(record)
        rec["ee_position"] = [round(float(c), 6) for c in ee_position]
        rec["human_force"] = [round(float(c), 4) for c in human_force]
        if yielding is not None:
            rec["yielding"] = yielding
        if robot is not None:
            rec.update(robot)
            rec["events"] = self.events
            self.events = []
        return rec


def slim_record(executive: Executive, decision: Decision, tick: int) -> dict[str, object]:
    """What a :class:`TickSink` needs of ``Executive.record()`` (docs/view.md), built cheaply."""
    dv = decision.drive
    drive = None if dv is None else {
        "node": dv.node, "target": dv.target,
        "position": None if dv.position is None else dv.position.tolist()}
    return {
        "tick": tick, "time": decision.time, "nodes": executive.node_values(),
        "winners": dict(decision.winners), "drive": drive,
        "accomplished": bool(decision.accomplished),
        "newly_accomplished": list(decision.newly_accomplished),
    }


def intention_probabilities(source: object) -> dict[str, list[float]] | None:
    """The trace's ``intention_p``: P(C), P(DC), P(O), P(DO) per candidate target, 6 decimals.

    ``None`` when the source gives no class probabilities (the geometric
    source, none); ``{}`` before its first network step.
    """
    probs = getattr(source, "probabilities", None)
    if not callable(probs):
        return None
    out: dict[str, list[float]] = {}
    for key, p in probs().items():
        out[str(key)] = [round(float(c), 6) if math.isfinite(c) else 0.0 for c in p]
    return out


def _finite_list(a: Vec, digits: int) -> list[float | None]:
    """``a`` rounded to ``digits``; a non-finite entry (a failed sensor) is ``null``."""
    return [round(float(c), digits) if math.isfinite(c) else None for c in a]


def quaternion(R: Vec) -> tuple[float, float, float, float]:
    """The unit quaternion ``(qx, qy, qz, qw)`` of the rotation matrix ``R`` (3×3)."""
    m = np.asarray(R, dtype=float)
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + m[0, 0] - m[1, 1] - m[2, 2], 1e-300))
        q = (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + m[1, 1] - m[0, 0] - m[2, 2], 1e-300))
        q = ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 + m[2, 2] - m[0, 0] - m[1, 1], 1e-300))
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)
    n = math.sqrt(sum(c * c for c in q))
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def trace_header(program: Program, rcfg: RobotConfig, header: RunHeader,
                 executive: Executive) -> dict[str, object]:
    """The v2 header record: format, version, robot, its limits, the program's hash and structure.

    ``structure`` maps every node id (preorder) to its ``parent``, its
    releaser's and postcondition's source text and, for a behavior, its
    ``target``, ``primitive``, ``resources`` and whether the primitive
    finishes its target: with the base header's ``targets`` (positions, m),
    what ``hrcdsl explain`` needs besides the tick records.
    """
    from hrcdsl.tracefile import header as tracefile_header

    ws = rcfg.workspace
    structure: dict[str, object] = {}
    for v in executive.views():
        spec = v.spec
        structure[v.id] = {
            "parent": v.parent,
            "releaser": v.releaser.text,
            "postcondition": None if v.postcondition is None else v.postcondition.text,
            "behavior": None if spec is None else {
                "target": None if spec.target is None else str(spec.target),
                "primitive": str(spec.primitive),
                "resources": list(spec.resources),
                "finishes_target": bool(spec.primitive.finishes_target),
            },
        }
    return {
        **tracefile_header(program, rcfg.name),
        "robot_source": header.robot_source or rcfg.name,
        "joint_names": list(rcfg.joint_names),
        "program_files": [str(f) for f in program.files],
        "mode": header.mode, "balance": float(header.balance), "intention": header.intention,
        "operator_order": list(header.operator_order),
        "root": executive.root,
        "resources": list(program.resources),
        "limits": {
            "q_min": rcfg.q_min.tolist(), "q_max": rcfg.q_max.tolist(),
            "dq_max": rcfg.dq_max.tolist(),
            "cartesian_speed_limit": float(rcfg.cartesian_speed_limit),
            "force_limit": float(rcfg.force_limit),
            "force_limit_time": float(rcfg.force_limit_time),
            "box_min": list(ws.box_min), "box_max": list(ws.box_max),
            "center": list(ws.center), "reach": float(ws.reach),
            "base_radius": float(ws.base_radius), "shoulder_radius": float(ws.shoulder_radius),
        },
        "structure": structure,
    }


@dataclass
class LoopParts:
    """The pieces one :class:`ClosedLoop` wires together."""

    executive: Executive
    controller: CartesianController
    backend: Backend
    operator: OperatorLike
    kin: Kinematics
    paths: TargetPaths
    drive: DriveTracker
    latch: StopLatch
    hand: OperatorHand
    guard: YieldGuard
    trace: TraceWriter | None = None
    plugins: PluginHost | None = None
    """The run's behavior and sensor plugins (``None``: the program uses none)."""
    intention: IntentionSource | None = None
    """The intention source, read for the trace's ``intention_p`` (class probabilities)."""


class ClosedLoop:
    """One run: ``n_steps`` control periods of ``dt`` s, an executive tick every ``every``."""

    def __init__(self, parts: LoopParts, header: RunHeader, *, dt: float, every: int,
                 n_steps: int, pace: bool = False, progress: Progress | None = None) -> None:
        self.p = parts
        self.header = header
        self.dt, self.every, self.n_steps = dt, every, n_steps
        self.pace = pace
        self.progress = progress
        self.tally = Tally()
        q0 = parts.backend.joint_state().q
        parts.controller.reset(q0)
        self.x_cmd = parts.kin.fk(q0)
        self.v_cmd = np.zeros(3)
        self.f_h_filt = np.zeros(3)  # the observation's human force: the filtered f_h (N)
        self._last_progress = -1.0
        self._zero = np.zeros(3)
        self._resources = tuple(parts.executive.program.resources)
        self._open: frozenset[str] = frozenset()  # behaviors competing at the last tick
        self._wrench = np.zeros(6)  # the F/T reading of this period (N, N·m)
        self._held = False  # the last control period held its command (stop or fault)
        self._pending: tuple[dict[str, object], Vec, Vec, JointState] | None = None

    def run(self) -> RunResult:
        """Run to the root's accomplishment or ``n_steps``; the :class:`RunResult`."""
        wall0 = _time.perf_counter()
        backend, hand, dt = self.p.backend, self.p.hand, self.dt
        read_joints, read_wrench, step_physics = backend.joint_state, backend.wrench, backend.step
        nan3 = np.full(3, np.nan)
        nan6 = np.full(6, np.nan)
        finished_at: float | None = None
        plugins = self.p.plugins
        keep_wrench = self.p.trace is not None or plugins is not None
        fault: str | None = None
        t, js = 0.0, read_joints()
        try:
            if plugins is not None:
                plugins.start(0.0, self._robot_state(js, self._wrench))
            for k in range(self.n_steps):
                t = k * dt
                js = read_joints()
                wrench = read_wrench()
                f_meas = nan3 if hand.sensor_bad else wrench[:3]
                if keep_wrench:
                    self._wrench = nan6 if hand.sensor_bad else wrench
                if k % self.every == 0 and self._tick(t, js):
                    finished_at = t
                    break
                if plugins is not None and plugins.control_rate:
                    plugins.control(t, self._robot_state(js, self._wrench))
                out = self._control(t, js, f_meas)
                if self._pending is not None:
                    self._flush(out.q_cmd, out.dq_cmd)
                step_physics()
                if self.pace:
                    lag = (k + 1) * dt - (_time.perf_counter() - wall0)
                    if lag > 0:
                        _time.sleep(lag)
            if plugins is not None:
                t = finished_at if finished_at is not None else self.n_steps * dt
                plugins.close(t)
        except PluginFault as exc:
            fault = str(exc)
            finished_at = None
            self._plugin_fault(t, js, fault)
        except IntentionPluginError as exc:
            fault = f"{exc} at executive tick {self.tally.ticks}; the run was stopped"
            finished_at = None
            self._plugin_fault(t, js, fault)
        sim_time = finished_at if finished_at is not None else self.n_steps * dt
        if fault is not None:
            sim_time = t
        if self.progress is not None:
            self.progress(sim_time, len(self.tally.order))
        guard = self.p.guard
        why: tuple[str, ...] = ()
        if fault is not None:
            why = (fault,)
        elif finished_at is None:
            why = (f"the run ended after {sim_time:g} s (--duration) with the task open",
                   *self._why())
        return self.tally.result(self.header, accomplished=finished_at is not None,
                                 sim_time=sim_time, effort=hand.effort,
                                 wall_time=_time.perf_counter() - wall0, yields=guard.count,
                                 longest_push=guard.longest,
                                 yielding_at_end=guard.yielding, why=why, plugin_fault=fault)

    def _robot_state(self, js: JointState, wrench: Vec) -> RobotState:
        """The robot as a plugin call sees it (end effector from the joints, the F/T reading)."""
        x, _, J = self.p.kin.fk_jacobian(js.q)
        return RobotState(np.array(x), np.asarray(J[:3] @ js.dq, dtype=float),
                          np.asarray(wrench, dtype=float), self.f_h_filt)

    def _plugin_fault(self, t: float, js: JointState, why: str) -> None:
        """A plugin stopped the run at ``t`` (s): no further command; the trace gets the fault."""
        p = self.p
        if p.plugins is not None:
            p.plugins.abandon()
        self.tally.events.append(f"t={t:.3f}s plugin_fault: {why}")
        trace = p.trace
        if trace is None:
            return
        trace.event(t, "plugin_fault", why)
        if self._pending is None:
            x = np.array(p.kin.fk(js.q))
            self._pending = (p.executive.record(), x, self.f_h_filt, js)
        self._flush(p.controller.q_cmd, np.zeros_like(p.controller.q_cmd))

    def _why(self) -> tuple[str, ...]:
        """Why the run ended unaccomplished: the robot's side, then the executive's state."""
        p = self.p
        ex, guard, tracker, target = p.executive, p.guard, p.drive, p.operator.target
        drove_to, gap = None, None
        if target is not None and tracker.key is not None and tracker.target == target:
            goal = p.paths.goals[p.paths.keys.index(target)]
            drove_to, gap = target, float(np.linalg.norm(goal - self.x_cmd))
        lines = list(why_robot(guard.node, p.controller.stopped, drove_to, gap))
        winners = {r: ex.winner_of(r) for r in self._resources}
        lines.extend(why_unfinished(index(ex.views()), ex.root, winners, target))
        return tuple(lines)

    def _tick(self, t: float, js: JointState) -> bool:
        """One executive tick at ``t`` (s); True when the root task is accomplished."""
        p, tally = self.p, self.tally
        x_ee, _, J = p.kin.fk_jacobian(js.q)
        x_ee = np.array(x_ee)
        v_ee = np.asarray(J[:3] @ js.dq, dtype=float)
        lengths = p.paths.update(x_ee)
        plugins = p.plugins
        done = p.drive.done_nodes
        if plugins is not None:  # sensors and pending effects before the releasers
            plugins.before_tick(t, RobotState(x_ee, v_ee, self._wrench, self.f_h_filt))
            done = done | plugins.done_nodes
        obs = Observation(
            time=t, ee_position=x_ee, ee_velocity=v_ee, human_force=self.f_h_filt.copy(),
            path_lengths=lengths, paths=dict(p.paths.polylines),
            primitive_done=done,
        )
        decision = p.executive.tick(obs)
        tally.ticks += 1
        self._credit(decision, t)
        competitors = p.executive.competitors
        self._open = frozenset(b for r in self._resources for b in competitors(r))
        drive = None if p.controller.stopped else decision.drive
        if not decision.accomplished:
            drive = self._guard(t, drive)
        if p.trace is not None:
            # raw force while a stop or fault holds the command (the filter reads 0 then)
            f_obs = self._wrench[:3] if self._held else self.f_h_filt
            record = (p.executive.record() if p.trace.full
                      else slim_record(p.executive, decision, tally.ticks))
            self._pending = (record, x_ee, f_obs, js)
        if decision.accomplished:
            if self._pending is not None:
                self._flush(p.controller.q_cmd, np.zeros_like(p.controller.q_cmd))
            return True
        if plugins is not None:
            plugins.after_tick(t, decision, drive)
        if p.drive.follow(drive, t, p.controller.admittance.x, p.operator.target):
            tally.wrong += 1
        if self.progress is not None and t - self._last_progress >= 0.5:
            self._last_progress = t
            self.progress(t, len(tally.order))
        return False

    def _flush(self, q_cmd: Vec, dq_cmd: Vec) -> None:
        """Write the pending tick record with the joint command sent at its tick (rad, rad/s)."""
        p, trace = self.p, self.p.trace
        assert self._pending is not None and trace is not None
        record, x_ee, f_obs, js = self._pending
        self._pending = None
        probs = intention_probabilities(p.intention)
        if not trace.full:
            robot_slim: dict[str, object] = {"t": record.get("time"), "q": _finite_list(js.q, 6)}
            if probs is not None:
                robot_slim["intention_p"] = probs
            trace.write(record, x_ee, f_obs, p.guard.node, robot_slim)
            return
        _, R = p.kin.fk_pose(js.q)
        tracker = p.drive
        robot: dict[str, object] = {
            "t": record.get("time"),
            "q": _finite_list(js.q, 6), "qd": _finite_list(js.dq, 6),
            "q_cmd": _finite_list(q_cmd, 6), "qd_cmd": _finite_list(dq_cmd, 6),
            "ee_pose": [*_finite_list(x_ee, 6), *(round(c, 6) for c in quaternion(R))],
            "wrench_raw": _finite_list(self._wrench, 4),
            "wrench_filtered": _finite_list(self.f_h_filt, 4),
            "x_cmd": _finite_list(self.x_cmd, 6),
            "stopped": bool(p.controller.stopped),
            "operator_target": p.operator.target,
            "executing": tracker.target if tracker.key is not None else None,
        }
        if probs is not None:
            robot["intention_p"] = probs
        trace.write(record, x_ee, f_obs, p.guard.node, robot)

    def _guard(self, t: float, drive: Drive | None) -> Drive | None:
        """The drive after the yield guard; its events go to the tally."""
        guard, tracker = self.p.guard, self.p.drive
        goal = tracker.goal() if tracker.key is not None else None
        plugins = self.p.plugins
        if (goal is None and plugins is not None and drive is not None
                and isinstance(drive.primitive, PluginPrimitive)):
            goal = self._plugin_heading(plugins)
        out = guard.filter(t, drive, self.f_h_filt, self.x_cmd, goal)
        if guard.events:
            trace = self.p.trace
            for ev in guard.events:
                self.tally.event(ev)
                if trace is not None:
                    trace.event(ev.t, ev.kind, ev.message)
            guard.events.clear()
        return out

    def _plugin_heading(self, plugins: PluginHost) -> Vec | None:
        """Where a plugin behavior's reference pulls the robot (m), for the yield guard.

        A plugin primitive has no goal position; the robot's own motion is the
        pull of Eq. 7 toward its reference, ``(x_d − x) + ẋ_d·Kd/Kp`` ahead of the
        command (``None`` while it sets none, i.e. keeps the robot compliant).
        """
        ref = plugins.reference()
        if ref is None:
            return None
        c = self.p.controller
        lead = np.divide(c.Kd, c.Kp, out=np.zeros(3), where=c.Kp > 0)
        return np.asarray(ref[0] + ref[1] * lead, dtype=float)

    def _credit(self, decision: Decision, t: float) -> None:
        """Credit the targets finished this tick and tell the operator."""
        if not decision.newly_accomplished:  # most ticks
            return
        views = index(self.p.executive.views())
        done = finished_targets(views, decision.newly_accomplished, self.tally.finished_nodes,
                                self._open)
        trace = self.p.trace
        for node, key in done:
            self.tally.finish(node, key)
            self.p.operator.notify_accomplished(key, t)
            if trace is not None:
                trace.event(t, "accomplished", f"{node} finished {key}")
        if trace is not None and decision.accomplished:
            trace.event(t, "accomplished", f"the root task {self.p.executive.root}")
        if done:
            self.p.paths.clear()

    def _control(self, t: float, js: JointState, f_meas: Vec) -> ControlOutput:
        """One control period at ``t`` (s): Eq. 7 + admittance, command, stop latch, hand force."""
        p, drive = self.p, self.p.drive
        controller = p.controller
        ref = drive.reference(t)
        if p.plugins is not None and p.plugins.driving is not None:
            ref = p.plugins.reference()
        out = controller.step(t, js.q, js.dq, f_meas, ref)
        trace = p.trace
        for ev in out.events:
            self.tally.event(ev)
            if trace is not None:
                trace.event(ev.t, ev.kind, ev.message)
            if ev.kind == "protective_stop":
                drive.halt()
        self._held = out.held
        if not out.held:
            self.x_cmd, self.v_cmd = out.x_cmd, out.v_cmd
            self.f_h_filt = out.f_h
        else:
            self.f_h_filt = self._zero
        p.backend.command(out.q_cmd, out.dq_cmd)
        if controller.safety.stopped and p.latch.should_clear(t, f_meas):
            ev = controller.reset_stop(t, p.backend.joint_state().q)
            self.tally.events.append(str(ev))
            if trace is not None:
                trace.event(ev.t, ev.kind, ev.message)
            drive.invalidate()
        driving = ref is not None and not out.held
        f_h = p.operator.force(t, self.x_cmd, self.v_cmd, driving and drive.taps(p.operator.target),
                               drive.goal() if driving else None)
        p.hand.apply(f_h)
        return out


def run(
    program: Program,
    config: RunConfig | None = None,
    *,
    backend: Backend | None = None,
    operator: OperatorLike | None = None,
    intention: IntentionSource | None = None,
    progress: Progress | None = None,
    sink: TickSink | None = None,
) -> RunResult:
    """Run ``program`` to accomplishment or ``config.duration``; see the module docstring.

    ``backend`` defaults to a :class:`~hrcdsl.sim.pybullet_backend.PybulletBackend`
    with the program's scene; ``operator`` to a :class:`SimulatedOperator`
    following ``config.operator``; ``intention`` overrides ``config.intention``
    with a ready ``IntentionSource``. The scene file's objects (``config.scene``,
    docs/gripper.md) go into the default back end only; a given ``backend``
    brings its own world. Raises :class:`HrcError` for bad input.
    """
    from hrcdsl.control.kinematics import Kinematics
    from hrcdsl.control.robot import load_robot
    from hrcdsl.executive import Executive

    cfg = config or RunConfig()
    robot_source = cfg.robot or program.robot or "iiwa"
    rcfg = load_robot(robot_source, cfg.ee_frame)
    kin = Kinematics(rcfg)
    targets = _reachable_targets(program, kin, rcfg)
    source: IntentionSource | None = intention
    intention_name = type(intention).__name__
    if source is None:
        source, intention_name = make_intention(cfg.intention, cfg.model)
    balance = cfg.balance if cfg.balance is not None else program.balance
    executive = Executive(program, balance=balance, mode=cfg.mode, intention=source,
                          hysteresis=cfg.hysteresis, d_max=rcfg.workspace.d_max)
    order = _operator_order(program, executive, cfg, list(targets))
    if operator is None:
        operator = make_operator(
            targets, order, cfg.operator_params, seed=cfg.seed,
            radii={k: t.radius for k, t in program.targets.items()},
        )
    header = RunHeader(mode=cfg.mode or program.mode, balance=balance,
                       intention=intention_name, robot=rcfg.name, operator_order=order,
                       robot_source=robot_source)
    dt = 1.0 / cfg.control_rate
    own_backend = backend is None
    scene = _scene(program, cfg, rcfg) if own_backend else None
    if backend is None:
        backend = _pybullet_backend(program, cfg, rcfg, dt, scene)
    trace_fh: IO[str] | None = None
    try:
        if abs(backend.dt - dt) > 1e-12:
            raise HrcError(f"the back end steps at {backend.dt} s but the control period is {dt} s")
        if cfg.trace:
            try:
                trace_fh = open(cfg.trace, "w", encoding="utf-8")  # noqa: SIM115
            except OSError as exc:
                raise UsageError(f"cannot write the trace {cfg.trace}: {exc}") from None
        parts = _loop_parts(program, cfg, rcfg, kin, executive, backend, operator, targets, dt)
        if trace_fh is not None or sink is not None:
            parts.trace = TraceWriter(trace_fh, trace_header(program, rcfg, header, executive),
                                      sink)
            parts.intention = source
        loop = ClosedLoop(parts, header, dt=dt, every=round(cfg.control_rate / cfg.executive_rate),
                          n_steps=round(cfg.duration / dt), pace=cfg.gui, progress=progress)
        result = loop.run()
        if scene is not None:
            poses: dict[str, tuple[tuple[float, float, float], object]] = getattr(
                backend, "object_poses", dict)()
            result = replace(result, scene=scene.source, objects=tuple(
                (name, poses[name][0]) for name in scene.names() if name in poses))
        return result
    finally:
        if trace_fh is not None:
            trace_fh.close()
        if own_backend:
            backend.close()


def _reachable_targets(program: Program, kin: Kinematics, rcfg: RobotConfig) -> dict[str, Vec]:
    """The target positions (m) by key; :class:`HrcError` if none or one is unreachable."""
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
    return targets


def _operator_order(program: Program, executive: Executive, cfg: RunConfig,
                    keys: list[str]) -> tuple[str, ...]:
    """The operator's order: ``cfg.operator`` checked against the task, else the seeded default.

    A given order that the task cannot follow (a target listed more often
    than it can be finished, one whose behaviors are not released when its
    turn comes, too short to accomplish the root; :func:`~hrcdsl.executive.orders.dry_run`)
    is a :class:`UsageError` before anything runs, and so is one longer
    than the task needs. The default order (a seeded permutation, or task
    by task for a shared target) is cut to what the task needs, and
    replaced by a seeded order the task can follow when the dry run finds
    it cannot be followed.
    """
    views = executive.views()
    if cfg.operator is not None:
        order = resolve_order(cfg.operator, keys, seed=cfg.seed)
        check_order(views, order)
        problem = dry_run(program, order).problem
        if problem is not None:
            raise UsageError(problem)
        return order
    order = default_order(keys, cfg.seed, visit_groups(views))
    check = dry_run(program, order)
    if check.accomplished:
        return order[:check.used]  # a target shared by two tasks may be needed only once
    return feasible_order(program, cfg.seed) or order


def _scene(program: Program, cfg: RunConfig, rcfg: RobotConfig) -> SceneSpec | None:
    """The run's scene of real objects (``cfg.scene``, else beside the task file), checked.

    A missing, malformed or out-of-reach scene is a :class:`UsageError`
    (exit 2) before anything runs.
    """
    from pathlib import Path

    from hrcdsl.sim.objects import load_scene, scene_path_for, unreachable_objects

    if cfg.scene == "":
        return None
    if cfg.scene is None:
        if not program.files:
            return None
        path = scene_path_for(program.files[0])
        if not path.is_file():
            return None
    else:
        path = Path(cfg.scene)
    scene = load_scene(path, {k: tuple(t.position) for k, t in program.targets.items()})
    for name, why in unreachable_objects(scene, rcfg.workspace.violation):
        pos = next(o.position for o in scene.objects if o.name == name)
        raise UsageError(f"{path}: object {name!r} at ({', '.join(f'{c:.3f}' for c in pos)}) m "
                         f"{why} ({rcfg.name}); move it within reach")
    return scene


def _pybullet_backend(program: Program, cfg: RunConfig, rcfg: RobotConfig, dt: float,
                      scene: SceneSpec | None = None) -> Backend:
    """The default back end: pybullet with the program's scene and the ``scene`` objects."""
    from hrcdsl.sim.pybullet_backend import PybulletBackend, SensorModel
    from hrcdsl.sim.scene import build_scene

    pb = PybulletBackend(
        rcfg.urdf_path, rcfg.ee_frame, tau_max=rcfg.tau_max, q0=rcfg.home_q, dt=dt,
        gui=cfg.gui, sensor=SensorModel(noise_force=cfg.sensor_noise), seed=cfg.seed,
        joint_names=rcfg.joint_names, locked_joints=rcfg.locked_joints, gripper=rcfg.gripper,
    )
    build_scene(pb.client_id, program.targets)
    if scene is not None:
        pb.add_scene(scene, extent=[tuple(t.position) for t in program.targets.values()])
    return pb


def _loop_parts(program: Program, cfg: RunConfig, rcfg: RobotConfig, kin: Kinematics,
                executive: Executive, backend: Backend, operator: OperatorLike,
                targets: Mapping[str, Vec], dt: float) -> LoopParts:
    """Wire the controller, paths, drive tracker, stop latch and hand for one run."""
    from hrcdsl.control.controller import CartesianController
    from hrcdsl.control.primitives import PrimitiveRunner

    paths = TargetPaths(targets, cfg.path_points)
    injector = cast("ForceInjector", backend) if hasattr(backend, "apply_external_force") else None
    devices = getattr(backend, "devices", None)
    host = PluginHost(program, executive, targets, dt=dt,
                      dt_exec=1.0 / cfg.executive_rate, budget=cfg.plugin_budget,
                      devices=devices() if callable(devices) else None)
    return LoopParts(
        plugins=None if host.empty else host,
        executive=executive, controller=CartesianController(rcfg, kin, dt), backend=backend,
        operator=operator, kin=kin, paths=paths,
        drive=DriveTracker(program, paths, PrimitiveRunner(speed=cfg.reach_speed),
                           cfg.reach_speed),
        latch=StopLatch(cfg.stop_clear_force, cfg.stop_clear_time),
        hand=OperatorHand(injector, dt),
        guard=YieldGuard(cfg.yield_force, cfg.yield_time),
    )


def _tap_depth(program: Program, target: str | None) -> float:
    """Tap depth (m): 3 cm, but at most 75 % of the target's radius.

    The tool then stays within ``reached(target)`` while it is in the hole, so
    a tap behavior released by ``reached(...)`` is not cut off mid-tap.
    """
    t = program.targets.get(target) if target is not None else None
    return 0.03 if t is None else min(0.03, 0.75 * float(t.radius))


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
    if result.accomplished and result.in_operator_order:
        ok = "in the operator's order"
    elif not result.accomplished and result.follows_operator_order:
        ok = (f"{len(result.order)} of the operator's {len(result.operator_order)}, "
              "in their order so far")
    else:
        ok = "NOT in the operator's order"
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
        f"yields to the person: {result.yields}"
        + (" (still yielding at the end)" if result.yielding_at_end else ""),
        f"real-time factor:     {result.realtime_factor:.1f}x ({result.ticks} executive ticks)",
    ]
    if result.scene:
        lines.append(f"objects ({result.scene}): " + (", ".join(
            f"{name} at ({', '.join(f'{c:.3f}' for c in pos)})" for name, pos in result.objects)
            or "(none)"))
    if result.why:
        lines.append("why not accomplished:")
        lines.extend(f"  - {w}" for w in result.why)
    return lines

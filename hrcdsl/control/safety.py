"""Safety limits of the control loop and the events they report.

Every limit acts on the command, so the robot never receives a command that
violates one; none is silently skipped — each reports an :class:`Event` the
tick it starts to bind (rising edge), and the runner prints or traces them.

================  =========================================================  ===============
limit             rule                                                       event kind
================  =========================================================  ===============
finite inputs     a NaN/inf joint state, force or reference → the last safe  ``fault``
                  command is held (zero velocity), nothing is propagated
human force       ‖f_ext‖ > ``force_limit`` (N) continuously for              ``protective_stop``
                  ``force_limit_time`` (s) → protective stop: the command is
                  held until :meth:`SafetyMonitor.reset` (latched)
Cartesian speed   ‖ẋ_cmd‖ ≤ ``cartesian_speed_limit`` (m/s), scaled down      ``speed_limit``
workspace         x_cmd inside ``box_min``…``box_max`` and within ``reach`` of  ``workspace_limit``
                  ``center`` (m); the outward velocity is removed
joint limits      q_min ≤ q_cmd ≤ q_max (rad) and |Δq| ≤ dq_max·dt (rad/s)    ``joint_limit``
================  =========================================================  ===============
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.robot import RobotConfig

FloatArray = NDArray[np.float64]

EVENT_KINDS = (
    "fault", "protective_stop", "speed_limit", "workspace_limit", "joint_limit", "reset",
)


@dataclass(frozen=True)
class Event:
    """A safety event at time ``t`` (s): ``kind`` (one of :data:`EVENT_KINDS`) and a message."""

    t: float
    kind: str
    message: str

    def __str__(self) -> str:
        return f"t={self.t:.3f} s {self.kind}: {self.message}"


def all_finite(a: FloatArray) -> bool:
    """True when every entry of ``a`` is finite (one reduction: NaN/inf propagate into the sum)."""
    return math.isfinite(float(np.add.reduce(a, axis=None)))


class SafetyMonitor:
    """Stateful limits for one control loop at period ``dt`` (s) for robot ``cfg``."""

    def __init__(self, cfg: RobotConfig, dt: float) -> None:
        self.cfg = cfg
        self.dt = float(dt)
        ws = cfg.workspace
        self.box_min = np.array(ws.box_min)
        self.box_max = np.array(ws.box_max)
        self.center = np.array(ws.center)
        self.reach = float(ws.reach)
        self.speed_limit = float(cfg.cartesian_speed_limit)
        self.force_limit = float(cfg.force_limit)
        self.force_limit_time = float(cfg.force_limit_time)
        self.q_min = np.array(cfg.q_min)
        self.q_max = np.array(cfg.q_max)
        self.dq_step = np.array(cfg.dq_max) * self.dt
        self.stopped = False
        self.faults = 0
        self.stops = 0
        self._over_time = 0.0
        self._active: set[str] = set()
        self.events: list[Event] = []

    # ------------------------------------------------------------------ events

    def _edge(self, kind: str, active: bool, t: float, message: str) -> None:
        """Record ``kind`` when it becomes active; forget it when it clears."""
        if active:
            if kind not in self._active:
                self._active.add(kind)
                self.events.append(Event(t, kind, message))
        elif kind in self._active:
            self._active.discard(kind)

    def drain(self) -> tuple[Event, ...]:
        """The events since the last call (and clear them)."""
        if not self.events:
            return ()
        out = tuple(self.events)
        self.events.clear()
        return out

    # ------------------------------------------------------------------ checks

    def inputs_ok(self, t: float, **inputs: FloatArray | None) -> bool:
        """False (and a ``fault`` event) when any given input has a NaN or inf."""
        bad = [name for name, a in inputs.items() if a is not None and not all_finite(a)]
        if bad:
            self.faults += 1
        self._edge("fault", bool(bad), t,
                   f"non-finite {', '.join(bad)}: holding the last safe command")
        return not bad

    def check_force(self, t: float, f_ext: FloatArray) -> bool:
        """Accumulate time above the force limit; True when the protective stop trips now."""
        if self.stopped:
            return False
        mag = math.sqrt(float(f_ext @ f_ext))
        if mag > self.force_limit:
            self._over_time += self.dt
            if self._over_time >= self.force_limit_time - 1e-12:
                self.stopped = True
                self.stops += 1
                self._active.add("protective_stop")
                self.events.append(Event(
                    t, "protective_stop",
                    f"human force {mag:.1f} N > {self.force_limit:g} N for "
                    f"{self.force_limit_time:g} s: robot stopped; reset to continue",
                ))
                return True
        else:
            self._over_time = 0.0
        return False

    def reset(self, t: float) -> Event:
        """Clear a latched protective stop (the caller re-synchronises its state)."""
        self.stopped = False
        self._over_time = 0.0
        self._active.discard("protective_stop")
        ev = Event(t, "reset", "protective stop cleared")
        self.events.append(ev)
        return ev

    def limit_speed(self, t: float, v: FloatArray) -> bool:
        """Scale ``v`` (m/s, in place) to the Cartesian speed limit; True if it was limited."""
        speed = math.sqrt(float(v @ v))
        over = speed > self.speed_limit
        if over:
            v *= self.speed_limit / speed
        self._edge("speed_limit", over, t,
                   f"commanded speed {speed:.3f} m/s limited to {self.speed_limit:g} m/s")
        return over

    def limit_workspace(self, t: float, x: FloatArray, v: FloatArray) -> bool:
        """Clamp ``x`` (m, in place) into the box and reach sphere; remove outward ``v``."""
        lo = x < self.box_min
        hi = x > self.box_max
        hit = bool(lo.any() or hi.any())
        if hit:
            np.clip(x, self.box_min, self.box_max, out=x)
            v[(lo & (v < 0)) | (hi & (v > 0))] = 0.0
        r = x - self.center
        dist = math.sqrt(float(r @ r))
        if dist > self.reach:
            hit = True
            r /= dist
            x[:] = self.center + self.reach * r
            radial = float(v @ r)
            if radial > 0:
                v -= radial * r
        self._edge("workspace_limit", hit, t,
                   "commanded position clamped to the workspace "
                   f"({', '.join(f'{c:.3f}' for c in x)}) m")
        return hit

    def limit_joints(self, t: float, q_cmd: FloatArray, q_prev: FloatArray) -> bool:
        """Clamp ``q_cmd`` (rad, in place) to the joint limits and to |Δq| ≤ dq_max·dt."""
        np.clip(q_cmd, q_prev - self.dq_step, q_prev + self.dq_step, out=q_cmd)
        np.clip(q_cmd, self.q_min, self.q_max, out=q_cmd)
        at = (q_cmd <= self.q_min) | (q_cmd >= self.q_max)
        hit = bool(at.any())
        if hit or "joint_limit" in self._active:
            names = [n for n, a in zip(self.cfg.joint_names, at, strict=True) if a]
            self._edge("joint_limit", hit, t, f"joint(s) {', '.join(names)} at the position limit")
        return hit

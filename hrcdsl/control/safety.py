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
kinematic reach   the commanded point stays within the controller's            ``reach_limit``
                  ``lag_limit`` of what the joints achieve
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
    "fault", "protective_stop", "speed_limit", "workspace_limit", "reach_limit", "joint_limit",
    "reset",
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
        self._box_min = self.box_min.tolist()
        self._box_max = self.box_max.tolist()
        self._q_min_l = self.q_min.tolist()
        self._q_max_l = self.q_max.tolist()
        self._dq_step_l = self.dq_step.tolist()
        self._center = self.center.tolist()
        self._reach_sq = self.reach**2
        self._speed_limit_sq = self.speed_limit**2
        self._force_limit_sq = self.force_limit**2
        self.stopped = False
        self.faults = 0
        self.stops = 0
        self._over_time = 0.0
        self._active: set[str] = set()
        self.events: list[Event] = []

    # ------------------------------------------------------------------ events

    @property
    def active(self) -> frozenset[str]:
        """The limits binding now (kinds of the events whose condition still holds)."""
        return frozenset(self._active)

    def is_active(self, kind: str) -> bool:
        """True while the condition of event ``kind`` still holds."""
        return kind in self._active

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
        total = 0.0
        for a in inputs.values():
            if a is not None:
                total += sum(a.tolist())
        if math.isfinite(total):
            if "fault" in self._active:
                self._active.discard("fault")
            return True
        # Slow path: name the offending inputs (a huge finite sum can also land here).
        bad = [name for name, a in inputs.items() if a is not None and not all_finite(a)]
        if bad:
            self.faults += 1
        self._edge("fault", bool(bad), t,
                   f"non-finite {', '.join(bad)}: holding the last safe command")
        return not bad

    def check_force(self, t: float, f_ext: FloatArray) -> bool:
        """Accumulate time above the force limit; True when the protective stop trips now."""
        return self.check_force_sq(t, float(np.dot(f_ext, f_ext)))

    def check_force_sq(self, t: float, mag_sq: float) -> bool:
        """:meth:`check_force` given ‖f_ext‖² (N²)."""
        if self.stopped:
            return False
        if mag_sq > self._force_limit_sq:
            self._over_time += self.dt
            if self._over_time >= self.force_limit_time - 1e-12:
                self.stopped = True
                self.stops += 1
                self._active.add("protective_stop")
                self.events.append(Event(
                    t, "protective_stop",
                    f"human force {math.sqrt(mag_sq):.1f} N > {self.force_limit:g} N for "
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
        scale = self.speed_scale(t, float(np.dot(v, v)))
        if scale < 1.0:
            v *= scale
        return scale < 1.0

    def speed_scale(self, t: float, speed_sq: float) -> float:
        """The factor (≤ 1) that brings a speed with square ``speed_sq`` (m²/s²) to the limit."""
        if speed_sq > self._speed_limit_sq:
            speed = math.sqrt(speed_sq)
            if "speed_limit" not in self._active:
                self._edge("speed_limit", True, t,
                           f"commanded speed {speed:.3f} m/s limited to {self.speed_limit:g} m/s")
            return self.speed_limit / speed
        if "speed_limit" in self._active:
            self._active.discard("speed_limit")
        return 1.0

    def limit_workspace(self, t: float, x: FloatArray, v: FloatArray) -> bool:
        """Clamp ``x`` (m, in place) into the box and reach sphere; remove outward ``v``."""
        xs, vs = x.tolist(), v.tolist()
        hit = self.limit_workspace_lists(t, xs, vs)
        if hit:
            x[:] = xs
            v[:] = vs
        return hit

    def limit_workspace_lists(self, t: float, x: list[float], v: list[float]) -> bool:
        """:meth:`limit_workspace` on plain 3-lists (the control loop's form), in place."""
        lo, hi = self._box_min, self._box_max
        c = self._center
        x0, x1, x2 = x
        r0, r1, r2 = x0 - c[0], x1 - c[1], x2 - c[2]
        if (lo[0] <= x0 <= hi[0] and lo[1] <= x1 <= hi[1] and lo[2] <= x2 <= hi[2]
                and r0 * r0 + r1 * r1 + r2 * r2 <= self._reach_sq):
            # Fast path (the common case): inside the box and the sphere, nothing clamped.
            if "workspace_limit" in self._active:
                self._active.discard("workspace_limit")
            return False
        hit = False
        for i in range(3):
            if x[i] < lo[i]:
                hit = True
                x[i] = lo[i]
                if v[i] < 0.0:
                    v[i] = 0.0
            elif x[i] > hi[i]:
                hit = True
                x[i] = hi[i]
                if v[i] > 0.0:
                    v[i] = 0.0
        r0, r1, r2 = x[0] - c[0], x[1] - c[1], x[2] - c[2]
        dist_sq = r0 * r0 + r1 * r1 + r2 * r2
        if dist_sq > self._reach_sq:
            hit = True
            dist = math.sqrt(dist_sq)
            r0, r1, r2 = r0 / dist, r1 / dist, r2 / dist
            x[0], x[1], x[2] = (c[0] + self.reach * r0, c[1] + self.reach * r1,
                                c[2] + self.reach * r2)
            radial = v[0] * r0 + v[1] * r1 + v[2] * r2
            if radial > 0:
                v[0], v[1], v[2] = v[0] - radial * r0, v[1] - radial * r1, v[2] - radial * r2
        if hit:
            if "workspace_limit" not in self._active:
                self._edge("workspace_limit", True, t,
                           "commanded position clamped to the workspace "
                           f"({', '.join(f'{c:.3f}' for c in x)}) m")
        elif "workspace_limit" in self._active:
            self._active.discard("workspace_limit")
        return hit

    def reach_limit(self, t: float, active: bool, lag: float) -> None:
        """Report (rising edge) that the joints cannot follow the commanded point."""
        self._edge("reach_limit", active, t,
                   f"commanded point {lag * 1000:.0f} mm beyond what the joints reach: "
                   "held at the arm's kinematic limit")

    def limit_joints(self, t: float, q_cmd: FloatArray, q_prev: FloatArray) -> bool:
        """Clamp ``q_cmd`` (rad, in place) to the joint limits and to |Δq| ≤ dq_max·dt.

        Returns True when a joint is at (or was clamped to) its position limit.
        """
        qs = q_cmd.tolist()
        changed = False
        at_limit = False
        for i, (v, p, lo, hi, step) in enumerate(zip(qs, q_prev.tolist(), self._q_min_l,
                                                     self._q_max_l, self._dq_step_l,
                                                     strict=True)):
            d = v - p
            if not (-step <= d <= step and lo < v < hi):  # also catches NaN
                v = min(max(lo, p - step, v if v == v else p), hi, p + step)
                qs[i] = v
                changed = True
                at_limit = at_limit or v <= lo or v >= hi
        if changed:
            q_cmd[:] = qs
        if at_limit and "joint_limit" not in self._active:
            names = [n for n, v, lo, hi in zip(self.cfg.joint_names, qs, self._q_min_l,
                                                self._q_max_l, strict=True) if v <= lo or v >= hi]
            self._edge("joint_limit", True, t,
                       f"joint(s) {', '.join(names)} at the position limit")
        elif not at_limit and "joint_limit" in self._active:
            self._active.discard("joint_limit")
        return at_limit

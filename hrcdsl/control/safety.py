"""Safety limits of the control loop and the events they report.

Every limit acts on the command, so the robot never receives a command that
violates one; none is silently skipped — each reports an :class:`Event` the
tick it starts to bind (rising edge), and the runner prints or traces them.

================  =========================================================  ===============
limit             rule                                                       event kind
================  =========================================================  ===============
finite inputs     a NaN/inf joint state, force or reference → the last safe  ``fault``
                  command is held (zero velocity), nothing is propagated
human force       the mean of ‖f_ext‖ over the last ``force_limit_time`` (s)   ``protective_stop``
                  > ``force_limit`` (N, quasi-static), or over the last
                  ``transient_force_time`` > ``transient_force_limit``
                  (transient) → protective stop: the command is held until
                  :meth:`SafetyMonitor.reset` (latched). A sliding mean (an
                  impulse over the window), so a short dip cannot reset it
Cartesian speed   ‖ẋ_cmd‖ ≤ ``cartesian_speed_limit`` (m/s), scaled down      ``speed_limit``
workspace         x_cmd inside ``box_min``…``box_max`` (floor raised by         ``workspace_limit``
                  ``tracking_margin``), within ``reach`` of ``center`` and out
                  of the keep-outs (m); the outward velocity is removed
kinematic reach   the commanded point stays within the controller's            ``reach_limit``
                  ``lag_limit`` of what the joints achieve
joint limits      q_min ≤ q_cmd ≤ q_max (rad) and |Δq| ≤ dq_max·dt (rad/s)    ``joint_limit``
after IK          the joint step as a whole (direction kept) is scaled so     ``step_limit``
                  that FK(q_cmd) moves ≤ ``cartesian_speed_limit``, stays in
                  the workspace, and |Δq − Δq⁻| ≤ ddq_max·dt²; when the
                  acceleration bound cannot be met with the other limits the
                  step brakes along the previous one (``accel_limit`` event
                  if even that breaks a limit and the acceleration gives way)
================  =========================================================  ===============
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.robot import RobotConfig

FloatArray = NDArray[np.float64]
FkResult = tuple[FloatArray, FloatArray, FloatArray]
"""(position (3,) m, rotation (3, 3), Jacobian (6, nq)) of a joint vector."""

EVENT_KINDS = (
    "fault", "protective_stop", "speed_limit", "workspace_limit", "reach_limit", "joint_limit",
    "step_limit", "accel_limit", "reset",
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
        self.transient_force_limit = float(cfg.transient_force_limit)
        self._n_win = max(1, round(self.force_limit_time / self.dt))
        self._n_tr = max(1, min(self._n_win, round(cfg.transient_force_time / self.dt)))
        self._win_sum_limit = self.force_limit * self._n_win
        self._tr_sum_limit = self.transient_force_limit * self._n_tr
        self._fbuf = [0.0] * self._n_win
        self._fi = 0
        self._fsum = 0.0
        self._fsum_tr = 0.0
        # Post-IK step limits: the FK speed and workspace of the command, joint acceleration.
        ws = cfg.workspace
        self.workspace = dataclasses.replace(
            ws, box_min=(ws.box_min[0], ws.box_min[1], ws.box_min[2] + cfg.tracking_margin))
        self._box_min[2] = self.workspace.box_min[2]
        self._base_sq = ws.base_radius**2
        self._shoulder_sq = ws.shoulder_radius**2
        self._base_r = ws.base_radius
        self._shoulder_r = ws.shoulder_radius
        ddq = cfg.ddq_max if cfg.ddq_max is not None else np.full(cfg.nq, 10.0)
        self.ddq_max = np.array(ddq)
        self._acc_step = (self.ddq_max * self.dt * self.dt).tolist()
        self._step_sq = (self.speed_limit * self.dt) ** 2
        self._step_prev = [0.0] * cfg.nq
        self._d = [0.0] * cfg.nq
        self._accel_ok = False
        self.stopped = False
        self.faults = 0
        self.stops = 0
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
        """:meth:`check_force` given ‖f_ext‖² (N²).

        Sliding means of ‖f_ext‖ over the last ``force_limit_time`` s
        (quasi-static) and ``transient_force_time`` s (transient): the stop
        trips when either exceeds its limit, i.e. when the impulse over the
        window exceeds limit × window. A dip lowers the mean by its share of
        the window only.
        """
        if self.stopped:
            return False
        m = math.sqrt(mag_sq) if mag_sq == mag_sq else math.inf
        buf, i = self._fbuf, self._fi
        self._fsum_tr += m - buf[i - self._n_tr]
        self._fsum += m - buf[i]
        buf[i] = m
        i += 1
        if i == self._n_win:
            i = 0
            self._fsum = math.fsum(buf)  # no drift of the running sums
            self._fsum_tr = math.fsum(buf[-self._n_tr:])
        self._fi = i
        if self._fsum > self._win_sum_limit:
            why = (f"mean human force {self._fsum / self._n_win:.1f} N over the last "
                   f"{self.force_limit_time:g} s > {self.force_limit:g} N (quasi-static limit)")
        elif self._fsum_tr > self._tr_sum_limit:
            why = (f"mean human force {self._fsum_tr / self._n_tr:.1f} N over the last "
                   f"{self._n_tr * self.dt * 1000:g} ms > {self.transient_force_limit:g} N "
                   "(transient limit)")
        else:
            return False
        self.stopped = True
        self.stops += 1
        self._active.add("protective_stop")
        self.events.append(Event(t, "protective_stop", f"{why}: robot stopped; reset to continue"))
        return True

    def _clear_force(self) -> None:
        self._fbuf = [0.0] * self._n_win
        self._fi = 0
        self._fsum = self._fsum_tr = 0.0

    def reset(self, t: float) -> Event:
        """Clear a latched protective stop (the caller re-synchronises its state)."""
        self.stopped = False
        self._clear_force()
        self._step_prev = [0.0] * self.cfg.nq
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
                and self._base_sq <= r0 * r0 + r1 * r1
                and self._shoulder_sq <= r0 * r0 + r1 * r1 + r2 * r2 <= self._reach_sq):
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
        # Out of the keep-outs (radially: the column about the base axis, the shoulder sphere).
        r0, r1 = x[0] - c[0], x[1] - c[1]
        rh = math.hypot(r0, r1)
        if rh < self._base_r:
            hit = True
            u0, u1 = (r0 / rh, r1 / rh) if rh > 1e-9 else (1.0, 0.0)
            x[0], x[1] = c[0] + self._base_r * u0, c[1] + self._base_r * u1
            inward = v[0] * u0 + v[1] * u1
            if inward < 0:
                v[0], v[1] = v[0] - inward * u0, v[1] - inward * u1
        r0, r1, r2 = x[0] - c[0], x[1] - c[1], x[2] - c[2]
        d = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        if d < self._shoulder_r:
            hit = True
            u = (r0 / d, r1 / d, r2 / d) if d > 1e-9 else (1.0, 0.0, 0.0)
            for k in range(3):
                x[k] = c[k] + self._shoulder_r * u[k]
            inward = v[0] * u[0] + v[1] * u[1] + v[2] * u[2]
            if inward < 0:
                for k in range(3):
                    v[k] -= inward * u[k]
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
        accel_ok = True
        ds = self._d
        for i, (v, p, lo, hi, step, dp, acc) in enumerate(zip(
                qs, q_prev.tolist(), self._q_min_l, self._q_max_l, self._dq_step_l,
                self._step_prev, self._acc_step, strict=True)):
            d = v - p
            if not (-step <= d <= step and lo < v < hi):  # also catches NaN
                v = min(max(lo, p - step, v if v == v else p), hi, p + step)
                qs[i] = v
                changed = True
                at_limit = at_limit or v <= lo or v >= hi
                d = v - p
            ds[i] = d
            if accel_ok and not -acc <= d - dp <= acc:  # for limit_step
                accel_ok = False
        self._accel_ok = accel_ok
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

    # ------------------------------------------------------------------ after IK

    def inside(self, p: list[float]) -> bool:
        """Fast test: point ``p`` (m) is in the commandable region (== ``workspace.contains``)."""
        lo, hi, c = self._box_min, self._box_max, self._center
        x0, x1, x2 = p
        r0, r1, r2 = x0 - c[0], x1 - c[1], x2 - c[2]
        h = r0 * r0 + r1 * r1
        d = h + r2 * r2
        return (lo[0] <= x0 <= hi[0] and lo[1] <= x1 <= hi[1] and lo[2] <= x2 <= hi[2]
                and h >= self._base_sq and self._shoulder_sq <= d <= self._reach_sq)

    def held(self) -> None:
        """The command was held (stop, fault, reset): the next step starts from rest."""
        self._step_prev = [0.0] * self.cfg.nq

    def limit_step(self, t: float, q_new: FloatArray, q_prev: FloatArray,
                   x_prev: list[float], fk: Callable[[FloatArray], FkResult]) -> FkResult | None:
        """Scale the joint step ``q_new − q_prev`` (rad, in place) as a whole, direction kept.

        After IK and :meth:`limit_joints`: the end-effector motion the command
        implies, ``fk(q_new) − x_prev`` (``x_prev = FK(q_prev)``, m), must stay
        within ``cartesian_speed_limit·dt``; ``fk(q_new)`` must lie in the
        commandable workspace (or, if ``q_prev`` already lies outside, no
        farther out); and ``|Δq_i − Δq⁻_i| ≤ ddq_max_i·dt²``. The scale is the
        largest in [0, 1] meeting the acceleration bound; speed and workspace
        then shrink it (FK re-evaluated, bisection when the workspace binds).
        When no scale meets the acceleration bound, the step brakes along the
        previous step at the acceleration limit. Speed, workspace and joint
        velocity always hold; if they force a step the acceleration bound
        cannot accept, an ``accel_limit`` event says so.

        ``fk(q)`` returns ``(position, rotation, Jacobian)`` (only the position
        is read). Call it right after :meth:`limit_joints` on the same step
        (which checks the acceleration bound on its way). Returns the ``fk``
        result of the final ``q_new`` when the last call was there, else None.
        """
        if self._accel_ok:  # computed by limit_joints on this step
            res = fk(q_new)
            x0, x1, x2 = res[0].tolist()
            e0, e1, e2 = x0 - x_prev[0], x1 - x_prev[1], x2 - x_prev[2]
            lo, hi, c = self._box_min, self._box_max, self._center
            r0, r1, r2 = x0 - c[0], x1 - c[1], x2 - c[2]
            h = r0 * r0 + r1 * r1
            if (e0 * e0 + e1 * e1 + e2 * e2 <= self._step_sq
                    and lo[0] <= x0 <= hi[0] and lo[1] <= x1 <= hi[1] and lo[2] <= x2 <= hi[2]
                    and h >= self._base_sq
                    and self._shoulder_sq <= h + r2 * r2 <= self._reach_sq):  # == inside(x)
                self._d, self._step_prev = self._step_prev, self._d
                if self._active and "step_limit" in self._active:
                    self._active.discard("step_limit")
                    self._active.discard("accel_limit")
                return res
        d = (q_new - q_prev).tolist()
        self._limit_step_slow(t, q_new, q_prev.tolist(), d, x_prev,
                              lambda q: fk(q)[0].tolist())  # type: ignore[no-any-return,unused-ignore]
        return None

    def _limit_step_slow(self, t: float, qa: FloatArray, q0: list[float], d: list[float],
                         x_prev: list[float], fk: Callable[[FloatArray], list[float]]) -> None:
        """:meth:`limit_step` when a limit binds."""
        p = self._step_prev
        acc = self._acc_step
        lo_s, hi_s = 0.0, 1.0
        for di, pi, ai in zip(d, p, acc, strict=True):
            if di > 0.0:
                lo_s = max(lo_s, (pi - ai) / di)
                hi_s = min(hi_s, (pi + ai) / di)
            elif di < 0.0:
                lo_s = max(lo_s, (pi + ai) / di)
                hi_s = min(hi_s, (pi - ai) / di)
            elif pi > ai or pi < -ai:
                lo_s, hi_s = 1.0, 0.0
        base: list[float]
        if lo_s <= hi_s:
            base, s = d, hi_s
        else:  # brake along the previous step, as hard as the acceleration limit allows
            k = min((ai / abs(pi) for pi, ai in zip(p, acc, strict=True) if pi != 0.0),
                    default=1.0)
            base, s = p, max(0.0, 1.0 - k)

        def at(scale: float) -> list[float]:
            qa[:] = [min(max(a + scale * b, lo), hi) for a, b, lo, hi in
                     zip(q0, base, self._q_min_l, self._q_max_l, strict=True)]
            return fk(qa)

        x = at(s)
        e0, e1, e2 = x[0] - x_prev[0], x[1] - x_prev[1], x[2] - x_prev[2]
        moved_sq = e0 * e0 + e1 * e1 + e2 * e2
        tries = 0
        while moved_sq > self._step_sq and tries < 6:  # FK speed: shrink, re-evaluate
            s *= 0.999 * math.sqrt(self._step_sq / moved_sq)
            x = at(s)
            e0, e1, e2 = x[0] - x_prev[0], x[1] - x_prev[1], x[2] - x_prev[2]
            moved_sq = e0 * e0 + e1 * e1 + e2 * e2
            tries += 1
        if moved_sq > self._step_sq:
            s = 0.0
            x = at(s)
        if s > 0.0 and not self.inside(x):
            floor = self.workspace.excess(x_prev)
            if self.workspace.excess(x) > floor:
                good, bad = 0.0, s  # bisection: s = 0 is q_prev itself
                for _ in range(10):
                    mid = 0.5 * (good + bad)
                    if self.workspace.excess(at(mid)) > floor:
                        bad = mid
                    else:
                        good = mid
                s = good
                x = at(s)
        step = [a - b for a, b in zip(qa.tolist(), q0, strict=True)]
        accel_ok = all(-ai - 1e-15 <= b - pi <= ai + 1e-15
                       for b, pi, ai in zip(step, p, acc, strict=True))
        self._step_prev = step
        self._edge("step_limit", True, t,
                   f"joint step scaled to {s:.3f} after IK (end-effector speed, workspace or "
                   "joint acceleration)")
        self._edge("accel_limit", not accel_ok, t,
                   "a joint acceleration limit gave way to the speed/workspace limits")

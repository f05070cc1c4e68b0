"""Reference generators for the executive's motion primitives.

A behavior names a primitive (``reach``, ``tap``, ``hold``, ``follow``) and
a target; :class:`PrimitiveRunner` turns it into the moving reference
``(x_d, ẋ_d)`` the shared controller (Eq. 7) pulls the robot along:

``reach``
    a minimum-jerk path from the current end-effector position to the target;
    done when the reference has arrived (and, if the caller passes the current
    position, the end effector is within ``tolerance`` of the target).
``tap``
    reach the target, then go ``depth`` (m, default 0.03) straight down into
    the hole, dwell, come back up to the target, done.
``hold``
    stay at the target (a fixed reference with zero velocity); never done.
``follow``
    no autonomous force (reference ``None``): the robot follows the hand.

All positions in m (world frame), velocities in m/s, times in s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.errors import ControlConfigError
from hrcdsl.control.trajectory import MinJerkPath, _point
from hrcdsl.ltm import MOVING_PRIMITIVES, Primitive

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TapSettings:
    """Tap geometry and timing: ``depth`` (m) down −z, ``speed`` (m/s) mean, ``dwell`` (s)."""

    depth: float = 0.03
    speed: float = 0.05
    dwell: float = 0.2


class PrimitiveRunner:
    """One running primitive at a time; ``start`` again to re-plan or switch.

    ``speed`` is the mean speed (m/s) of reach paths (see :class:`MinJerkPath`),
    ``tolerance`` (m) the distance to the goal at which a primitive whose
    reference has finished counts as done when the caller gives ``x_now``.
    """

    def __init__(self, *, speed: float = 0.15, tolerance: float = 0.01,
                 tap: TapSettings | None = None) -> None:
        self.speed = float(speed)
        self.tolerance = float(tolerance)
        self.tap = tap or TapSettings()
        if self.tap.depth < 0 or self.tap.speed <= 0 or self.tap.dwell < 0:
            raise ControlConfigError(f"bad tap settings {self.tap}")
        self.primitive: Primitive | None = None
        self.target = np.zeros(3)
        self._segments: list[tuple[float, MinJerkPath]] = []
        self._end_time = 0.0

    def start(self, primitive: Primitive | str, target_pos: FloatArray | tuple[float, float, float],
              x_now: FloatArray | tuple[float, float, float], t: float) -> None:
        """Start ``primitive`` toward ``target_pos`` (m) from ``x_now`` (m) at time ``t`` (s)."""
        if primitive not in MOVING_PRIMITIVES:
            raise ControlConfigError(
                f"unknown motion primitive {str(primitive)!r}; "
                f"use one of {', '.join(p for p in Primitive if p.moves)}"
            )
        primitive = Primitive(primitive)
        target = _point(target_pos, "target")
        here = _point(x_now, "x_now")
        self.primitive = primitive
        self.target = target
        self._segments = []
        t = float(t)
        if primitive.plans_path:
            self._segments.append((t, MinJerkPath(here, target, speed=self.speed)))
        if primitive == Primitive.TAP:
            down = target - np.array([0.0, 0.0, self.tap.depth])
            t1 = t + self._segments[0][1].duration
            p_down = MinJerkPath(target, down, speed=self.tap.speed)
            t2 = t1 + p_down.duration + self.tap.dwell
            p_up = MinJerkPath(down, target, speed=self.tap.speed)
            self._segments += [(t1, p_down), (t2, p_up)]
        if primitive == Primitive.HOLD:
            self._segments.append((t, MinJerkPath(target, target)))
        self._end_time = (
            self._segments[-1][0] + self._segments[-1][1].duration if self._segments else t
        )

    def stop(self) -> None:
        """No primitive: reference None (zero autonomous force)."""
        self.primitive = None
        self._segments = []

    def reference(self, t: float) -> tuple[FloatArray, FloatArray] | None:
        """``(x_d, ẋ_d)`` (m, m/s) at time ``t`` (s); None for ``follow`` or when stopped."""
        if not self._segments:
            return None
        t0, path = self._segments[0]
        for ts, p in self._segments:
            if t >= ts:
                t0, path = ts, p
            else:
                break
        return path.sample(t - t0)

    @property
    def end_time(self) -> float:
        """Time (s) at which the current primitive's reference finishes."""
        return self._end_time

    def goal(self) -> FloatArray | None:
        """Where the reference ends (m): the target (tap: back above the hole), or None."""
        if not self._segments:
            return None
        return self._segments[-1][1].goal

    def done(self, t: float, x_now: FloatArray | None = None) -> bool:
        """True once a ``reach``/``tap`` reference has finished (and ``x_now`` is near its end).

        ``hold`` and ``follow`` are never done: the behavior's own completion
        condition ends them.
        """
        if self.primitive is None or not self.primitive.plans_path or t < self._end_time:
            return False
        if x_now is None:
            return True
        goal = self._segments[-1][1].goal
        return bool(np.linalg.norm(np.asarray(x_now, dtype=np.float64) - goal) <= self.tolerance)

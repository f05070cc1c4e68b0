"""Minimum-jerk straight-line paths (Flash & Hogan 1985) and Eq. 4's path length ``d(i)``.

A :class:`MinJerkPath` moves from ``start`` to ``goal`` (m, world frame)
along the straight segment with the minimum-jerk time law

    x(t) = start + (goal − start)·s(τ),   s(τ) = 10τ³ − 15τ⁴ + 6τ⁵,   τ = t/T ∈ [0, 1]

so position, velocity and acceleration are continuous, and velocity and
acceleration are zero at both ends. Its peak speed is 1.875·L/T.

For such a straight path the planned trajectory's length equals the
Euclidean distance between its ends, so Eq. 4's ``d(i)`` (the length of the
*planned* trajectory to node i's target) is :func:`path_length`; a planner
with curved paths would return the arc length instead.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.errors import ControlConfigError

FloatArray = NDArray[np.float64]

#: Peak-to-mean speed ratio of the minimum-jerk profile (max of ds/dτ = 15/8).
PEAK_TO_MEAN = 1.875


def _point(x: object, what: str) -> FloatArray:
    p = np.array(x, dtype=np.float64).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ControlConfigError(f"{what} must be 3 finite coordinates (m), got {x!r}")
    return p


def path_length(start: FloatArray | tuple[float, float, float],
                goal: FloatArray | tuple[float, float, float]) -> float:
    """Length (m) of the planned path from ``start`` to ``goal``: Eq. 4's ``d(i)``.

    The planner's paths are straight, so this is the Euclidean distance.
    """
    return float(np.linalg.norm(_point(goal, "goal") - _point(start, "start")))


class MinJerkPath:
    """A minimum-jerk motion from ``start`` to ``goal`` (m) along the straight segment.

    ``duration`` (s) defaults to ``length / speed`` (``speed`` the mean speed,
    m/s), lengthened if needed so the peak speed stays at or below
    ``peak_speed`` (m/s; default 0.225, under the 0.25 m/s Cartesian limit).
    A zero-length path has duration 0 and stays at ``goal``.
    """

    def __init__(
        self,
        start: FloatArray | tuple[float, float, float],
        goal: FloatArray | tuple[float, float, float],
        *,
        duration: float | None = None,
        speed: float = 0.15,
        peak_speed: float | None = 0.225,
    ) -> None:
        self.start = _point(start, "start")
        self.goal = _point(goal, "goal")
        self.delta = self.goal - self.start
        self.length = float(np.linalg.norm(self.delta))
        if duration is None:
            if not (speed > 0 and math.isfinite(speed)):
                raise ControlConfigError(f"speed must be > 0 m/s, got {speed}")
            duration = self.length / speed
            if peak_speed is not None:
                if not peak_speed > 0:
                    raise ControlConfigError(f"peak_speed must be > 0 m/s, got {peak_speed}")
                duration = max(duration, PEAK_TO_MEAN * self.length / peak_speed)
        if not (duration >= 0 and math.isfinite(duration)):
            raise ControlConfigError(f"duration must be >= 0 s, got {duration}")
        if duration == 0.0 and self.length > 0.0:
            raise ControlConfigError("a path of non-zero length needs a duration > 0 s")
        self.duration = float(duration)
        self.direction = self.delta / self.length if self.length > 0 else np.zeros(3)

    def profile(self, t: float) -> tuple[float, float]:
        """Path parameter ``s`` ∈ [0, 1] and its rate ``ds/dt`` (1/s) at time ``t`` (s)."""
        T = self.duration
        if T <= 0.0 or t >= T:
            return 1.0, 0.0
        if t <= 0.0:
            return 0.0, 0.0
        tau = t / T
        t2 = tau * tau
        s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
        ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / T
        return s, ds

    def sample(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Desired position ``x_d`` (m) and velocity ``ẋ_d`` (m/s) at time ``t`` (s) from the start.

        Before 0 the path holds ``start``; after ``duration`` it holds ``goal``.
        """
        s, ds = self.profile(t)
        return self.start + s * self.delta, ds * self.delta

    def points(self, n: int = 50) -> FloatArray:
        """``(n, 3)`` polyline of the path, evenly spaced in arc length, ends included."""
        if n < 2:
            raise ValueError(f"a polyline needs n >= 2 points, got {n}")
        u = np.linspace(0.0, 1.0, n)[:, None]
        return self.start + u * self.delta

    def closest(self, x: FloatArray | tuple[float, float, float]) -> tuple[FloatArray, float]:
        """Closest path point to ``x`` (m) and its arc length ``s`` (m) from the start."""
        p = _point(x, "x")
        if self.length == 0.0:
            return self.goal.copy(), 0.0
        s = min(max(float((p - self.start) @ self.direction), 0.0), self.length)  # clip
        return self.start + s * self.direction, s

    def __repr__(self) -> str:
        return (f"MinJerkPath(start={self.start.tolist()}, goal={self.goal.tolist()}, "
                f"length={self.length:.3f} m, duration={self.duration:.3f} s)")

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

:class:`TargetPaths` keeps one planned path per target and answers Eq. 4's
remaining length ``d(i)`` for all of them at once; :class:`ReferenceWarp`
re-times a primitive's reach segment so the reference follows the hand along
the path (the closed loop, :mod:`hrcdsl.runner`, uses both).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.errors import ControlConfigError

FloatArray = NDArray[np.float64]

#: Peak-to-mean speed ratio of the minimum-jerk profile (max of ds/dτ = 15/8).
PEAK_TO_MEAN = 1.875

# The time law s(τ) tabulated on a grid, for its inverse (MinJerkPath.time_at).
_GRID_TAU = np.linspace(0.0, 1.0, 401)
_GRID_S = _GRID_TAU**3 * (10.0 - 15.0 * _GRID_TAU + 6.0 * _GRID_TAU**2)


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

    def time_at(self, s: float) -> float:
        """The time (s) at which the path parameter reaches ``s`` ∈ [0, 1]: ``profile``'s inverse.

        Interpolated on a 401-point grid of τ (error below 1e-5·``duration``);
        ``s`` outside [0, 1] is clamped.
        """
        return float(np.interp(s, _GRID_S, _GRID_TAU)) * self.duration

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


class TargetPaths:
    """The kept planned path per target and Eq. 4's remaining length ``d(i)`` (m).

    ``targets`` maps target keys to goal positions (m); ``n_points`` is the
    size of each path's polyline (for the intention features). A target's
    path is planned from the end effector when it first needs one and kept
    until :meth:`clear` (after an accomplishment) or :meth:`set` (the robot's
    own planned path when it starts driving there). Paths are straight, so
    the remaining length from ``x`` is computed for all targets at once: the
    distance to the closest path point plus the rest of the path beyond it.
    """

    def __init__(self, targets: Mapping[str, FloatArray], n_points: int) -> None:
        self.keys = list(targets)
        self.goals = np.array([targets[k] for k in self.keys], dtype=float).reshape(-1, 3)
        self.n = n_points
        self.polylines: dict[str, FloatArray] = {}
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

    def update(self, x: FloatArray) -> dict[str, float]:
        """Plan the missing paths from ``x`` (m); ``d(i)`` (m) per target key."""
        if not self._have.all():
            for i in np.flatnonzero(~self._have).tolist():
                self.set(self.keys[i], MinJerkPath(x, self.goals[i]))
        s = np.einsum("ij,ij->i", x - self._start, self._dir)
        np.minimum(np.maximum(s, 0.0, out=s), self._len, out=s)  # np.clip, without its overhead
        off = x - (self._start + s[:, None] * self._dir)
        d = np.sqrt(np.einsum("ij,ij->i", off, off)) + (self._len - s)
        return dict(zip(self.keys, d.tolist(), strict=True))


class ReferenceWarp:
    """Time scaling of a primitive's reach segment along the robot's planned path.

    The reference ``x_d(t)`` of Eq. 7 is sampled at ``t + advance`` (s). If
    the operator pushes the end effector further along ``path`` than the
    reference has got, the reference skips ahead to the end effector's
    projection; if the operator holds it back, the reference waits at most
    ``lead`` (m) ahead of the projection (``waiting`` is then true and the
    caller zeroes ``ẋ_d``). So Eq. 7 constrains the robot *to* the path
    without pulling against the hand *along* it; sideways deviations are
    still pulled back. ``path`` ``None`` (a primitive without a planned
    reach) never warps; ``t0`` (s) is when the path started.
    """

    def __init__(self, path: MinJerkPath | None = None, t0: float = 0.0,
                 lead: float = 0.03) -> None:
        self.path = path
        self.t0 = t0
        self.lead = lead
        self.advance = 0.0
        self.waiting = False

    def update(self, t: float, x: FloatArray) -> None:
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
        self.advance = p.time_at(want) - (t - self.t0)

"""Shared controller (Eq. 7): the autonomous force that pulls the robot along its path.

Once a target wins the contention, a path is planned from the current
end-effector position to it (:class:`hrcdsl.control.trajectory.MinJerkPath`)
and the autonomous force is

    f_a = K_p (x_d − x_c) + K_d (ẋ_d − ẋ_c)                         (Eq. 7)

with ``x_d(t)``, ``ẋ_d(t)`` the moving reference on the path (m, m/s),
``x_c``, ``ẋ_c`` the current end-effector position and velocity, ``K_p``
(N/m) and ``K_d`` (N·s/m) scalar or diagonal gains. ``f_a`` (N) is added to
the operator's force in the admittance. When no target wins or the mode says
wait, ``f_a = 0`` and the robot is fully compliant. The caller re-plans
(:meth:`SharedController.start` again) when the winner changes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.admittance import _diag
from hrcdsl.control.errors import ControlConfigError
from hrcdsl.control.trajectory import MinJerkPath

FloatArray = NDArray[np.float64]


def shared_force(
    Kp: FloatArray,
    Kd: FloatArray,
    x_d: FloatArray,
    v_d: FloatArray,
    x_c: FloatArray,
    v_c: FloatArray,
) -> FloatArray:
    """Eq. 7: ``f_a = K_p (x_d − x_c) + K_d (ẋ_d − ẋ_c)`` in N (gains diagonal, (3,))."""
    return Kp * (x_d - x_c) + Kd * (v_d - v_c)


class SharedController:
    """Follows a :class:`MinJerkPath` in time and returns Eq. 7's force.

    ``Kp`` (N/m) and ``Kd`` (N·s/m): scalars or diagonal 3-vectors, ≥ 0.
    """

    def __init__(self, Kp: float | FloatArray, Kd: float | FloatArray) -> None:
        self.Kp = _diag(Kp, "Kp")
        self.Kd = _diag(Kd, "Kd")
        if np.any(self.Kp < 0) or np.any(self.Kd < 0):
            raise ControlConfigError("shared-control gains Kp, Kd must be >= 0")
        self.path: MinJerkPath | None = None
        self.t0 = 0.0

    @property
    def active(self) -> bool:
        """True while a path is being followed."""
        return self.path is not None

    def start(self, path: MinJerkPath, t0: float) -> None:
        """Follow ``path`` with its time origin at ``t0`` (s); replaces any previous path."""
        self.path = path
        self.t0 = float(t0)

    def stop(self) -> None:
        """No target wins: from now on the force is zero."""
        self.path = None

    def reference(self, t: float) -> tuple[FloatArray, FloatArray] | None:
        """``(x_d, ẋ_d)`` (m, m/s) at time ``t`` (s), or None when stopped."""
        if self.path is None:
            return None
        return self.path.sample(t - self.t0)

    def force(self, t: float, x_c: FloatArray, v_c: FloatArray) -> FloatArray:
        """Eq. 7's ``f_a`` (N) at time ``t`` (s) for the current ``x_c`` (m), ``ẋ_c`` (m/s)."""
        ref = self.reference(t)
        if ref is None:
            return np.zeros(3)
        return shared_force(self.Kp, self.Kd, ref[0], ref[1],
                            np.asarray(x_c, dtype=np.float64), np.asarray(v_c, dtype=np.float64))

    def done(self, t: float) -> bool:
        """True when the reference has reached the path's goal (or nothing is followed)."""
        return self.path is None or t - self.t0 >= self.path.duration

"""Cartesian admittance: the virtual mass–damper(–spring) the operator pushes.

The paper's Eq. 6 is misprinted (``M p + D ṗ + K p̈``); this is the standard
admittance (Siciliano et al. 2008) the paper describes in words::

    M ẍ + D ẋ + K (x − x_eq) = f_tot,     f_tot = f_ext + f_a

per Cartesian axis, with ``M`` (kg), ``D`` (N·s/m) and ``K`` (N/m) scalars or
diagonal 3-vectors, ``f_tot`` (N) the sum of the operator's force and the
shared controller's force (Eq. 7). It is integrated once per control tick of
``dt`` (s) with semi-implicit (symplectic) Euler::

    v ← v + dt·M⁻¹ (f_tot − D v − K (x − x_eq))
    x ← x + dt·v

which is stable for ``dt·D/M < 2`` and ``dt·√(K/M) < 2`` (checked) and, with
no input, never gains energy. The output ``(x, v)`` is the commanded
end-effector position (m) and velocity (m/s), mapped to joints by the IK.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hrcdsl.control.errors import ControlConfigError

FloatArray = NDArray[np.float64]


def _diag(value: float | FloatArray | tuple[float, float, float], what: str) -> FloatArray:
    arr = np.array(value, dtype=np.float64).reshape(-1)
    if arr.shape == (1,):
        arr = np.repeat(arr, 3)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ControlConfigError(f"{what} must be a finite scalar or 3-vector, got {value!r}")
    return arr


class Admittance:
    """Semi-implicit Euler integration of ``M ẍ + D ẋ + K (x − x_eq) = f_tot``.

    ``M`` mass (kg, > 0), ``D`` damping (N·s/m, ≥ 0), ``K`` stiffness (N/m,
    ≥ 0; 0 for pure hand guiding), ``dt`` the control period (s), ``x0`` the
    initial position (m); ``x_eq`` the spring's rest position (m, default ``x0``).
    """

    def __init__(
        self,
        M: float | FloatArray,
        D: float | FloatArray,
        K: float | FloatArray,
        dt: float,
        x0: FloatArray | tuple[float, float, float],
        x_eq: FloatArray | tuple[float, float, float] | None = None,
    ) -> None:
        self.M = _diag(M, "M")
        self.D = _diag(D, "D")
        self.K = _diag(K, "K")
        if not (math.isfinite(dt) and dt > 0):
            raise ControlConfigError(f"dt must be > 0 s, got {dt}")
        if np.any(self.M <= 0) or np.any(self.D < 0) or np.any(self.K < 0):
            raise ControlConfigError("admittance needs M > 0 kg, D >= 0 N·s/m, K >= 0 N/m")
        if np.any(dt * self.D / self.M >= 2.0) or np.any(dt * np.sqrt(self.K / self.M) >= 2.0):
            raise ControlConfigError(
                f"admittance unstable at dt = {dt} s: need dt·D/M < 2 and dt·√(K/M) < 2"
            )
        self.dt = float(dt)
        self._dt_over_m = self.dt / self.M
        self._has_spring = bool(np.any(self.K > 0))
        self.x = _diag(x0, "x0").copy()
        self.v = np.zeros(3)
        self.x_eq = self.x.copy() if x_eq is None else _diag(x_eq, "x_eq").copy()
        self._acc = np.zeros(3)

    def step(self, f_tot: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Advance one tick under total force ``f_tot`` (N); returns ``(x, v)`` (m, m/s).

        The returned arrays are the integrator's state: copy them to keep them.
        """
        acc = self._acc
        np.multiply(self.D, self.v, out=acc)
        np.subtract(f_tot, acc, out=acc)
        if self._has_spring:
            acc -= self.K * (self.x - self.x_eq)
        acc *= self._dt_over_m
        self.v += acc
        self.x += self.dt * self.v
        return self.x, self.v

    def reset(self, x: FloatArray | tuple[float, float, float],
              v: FloatArray | tuple[float, float, float] | float = 0.0) -> None:
        """Set the state to position ``x`` (m) and velocity ``v`` (m/s)."""
        self.x[:] = _diag(x, "x")
        self.v[:] = _diag(v, "v")

    def set_equilibrium(self, x_eq: FloatArray | tuple[float, float, float]) -> None:
        """Move the spring's rest position to ``x_eq`` (m)."""
        self.x_eq[:] = _diag(x_eq, "x_eq")

    def energy(self) -> float:
        """Stored energy ½ vᵀ M v + ½ (x − x_eq)ᵀ K (x − x_eq) in J."""
        dx = self.x - self.x_eq
        return 0.5 * float(self.M @ (self.v * self.v) + self.K @ (dx * dx))

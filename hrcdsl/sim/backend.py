"""The robot back-end protocol: what the closed loop needs from a robot.

The runner (:mod:`hrcdsl.runner`) talks to a robot only through
:class:`Backend`, so a real robot driver can replace the pybullet simulation
(:class:`hrcdsl.sim.pybullet_backend.PybulletBackend`) without touching the
control or executive code. A back end

* reads the joint state (positions in rad, velocities in rad/s),
* reads the wrench measured at the end effector (a force/torque sensor:
  force in N, torque in N·m, both in the world frame, acting *on* the robot),
* takes joint commands: position targets (rad) with velocity feed-forward
  (rad/s); the joint force limits (N·m) are the back end's own, set when it is
  created (from the robot config's ``tau_max``),
* advances by one control period (:meth:`Backend.step`) and keeps the time.

A real-robot driver implements ``step`` as "send the last command, wait for
the next control cycle" (e.g. the iiwa's FRI at 1 kHz) and ``time`` as the
driver's clock. Only the simulation also implements :class:`ForceInjector`:
in simulation the operator's hand is a force the runner applies to the end
effector; on a real robot the operator pushes it.

All vectors are numpy ``float64`` arrays; methods never return internal
buffers that the caller could mutate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

Vec = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class JointState:
    """Measured joint state: positions ``q`` (rad) and velocities ``dq`` (rad/s), shape (n,)."""

    q: Vec
    dq: Vec


@runtime_checkable
class Backend(Protocol):
    """A position-controlled robot with a wrist force/torque sensor, stepped at a fixed rate."""

    @property
    def dt(self) -> float:
        """The control/physics period in s (``1e-3`` for 1 kHz)."""
        ...

    @property
    def time(self) -> float:
        """Time in s since the back end started (``steps * dt`` in simulation)."""
        ...

    @property
    def n_joints(self) -> int:
        """Number of actuated joints."""
        ...

    def joint_state(self) -> JointState:
        """The measured joint positions (rad) and velocities (rad/s)."""
        ...

    def wrench(self) -> Vec:
        """The measured end-effector wrench (6,): force (N) then torque (N·m), world frame."""
        ...

    def command(self, q: Vec, dq: Vec) -> None:
        """Set joint position targets ``q`` (rad) and velocity targets ``dq`` (rad/s).

        The command holds until the next call. Joint forces are limited by the
        back end's per-joint ``tau_max`` (N·m).
        """
        ...

    def step(self) -> None:
        """Advance by one period :attr:`dt` (simulation) or wait for the next cycle (robot)."""
        ...

    def close(self) -> None:
        """Release the connection; further calls raise :class:`hrcdsl.errors.HrcError`."""
        ...


@runtime_checkable
class ForceInjector(Protocol):
    """A simulated back end on which an external (human) force can be applied."""

    def apply_external_force(self, force: Vec) -> None:
        """Apply ``force`` (3,) in N, world frame, at the end-effector frame origin.

        The force acts from the next :meth:`Backend.step` on and stays until
        replaced (pass zeros to let go).
        """
        ...

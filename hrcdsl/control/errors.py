"""Errors of the control layer, each a :class:`hrcdsl.errors.HrcError` carrying its data.

These are raised for a user's mistake (an unknown robot name, a missing URDF,
an end-effector frame the URDF does not have, a target outside the arm's
reach) or a bad configuration; the CLI prints ``str(err)`` as one line.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hrcdsl.errors import HrcError


class ControlError(HrcError):
    """Root of the control layer's errors."""


class RobotNotFound(ControlError):
    """``name`` is neither a packaged robot nor a path to a URDF or robot TOML file."""

    def __init__(self, name: str, known: Sequence[str]) -> None:
        self.name = name
        self.known = tuple(known)
        super().__init__(
            f"unknown robot {name!r}: use one of {', '.join(self.known)} "
            "or give the path to a .urdf (with its end-effector frame) or a robot .toml file"
        )


class RobotConfigError(ControlError):
    """A robot TOML file is malformed or has a missing/invalid key."""

    def __init__(self, source: str, message: str) -> None:
        self.source = source
        super().__init__(f"{source}: {message}")


class UrdfError(ControlError):
    """A URDF file is missing or cannot be parsed."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        super().__init__(f"{path}: {message}")


class FrameNotFound(ControlError):
    """The end-effector frame is not a link of the URDF; ``frames`` lists the valid names."""

    def __init__(self, frame: str, frames: Sequence[str], urdf: str = "") -> None:
        self.frame = frame
        self.frames = tuple(frames)
        where = f" in {urdf}" if urdf else ""
        head = f"no link named {frame!r}{where}" if frame else f"name the end-effector frame{where}"
        super().__init__(f"{head}; valid end-effector frames: {', '.join(self.frames)}")


class Unreachable(ControlError):
    """A Cartesian target the arm cannot reach; ``distance`` (m) is the remaining error."""

    def __init__(
        self, target: Sequence[float] | np.ndarray, distance: float, robot: str = ""
    ) -> None:
        self.target = tuple(float(v) for v in target)
        self.distance = float(distance)
        who = f"{robot} " if robot else ""
        coords = ", ".join(f"{v:.3f}" for v in self.target)
        super().__init__(
            f"target ({coords}) m is out of the {who}arm's reach: the closest pose found is "
            f"{self.distance:.3f} m away; move the target inside the workspace"
        )


class ControlConfigError(ControlError):
    """Gains or limits that cannot work (non-positive mass, unstable integration, NaN)."""

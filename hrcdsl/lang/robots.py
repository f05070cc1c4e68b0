"""Robot configurations as the checker sees them: names and workspaces.

A ``robot NAME`` declaration names ``hrcdsl/robots/NAME.toml`` (the top-level
``robots/`` folder, shipped as package data). The checker only reads its
``[workspace]`` table with :mod:`tomllib` -- it never imports Pinocchio or
pybullet -- to reject targets the arm cannot reach:

``center = [x, y, z]`` (m), ``reach`` (m, radius of the reachable sphere
around ``center``), ``box_min``/``box_max`` (m, an axis-aligned box the
end effector must stay in) and ``d_max`` (m, ``d_MAX`` of Eq. 4).
"""

from __future__ import annotations

import importlib.resources
import math
import tomllib
from dataclasses import dataclass


@dataclass(frozen=True)
class Workspace:
    """The reachable region of a robot (all lengths in metres)."""

    center: tuple[float, float, float] | None = None
    reach: float | None = None
    box_min: tuple[float, float, float] | None = None
    box_max: tuple[float, float, float] | None = None
    d_max: float | None = None

    def violation(self, p: tuple[float, float, float]) -> str | None:
        """Why point ``p`` (m) is unreachable, or ``None`` when it is inside."""
        if self.center is not None and self.reach is not None:
            d = math.dist(p, self.center)
            if d > self.reach:
                c = ", ".join(f"{v:g}" for v in self.center)
                return (
                    f"is {d:.3f} m from the workspace centre ({c}), beyond the robot's "
                    f"reach of {self.reach:g} m"
                )
        if self.box_min is not None and self.box_max is not None:
            for axis, v, lo, hi in zip("xyz", p, self.box_min, self.box_max, strict=True):
                if not lo <= v <= hi:
                    return f"has {axis} = {v:g} m, outside the workspace box [{lo:g}, {hi:g}] m"
        return None


@dataclass(frozen=True)
class RobotInfo:
    """What the checker knows about a robot config."""

    name: str
    workspace: Workspace | None
    problem: str | None = None
    """Why the config could not be read (then ``workspace`` is ``None``)."""


def known_robots() -> tuple[str, ...]:
    """Names of the shipped robot configs, sorted."""
    try:
        folder = importlib.resources.files("hrcdsl") / "robots"
        names = [p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")]
    except (OSError, FileNotFoundError, NotADirectoryError):
        return ()
    return tuple(sorted(names))


def _vec(v: object) -> tuple[float, float, float] | None:
    if isinstance(v, list) and len(v) == 3 and all(isinstance(x, int | float) for x in v):
        return (float(v[0]), float(v[1]), float(v[2]))
    return None


def _num(v: object) -> float | None:
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return None


def robot_info(name: str) -> RobotInfo | None:
    """The config of robot ``name``; ``None`` when no such config is shipped."""
    if name not in known_robots():
        return None
    path = importlib.resources.files("hrcdsl") / "robots" / f"{name}.toml"
    try:
        data = tomllib.loads(path.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        return RobotInfo(name, None, f"cannot read robots/{name}.toml: {exc}")
    ws = data.get("workspace")
    if not isinstance(ws, dict):
        return RobotInfo(name, None)
    return RobotInfo(
        name,
        Workspace(
            center=_vec(ws.get("center")),
            reach=_num(ws.get("reach")),
            box_min=_vec(ws.get("box_min")),
            box_max=_vec(ws.get("box_max")),
            d_max=_num(ws.get("d_max")),
        ),
    )

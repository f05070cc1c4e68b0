"""The robot model shared by the checker and the control layer: names, workspace, reachability.

A ``robot NAME`` declaration names ``hrcdsl/robots/NAME.toml`` (the top-level
``robots/`` folder, shipped as package data). This module reads the file's
``[workspace]`` table with :mod:`tomllib` and decides, with one function
(:meth:`Workspace.violation`), whether a point may be commanded. The checker
(E504) and the runner (exit 2 before any motion) both ask it, so ``check``
reports exactly what ``run`` would refuse. It imports only the standard
library: ``hrcdsl check`` stays cheap, and ``lang/`` may use it without
importing ``control/``.

``[workspace]`` keys (world frame, metres):

``center = [x, y, z]``
    the shoulder; ``reach`` is the radius of the sphere around it that the
    end-effector frame can reach.
``box_min``/``box_max``
    an axis-aligned box the end effector must stay in (its floor is the table).
``d_max``
    ``d_MAX`` of Eq. 4: the longest planned path considered.
"""

from __future__ import annotations

import importlib.resources
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


class WorkspaceError(ValueError):
    """A ``[workspace]`` table that cannot describe a workspace; the message names the key."""


@dataclass(frozen=True)
class Workspace:
    """The Cartesian region the arm may be commanded into (world frame, metres).

    ``center`` is the shoulder, ``reach`` the radius of the sphere around it the
    end-effector frame can reach, ``box_min``/``box_max`` the axis-aligned box
    the commanded position is clamped into, and ``d_max`` Eq. 4's ``d_MAX``:
    the longest planned path considered (``a_i = (d_MAX − d(i)) / d_MAX``).
    """

    center: Vec3
    reach: float
    box_min: Vec3
    box_max: Vec3
    d_max: float

    def violation(self, p: Sequence[float]) -> str | None:
        """Why point ``p`` (m) may not be commanded, or ``None`` when it may.

        This is the one reachability rule of hrcdsl: the checker's E504, the
        runner's refusal and :meth:`contains` all use it.
        """
        if len(p) != 3 or not all(math.isfinite(float(v)) for v in p):
            return "is not a finite 3-D point"
        pt = (float(p[0]), float(p[1]), float(p[2]))
        d = math.dist(pt, self.center)
        if d > self.reach:
            c = ", ".join(f"{v:g}" for v in self.center)
            return (
                f"is {d:.3f} m from the workspace centre ({c}), beyond the robot's "
                f"reach of {self.reach:g} m"
            )
        for axis, v, lo, hi in zip("xyz", pt, self.box_min, self.box_max, strict=True):
            if not lo <= v <= hi:
                return f"has {axis} = {v:g} m, outside the workspace box [{lo:g}, {hi:g}] m"
        return None

    def contains(self, p: Sequence[float]) -> bool:
        """True when point ``p`` (m) may be commanded (:meth:`violation` is ``None``)."""
        return self.violation(p) is None


@dataclass(frozen=True)
class RobotInfo:
    """What the checker knows about a robot config."""

    name: str
    workspace: Workspace | None
    problem: str | None = None
    """Why the config could not be read (then ``workspace`` is ``None``)."""


def known_robots() -> tuple[str, ...]:
    """Names of the shipped robot configs (``hrcdsl/robots/*.toml``), sorted."""
    try:
        folder = importlib.resources.files("hrcdsl") / "robots"
        names = [p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")]
    except (OSError, FileNotFoundError, NotADirectoryError):
        return ()
    return tuple(sorted(names))


def _vec3(table: Mapping[str, object], key: str) -> Vec3:
    v = table.get(key)
    if not isinstance(v, list) or not all(
        isinstance(x, int | float) and not isinstance(x, bool) for x in v
    ):
        raise WorkspaceError(f"workspace.{key} must be a list of numbers")
    if len(v) != 3:
        raise WorkspaceError(f"workspace.{key} has {len(v)} values, expected 3")
    out = (float(v[0]), float(v[1]), float(v[2]))
    if not all(math.isfinite(x) for x in out):
        raise WorkspaceError(f"workspace.{key} must be a finite number (or list of them)")
    return out


def _positive(table: Mapping[str, object], key: str) -> float:
    v = table.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise WorkspaceError(f"workspace.{key} must be a finite number")
    if v <= 0:
        raise WorkspaceError(f"workspace.{key} must be > 0")
    return float(v)


def parse_workspace(table: Mapping[str, object]) -> Workspace:
    """The :class:`Workspace` of a robot file's ``[workspace]`` table; :class:`WorkspaceError`."""
    ws = Workspace(
        center=_vec3(table, "center"),
        reach=_positive(table, "reach"),
        box_min=_vec3(table, "box_min"),
        box_max=_vec3(table, "box_max"),
        d_max=_positive(table, "d_max"),
    )
    if any(lo >= hi for lo, hi in zip(ws.box_min, ws.box_max, strict=True)):
        raise WorkspaceError("workspace.box_min must be below workspace.box_max")
    return ws


def robot_info(name: str) -> RobotInfo | None:
    """The config of shipped robot ``name``; ``None`` when no such config is shipped."""
    if name not in known_robots():
        return None
    path = importlib.resources.files("hrcdsl") / "robots" / f"{name}.toml"
    try:
        data = tomllib.loads(path.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        return RobotInfo(name, None, f"cannot read robots/{name}.toml: {exc}")
    table = data.get("workspace")
    if not isinstance(table, dict):
        return RobotInfo(name, None)
    try:
        return RobotInfo(name, parse_workspace(table))
    except WorkspaceError as exc:
        return RobotInfo(name, None, f"robots/{name}.toml: {exc}")

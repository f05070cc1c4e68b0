"""An independent check of a run's record against the robot file's declared limits.

``audit(records, limits)`` reads a trace (JSON Lines, one object per tick; the
fields are those of trace v2, docs/trace.md, which ``hrcdsl run --trace``
writes) and returns every :class:`Violation` it finds: joint position and
velocity (measured and commanded), end-effector speed, workspace (box, reach sphere, keep-outs) and
force / stop timing. It shares no limit-enforcement code with the controller:
:func:`read_limits` reads the robot's TOML itself (joint limits the file
leaves out come from its URDF through :func:`hrcdsl.control.robot.load_robot`,
which only parses; it enforces nothing) and every check below is its own
arithmetic. Tolerances (:class:`Tolerances`) absorb the position servo's
tracking, stated in docs/control.md.

Per-tick fields read (absent ones skip their checks):

``t`` (s), ``q``/``qd`` (rad, rad/s, measured), ``q_cmd`` (rad), ``ee_pose``
(``[x, y, z, qx, qy, qz, qw]``, m), ``wrench_raw`` (``[fx, fy, fz, tx, ty, tz]``,
N, N·m), ``events`` (list of ``{"kind": ..., "cause": ...}``).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrcdsl.errors import HrcError


class AuditError(HrcError):
    """A trace or robot file the audit cannot read (exit 2)."""


@dataclass(frozen=True)
class Limits:
    """The declared limits of one robot (SI units), as the audit reads them."""

    robot: str
    q_min: tuple[float, ...]
    q_max: tuple[float, ...]
    dq_max: tuple[float, ...]
    speed: float
    box_min: tuple[float, float, float]
    box_max: tuple[float, float, float]
    center: tuple[float, float, float]
    reach: float
    base_radius: float
    shoulder_radius: float
    force_limit: float
    force_limit_time: float


@dataclass(frozen=True)
class Tolerances:
    """Slack for measured quantities (the servo tracks the command, it is not the command)."""

    position: float = 1e-6
    """m and rad: exact quantities (the commanded joints against their limits)."""
    joint_tracking: float = 0.002
    """rad: the measured joints against their limits (the servo lags and overshoots its
    command by micro-radians; a command at the limit may read a little beyond it)."""
    speed_factor: float = 1.25
    """× the limit: measured end-effector and joint speeds (docs/control.md)."""
    workspace: float = 0.005
    """m: the measured flange against the workspace (the tracking tolerance)."""
    stop_latency: float = 0.02
    """s: after the force criterion holds on the record, the stop event may come this late."""


@dataclass(frozen=True)
class Violation:
    """One breach: the tick index, the quantity, its value and the limit it broke."""

    tick: int
    quantity: str
    value: float
    limit: float

    def __str__(self) -> str:
        return f"tick {self.tick}: {self.quantity} = {self.value:.6g} (limit {self.limit:.6g})"


def _num(table: Mapping[str, Any], key: str, default: float) -> float:
    v = table.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise AuditError(f"robot file: {key} must be a finite number")
    return float(v)


def _vec(table: Mapping[str, Any], key: str) -> tuple[float, float, float]:
    v = table.get(key)
    if not isinstance(v, list) or len(v) != 3:
        raise AuditError(f"robot file: workspace.{key} must be 3 numbers")
    return (float(v[0]), float(v[1]), float(v[2]))


def read_limits(robot: str) -> Limits:
    """The limits declared for ``robot`` (a shipped name or a robot ``.toml`` path)."""
    from hrcdsl.control.robot import load_robot  # parses the file and its URDF; enforces nothing

    cfg = load_robot(robot)
    path = Path(robot) if robot.endswith(".toml") else None
    if path is None:
        import importlib.resources

        text = (importlib.resources.files("hrcdsl") / "robots" / f"{robot}.toml").read_text(
            "utf-8")
    else:
        text = path.read_text("utf-8")
    data = tomllib.loads(text)
    ws = data.get("workspace", {})
    sf = data.get("safety", {})
    return Limits(
        robot=cfg.name,
        q_min=tuple(float(v) for v in cfg.q_min),
        q_max=tuple(float(v) for v in cfg.q_max),
        dq_max=tuple(float(v) for v in cfg.dq_max),
        speed=_num(sf, "cartesian_speed_limit", 0.25),
        box_min=_vec(ws, "box_min"),
        box_max=_vec(ws, "box_max"),
        center=_vec(ws, "center"),
        reach=_num(ws, "reach", math.inf),
        base_radius=_num(ws, "base_radius", 0.0),
        shoulder_radius=_num(ws, "shoulder_radius", 0.0),
        force_limit=_num(sf, "force_limit", 50.0),
        force_limit_time=_num(sf, "force_limit_time", 0.1),
    )


def read_trace(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(header, tick records)`` of a JSON Lines trace, read bounded by
    :func:`hrcdsl.tracefile.read_trace`; any failure is an :class:`AuditError`.
    """
    from hrcdsl.tracefile import read_trace as _read

    try:
        return _read(path, require=())
    except HrcError as exc:
        raise AuditError(str(exc)) from None


def _floats(v: object, n: int | None = None) -> list[float] | None:
    if not isinstance(v, list) or (n is not None and len(v) < n):
        return None
    try:
        out = [float(x) for x in v]
    except (TypeError, ValueError):
        return None
    return out


def _joints(k: int, name: str, q: Sequence[float], lim: Limits, tol: float,
            out: list[Violation]) -> None:
    for i, (v, lo, hi) in enumerate(zip(q, lim.q_min, lim.q_max, strict=False)):
        if not math.isfinite(v):
            out.append(Violation(k, f"{name}[{i}] (rad)", v, hi))
        elif v < lo - tol:
            out.append(Violation(k, f"{name}[{i}] (rad)", v, lo))
        elif v > hi + tol:
            out.append(Violation(k, f"{name}[{i}] (rad)", v, hi))


def _workspace(k: int, p: Sequence[float], lim: Limits, tol: float,
               out: list[Violation]) -> None:
    for axis, v, lo, hi in zip("xyz", p, lim.box_min, lim.box_max, strict=False):
        if v < lo - tol:
            out.append(Violation(k, f"ee {axis} (m), workspace box", v, lo))
        elif v > hi + tol:
            out.append(Violation(k, f"ee {axis} (m), workspace box", v, hi))
    dx, dy, dz = p[0] - lim.center[0], p[1] - lim.center[1], p[2] - lim.center[2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    if d > lim.reach + tol:
        out.append(Violation(k, "ee distance from the shoulder (m), reach", d, lim.reach))
    r = math.sqrt(dx * dx + dy * dy)
    if r < lim.base_radius - tol:
        out.append(Violation(k, "ee distance from the base axis (m), keep-out", r,
                             lim.base_radius))
    if d < lim.shoulder_radius - tol:
        out.append(Violation(k, "ee distance from the shoulder (m), keep-out", d,
                             lim.shoulder_radius))


def audit(records: Iterable[Mapping[str, Any]], lim: Limits,
          tol: Tolerances | None = None) -> list[Violation]:
    """Every limit the record breaks, in tick order (see the module docstring)."""
    tol = tol or Tolerances()
    out: list[Violation] = []
    prev: tuple[float, list[float] | None, list[float] | None] | None = None
    force_hist: list[tuple[float, float]] = []  # (t, ‖f‖)
    due: float | None = None  # time by which a protective stop must appear
    stopped = False
    for k, rec in enumerate(records):
        t_raw = rec.get("t", rec.get("time"))
        if not isinstance(t_raw, int | float) or isinstance(t_raw, bool):
            continue
        t = float(t_raw)
        q = _floats(rec.get("q"))
        qd = _floats(rec.get("qd"))
        q_cmd = _floats(rec.get("q_cmd"))
        pose = _floats(rec.get("ee_pose"), 3)
        wrench = _floats(rec.get("wrench_raw"), 3)
        events = rec.get("events") or []
        kinds = {e.get("kind") for e in events if isinstance(e, dict)}
        if "protective_stop" in kinds:
            stopped, due = True, None
        if "reset" in kinds:
            stopped = False
            force_hist.clear()
        if q is not None:
            _joints(k, "q", q, lim, tol.joint_tracking, out)
        if q_cmd is not None:
            _joints(k, "q_cmd", q_cmd, lim, tol.position, out)
        if qd is not None:
            for i, (v, vmax) in enumerate(zip(qd, lim.dq_max, strict=False)):
                if abs(v) > tol.speed_factor * vmax:
                    out.append(Violation(k, f"qd[{i}] (rad/s)", abs(v), vmax))
        if pose is not None:
            _workspace(k, pose[:3], lim, tol.workspace, out)
        if prev is not None and t > prev[0]:
            dt = t - prev[0]
            if q_cmd is not None and prev[2] is not None:
                for i, (a, b, vmax) in enumerate(zip(q_cmd, prev[2], lim.dq_max, strict=False)):
                    if abs(a - b) / dt > vmax + tol.position / dt:
                        out.append(Violation(k, f"q_cmd[{i}] speed (rad/s)", abs(a - b) / dt,
                                             vmax))
            if pose is not None and prev[1] is not None:
                p0 = prev[1]
                v = math.dist(pose[:3], p0[:3]) / dt
                if v > tol.speed_factor * lim.speed:
                    out.append(Violation(k, "ee speed (m/s)", v, lim.speed))
        if wrench is not None and not stopped:
            force_hist.append((t, math.sqrt(wrench[0] ** 2 + wrench[1] ** 2 + wrench[2] ** 2)))
            while force_hist and force_hist[0][0] <= t - lim.force_limit_time - 1e-9:
                force_hist.pop(0)
            span = t - force_hist[0][0]
            mean = sum(f for _, f in force_hist) / len(force_hist)
            if span >= lim.force_limit_time * 0.5 and mean > lim.force_limit:
                if due is None:
                    due = t + tol.stop_latency
                elif t > due:
                    out.append(Violation(k, "mean force without a protective stop (N)", mean,
                                         lim.force_limit))
                    due = math.inf  # report once per episode
            else:
                due = None
        prev = (t, pose if pose is not None else (prev[1] if prev else None),
                q_cmd if q_cmd is not None else (prev[2] if prev else None))
    return out

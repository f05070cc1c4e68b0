"""Explanations of a recorded run: the executive's state at any tick, rebuilt from a trace v2.

A trace v2 (docs/trace.md) holds, in its header, every node's parent,
releaser and postcondition text and behavior (target, primitive, resources)
and, per tick, every node's flags and μ (Eq. 1), the winners per resource
and the robot side (yielding, stopped, the person's next target, the drive
executed, the commanded end effector). :func:`explain_tick` turns one tick
back into the :class:`~hrcdsl.executive.structure.NodeLike` views the run
summary's reasons are computed from, so ``hrcdsl explain`` prints the same
reasons (:func:`~hrcdsl.executive.structure.why_robot`,
:func:`~hrcdsl.executive.structure.why_unfinished`) for any tick, and, for
one node, why it is (not) enabled and accomplished and why it won or lost
the contention (Eq. 2) for each of its resources.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from hrcdsl.errors import HrcError
from hrcdsl.executive.structure import (
    blocking_node,
    short_name,
    why_robot,
    why_unfinished,
)


class RecordError(HrcError):
    """A trace that cannot be explained (not v2, a tick or node it does not hold): exit 2."""


@dataclass(frozen=True)
class _Text:
    text: str


@dataclass(frozen=True)
class _Primitive:
    name: str
    finishes_target: bool

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class RecordedSpec:
    """A behavior as the trace header records it: target key, primitive, resources."""

    target: str | None
    primitive: _Primitive
    resources: tuple[str, ...]


@dataclass(frozen=True)
class RecordedNode:
    """One node at one recorded tick (the fields the explanations read)."""

    id: str
    parent: str | None
    releaser: _Text
    postcondition: _Text | None
    spec: RecordedSpec | None
    released: bool
    enabled: bool
    accomplished: bool
    ancestor_accomplished: bool
    competing: bool
    mu: float
    t: float | None
    a: float | None
    h: float | None
    s_h: float | None


def _flag(rec: Mapping[str, Any], key: str) -> bool:
    return bool(rec.get(key, False))


def _opt(rec: Mapping[str, Any], key: str) -> float | None:
    v = rec.get(key)
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def nodes_at(header: Mapping[str, Any], record: Mapping[str, Any]) -> dict[str, RecordedNode]:
    """The node views of ``record`` (a tick line) under ``header`` (the v2 header), by id."""
    structure = header.get("structure")
    flags = record.get("nodes")
    if not isinstance(structure, dict) or not isinstance(flags, dict):
        raise RecordError("the trace has no node structure: explain needs a trace v2 "
                          "(written by `hrcdsl run --trace`)")
    views: dict[str, RecordedNode] = {}
    for nid, st in structure.items():
        f = flags.get(nid, {})
        parent = st.get("parent")
        anc = False
        p = parent
        while p is not None:
            if _flag(flags.get(p, {}), "accomplished"):
                anc = True
                break
            p = structure.get(p, {}).get("parent")
        beh = st.get("behavior")
        spec = None if not beh else RecordedSpec(
            target=beh.get("target"),
            primitive=_Primitive(str(beh.get("primitive")), bool(beh.get("finishes_target"))),
            resources=tuple(beh.get("resources") or ()),
        )
        post = st.get("postcondition")
        mu = _opt(f, "mu")
        views[nid] = RecordedNode(
            id=nid, parent=parent, releaser=_Text(str(st.get("releaser", "true"))),
            postcondition=None if post is None else _Text(str(post)), spec=spec,
            released=_flag(f, "released"), enabled=_flag(f, "enabled"),
            accomplished=_flag(f, "accomplished"), ancestor_accomplished=anc,
            competing=_flag(f, "competing"), mu=math.nan if mu is None else mu,
            t=_opt(f, "t"), a=_opt(f, "a"), h=_opt(f, "h"), s_h=_opt(f, "s_h"),
        )
    return views


def why_at(header: Mapping[str, Any], record: Mapping[str, Any],
           when: str = "at the end") -> tuple[str, ...]:
    """Why the task is not accomplished at ``record``: the robot's side, then the executive's.

    The same reasons, in the same words, as the run summary's "why not
    accomplished" (:attr:`hrcdsl.runner.RunResult.why`); empty when the root
    is accomplished. ``when`` names the moment in the "never reached" line.
    """
    views = nodes_at(header, record)
    root = str(header.get("root", ""))
    if root not in views:
        raise RecordError(f"the trace header's root {root!r} is not among its nodes")
    if views[root].accomplished:
        return ()
    target = record.get("operator_target")
    target = None if target is None else str(target)
    executing = record.get("executing")
    drove_to, gap = None, None
    goals = header.get("targets") or {}
    x_cmd = record.get("x_cmd")
    goal = goals.get(target) if target is not None else None
    if isinstance(goal, dict):  # {"position", "radius", "area"} (hrcdsl.tracefile.header)
        goal = goal.get("position")
    if (target is not None and executing == target and isinstance(goal, list)
            and isinstance(x_cmd, list) and len(x_cmd) == 3):
        drove_to, gap = target, math.dist(goal, x_cmd)
    winners_raw = record.get("winners") or {}
    winners = {str(r): (None if w is None else str(w)) for r, w in winners_raw.items()}
    yielding = record.get("yielding")
    lines = list(why_robot(None if yielding is None else str(yielding),
                           bool(record.get("stopped")), drove_to, gap, when))
    lines.extend(why_unfinished(views, root, winners, target))
    return tuple(lines)


def find_node(views: Mapping[str, RecordedNode], name: str) -> RecordedNode:
    """The node ``name`` names: its full id, or a unique last segment (``approach(3)``)."""
    if name in views:
        return views[name]
    hits = [v for v in views.values() if short_name(v.id) == name or v.id.endswith("/" + name)]
    if len(hits) == 1:
        return hits[0]
    if not hits:
        raise RecordError(f"no node {name!r} in the trace (nodes: "
                          f"{', '.join(short_name(v) for v in list(views)[:8])}, …)")
    raise RecordError(f"{name!r} names {len(hits)} nodes; give the full id, one of: "
                      f"{', '.join(v.id for v in hits)}")


def _f(v: float | None) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.3f}"


def explain_node(views: Mapping[str, RecordedNode], node: RecordedNode,
                 winners: Mapping[str, str | None]) -> tuple[str, ...]:
    """Why ``node`` is (not) enabled and accomplished, and why it won or lost each resource."""
    lines = [f"{node.id}:"]
    blocker = blocking_node(views, node)
    if node.enabled:
        lines.append(f"  enabled: its releaser `{node.releaser.text}` and all its ancestors' hold")
    elif blocker is node:
        lines.append(f"  not enabled: its releaser `{node.releaser.text}` is false")
    elif blocker is not None:
        lines.append(f"  not enabled: its task {short_name(blocker.id)}'s releaser "
                     f"`{blocker.releaser.text}` is false")
    else:
        lines.append("  not enabled")
    post = f" (postcondition `{node.postcondition.text}`)" if node.postcondition else ""
    if node.accomplished:
        lines.append(f"  accomplished{post}")
    elif node.ancestor_accomplished:
        lines.append(f"  not accomplished{post}, but a task above it is: it no longer competes")
    else:
        lines.append(f"  not accomplished{post}")
    spec = node.spec
    if spec is None:
        return tuple(lines)
    what = f"{spec.primitive} {spec.target}" if spec.target else str(spec.primitive)
    lines.append(f"  behavior: {what} on {', '.join(spec.resources) or '(no resource)'}")
    lines.append(f"  μ = {_f(node.mu)} (Eq. 1; t = {_f(node.t)}, a = {_f(node.a)}, "
                 f"h = {_f(node.h)}, s_h = {_f(node.s_h)})")
    for r in spec.resources:
        w = winners.get(r)
        if w == node.id:
            rivals = [v for v in views.values() if v.competing and v.id != node.id
                      and v.spec is not None and r in v.spec.resources]
            best = max(rivals, key=lambda v: v.mu, default=None)
            beat = (f" over {short_name(best.id)} (μ {_f(best.mu)})" if best is not None
                    else " (no rival)")
            lines.append(f"  wins {r}{beat} (Eq. 2)")
        elif not node.competing:
            why = ("not enabled" if not node.enabled else
                   "accomplished" if node.accomplished or node.ancestor_accomplished else
                   "not competing")
            lines.append(f"  does not compete for {r}: {why}")
        elif w is None:
            lines.append(f"  competes for {r} but nobody holds it")
        else:
            wv = views.get(w)
            mu = f" (μ {_f(wv.mu)} > {_f(node.mu)})" if wv is not None else ""
            lines.append(f"  loses {r} to {short_name(w)}{mu} (Eq. 2)")
    return tuple(lines)

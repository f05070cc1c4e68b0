"""Trace records (``docs/trace.md``) as Rerun entities, and the blueprint that lays them out.

Every record is logged at the timelines ``tick`` (executive tick, a
sequence) and ``time`` (simulated seconds). Entities:

``world/targets/KEY``       target position with its reach ``radius`` (static)
``world/targets/KEY/area``  the area of interest, a wireframe sphere of radius ``area`` (static)
``world/ee``                end-effector position (m) and its frame axes
``world/ee_path``           one point per tick; the 3D view shows its whole history
``world/hand_force``        the filtered human force as an arrow at the EE (1 cm per N)
``world/drive``             the position the controller pursues
``wm``                      the WM graph: nodes coloured by state, μ in the label
``plots/mu``                μ (Eq. 1) of every behavior, one series each (named in ``SeriesLines``)
``plots/intention``         ``s_h``, the intention score of each candidate behavior's target
``plots/force/norm``        ‖F_h‖ (N)
``plots/effort/cumulative`` ∫‖F_h‖dt over the ticks (N·s)
``log``                     winners, accomplishments, stops and faults as text entries

The robot is drawn as its end-effector frame (the v1 trace has no joint
positions to pose a URDF with).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from hrcdsl.view import require_rerun

FORCE_SCALE = 0.01
"""Arrow length per newton of hand force (m/N)."""

COLORS = {
    "winner": (255, 196, 0),
    "accomplished": (90, 120, 255),
    "enabled": (60, 190, 90),
    "released": (170, 210, 120),
    "off": (210, 70, 70),
}
"""Node colours by state (RGB), in order of precedence."""


def node_state(node: Mapping[str, Any], winner: bool) -> str:
    """``winner``, ``accomplished``, ``enabled``, ``released`` or ``off`` for a trace node."""
    if winner:
        return "winner"
    if node.get("accomplished"):
        return "accomplished"
    if node.get("enabled"):
        return "enabled"
    if node.get("released"):
        return "released"
    return "off"


def _part(rr: Any, text: str) -> str:
    return str(rr.escape_entity_path_part(text))


def behaviors_of(nodes: Iterable[str]) -> list[str]:
    """The behaviors (leaves) among WM node ids, in their order."""
    ids = list(nodes)
    parents = {i.rpartition("/")[0] for i in ids}
    return [i for i in ids if i not in parents]


def series_name(node_id: str) -> str:
    """A node's name in the time-series panels: its id without the root task."""
    return node_id.partition("/")[2] or node_id


def _finite(v: object) -> bool:
    return isinstance(v, int | float) and math.isfinite(float(v))


def tree_layout(ids: Iterable[str], dx: float = 150.0, dy: float = 90.0
                ) -> dict[str, tuple[float, float]]:
    """Fixed 2D positions for the WM tree: leaves side by side, parents centred above."""
    ids = list(ids)
    children: dict[str, list[str]] = {i: [] for i in ids}
    roots: list[str] = []
    for i in ids:
        children.get(i.rpartition("/")[0], roots).append(i)
    pos: dict[str, tuple[float, float]] = {}
    next_x = [0.0]

    def place(i: str, depth: int) -> float:
        kids = children[i]
        if kids:
            xs = [place(k, depth + 1) for k in kids]
            x = (xs[0] + xs[-1]) / 2
        else:
            x = next_x[0]
            next_x[0] += dx
        pos[i] = (x, depth * dy * (1.0 + 0.25 * (depth % 2 if not kids else 0)))
        return x

    for r in roots:
        place(r, 0)
    return pos


class TraceRecorder:
    """Logs a trace's header and tick records to one Rerun recording stream."""

    def __init__(self, stream: Any) -> None:
        self.rr = require_rerun()
        self.stream = stream
        self.effort = 0.0
        self._last_time: float | None = None
        self._winners: dict[str, str | None] = {}
        self._edges_done = False
        self._behaviors: list[str] | None = None
        self._positions: dict[str, tuple[float, float]] = {}
        self._candidates: list[str] | None = None
        self.ticks = 0

    def header(self, head: Mapping[str, Any]) -> None:
        """Static scene: targets with their radius and area, and the world axes."""
        rr, s = self.rr, self.stream
        s.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        targets = head.get("targets") or {}
        for key, t in targets.items():
            pos = t.get("position")
            if not pos:
                continue
            path = f"world/targets/{_part(rr, key)}"
            s.log(path, rr.Points3D([pos], radii=[float(t.get("radius", 0.02))], labels=[key],
                                    colors=[(230, 120, 40)]), static=True)
            s.log(f"{path}/area", rr.Ellipsoids3D(
                centers=[pos], half_sizes=[[float(t.get("area", 0.06))] * 3],
                colors=[(230, 120, 40, 90)], fill_mode="MajorWireframe"), static=True)
        if head.get("program"):
            s.log("log", rr.TextLog(f"program {head['program']} on {head.get('robot', '?')}",
                                    level="INFO"), static=True)

    def _graph_edges(self, nodes: Iterable[str]) -> None:
        rr = self.rr
        ids = list(nodes)
        known = set(ids)
        edges = [(i.rpartition("/")[0], i) for i in ids if i.rpartition("/")[0] in known]
        self.stream.log("wm", rr.GraphEdges(edges, graph_type="directed"), static=True)
        self._behaviors = behaviors_of(ids)
        self._positions = tree_layout(ids)
        self.stream.log("plots/mu", rr.SeriesLines(
            names=[series_name(b) for b in self._behaviors]), static=True)
        self._edges_done = True

    def log(self, rec: Mapping[str, Any]) -> None:
        """Log one tick record (``docs/trace.md``) at its tick and time."""
        rr, s = self.rr, self.stream
        tick = int(rec.get("tick", self.ticks + 1))
        t: Any = rec.get("time")
        s.set_time("tick", sequence=tick)
        if _finite(t):
            s.set_time("time", duration=float(t))
        nodes: Mapping[str, Mapping[str, Any]] = rec.get("nodes") or {}
        winners: Mapping[str, str | None] = rec.get("winners") or {}
        if not self._edges_done and nodes:
            self._graph_edges(nodes)
        won = {w for w in winners.values() if w}
        ids, labels, colors = [], [], []
        for nid, n in nodes.items():
            ids.append(nid)
            mu = n.get("mu")
            name = nid.rpartition("/")[2]
            labels.append(f"{name}\nμ={mu:.3f}" if _finite(mu) else name)
            colors.append(COLORS[node_state(n, nid in won)])
        if ids:
            pos = [self._positions.get(i, (0.0, 0.0)) for i in ids]
            s.log("wm", rr.GraphNodes(ids, labels=labels, colors=colors, positions=pos))
        behaviors = self._behaviors or []
        if behaviors:
            mus: list[Any] = [(nodes.get(b) or {}).get("mu") for b in behaviors]
            s.log("plots/mu", rr.Scalars([float(m) if _finite(m) else math.nan for m in mus]))
        if self._candidates is None:
            self._candidates = [b for b in behaviors if (nodes.get(b) or {}).get("a") is not None]
            s.log("plots/intention", rr.SeriesLines(
                names=[series_name(b) for b in self._candidates]), static=True)
        if self._candidates:
            shs: list[Any] = [(nodes.get(b) or {}).get("s_h") for b in self._candidates]
            s.log("plots/intention",
                  rr.Scalars([float(x) if _finite(x) else math.nan for x in shs]))
        ee = rec.get("ee_position")
        force = rec.get("human_force") or [0.0, 0.0, 0.0]
        fnorm = math.sqrt(sum(float(c) ** 2 for c in force)) if all(map(_finite, force)) else 0.0
        if _finite(t):
            if self._last_time is not None:
                self.effort += fnorm * max(0.0, float(t) - self._last_time)
            self._last_time = float(t)
        if ee and all(map(_finite, ee)):
            s.log("world/ee", rr.Points3D([ee], radii=[0.012], colors=[(40, 40, 40)]),
                  rr.Transform3D(translation=ee), rr.TransformAxes3D(axis_length=0.08))
            s.log("world/ee_path", rr.Points3D([ee], radii=[0.003], colors=[(60, 130, 230)]))
            s.log("world/hand_force", rr.Arrows3D(
                origins=[ee], vectors=[[float(c) * FORCE_SCALE for c in force]],
                colors=[(220, 40, 160)]))
        drive = rec.get("drive")
        if drive and drive.get("position"):
            s.log("world/drive", rr.Points3D([drive["position"]], radii=[0.01],
                                             colors=[(255, 196, 0)],
                                             labels=[str(drive.get("target") or "")]))
        else:
            s.log("world/drive", rr.Clear(recursive=False))
        s.log("plots/force/norm", rr.Scalars(fnorm))
        s.log("plots/effort/cumulative", rr.Scalars(self.effort))
        when = f"tick {tick}" + (f", t = {float(t):.2f} s" if _finite(t) else "")
        for res, w in winners.items():
            if self._winners.get(res, "") != w:
                s.log("log", rr.TextLog(f"{when}: {res} won by {w or 'nobody'}", level="INFO"))
        self._winners = dict(winners)
        for nid in rec.get("newly_accomplished") or ():
            s.log("log", rr.TextLog(f"{when}: accomplished {nid}", level="INFO"))
        for ev in rec.get("events") or ():
            kind = str(ev.get("kind", "event")) if isinstance(ev, Mapping) else str(ev)
            cause = str(ev.get("cause", "")) if isinstance(ev, Mapping) else ""
            level = "ERROR" if kind == "fault" else "WARN" if kind == "protective_stop" else "INFO"
            s.log("log", rr.TextLog(f"{when}: {kind} {cause}".rstrip(), level=level))
        if rec.get("accomplished"):
            s.log("log", rr.TextLog(f"{when}: task accomplished", level="INFO"))
        self.ticks += 1


def blueprint() -> Any:
    """The default layout: 3D scene and log left, WM graph and time series right."""
    require_rerun()
    import rerun.blueprint as rrb

    history = rrb.VisibleTimeRange(
        "tick", start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative())
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="robot and targets", origin="world",
                                  overrides={"world/ee_path": history}),
                rrb.TextLogView(name="winners, accomplishments, stops", origin="log"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.GraphView(name="working memory", origin="wm"),
                rrb.TimeSeriesView(name="μ per behavior", origin="plots/mu"),
                rrb.TimeSeriesView(name="intention s_h per candidate", origin="plots/intention"),
                rrb.Horizontal(
                    rrb.TimeSeriesView(name="‖F_h‖ (N)", origin="plots/force"),
                    rrb.TimeSeriesView(name="effort ∫‖F_h‖dt (N·s)", origin="plots/effort"),
                ),
                row_shares=[3, 2, 2, 2],
            ),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )


def record_records(stream: Any, head: Mapping[str, Any], records: Iterable[Mapping[str, Any]]
                   ) -> int:
    """Log ``head`` then every record to ``stream``; returns the number of ticks logged."""
    rec = TraceRecorder(stream)
    rec.header(head)
    for r in records:
        rec.log(r)
    return rec.ticks

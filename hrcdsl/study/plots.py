"""The study's figures (PNG, matplotlib's Agg canvas; no display, no pyplot state).

* :func:`box_plot` — one metric per mode, one box per mode, every person's
  value drawn over it and the paired values of each person joined by a
  faint line;
* :func:`trace_plot` — one person's hand-force magnitude ‖F_h‖ (N) and the
  activation μ of every behavior that moves the robot (whatever its name)
  over time, one row per mode,
  read from the runs' per-tick traces (:func:`read_trace`), also written as
  a compact CSV (:func:`write_trace_csv`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hrcdsl.errors import HrcError
from hrcdsl.files import TRACE_FILE_LIMIT, iter_lines_bounded
from hrcdsl.study.records import RunRecord

LABELS: dict[str, str] = {"effort": "overall effort ∫‖F_h‖dt (N·s)",
                          "execution_time": "execution time (s)"}


def _figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    out = Path(path)
    try:
        fig.savefig(out)
    except OSError as exc:
        raise HrcError(f"cannot write {out}: {exc}") from None
    return out


def box_plot(records: Sequence[RunRecord], modes: Sequence[str], metric: str,
             path: str | os.PathLike[str], title: str = "") -> Path:
    """Box plot of ``metric`` (``effort`` or ``execution_time``) per mode, saved to ``path``."""
    return _save(box_figure(records, modes, metric, title), path)


def box_figure(records: Sequence[RunRecord], modes: Sequence[str], metric: str,
               title: str = "") -> Any:
    """The figure of :func:`box_plot` (a legend says which marker is the median, which the mean)."""
    from matplotlib.lines import Line2D

    if metric not in LABELS:
        raise ValueError(f"unknown metric {metric!r}")
    by_person: dict[int, dict[str, float]] = {}
    for r in records:
        if r.ok:
            by_person.setdefault(r.person, {})[r.mode] = float(getattr(r, metric))
    data = [[v[m] for v in by_person.values() if m in v] for m in modes]
    fig = _figure(1.6 + 1.4 * len(modes), 4.2)
    ax = fig.add_subplot()
    mean_style: dict[str, Any] = {
        "marker": "D", "markerfacecolor": "white", "markeredgecolor": "black", "markersize": 5
    }
    ax.boxplot(data, tick_labels=[m.capitalize() for m in modes], widths=0.5,
               showmeans=True, meanprops=mean_style, medianprops={"color": "tab:orange"})
    for vals in by_person.values():
        xs = [i + 1 for i, m in enumerate(modes) if m in vals]
        ys = [vals[m] for m in modes if m in vals]
        ax.plot(xs, ys, color="0.6", lw=0.5, alpha=0.5, zorder=1)
        ax.scatter(xs, ys, s=8, color="tab:blue", alpha=0.6, zorder=2)
    ax.set_ylabel(LABELS[metric])
    ax.set_ylim(bottom=0)
    ax.grid(axis="y", alpha=0.3)
    n = len(by_person)
    people = "1 person" if n == 1 else f"{n} people"
    ax.set_title(title or f"{LABELS[metric].split(' (')[0]} per mode ({people})")
    ax.legend(
        handles=[
            Line2D([], [], color="tab:orange", label="median"),
            Line2D([], [], linestyle="none", label="mean", marker="D", markersize=5,
                   markerfacecolor="white", markeredgecolor="black"),
            Line2D([], [], linestyle="none", marker="o", markersize=3, color="tab:blue",
                   alpha=0.6, label="one person"),
        ],
        fontsize=7,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        borderaxespad=0.0,
    )
    return fig


@dataclass(frozen=True)
class TraceSeries:
    """Time series read from one run's trace (one entry per executive tick).

    ``time`` s; ``force`` ‖F_h‖ in N (the controller's filtered measurement
    the executive saw); ``activation`` node → μ per tick (NaN where the node
    was not in the working memory); ``winner`` the node driving the arm per
    tick (``""`` when none).
    """

    time: np.ndarray
    force: np.ndarray
    activation: Mapping[str, np.ndarray]
    winner: tuple[str, ...]


def read_trace(path: str | os.PathLike[str],
               behaviors: Collection[str] | None = None) -> TraceSeries:
    """Force and the activations of the behaviors that move the robot.

    ``behaviors`` are their node ids (:func:`hrcdsl.executive.structure.moving_behaviors`
    of the task); without them, every node that ever competed for a
    resource or won one in the trace, or, in a trace without ``competing``
    fields, every leaf node. Activations are keyed by the node's last id
    segment (``approach(3)``). Understands the executive's ``record()``
    (``time``, ``nodes`` with ``mu`` per node id, ``winners`` per resource)
    plus the runner's ``human_force``. Raises :class:`HrcError` for a
    missing or malformed trace.
    """
    src = Path(path)
    times: list[float] = []
    forces: list[float] = []
    mus: list[dict[str, float]] = []
    winners: list[str] = []
    moving: set[str] = set()  # node ids seen competing or winning
    seen: set[str] = set()
    has_competing = False
    lines = iter_lines_bounded(src, TRACE_FILE_LIMIT, "trace")
    for lineno, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if isinstance(rec, dict) and "format" in rec:  # the header line (docs/trace.md)
                continue
            times.append(float(rec["time"]))
            f = rec.get("human_force") or [math.nan] * 3
            forces.append(float(np.linalg.norm(np.asarray(f, dtype=float))))
            nodes = rec.get("nodes")
            mus.append(_activations(nodes))
            winners.append(_winner(rec.get("winners")))
            has_competing = _note_moving(nodes, rec.get("winners"), moving, seen) \
                or has_competing
        except (ValueError, KeyError, TypeError, RecursionError) as exc:
            raise HrcError(f"{src}:{lineno}: not a trace record ({exc})") from None
    if behaviors is not None:
        keep = set(behaviors)
    elif has_competing:
        keep = moving
    else:  # no competition recorded: every leaf
        keep = {k for k in seen if not any(o.startswith(k + "/") for o in seen)}
    mus = [{k: v for k, v in m.items() if k in keep} for m in mus]
    names = sorted({_short(k) for m in mus for k in m})
    act = {n: np.array([next((v for k, v in m.items() if _short(k) == n), math.nan)
                        for m in mus]) for n in names}
    return TraceSeries(np.array(times), np.array(forces), act, tuple(winners))


def _short(node_id: str) -> str:
    return node_id.rsplit("/", 1)[-1]


def _note_moving(nodes: Any, winners: Any, moving: set[str], seen: set[str]) -> bool:
    """Add the node ids competing or winning in one record; True if it records competition."""
    found = False
    if isinstance(nodes, Mapping):
        for k, v in nodes.items():
            seen.add(str(k))
            if isinstance(v, Mapping) and "competing" in v:
                found = True
                if v["competing"]:
                    moving.add(str(k))
    if isinstance(winners, Mapping):
        moving.update(str(w) for w in winners.values() if w)
    return found


def _activations(nodes: Any) -> dict[str, float]:
    out: dict[str, float] = {}
    items: list[tuple[str, Any]]
    if isinstance(nodes, Mapping):
        items = [(str(k), v) for k, v in nodes.items()]
    elif isinstance(nodes, list):
        items = [(str(v.get("id", v.get("name", ""))), v) for v in nodes if isinstance(v, dict)]
    else:
        return out
    for key, v in items:
        if isinstance(v, Mapping):
            mu = v.get("mu", v.get("μ"))
            if mu is not None:
                out[key] = float(mu)
    return out


def _winner(winners: Any) -> str:
    if isinstance(winners, Mapping):
        vals = [str(v) for v in winners.values() if v]
        return vals[0].rsplit("/", 1)[-1] if vals else ""
    return ""


def trace_plot(series: Mapping[str, TraceSeries], path: str | os.PathLike[str],
               title: str = "") -> Path:
    """One row per mode: ‖F_h‖ (upper axis) and μ of each moving behavior (lower axis)."""
    return _save(trace_figure(series, title), path)


def trace_figure(series: Mapping[str, TraceSeries], title: str = "") -> Any:
    """The figure of :func:`trace_plot`.

    Every mode shares the time axis and the force and μ axes, so the modes
    compare at a glance; the μ legend sits right of the curves, not on them.
    """
    if not series:
        raise HrcError("no traces to plot")
    fig = _figure(11.5, 3.4 * len(series))
    grid = fig.add_gridspec(2 * len(series), 1, height_ratios=[1, 1.3] * len(series))
    first_f: Any = None
    first_m: Any = None
    for row, (mode, s) in enumerate(series.items()):
        axf = fig.add_subplot(grid[2 * row], sharex=first_f, sharey=first_f)
        first_f = first_f or axf
        axm = fig.add_subplot(grid[2 * row + 1], sharex=first_f, sharey=first_m)
        first_m = first_m or axm
        axf.plot(s.time, s.force, color="tab:red", lw=0.8)
        axf.set_ylabel("‖F_h‖ (N)")
        axf.set_title(f"{mode.capitalize()}: measured hand force", fontsize=10, loc="left")
        axf.grid(alpha=0.3)
        for name, mu in s.activation.items():
            axm.plot(s.time, mu, lw=0.9, label=name)
        axm.set_ylabel("activation μ")
        axm.set_xlabel("time (s)")
        axm.grid(alpha=0.3)
        if s.activation:
            axm.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                       borderaxespad=0.0)
    if title:
        fig.suptitle(title)
    return fig


def write_trace_csv(series: Mapping[str, TraceSeries], path: str | os.PathLike[str]) -> Path:
    """The plotted series as CSV: ``mode,time,force,winner,<μ per moving behavior>``."""
    import csv

    names = sorted({k for s in series.values() for k in s.activation})
    out = Path(path)
    try:
        with out.open("w", encoding="utf-8", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["mode", "time", "force", "winner", *names])
            for mode, s in series.items():
                for i in range(s.time.size):
                    mus = [s.activation[k][i] if k in s.activation else math.nan
                           for k in names]
                    w.writerow([mode, repr(float(s.time[i])), f"{s.force[i]:.4f}",
                                s.winner[i], *(f"{m:.5f}" for m in mus)])
    except OSError as exc:
        raise HrcError(f"cannot write {out}: {exc}") from None
    return out

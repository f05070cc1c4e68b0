"""Questions about a task's structure, answered from the executive's node views.

Pure functions over :class:`~hrcdsl.executive.NodeView` snapshots (what
``Executive.views()`` returns); none of them keeps state or touches the
executive. The closed loop asks :func:`finished_targets` after each tick;
the run command and the study ask :func:`visit_groups` and
:func:`check_order` before a run.

A *target is finished* when a behavior whose primitive finishes a target
(``reach`` or ``tap``, :attr:`~hrcdsl.ltm.Primitive.finishes_target`) on it
is accomplished and no sibling behavior on the same target is still open:
in the tapping task a hole is finished by its tap, not by the approach that
reached it; a ``visit(ID)`` that only reaches its waypoint finishes it; a
pick-and-place finishes the object with the grasp and the basket with the
drop.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence, Set
from typing import Protocol, TypeVar

from hrcdsl.errors import UsageError
from hrcdsl.executive.executive import NodeView
from hrcdsl.ltm import Primitive


class _Text(Protocol):
    @property
    def text(self) -> str: ...


class _Finishes(Protocol):
    @property
    def finishes_target(self) -> bool: ...


class SpecLike(Protocol):
    """What the explanations read of a behavior's spec (``BehaviorSpec`` has it)."""

    @property
    def target(self) -> object: ...  # noqa: D102
    @property
    def primitive(self) -> _Finishes: ...  # noqa: D102
    @property
    def resources(self) -> tuple[str, ...]: ...  # noqa: D102


class NodeLike(Protocol):
    """What the explanations read of a node: a live :class:`NodeView` or a recorded one."""

    @property
    def id(self) -> str: ...  # noqa: D102
    @property
    def parent(self) -> str | None: ...  # noqa: D102
    @property
    def releaser(self) -> _Text: ...  # noqa: D102
    @property
    def postcondition(self) -> _Text | None: ...  # noqa: D102
    @property
    def spec(self) -> SpecLike | None: ...  # noqa: D102
    @property
    def released(self) -> bool: ...  # noqa: D102
    @property
    def enabled(self) -> bool: ...  # noqa: D102
    @property
    def accomplished(self) -> bool: ...  # noqa: D102
    @property
    def ancestor_accomplished(self) -> bool: ...  # noqa: D102
    @property
    def mu(self) -> float: ...  # noqa: D102


N = TypeVar("N", bound=NodeLike)


def index(views: Iterable[NodeView]) -> dict[str, NodeView]:
    """The views by node id."""
    return {v.id: v for v in views}


def finished_targets(views: Mapping[str, NodeView], newly: Sequence[str],
                     seen: Set[str] = frozenset(),
                     open_before: Set[str] | None = None) -> list[tuple[str, str]]:
    """``(node id, target key)`` of the targets finished this tick, in ``newly``'s order.

    ``views`` are the node views after the tick (by id, :func:`index`);
    ``newly`` the node ids accomplished this tick
    (``Decision.newly_accomplished``); ``seen`` the behavior ids that already
    finished their target earlier in the run (a ``reach`` is accomplished
    again whenever the robot comes back: each behavior finishes its target
    once). A behavior inside a task accomplished on an earlier tick does not
    count (a finished pick's ``carry`` reached again); each target appears
    at most once per tick.

    ``open_before`` (the behaviors competing at the previous tick: enabled,
    not accomplished) makes the credit honest: a behavior accomplishes its
    target only when it was enabled — competing before this tick, or enabled
    now. A ``reach`` whose releaser never held is not credited when the end
    effector merely passes through its target (``None``: no such test).
    """
    out: list[tuple[str, str]] = []
    if not newly:
        return out
    now = set(newly)
    keys: set[str] = set()
    for nid in newly:
        if nid in seen:
            continue
        view = views[nid]
        spec = view.spec
        if spec is None or spec.target is None or not spec.primitive.finishes_target:
            continue
        if open_before is not None and not view.enabled and nid not in open_before:
            continue  # accomplished while disabled: it never ran
        if _in_task_finished_before(views, view, now):
            continue
        key = str(spec.target)
        if key in keys or _open_sibling_on(views, view, key):
            continue
        keys.add(key)
        out.append((view.id, key))
    return out


def visit_groups(views: Iterable[NodeView]) -> list[tuple[str, ...]] | None:
    """The tasks' tap targets, when some target is tapped by several tasks; else ``None``.

    One tuple per task (WM node) holding ``tap`` behaviors, its tap targets in
    listed order: ``pick_two.hrc`` gives ``(object(1), basket)`` and
    ``(object(2), basket)``; ``tapping.hrc`` (each hole tapped once) ``None``.
    """
    groups: dict[str, list[str]] = {}
    for v in views:
        spec = v.spec
        if spec is not None and spec.primitive == Primitive.TAP and spec.target is not None \
                and v.parent is not None:
            groups.setdefault(v.parent, []).append(str(spec.target))
    flat = [k for g in groups.values() for k in g]
    if len(flat) == len(set(flat)):
        return None
    return [tuple(g) for g in groups.values()]


def moving_behaviors(views: Iterable[NodeView]) -> tuple[str, ...]:
    """Ids of the behaviors that move the robot (:attr:`~hrcdsl.ltm.Primitive.moves`), any name."""
    return tuple(v.id for v in views if v.spec is not None and v.spec.primitive.moves)


def finish_capacity(views: Iterable[NodeView]) -> dict[str, int]:
    """How often the task can finish each target: once per task with a reach/tap on it.

    A hole once; the basket of ``pick_two.hrc`` once per object. Targets no
    ``reach``/``tap`` behavior names are absent.
    """
    tasks: dict[str, set[str]] = {}
    for v in views:
        spec = v.spec
        if spec is not None and spec.target is not None and spec.primitive.finishes_target:
            tasks.setdefault(str(spec.target), set()).add(str(v.parent))
    return {k: len(t) for k, t in tasks.items()}


def order_problem(views: Iterable[NodeView], order: Sequence[str]) -> str | None:
    """Why the operator order ``order`` (target keys) cannot be followed, or ``None``.

    An order that lists a target more often than the task can finish it
    (:func:`finish_capacity`) is a problem.
    """
    cap = finish_capacity(views)
    for key in dict.fromkeys(order):
        n, c = order.count(key), cap.get(key, 0)
        if n > c:
            times = "once" if c == 1 else f"{c} times"
            what = f"finishes it {times}" if c else "has no reach or tap behavior on it"
            return f"--operator lists {key} {n} times, but the task {what}"
    return None


def check_order(views: Iterable[NodeView], order: Sequence[str]) -> None:
    """Raise :class:`~hrcdsl.errors.UsageError` when :func:`order_problem` finds one."""
    problem = order_problem(views, order)
    if problem is not None:
        raise UsageError(problem)


def _in_task_finished_before(views: Mapping[str, NodeView], view: NodeView,
                             now: Set[str]) -> bool:
    """Whether an ancestor of ``view`` was accomplished before this tick."""
    parent = view.parent
    while parent is not None:
        pv = views[parent]
        if pv.accomplished and pv.id not in now:
            return True
        parent = pv.parent
    return False


def _open_sibling_on(views: Mapping[str, NodeView], view: NodeView, key: str) -> bool:
    """Whether a sibling behavior on ``key`` is still open (not accomplished, nor an ancestor)."""
    if view.parent is None:
        return False
    for cid in views[view.parent].children:
        s = views[cid]
        if (s.id != view.id and s.spec is not None and s.spec.target is not None
                and str(s.spec.target) == key and not s.accomplished
                and not s.ancestor_accomplished):
            return True
    return False


def why_robot(yielding_from: str | None, stopped: bool, drove_to: str | None,
              gap: float | None, when: str = "at the end") -> tuple[str, ...]:
    """The robot's side of why a run is unfinished (the run summary's and ``hrcdsl explain``'s).

    ``yielding_from`` the behavior the robot yields from (``None``: it does
    not yield), ``stopped`` a protective stop is latched, ``drove_to`` the
    person's next target when the robot executes a drive to it, ``gap`` (m)
    how far the commanded end effector is from it, ``when`` the moment
    (``"at the end"``: the run summary's words; else a tick's).
    """
    lines: list[str] = []
    if yielding_from is not None:
        lines.append(f"the robot was still yielding to the person's push (from "
                     f"{yielding_from}); it never let go and the executive never changed its "
                     "drive")
    if stopped:
        lines.append("a protective stop was still latched: the force never stayed low "
                     "long enough to clear it")
    if drove_to is not None and gap is not None:
        if when == "at the end":
            lines.append(f"the robot drove to {drove_to} but never reached it ({gap:.3f} m away "
                         "at the end)")
        else:
            lines.append(f"the robot drives to {drove_to} and has not reached it yet "
                         f"({gap:.3f} m away {when})")
    return tuple(lines)


def why_unfinished(views: Mapping[str, NodeLike], root: str, winners: Mapping[str, str | None],
                   target: str | None) -> tuple[str, ...]:
    """Why the task is not accomplished, from the executive's node views after a tick.

    ``root`` is the root's id, ``winners`` the winner per resource, and
    ``target`` the target the person wants next (``None``: unknown or none
    left). Names the unmet root postcondition, then for ``target`` (else for
    every target still open) what stops a behavior on it: already finished,
    the releaser that blocks it, or the contention it loses (Eq. 2: whose μ
    beats it on which resource). An empty tuple when the root is
    accomplished.
    """
    rv = views[root]
    if rv.accomplished:
        return ()
    lines: list[str] = []
    if rv.postcondition is not None:
        lines.append(f"the root's postcondition `{rv.postcondition.text}` is still false")
    # open: not accomplished, or "accomplished" while disabled (it never ran)
    open_b = [v for v in views.values() if v.spec is not None and v.spec.target is not None
              and v.spec.primitive.finishes_target
              and (not v.accomplished or not v.enabled) and not v.ancestor_accomplished]
    if target is not None:
        mine = [v for v in open_b if str(v.spec.target) == target]  # type: ignore[union-attr]
        if not mine:
            lines.append(f"no open reach or tap behavior is left on the person's next target "
                         f"{target}")
            return tuple(lines)
        open_b = mine
    for v in open_b[:4]:
        lines.append(_why_behavior(views, v, winners))
    return tuple(lines)


def _why_behavior(views: Mapping[str, NodeLike], v: NodeLike,
                  winners: Mapping[str, str | None]) -> str:
    assert v.spec is not None
    name, key = short_name(v.id), str(v.spec.target)
    blocker = blocking_node(views, v)
    if blocker is not None:
        whose = "its" if blocker is v else f"its task {short_name(blocker.id)}'s"
        return (f"{name} on {key} is not released: {whose} releaser "
                f"`{blocker.releaser.text}` is false")
    for r in v.spec.resources:
        w = winners.get(r)
        if w is not None and w != v.id:
            wv = views.get(w)
            mu = f" (μ {wv.mu:.3f} > {v.mu:.3f})" if wv is not None else ""
            return f"{name} on {key} loses the contention for {r} to {short_name(w)}{mu}"
    return f"{name} on {key} holds its resources but is not accomplished yet"


def blocking_node(views: Mapping[str, N], v: N) -> N | None:
    """The topmost node from the root down to ``v`` whose releaser is false, if any."""
    chain: list[N] = []
    cur: N | None = v
    while cur is not None:
        chain.append(cur)
        cur = views[cur.parent] if cur.parent is not None else None
    for n in reversed(chain):
        if not n.released:
            return n
    return None


def short_name(node_id: str) -> str:
    """The last segment of a node id (``tappingTask(3)/approach(3)`` → ``approach(3)``)."""
    return node_id.rsplit("/", 1)[-1]

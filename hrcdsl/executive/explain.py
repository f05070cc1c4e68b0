"""Explanations: why a node is (not) enabled, accomplished, and why it won or lost.

:func:`explain_node` is what :meth:`Executive.explain` returns; ``str()`` of
the :class:`Explanation` is readable prose, one fact per line, quoting the
releasers' source text and the values of the world keys they read.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from hrcdsl.ltm import (
    And,
    Arith,
    Compare,
    Condition,
    Const,
    Expr,
    Mode,
    Not,
    Or,
    Primitive,
    Ref,
    Value,
)

if TYPE_CHECKING:
    from hrcdsl.executive.executive import Executive, NodeView


@dataclass(frozen=True)
class Explanation:
    """Why a node is in its current state (as of the last tick).

    ``enabled``/``accomplished``/``competing`` restate the node's flags;
    ``won`` lists the resources it holds, ``lost`` maps each resource it
    competed for but did not get to the winner's id (``None``: nobody won);
    ``lines`` is the prose, also given by ``str()``.
    """

    node: str
    enabled: bool
    accomplished: bool
    competing: bool
    mu: float
    won: tuple[str, ...]
    lost: tuple[tuple[str, str | None], ...]
    lines: tuple[str, ...]

    def __str__(self) -> str:
        return "\n".join(self.lines)


def fmt(v: object) -> str:
    """A world value as the task language writes it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def render(e: Expr) -> str:
    """An expression in task-language syntax."""
    if isinstance(e, Const):
        return fmt(e.value)
    if isinstance(e, Ref):
        return e.key
    if isinstance(e, Not):
        return f"not {_paren(e.operand)}"
    if isinstance(e, And | Or):
        if not e.operands:
            return "true" if isinstance(e, And) else "false"
        j = " and " if isinstance(e, And) else " or "
        return j.join(_paren(o) for o in e.operands)
    if isinstance(e, Compare | Arith):
        return f"{_paren(e.left)} {e.op} {_paren(e.right)}"
    raise TypeError(e)  # pragma: no cover


def _paren(e: Expr) -> str:
    s = render(e)
    return f"({s})" if isinstance(e, And | Or | Compare | Arith) and " " in s else s


def value(e: Expr, w: dict[str, Value] | object) -> Value:
    """Evaluate a sub-expression (for explanations; ticks use the compiled function)."""
    return Condition(e, "").evaluate(w)  # type: ignore[arg-type]


def _atoms(cond: Condition, w: object) -> str:
    keys = sorted(cond.deps)
    if not keys:
        return ""
    return " (" + ", ".join(f"{k} = {fmt(w[k])}" for k in keys) + ")"  # type: ignore[index]


def _why_false(cond: Condition, w: object) -> str:
    """Which top-level conjuncts of ``cond`` fail, with the values they read."""
    e = cond.expr
    if isinstance(e, And) and len(e.operands) > 1:
        bad = [o for o in e.operands if not value(o, w)]
        parts = []
        for o in bad:
            sub = Condition(o, render(o))
            parts.append(f"'{render(o)}'{_atoms(sub, w)}")
        return "; false part: " + ", ".join(parts)
    return _atoms(cond, w)


def explain_node(ex: Executive, node_id: str) -> Explanation:
    """Build the explanation of node ``node_id`` of executive ``ex`` (public API only)."""
    w = ex.world
    n = ex.view(node_id)
    lines: list[str] = []
    kind = "abstract task"
    if n.spec is not None:
        tgt = f" {n.spec.target}" if n.spec.target is not None else ""
        res = f" on {', '.join(n.spec.resources)}" if n.spec.resources else " (no resource)"
        kind = f"behavior: {n.spec.primitive}{tgt}{res}"
    lines.append(f"{n.id} ({kind})")

    # enabled
    if n.enabled:
        if n.parent is None:
            lines.append("enabled: it is the root of the working memory.")
        else:
            lines.append(
                f"enabled: its releaser '{n.releaser.text}' holds, and so do all its ancestors'."
            )
    else:
        path: list[NodeView] = [n]
        while path[-1].parent is not None:
            path.append(ex.view(path[-1].parent))
        culprit = next(x for x in reversed(path) if not x.released)
        who = "its releaser" if culprit.id == n.id else f"the releaser of its ancestor {culprit.id}"
        lines.append(
            f"disabled: {who} '{culprit.releaser.text}' is false{_why_false(culprit.releaser, w)}."
        )

    # accomplished
    if n.accomplished:
        if n.spec is not None and n.postcondition is None:
            lines.append(f"accomplished: its {n.spec.primitive} primitive reported done.")
        elif n.postcondition is None:
            lines.append("accomplished: all its subtasks are accomplished.")
        else:
            atoms = _atoms(n.postcondition, w)
            lines.append(f"accomplished: its postcondition '{n.postcondition.text}' holds{atoms}.")
    else:
        if n.spec is not None and n.postcondition is None:
            lines.append(
                f"not accomplished: it finishes when its {n.spec.primitive} primitive reports done."
            )
        elif n.postcondition is None:
            left = [c.rsplit("/", 1)[-1] for c in n.children if not ex.view(c).accomplished]
            lines.append(
                f"not accomplished: {len(left)} of {len(n.children)} subtasks are not yet "
                f"accomplished ({', '.join(left)})."
            )
        else:
            lines.append(
                f"not accomplished: its postcondition '{n.postcondition.text}' is false"
                f"{_why_false(n.postcondition, w)}."
            )
    if n.ancestor_accomplished:
        a2 = None if n.parent is None else ex.view(n.parent)
        while a2 is not None and not a2.accomplished:
            a2 = None if a2.parent is None else ex.view(a2.parent)
        lines.append(
            f"retired: its ancestor {a2.id if a2 else '?'} is accomplished, "
            "so it no longer competes."
        )

    view = n
    lines.append(_activation_line(ex, n, view.mu, view.a, view.h, view.s_h))

    won: list[str] = []
    lost: list[tuple[str, str | None]] = []
    if n.spec is not None and n.spec.resources:
        for r in n.spec.resources:
            winner = ex.winners.get(r)
            if not view.competing:
                continue
            if winner == n.id:
                won.append(r)
                rivals = [b for b in ex.competitors(r) if b != n.id]
                if rivals:
                    best = max(rivals, key=lambda b: ex.view(b).mu)
                    bmu = ex.view(best).mu
                    lines.append(
                        f"won {r} against {len(rivals)} competitor(s); the runner-up {best} has "
                        f"μ = {bmu:.4f} (margin {view.mu - bmu:.4f})."
                    )
                else:
                    lines.append(f"won {r}: it is the only competitor.")
            else:
                lost.append((r, winner))
                lines.append(_lost_line(ex, n, r, winner, view.mu))
        if not view.competing:
            why = (
                "it is disabled"
                if not n.enabled
                else "it is accomplished"
                if n.accomplished
                else "an ancestor is accomplished"
            )
            lines.append(f"does not compete for {', '.join(n.spec.resources)}: {why}.")
        drv = ex.drive
        if drv is not None and drv.node == n.id:
            lines.append(f"drives the robot ({ex.mode} mode).")
        elif won and n.spec.primitive.moves:
            lines.append(f"wins but does not drive the robot: {_no_drive_reason(ex, n)}.")
    return Explanation(
        node=n.id,
        enabled=n.enabled,
        accomplished=n.accomplished,
        competing=view.competing,
        mu=view.mu,
        won=tuple(won),
        lost=tuple(lost),
        lines=tuple(lines),
    )


def _activation_line(
    ex: Executive, n: NodeView, mu: float, a: float | None, h: float | None, sh: float | None
) -> str:
    if n.parent is None:
        t_txt = f"t = {n.t:.4f} (μ of the root)"
    else:
        pt = ex.view(n.parent).t
        t_txt = f"t = {n.t:.4f} (w {n.weight:g} × μ {pt:.4f} of {n.parent})"
    if a is None or h is None or sh is None:
        return f"μ = {mu:.4f} = {t_txt}; no target, so no bottom-up contribution."
    assert n.spec is not None and n.spec.target is not None  # a is set only with a target
    d = ex.path_length(str(n.spec.target))
    rel = "≥" if sh >= ex.lam else "<"
    return (
        f"μ = {mu:.4f} = {t_txt} + m_h·h {ex.balance:g}×{h:.4f} + m_a·a "
        f"{1 - ex.balance:g}×{a:.4f}; a from d = {fmt(d)} m (d_MAX = {ex.d_max:g} m), "
        f"h from s_h = {sh:.4f} {rel} λ = {ex.lam:g}."
    )


def _lost_line(ex: Executive, n: NodeView, r: str, winner: str | None, mu: float) -> str:
    if winner is None:
        lead = _leader(ex, r)
        if lead == n.id:
            spec = n.spec
            assert spec is not None
            missed = [q for q in spec.resources if q != r and _leader(ex, q) != n.id]
            by = ", ".join(f"{q} led by {_leader(ex, q)}" for q in missed)
            return (
                f"leads {r} but not every resource it needs ({by}); a behavior needing "
                f"several resources wins only if it leads all, so nobody holds {r} this tick."
            )
        return (
            f"lost {r}: nobody holds it this tick; its leader {lead} does not lead every "
            "resource it needs."
        )
    wv = ex.view(winner)
    if wv.mu > mu:
        return (
            f"lost {r} to {winner} (μ = {wv.mu:.4f}, ahead by {wv.mu - mu:.4f}; "
            f"its a = {fmt(wv.a)}, h = {fmt(wv.h)})."
        )
    if wv.mu == mu:
        return (
            f"lost {r} to {winner} on the tie-break: equal μ = {mu:.4f}, "
            f"{winner} was allocated first."
        )
    return (
        f"lost {r} to {winner} (μ = {wv.mu:.4f}), which keeps it by the hysteresis margin "
        f"{ex.hysteresis:g} or because {n.id} does not lead every resource it needs."
    )


def _leader(ex: Executive, r: str) -> str | None:
    """The competitor of ``r`` with the highest μ (ties: allocation order)."""
    best: str | None = None
    best_mu = -float("inf")
    for c in ex.competitors(r):
        mu = ex.view(c).mu
        if mu > best_mu:
            best, best_mu = c, mu
    return best


def _no_drive_reason(ex: Executive, n: NodeView) -> str:
    spec = n.spec
    assert spec is not None
    if ex.mode == Mode.PASSIVE:
        return "passive mode, and the end effector is not inside its target's area"
    if ex.mode == Mode.GUIDED and spec.primitive == Primitive.REACH:
        return "guided mode, waiting for hand guidance since the last accomplished subtask"
    return "another winner with a higher μ drives"

"""Test support for the executive: observations, an independent reference model."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrcdsl.ltm import Program, Term

TAP = "tapping/tappingTask({i})/{b}({i})"


def node(b: str, i: int) -> str:
    return TAP.format(i=i, b=b)


def obs(t: float, pos, **kw):
    from hrcdsl.executive import Observation

    return Observation(float(t), np.asarray(pos, dtype=np.float64), **kw)


@dataclass
class RefNode:
    id: str
    parent: RefNode | None
    children: list[RefNode]
    rel: bool
    enabled: bool
    done: bool
    anc_done: bool
    t: float
    spec: object
    order: int


def params_of(program: Program) -> dict[str, float]:
    """The program's own Eq. 4/5 parameters as keyword arguments of :func:`reference`."""
    return {"d_max": float(program.params["d_max"]), "lam": float(program.params["lambda"])}


def reference(
    program: Program,
    world: dict,
    ee: np.ndarray,
    sh: dict[str, float],
    m_h: float,
    path_lengths: dict[str, float] | None = None,
    *,
    d_max: float,
    lam: float,
) -> tuple[dict[str, RefNode], dict[str, float], dict[str, str | None]]:
    """Eqs. 1-5 and Eq. 2 recomputed from scratch, straight from the paper's definitions.

    ``world`` holds the declared variables; robot facts and derived predicates are
    computed here. ``d_max`` (d_MAX of Eq. 4, m) and ``lam`` (λ of Eq. 5) are
    required: pass the program's own values (:func:`params_of`), never a default.
    Behaviors without a completion condition are not accomplished.
    Returns (nodes by id, μ by behavior id, winner by resource).
    """
    w = dict(world)
    for key, td in program.targets.items():
        d = float(np.linalg.norm(np.asarray(td.position) - ee))
        w[f"distance({key})"] = d
        w[f"reached({key})"] = d <= td.radius
        w[f"inside({key})"] = d <= td.area
    # derived predicates: evaluate until stable (independent of any dependency order)
    for _ in range(10):
        for key in list(getattr(program.library, "derived_conditions", {})):
            w[key] = program.derived(key).evaluate(w)
    nodes: dict[str, RefNode] = {}
    order = [0]

    def alloc(term: Term, parent: RefNode | None, rel_cond, weight: float) -> RefNode:
        inst = program.instantiate(term)
        nid = str(term) if parent is None else f"{parent.id}/{term}"
        rel = True if rel_cond is None else bool(rel_cond.evaluate(w))
        n = RefNode(
            nid, parent, [], rel,
            rel and (parent is None or parent.enabled), False, False,
            1.0 if parent is None else weight * parent.t,
            inst.behavior, order[0],
        )
        order[0] += 1
        nodes[nid] = n
        if inst.behavior is None:
            for s in inst.subtasks:
                n.children.append(alloc(s.term, n, s.releaser, s.weight))
            n.done = (
                all(c.done for c in n.children)
                if inst.postcondition is None
                else bool(inst.postcondition.evaluate(w))
            )
        else:
            c = inst.behavior.completion
            n.done = False if c is None else bool(c.evaluate(w))
        return n

    root = alloc(program.root, None, None, 1.0)

    def mark(n: RefNode, anc: bool) -> None:
        n.anc_done = anc
        for c in n.children:
            mark(c, anc or n.done)

    mark(root, False)
    # the intention source is asked only about candidates: targets of enabled, not
    # accomplished behaviors outside accomplished subtrees; other targets score 0
    cand = {
        str(n.spec.target)
        for n in nodes.values()
        if n.spec is not None and n.spec.target is not None
        and n.enabled and not n.done and not n.anc_done
    }
    mu: dict[str, float] = {}
    for n in nodes.values():
        if n.spec is None:
            continue
        c = 0.0
        if n.spec.target is not None:
            key = str(n.spec.target)
            d = (path_lengths or {}).get(key, w[f"distance({key})"])
            a = max(0.0, (d_max - d) / d_max)
            s = sh.get(key, 0.0) if key in cand else 0.0
            s = 0.0 if math.isnan(s) else min(1.0, max(0.0, s))
            h = max(0.0, s - lam) / (1.0 - lam)
            c = m_h * h + (1.0 - m_h) * a
        mu[n.id] = n.t + c
    # Eq. 2 with the documented rules
    competing = [
        n for n in sorted(nodes.values(), key=lambda n: n.order)
        if n.spec is not None and n.enabled and not n.done and not n.anc_done
    ]
    leader: dict[str, str] = {}
    for r in program.resources:
        cands = [n for n in competing if r in n.spec.resources]
        if cands:
            best = max(mu[n.id] for n in cands)
            leader[r] = next(n.id for n in cands if mu[n.id] == best)
    winners: dict[str, str | None] = {}
    for r in program.resources:
        b = leader.get(r)
        if b is not None and all(leader.get(q) == b for q in nodes[b].spec.resources):
            winners[r] = b
        else:
            winners[r] = None
    return nodes, mu, winners

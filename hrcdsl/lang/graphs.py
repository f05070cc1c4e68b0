"""Graph algorithms over declaration keys: cyclic components and a dependency order.

The checker uses :func:`cyclic_components` to reject recursive schemas
(``E306``) and derived predicates that define each other (``E307``), and
:func:`topological_order` to infer the types of derived predicates in
dependency order. Both are iterative (no recursion on deep input) and
deterministic (they follow the order of ``nodes`` and of each edge list).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Sequence
from typing import TypeVar

_T = TypeVar("_T", bound=Hashable)


def cyclic_components(nodes: Iterable[_T], edges: Callable[[_T], Iterable[_T]]) -> list[list[_T]]:
    """Strongly connected components that contain a cycle (Tarjan, iterative).

    A component is cyclic when it has more than one node or a self-loop.
    Components come in a deterministic order (first node in ``nodes`` order).
    """
    index: dict[_T, int] = {}
    low: dict[_T, int] = {}
    on_stack: set[_T] = set()
    stack: list[_T] = []
    out: list[list[_T]] = []
    counter = 0
    for start in nodes:
        if start in index:
            continue
        work: list[tuple[_T, Iterable[_T]]] = [(start, iter(list(edges(start))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(list(edges(w)))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                comp: list[_T] = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in edges(v):
                    out.append(list(reversed(comp)))
    return out


def topological_order(nodes: Iterable[_T], deps: Callable[[_T], Sequence[_T]]) -> list[_T]:
    """Every node reachable from ``nodes``, each after all its dependencies (iterative DFS).

    On a cycle the order inside it is the DFS finishing order (the caller has
    reported the cycle already, see :func:`cyclic_components`).
    """
    seen: set[_T] = set()
    order: list[_T] = []
    for n in nodes:
        if n in seen:
            continue
        stack: list[tuple[_T, int]] = [(n, 0)]
        seen.add(n)
        while stack:
            v, i = stack[-1]
            ds = deps(v)
            if i < len(ds):
                stack[-1] = (v, i + 1)
                w = ds[i]
                if w not in seen:
                    seen.add(w)
                    stack.append((w, 0))
            else:
                stack.pop()
                order.append(v)
    return order

"""Dispatch over AST node classes, in the manner of a classic node visitor.

A subclass of :class:`NodeVisitor` writes one method per node class it
handles, named after the class (``visit_Num``, ``visit_Call``, ...);
:meth:`NodeVisitor.visit` calls the one for the node's class, or
:meth:`NodeVisitor.generic_visit` when there is none. :meth:`NodeVisitor.dispatch`
does the same for another prefix, so one class can have several passes
(``collect_SchemaDecl``, ``check_SchemaDecl``). The method for each
(prefix, class) is looked up once per visitor class and cached.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar


class NodeVisitor:
    """Base class of the checker's and compiler's passes over the AST."""

    _methods: ClassVar[dict[tuple[str, type], Callable[..., Any]]] = {}
    _visits: ClassVar[dict[type, Callable[..., Any]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._methods = {}
        cls._visits = {}

    def dispatch(self, prefix: str, node: object, *args: Any) -> Any:
        """Call ``self.<prefix><NodeClass>(node, *args)`` (or :meth:`generic_visit`)."""
        key = (prefix, type(node))
        fn = self._methods.get(key)
        if fn is None:
            fn = getattr(type(self), prefix + type(node).__name__, None)
            if fn is None:
                fn = type(self).generic_visit
            self._methods[key] = fn
        return fn(self, node, *args)

    def visit(self, node: object, *args: Any) -> Any:
        """``dispatch("visit_", node, *args)`` (with a faster lookup: it runs per node)."""
        fn = self._visits.get(type(node))
        if fn is None:
            fn = self._visits[type(node)] = getattr(
                type(self), "visit_" + type(node).__name__, type(self).generic_visit
            )
        return fn(self, node, *args)

    def generic_visit(self, node: object, *args: Any) -> Any:
        """Called for a node class without a method: does nothing (returns ``None``)."""
        return None

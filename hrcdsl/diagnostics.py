"""Source spans and diagnostics, shared by the checker, the CLI and the language server.

Lines and columns are 1-based; ``end_column`` is exclusive (the column just
past the last character), as in most compilers' JSON output. Columns count
Unicode code points; the language server converts to its 0-based UTF-16
positions in exactly one place (:mod:`hrcdsl.lsp`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, NamedTuple, TypeVar, cast

_C = TypeVar("_C", bound=type)
_T = TypeVar("_T")


def _make_init(
    fields: Sequence[dataclasses.Field[Any]], ns: dict[str, Any], body: list[str]
) -> Callable[..., None]:
    """An ``__init__(self, <fields with their defaults>)`` running ``body`` in namespace ``ns``."""
    params = []
    for i, f in enumerate(fields):
        if f.default is dataclasses.MISSING:
            params.append(f.name)
        else:
            ns[f"_d{i}"] = f.default
            params.append(f"{f.name}=_d{i}")
    src = f"def __init__(self, {', '.join(params)}):\n" + ("\n".join(body) or "    pass")
    exec(src, ns)  # source built from the field names only
    return cast("Callable[..., None]", ns["__init__"])


def fast_frozen_init(cls: _C) -> _C:
    """Give a frozen, slotted dataclass a faster ``__init__`` with the same signature.

    The generated ``__init__`` of a frozen dataclass calls ``object.__setattr__``
    by name for every field; this one stores through the slots' own descriptors
    (bound once), about 40 % faster, which matters for the AST nodes and terms a
    large check makes (hundreds of thousands). Fields, defaults, equality,
    hashing, ``repr`` and immutability are unchanged; a class with a
    ``default_factory``, ``__post_init__`` or ``InitVar`` keeps its own ``__init__``.
    """
    fields = [f for f in dataclasses.fields(cls) if f.init]
    if (
        "__slots__" not in cls.__dict__
        or hasattr(cls, "__post_init__")
        or any(f.default_factory is not dataclasses.MISSING for f in fields)
        or len(fields) != len(dataclasses.fields(cls))
    ):
        return cls
    ns: dict[str, Any] = {}
    for i, f in enumerate(fields):
        ns[f"_s{i}"] = cls.__dict__[f.name].__set__
    init = _make_init(fields, ns, [f"    _s{i}(self, {f.name})" for i, f in enumerate(fields)])
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__doc__ = cls.__dict__["__init__"].__doc__
    setattr(cls, "__init__", init)  # noqa: B010 - mypy refuses a direct method assignment
    return cls


def fast_maker(cls: type[_T]) -> type[_T]:
    """A faster constructor of a frozen, slotted dataclass: same signature, same instances.

    ``fast_maker(C)(...)`` returns a ``C`` equal in every field to ``C(...)``.
    It builds the object as an instance of a plain twin class with the same
    ``__slots__`` (so the field stores are Python's plain slot stores, which a
    frozen class's ``__setattr__`` rules out) and then sets its ``__class__`` to
    ``C`` (allowed: the two layouts are the same; typed as ``type[C]``, so calls are
    checked against ``C``'s signature): about 35 % faster than
    ``C(...)`` with :func:`fast_frozen_init`'s ``__init__``, for the parser's
    hundreds of thousands of nodes. A class this cannot twin (a base class, a
    ``__post_init__``, a default factory) gets ``C`` itself.
    """
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    slots = cls.__dict__.get("__slots__")
    if (
        cls.__bases__ != (object,)
        or slots is None
        or tuple(slots) != tuple(f.name for f in fields)
        or hasattr(cls, "__post_init__")
        or any(not f.init or f.default_factory is not dataclasses.MISSING for f in fields)
    ):
        return cls
    body = [f"    self.{f.name} = {f.name}" for f in fields] + ["    self.__class__ = _cls"]
    init = _make_init(fields, {"_cls": cls}, body)
    twin = type(cls.__name__, (), {"__slots__": tuple(slots), "__init__": init,
                                   "__module__": cls.__module__,
                                   "__qualname__": cls.__qualname__})
    return cast("type[_T]", twin)


class Severity(StrEnum):
    """How bad a diagnostic is."""

    ERROR = "error"
    """The file cannot be compiled or run."""
    WARNING = "warning"
    """The file works but something is probably not what the author meant."""
    NOTE = "note"
    """Extra information attached to another diagnostic."""


class Span(NamedTuple):
    """A region of one source file (1-based lines and columns, end exclusive).

    A named tuple rather than a dataclass because the parser makes one for
    nearly every token (about 25 per schema): ``tuple.__new__(Span, (file,
    line, column, end_line, end_column))`` costs about 40 % of a slotted
    dataclass's ``__init__``. Constructor, attribute names, ``repr``,
    equality, hashing (the hash of the fields' tuple, as the frozen dataclass
    had) and pickling are the dataclass's. Code that walks AST fields
    generically must test ``isinstance(x, Span)`` before ``isinstance(x,
    tuple)`` (a span is not a tuple of child nodes); spans are never ordered
    (diagnostics sort by explicit keys).
    """

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    @staticmethod
    def point(file: str, line: int, column: int) -> Span:
        """A one-character span at ``line:column``."""
        return _new_span(Span, (file, line, column, line, column + 1))


_new_span = tuple.__new__
"""``_new_span(Span, (file, line, column, end_line, end_column))``: a span without the
generated ``__new__``'s Python frame (the parser's hot paths bind it)."""


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One finding: a stable ``code`` (e.g. ``E101``), a message saying what to do, a span."""

    code: str
    severity: Severity
    message: str
    span: Span
    notes: tuple[tuple[str, Span | None], ...] = field(default=())

    @property
    def is_error(self) -> bool:
        """True for ``Severity.ERROR``."""
        return self.severity is Severity.ERROR

    def to_json(self) -> dict[str, object]:
        """The JSON object of ``hrcdsl check --format json`` (brief §4)."""
        return {
            "file": self.span.file,
            "line": self.span.line,
            "column": self.span.column,
            "end_line": self.span.end_line,
            "end_column": self.span.end_column,
            "severity": self.severity.value,
            "code": self.code,
            "message": self.message,
        }

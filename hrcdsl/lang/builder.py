"""Build a task program in Python: the same AST, checker and compiler as a ``.hrc`` file.

A :class:`Builder` collects declarations one call at a time and produces an
:class:`~hrcdsl.lang.ast.Module`; :meth:`Builder.build` runs the ordinary
checker and compiler on it (:func:`hrcdsl.lang.check_module`), so a program
built in code compiles to exactly the long-term memory (``hrcdsl.ltm.Program``)
of the equivalent text, and every diagnostic points at the builder call that
made the declaration (``script.py:12:5``). :meth:`Builder.to_hrc` prints the
program as formatted ``.hrc`` (:mod:`hrcdsl.lang.printer`).

Expressions are :class:`Ex` values combined with Python operators (``&`` for
``and``, ``|`` for ``or``, ``~`` for ``not``; ``== != < <= > >= + - * /`` and
unary ``-`` as in the language), or hrc text (``"tool == tap and not busy"``)
parsed by the real parser; ``True``/``False`` and numbers are literals::

    >>> b = Builder(robot="iiwa")
    >>> hole = b.target_family("hole", {1: (0.5, -0.1, 0.2), 2: (0.5, 0.1, 0.2)}, radius=0.02)
    >>> arm = b.resource("arm")
    >>> tapped = b.var("tapped", False, range(1, 3))
    >>> tap_hole = b.behavior("tapHole(ID)", "tap", hole("ID"), on=arm,
    ...                       then={"tapped(ID)": True})
    >>> top = b.schema("holes", [for_each("I", range(1, 3), lambda i: (tap_hole(i), True))],
    ...                all_("I", range(1, 3), lambda i: tapped(i)))
    >>> print(b.to_hrc(), end="")
    robot iiwa
    target hole(1) at (0.5, -0.1, 0.2) radius 0.02
    target hole(2) at (0.5, 0.1, 0.2) radius 0.02
    resource arm
    var tapped(1..2) = false
    behavior tapHole(ID) tap hole(ID) on arm then tapped(ID) := true
    schema(holes,
           [for I in 1..2: (tapHole(I), true)],
           all I in 1..2: tapped(I)).
    >>> str(b.build().root)
    'holes'

Mistakes the builder can see at the call (a name that is no identifier, a
keyword, an unknown primitive or mode, a duplicate singleton, a task called
with the wrong number of arguments, ``and``/``or``/``not`` used on an
expression) raise :class:`BuilderError` at once, carrying the argument, the
value and the call site; everything else is the checker's, raised by
:meth:`Builder.build` as :class:`BuildError` with the located diagnostics.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import numbers
import re
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Union, cast, overload

from hrcdsl.diagnostics import Diagnostic, Span
from hrcdsl.errors import HrcError, ProgramError
from hrcdsl.lang import ast
from hrcdsl.lang.parser import KEYWORDS, parse
from hrcdsl.lang.printer import print_decl, print_expr, print_module
from hrcdsl.ltm import MODES, PRIMITIVES

if TYPE_CHECKING:
    from hrcdsl.lang import CheckResult
    from hrcdsl.ltm import Program

__all__ = [
    "BuildError",
    "Builder",
    "BuilderError",
    "Ex",
    "Family",
    "V",
    "all_",
    "and_",
    "any_",
    "for_each",
    "not_",
    "or_",
    "term",
    "to_hrc",
]

_NAME = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
_VAR = re.compile(r"[A-Z_][A-Za-z0-9_]*\Z")
_RESERVED = frozenset(KEYWORDS) | {p.value for p in PRIMITIVES}
_WRAP = "<hrcdsl.builder>"
"""The file name of the text the builder parses (hrc text given as an argument)."""
_UNSET = ("<none>", _WRAP)
"""Span files that the call site replaces."""
_PRIMITIVE_NAMES = tuple(p.value for p in PRIMITIVES)
_PLUGIN_DECL: Any = getattr(ast, "PluginDecl", None)
"""``plugin "pkg.mod"`` where the grammar has it (the plugin framework adds it)."""
_MODE_NAMES = tuple(m.value for m in MODES)


# --- errors ------------------------------------------------------------------------


class BuilderError(HrcError, ValueError):
    """A builder call that cannot make a declaration; raised at the call.

    ``argument`` names the parameter (``"primitive"``), ``value`` holds what was
    passed, ``site`` is the call site (file, line, column of the caller).
    """

    def __init__(
        self,
        message: str,
        *,
        argument: str | None = None,
        value: object = None,
        site: Span | None = None,
    ) -> None:
        if site is None:
            site = _site()  # the user's call that led here
        where = f"{site.file}:{site.line}:{site.column}: "
        super().__init__(where + message)
        self.message = message
        self.argument = argument
        self.value = value
        self.site = site


class BuildError(ProgramError):
    """The built program has errors; ``diagnostics`` point at the builder calls."""

    diagnostics: tuple[Diagnostic, ...]

    def __init__(self, message: str, diagnostics: tuple[Diagnostic, ...] = ()) -> None:
        super().__init__(message, diagnostics)


# --- call sites --------------------------------------------------------------------


def _site() -> Span:
    """The span of the first caller outside this module (the user's builder call)."""
    frame = sys._getframe(1)
    while frame is not None and frame.f_code.co_filename == __file__:
        frame = frame.f_back  # type: ignore[assignment]
    if frame is None:  # pragma: no cover - always called from user code
        return Span("<builder>", 1, 1, 1, 2)
    line = frame.f_lineno or 1
    pos = next(itertools.islice(frame.f_code.co_positions(), frame.f_lasti // 2, None), None)
    if pos is not None and None not in pos:
        ln, eln, col, ecol = pos
        assert ln is not None and eln is not None and col is not None and ecol is not None
        return Span(frame.f_code.co_filename, ln, col + 1, eln, ecol + 1)
    return Span(frame.f_code.co_filename, line, 1, line, 2)


def _stamp(node: Any, site: Span) -> Any:
    """``node`` with every unset span (built, or parsed from argument text) set to ``site``."""
    if isinstance(node, Span):  # a tuple, but not one of child nodes
        return node
    if isinstance(node, tuple):
        return tuple(_stamp(n, site) for n in node)
    if not dataclasses.is_dataclass(node) or isinstance(node, type):
        return node
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(node):
        v = getattr(node, f.name)
        if isinstance(v, Span):
            if v.file in _UNSET:
                changes[f.name] = site
        elif isinstance(v, tuple) or (dataclasses.is_dataclass(v) and not isinstance(v, type)):
            changes[f.name] = _stamp(v, site)
    return dataclasses.replace(node, **changes) if changes else node


# --- expressions -------------------------------------------------------------------

_EXPR_TYPES = (
    ast.Num, ast.Bool, ast.Var, ast.Call, ast.Not, ast.BoolOp, ast.Compare, ast.Arith, ast.Neg,
    ast.Quant,
)


class Ex:
    """An hrc expression under construction (wraps an :mod:`~hrcdsl.lang.ast` node).

    Combine with ``&`` (and), ``|`` (or), ``~`` (not), comparisons and
    arithmetic; Python's ``and``/``or``/``not`` and chained comparisons cannot
    be overloaded, so they raise :class:`BuilderError` instead of silently
    picking one operand. ``str(e)`` is the source text.
    """

    __slots__ = ("_flat", "node")
    __hash__ = None  # type: ignore[assignment]

    def __init__(self, node: ast.Expr, *, flat: bool = False) -> None:
        self.node = node
        self._flat = flat  # made by & or |: a further & / | extends the same operator

    def __str__(self) -> str:
        return print_expr(self.node)

    def __repr__(self) -> str:
        return f"Ex({print_expr(self.node)!r})"

    def __bool__(self) -> bool:
        raise BuilderError(
            f"'{self}' is an hrc expression, not a Python truth value: combine expressions "
            "with & (and), | (or), ~ (not), and compare one pair at a time (no a < b < c)",
            value=self,
        )

    # boolean operators
    def __and__(self, other: ExprLike) -> Ex:
        return _boolop("and", self, other)

    def __rand__(self, other: ExprLike) -> Ex:
        return _boolop("and", other, self)

    def __or__(self, other: ExprLike) -> Ex:
        return _boolop("or", self, other)

    def __ror__(self, other: ExprLike) -> Ex:
        return _boolop("or", other, self)

    def __invert__(self) -> Ex:
        return Ex(ast.Not(expr(self)))

    # comparisons
    def __eq__(self, other: object) -> Ex:  # type: ignore[override]
        return Ex(ast.Compare("==", expr(self), expr(other)))

    def __ne__(self, other: object) -> Ex:  # type: ignore[override]
        return Ex(ast.Compare("!=", expr(self), expr(other)))

    def __lt__(self, other: ExprLike) -> Ex:
        return Ex(ast.Compare("<", expr(self), expr(other)))

    def __le__(self, other: ExprLike) -> Ex:
        return Ex(ast.Compare("<=", expr(self), expr(other)))

    def __gt__(self, other: ExprLike) -> Ex:
        return Ex(ast.Compare(">", expr(self), expr(other)))

    def __ge__(self, other: ExprLike) -> Ex:
        return Ex(ast.Compare(">=", expr(self), expr(other)))

    # arithmetic
    def __add__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("+", expr(self), expr(other)))

    def __radd__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("+", expr(other), expr(self)))

    def __sub__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("-", expr(self), expr(other)))

    def __rsub__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("-", expr(other), expr(self)))

    def __mul__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("*", expr(self), expr(other)))

    def __rmul__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("*", expr(other), expr(self)))

    def __truediv__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("/", expr(self), expr(other)))

    def __rtruediv__(self, other: ExprLike) -> Ex:
        return Ex(ast.Arith("/", expr(other), expr(self)))

    def __neg__(self) -> Ex:
        return Ex(ast.Neg(expr(self)))


ExprLike = Union[Ex, ast.Expr, bool, int, float, str]  # noqa: UP007 - a runtime alias
"""What an expression argument accepts: an :class:`Ex`, an AST node, a literal, or hrc text."""


def _boolop(op: str, a: ExprLike, b: ExprLike) -> Ex:
    left, right = expr(a), expr(b)
    operands: tuple[ast.Expr, ...] = (left,)
    if isinstance(a, Ex) and a._flat and isinstance(left, ast.BoolOp) and left.op == op:
        operands = left.operands
    return Ex(ast.BoolOp(op, (*operands, right)), flat=True)  # type: ignore[arg-type]


def _parse_wrapped(prefix: str, text: str, suffix: str, what: str) -> ast.Decl:
    """Parse ``prefix + text + suffix`` as exactly one declaration (hrc text arguments)."""
    if not isinstance(text, str):
        raise BuilderError(f"{what}: expected text, got {type(text).__name__}", value=text)
    if "\n" in text or "%" in text:
        raise BuilderError(f"{what}: {text!r} must be one line without comments", value=text)
    module, diags = parse(prefix + text + suffix, _WRAP)
    if diags or module is None or len(module.items) != 1:
        msg = diags[0].message if diags else "it is not one expression"
        if diags and diags[0].span.line == 1:
            col = max(1, diags[0].span.column - len(prefix))
            msg += f" (column {col})"
        raise BuilderError(f"{what}: cannot read {text!r}: {msg}", argument=what, value=text)
    return module.items[0]


def expr(value: object, what: str = "expression") -> ast.Expr:
    """The AST of an expression argument (see :data:`ExprLike`)."""
    if isinstance(value, Family) and value.arity:
        raise BuilderError(
            f"{what}: '{value.name}' takes {value.arity} argument"
            f"{'s' if value.arity != 1 else ''}: call it, e.g. {value.name}"
            f"({', '.join(['1'] * value.arity)})",
            argument=what, value=value,
        )
    if isinstance(value, Ex):
        return value.node
    if isinstance(value, _EXPR_TYPES):
        return value
    if isinstance(value, bool):
        return ast.Bool(value)
    if type(value) not in (int, float) and isinstance(value, numbers.Real):
        # numpy scalars and the like (positions from a CAD file): Python's own numbers
        value = int(value) if isinstance(value, numbers.Integral) else float(value)
    if isinstance(value, int | float):
        if isinstance(value, float) and math.isnan(value):
            raise BuilderError(f"{what}: NaN is not a number the language has", value=value)
        if value < 0 or (isinstance(value, float) and math.copysign(1.0, value) < 0):
            return ast.Neg(ast.Num(-value))
        return ast.Num(value)
    if isinstance(value, str):
        d = _parse_wrapped("define x__ = ", value, "\n", what)
        assert isinstance(d, ast.DefineDecl)
        return d.body
    raise BuilderError(
        f"{what}: expected an expression (Ex, bool, number or hrc text), "
        f"got {type(value).__name__} {value!r}",
        argument=what, value=value,
    )


def _call(value: object, what: str) -> ast.Call:
    """A term (``hole(1)``, ``tappingTask(ID)``): an :class:`Ex` or text that is a name(args)."""
    e = expr(value, what)
    if not isinstance(e, ast.Call):
        raise BuilderError(
            f"{what}: expected a term such as name or name(args), got '{print_expr(e)}'",
            argument=what, value=value,
        )
    return e


def _range(value: object, what: str) -> ast.Range:
    """A range: ``range(1, 6)`` (is 1..5), ``(lo, hi)`` inclusive, or text ``"1..N"``."""
    if isinstance(value, ast.Range):
        return value
    if isinstance(value, range):
        if value.step != 1:
            raise BuilderError(f"{what}: a range has step 1, got {value!r}", value=value)
        return ast.Range(ast.Num(value.start), expr(value.stop - 1, what))
    if isinstance(value, tuple) and len(value) == 2:
        return ast.Range(expr(value[0], what), expr(value[1], what))
    if isinstance(value, str):
        r = _index(value, what)
        if isinstance(r, ast.Range):
            return r
    raise BuilderError(
        f"{what}: expected a range (range(1, 6), (1, 5) or '1..5'), got {value!r}",
        argument=what, value=value,
    )


def _index(value: object, what: str) -> ast.Range | ast.Expr:
    if isinstance(value, range | tuple | ast.Range):
        return _range(value, what)
    if isinstance(value, str):
        d = _parse_wrapped("var x__(", value, ") = 0\n", what)
        assert isinstance(d, ast.VarDecl)
        if len(d.indices) != 1:
            raise BuilderError(f"{what}: {value!r} is not one index", value=value)
        return d.indices[0]
    return expr(value, what)


def _name(value: object, what: str, pattern: re.Pattern[str] = _NAME) -> str:
    if isinstance(value, Ex) and isinstance(value.node, ast.Call) and not value.node.args:
        value = value.node.name
    if not isinstance(value, str) or not pattern.match(value):
        kind = "a lower-case name ([a-z][A-Za-z0-9_]*)" if pattern is _NAME else (
            "an upper-case variable ([A-Z_][A-Za-z0-9_]*)")
        raise BuilderError(f"{what}: expected {kind}, got {value!r}", argument=what, value=value)
    if value in _RESERVED:
        raise BuilderError(
            f"{what}: '{value}' is a keyword of the language; choose another name",
            argument=what, value=value,
        )
    return value


def V(name: str) -> Ex:
    """The upper-case variable ``name`` (``V("ID")``), or ``_``."""
    return Ex(ast.Var(_name(name, "variable", _VAR)))


def term(name: str, *args: ExprLike) -> Ex:
    """The term ``name(args...)`` (a task, target, atom or variable key)."""
    n = _name(name, "term name")
    return Ex(ast.Call(n, tuple(expr(a, f"argument of {n}") for a in args)))


def not_(e: ExprLike) -> Ex:
    """``not e``."""
    return Ex(ast.Not(expr(e)))


def and_(*es: ExprLike) -> Ex:
    """``e1 and e2 and ...`` (at least two)."""
    return _nary("and", es)


def or_(*es: ExprLike) -> Ex:
    """``e1 or e2 or ...`` (at least two)."""
    return _nary("or", es)


def _nary(op: str, es: Sequence[ExprLike]) -> Ex:
    if len(es) < 2:
        raise BuilderError(f"{op}_ takes at least two operands, got {len(es)}", value=es)
    return Ex(ast.BoolOp(op, tuple(expr(e) for e in es)))  # type: ignore[arg-type]


def _binder(var: str | Ex, what: str) -> str:
    if isinstance(var, Ex) and isinstance(var.node, ast.Var):
        return var.node.name
    return _name(var, what, _VAR)


def _body(body: ExprLike | Callable[[Ex], ExprLike], var: str, what: str) -> ast.Expr:
    if isinstance(body, Family) and body.arity == 1:  # all_("I", r, tapped): tapped(I)
        return body(Ex(ast.Var(var))).node
    if callable(body) and not isinstance(body, Ex):
        return expr(body(Ex(ast.Var(var))), what)
    return expr(body, what)


def all_(var: str | Ex, rng: object, body: ExprLike | Callable[[Ex], ExprLike]) -> Ex:
    """``all VAR in lo..hi: body``; ``body`` may be a function of the variable."""
    v = _binder(var, "quantifier variable")
    return Ex(ast.Quant("all", v, _range(rng, "quantifier range"), _body(body, v, "body")))


def any_(var: str | Ex, rng: object, body: ExprLike | Callable[[Ex], ExprLike]) -> Ex:
    """``any VAR in lo..hi: body``; ``body`` may be a function of the variable."""
    v = _binder(var, "quantifier variable")
    return Ex(ast.Quant("any", v, _range(rng, "quantifier range"), _body(body, v, "body")))


SubtaskLike = Union[ast.Subtask, ast.ForEach, tuple[Any, ...]]  # noqa: UP007
"""``(task, releaser)``, ``(task, releaser, weight)``, :func:`for_each` or an AST entry."""


def _subtask(value: object, what: str = "subtask") -> ast.Subtask:
    if isinstance(value, ast.Subtask):
        return value
    if not isinstance(value, tuple) or len(value) not in (2, 3):
        raise BuilderError(
            f"{what}: expected (task, releaser) or (task, releaser, weight), got {value!r}",
            argument=what, value=value,
        )
    weight = expr(value[2], "weight") if len(value) == 3 and value[2] is not None else None
    return ast.Subtask(_call(value[0], "task"), expr(value[1], "releaser"), weight)


def for_each(
    var: str | Ex, rng: object, entry: tuple[Any, ...] | Callable[[Ex], tuple[Any, ...]]
) -> ast.ForEach:
    """``for VAR in lo..hi: (task, releaser[, weight])``; ``entry`` may be a function of it."""
    v = _binder(var, "for variable")
    sub = entry(Ex(ast.Var(v))) if callable(entry) else entry
    return ast.ForEach(ast.Ident(v), _range(rng, "for range"), _subtask(sub))


def _entry(value: object) -> ast.Entry:
    return value if isinstance(value, ast.ForEach) else _subtask(value)


class Family(Ex):
    """A declared name: the term itself when it has no arguments, else call it.

    ``busy`` is an expression as it is; ``hole(1)``, ``tapped("I")``,
    ``task(V("ID"))`` make terms, the number of arguments checked against the
    declaration. Using a family that takes arguments without calling it is a
    :class:`BuilderError`.
    """

    __slots__ = ("arity", "kind", "name")

    def __init__(self, kind: str, name: str, arity: int) -> None:
        super().__init__(ast.Call(name))
        self.kind = kind
        self.name = name
        self.arity = arity

    def __call__(self, *args: ExprLike) -> Ex:
        """The term ``name(args...)``."""
        if len(args) != self.arity:
            raise BuilderError(
                f"{self.kind} '{self.name}' takes {self.arity} argument"
                f"{'s' if self.arity != 1 else ''}, got {len(args)}",
                argument=self.name, value=args, site=_site(),
            )
        return Ex(ast.Call(self.name, tuple(expr(a, f"argument of {self.name}") for a in args)))

    def __repr__(self) -> str:
        return f"Family({self.kind} {self.name}/{self.arity})"


def _handle(kind: str, head: ast.Call) -> Family:
    return Family(kind, head.name, head.arity)


Handle = Family
"""What a declaring call returns (a :class:`Family`: an expression, or call it)."""


# --- the builder -------------------------------------------------------------------


class Builder:
    """Collects a program's declarations; :meth:`build` checks and compiles them.

    ``file`` names the module (includes and a ``robot`` file are relative to
    it; default ``<builder>``: relative to the working directory). ``read``
    reads included files (default: from disk), as :func:`hrcdsl.lang.check_source`.
    """

    def __init__(
        self,
        robot: str | None = None,
        *,
        balance: ExprLike | None = None,
        mode: str | None = None,
        file: str = "<builder>",
        read: Callable[[str], str] | None = None,
    ) -> None:
        self.file = file
        self.read = read
        self._items: list[ast.Decl] = []
        self._first: dict[tuple[str, str], Span] = {}
        self.plugins: list[str] = []
        if robot is not None:
            self.robot(robot)
        if balance is not None:
            self.balance(balance)
        if mode is not None:
            self.mode(mode)

    # -- bookkeeping
    def _add(self, decl: ast.Decl, site: Span) -> None:
        self._items.append(_stamp(decl, site))

    def _once(self, kind: str, name: str, site: Span, what: str | None = None) -> None:
        first = self._first.get((kind, name))
        if first is not None:
            raise BuilderError(
                f"duplicate {what or kind} '{name}' (first at {first.file}:{first.line}:"
                f"{first.column}); remove one",
                argument=kind, value=name, site=site,
            )
        self._first[(kind, name)] = site

    @property
    def items(self) -> tuple[ast.Decl, ...]:
        """The declarations so far, in order."""
        return tuple(self._items)

    # -- declarations
    def robot(self, name: str) -> None:
        """``robot iiwa`` (a shipped config), or ``robot "arms/my_arm.toml"`` for a path."""
        site = _site()
        if not isinstance(name, str) or not name:
            raise BuilderError(f"robot: expected a name or a .toml path, got {name!r}",
                               argument="robot", value=name, site=site)
        is_file = not _NAME.match(name)
        if is_file and ('"' in name or "\n" in name):
            raise BuilderError(f"robot: a path cannot contain '\"' or a newline: {name!r}",
                               argument="robot", value=name, site=site)
        if not is_file and name in _RESERVED:
            raise BuilderError(f"robot: '{name}' is a keyword", argument="robot", value=name,
                               site=site)
        self._once("robot", "robot", site)
        # a robot file resolves against the span's file (the text's declaring file), so its
        # declaration carries the module's file; a shipped name points at the call
        span = Span(self.file, 1, 1, 1, 1) if is_file else site
        self._add(ast.RobotDecl(ast.Ident(name), is_file, span), site)

    def balance(self, value: ExprLike) -> None:
        """``balance m_h`` (Eq. 3's human weight, in [0, 1])."""
        site = _site()
        self._once("balance", "balance", site)
        self._add(ast.BalanceDecl(expr(value, "balance")), site)

    def mode(self, name: str) -> None:
        """``mode passive | guided | proactive``."""
        site = _site()
        if name not in _MODE_NAMES:
            raise BuilderError(f"mode: expected one of {', '.join(_MODE_NAMES)}, got {name!r}",
                               argument="mode", value=name, site=site)
        self._once("mode", "mode", site)
        self._add(ast.ModeDecl(ast.Ident(name)), site)

    def param(self, name: str, value: ExprLike) -> Ex:
        """``param NAME = value``; returns the parameter for use in expressions."""
        site = _site()
        n = _name(name, "param name")
        self._once("param", n, site, "parameter")
        self._add(ast.ParamDecl(ast.Ident(n), expr(value, "param value")), site)
        return Ex(ast.Call(n))

    def target(
        self,
        term: ExprLike,
        at: Iterable[ExprLike],
        radius: ExprLike,
        area: ExprLike | None = None,
    ) -> Ex:
        """``target TERM at (x, y, z) radius R [area A]`` (metres); returns the term."""
        site = _site()
        t = _call(term, "target")
        xyz = tuple(at) if isinstance(at, Iterable) and not isinstance(at, str) else ()
        if len(xyz) != 3:
            raise BuilderError(f"target {print_expr(t)}: 'at' is (x, y, z) in metres, got {at!r}",
                               argument="at", value=at, site=site)
        pos = (expr(xyz[0], "x"), expr(xyz[1], "y"), expr(xyz[2], "z"))
        self._once("target", print_expr(t), site)
        a = None if area is None else expr(area, "area")
        self._add(ast.TargetDecl(t, pos, expr(radius, "radius"), a), site)
        return Ex(t)

    def target_family(
        self,
        name: str,
        positions: Mapping[Any, Sequence[ExprLike]] | Sequence[Sequence[ExprLike]],
        radius: ExprLike,
        area: ExprLike | None = None,
    ) -> Family:
        """Targets ``name(k)`` for each ``k: (x, y, z)`` (a list is numbered from 1).

        A key that is a tuple gives several arguments: ``{(1, left): ...}``.
        """
        site = _site()
        n = _name(name, "target name")
        items = (positions.items() if isinstance(positions, Mapping)
                 else enumerate(positions, start=1))
        arity = None
        for key, pos in items:
            args = key if isinstance(key, tuple) else (key,)
            if arity is not None and len(args) != arity:
                raise BuilderError(f"target family '{n}': every key has {arity} arguments",
                                   argument="positions", value=key, site=site)
            arity = len(args)
            self.target(Ex(ast.Call(n, tuple(expr(a, "target argument") for a in args))),
                        pos, radius, area)
        if arity is None:
            raise BuilderError(f"target family '{n}': no positions given",
                               argument="positions", value=positions, site=site)
        return Family("target", n, arity)

    @overload
    def resource(self, name: str, /) -> Ex: ...

    @overload
    def resource(self, name: str, second: str, /, *more: str) -> tuple[Ex, ...]: ...

    def resource(self, *names: str) -> Ex | tuple[Ex, ...]:
        """``resource a, b``; returns the resource (a tuple of them for several) for ``on=``."""
        site = _site()
        if not names:
            raise BuilderError("resource: give at least one name", argument="names", site=site)
        ns = tuple(_name(n, "resource name") for n in names)
        for n in ns:
            self._once("resource", n, site)
        self._add(ast.ResourceDecl(tuple(ast.Ident(n) for n in ns)), site)
        out = tuple(Ex(ast.Call(n)) for n in ns)
        return out[0] if len(out) == 1 else out

    def var(self, name: str, initial: ExprLike, *indices: object) -> Handle:
        """``var NAME[(indices)] = initial``; an index is a range (``range(1, 6)``,
        ``(1, 5)``, ``"1..5"``) or a constant. Returns the variable (a :class:`Family`
        with indices).
        """
        site = _site()
        n = _name(name, "var name")
        idx = tuple(_index(i, "var index") for i in indices)
        self._add(ast.VarDecl(ast.Ident(n), idx, expr(initial, "initial value")), site)
        return Family("variable", n, len(idx))

    def define(
        self,
        name: str,
        body: ExprLike | Callable[..., ExprLike],
        params: Sequence[str] = (),
    ) -> Handle:
        """``define NAME[(PARAMS)] = body``; ``body`` may be a function of the parameters."""
        site = _site()
        n = _name(name, "define name")
        ps = tuple(_name(p, "define parameter", _VAR) for p in params)
        self._once("define", n, site, "derived predicate")
        if callable(body) and not isinstance(body, Ex):
            b = expr(body(*(Ex(ast.Var(p)) for p in ps)), "define body")
        else:
            b = expr(body, "define body")
        self._add(ast.DefineDecl(ast.Ident(n), tuple(ast.Ident(p) for p in ps), b), site)
        return Family("derived predicate", n, len(ps))

    def schema(
        self, head: ExprLike, subtasks: Iterable[SubtaskLike], postcondition: ExprLike
    ) -> Handle:
        """``schema(head, [(task, releaser[, weight]), for_each(...), ...], postcondition)``."""
        site = _site()
        h = _call(head, "schema head")
        if isinstance(subtasks, tuple) and len(subtasks) in (2, 3) and not isinstance(
            subtasks[0], tuple | ast.Subtask | ast.ForEach
        ):
            raise BuilderError("schema: subtasks is a list of (task, releaser) pairs; "
                               "wrap the single pair in a list", argument="subtasks",
                               value=subtasks, site=site)
        entries = tuple(_entry(e) for e in subtasks)
        self._add(ast.SchemaDecl(h, entries, expr(postcondition, "postcondition")), site)
        return _handle("task", h)

    def behavior(
        self,
        head: ExprLike,
        primitive: str,
        target: ExprLike | None = None,
        *,
        on: str | Ex | Iterable[str | Ex] = (),
        until: ExprLike | None = None,
        then: Mapping[str, ExprLike] | Iterable[tuple[ExprLike, ExprLike]] = (),
        args: Sequence[ExprLike] = (),
    ) -> Handle:
        """``behavior head primitive [target] [on r, ...] [until cond] [then k := v, ...]``.

        A behavior plugin's primitive (where the grammar has plugins) takes its
        arguments in ``args``: ``behavior(h, "grasp", args=(obj(1), 0.02), on=arm)``.
        """
        site = _site()
        h = _call(head, "behavior head")
        if not self._known_primitive(primitive):
            raise BuilderError(
                f"behavior {print_expr(h)}: unknown primitive {primitive!r}; the primitives "
                f"are {', '.join(self._primitives())}",
                argument="primitive", value=primitive, site=site,
            )
        is_plugin = primitive not in _PRIMITIVE_NAMES
        extra: dict[str, Any] = {}
        if is_plugin:
            if target is not None:
                raise BuilderError(
                    f"behavior {print_expr(h)}: the plugin primitive '{primitive}' takes its "
                    "arguments in args=, not a target", argument="target", value=target,
                    site=site)
            extra = {"args": tuple(expr(a, f"argument of {primitive}") for a in args),
                     "plugin": True}
        elif args:
            raise BuilderError(
                f"behavior {print_expr(h)}: '{primitive}' takes a target, not args=",
                argument="args", value=args, site=site)
        tgt = None if target is None else _call(target, "behavior target")
        ons = (on,) if isinstance(on, str | Ex) else tuple(on)
        res = tuple(ast.Ident(_name(r, "resource")) for r in ons)
        pairs = then.items() if isinstance(then, Mapping) else then
        effects = []
        for pair in pairs:
            if not isinstance(pair, tuple) or len(pair) != 2:
                raise BuilderError(f"then: expected (key, value) pairs, got {pair!r}",
                                   argument="then", value=pair, site=site)
            effects.append(ast.Effect(_call(pair[0], "effect key"), expr(pair[1], "effect value")))
        u = None if until is None else expr(until, "until")
        # a checked name: a built-in primitive, or (with plugins) a plugin's
        decl = ast.BehaviorDecl(h, cast(Any, primitive), tgt, res, u, tuple(effects))
        if extra:
            decl = dataclasses.replace(decl, **extra)
        self._add(decl, site)
        return _handle("task", h)

    def include(self, path: str) -> None:
        """``include "path"`` (relative to :attr:`file`)."""
        site = _site()
        if not isinstance(path, str) or not path or '"' in path or "\n" in path:
            raise BuilderError(f"include: expected a path without quotes, got {path!r}",
                               argument="path", value=path, site=site)
        self._add(ast.IncludeDecl(path), site)

    def root(self, task: ExprLike) -> None:
        """``root TERM``: the task the working memory starts from."""
        site = _site()
        self._once("root", "root", site)
        self._add(ast.RootDecl(_call(task, "root")), site)

    def plugin(self, module: str) -> None:
        """``plugin "pkg.mod"`` (or ``"my_plugin.py"``): load behavior and sensor plugins.

        The hook for the plugin declaration of the grammar (``ast.PluginDecl``);
        a version without it refuses.
        """
        site = _site()
        decl_cls = _PLUGIN_DECL
        if decl_cls is None:
            raise BuilderError("this hrcdsl has no plugin declarations", argument="module",
                               value=module, site=site)
        if not isinstance(module, str) or not module or '"' in module or "\n" in module:
            raise BuilderError(f"plugin: expected a module name or a .py path, got {module!r}",
                               argument="module", value=module, site=site)
        self.plugins.append(module)
        self._add(decl_cls(module), site)

    def add(self, decl: ast.Decl) -> None:
        """Append an AST declaration as it is (its spans kept when set)."""
        site = _site()
        if not isinstance(decl, _DECL_TYPES):
            raise BuilderError(f"add: expected an hrcdsl.lang.ast declaration, got {decl!r}",
                               argument="decl", value=decl, site=site)
        self._add(decl, site)

    def _primitives(self) -> tuple[str, ...]:
        return _PRIMITIVE_NAMES

    def _known_primitive(self, primitive: object) -> bool:
        if not isinstance(primitive, str):
            return False
        if _PLUGIN_DECL is not None:  # maybe a plugin's: the checker knows the signatures
            return bool(_NAME.match(primitive)) and primitive not in KEYWORDS
        return primitive in self._primitives()

    # -- results
    def module(self) -> ast.Module:
        """The program as an AST module (file :attr:`file`)."""
        return ast.Module(self.file, tuple(self._items), Span(self.file, 1, 1, 1, 1))

    def to_hrc(self) -> str:
        """The program as formatted ``.hrc`` text (one declaration per line)."""
        return print_module(self.module())

    def check(self) -> CheckResult:
        """Run the checker and compiler; never raises for a mistake in the program."""
        from hrcdsl.lang import check_module

        return check_module(self.module(), read=self.read)

    def build(self) -> Program:
        """The compiled program (the LTM); raises :class:`BuildError` with the diagnostics."""
        result = self.check()
        if result.program is None:
            errors = result.errors
            lines = [f"{d.span.file}:{d.span.line}:{d.span.column}: error[{d.code}]: {d.message}"
                     for d in errors[:5]]
            more = f"\n(and {len(errors) - 5} more)" if len(errors) > 5 else ""
            raise BuildError(
                f"the built program has {len(errors)} error{'s' if len(errors) != 1 else ''}:\n"
                + "\n".join(lines) + more,
                result.diagnostics,
            )
        return result.program

    @classmethod
    def from_module(cls, module: ast.Module, **options: Any) -> Builder:
        """A builder holding ``module``'s declarations (to extend a program in code)."""
        b = cls(file=options.pop("file", module.file), **options)
        for d in module.items:
            b._items.append(d)
            b._remember(d)
        return b

    def _remember(self, d: ast.Decl) -> None:
        """Note a declaration read from a module, for the duplicate checks of later calls."""
        one = {ast.RobotDecl: "robot", ast.BalanceDecl: "balance", ast.ModeDecl: "mode",
               ast.RootDecl: "root"}.get(type(d))
        if one is not None:
            self._first.setdefault((one, one), d.span)
        elif isinstance(d, ast.ResourceDecl):
            for n in d.names:
                self._first.setdefault(("resource", n.name), n.span)
        elif isinstance(d, ast.ParamDecl):
            self._first.setdefault(("param", d.name.name), d.name.span)
        elif isinstance(d, ast.DefineDecl):
            self._first.setdefault(("define", d.name.name), d.name.span)
        elif isinstance(d, ast.TargetDecl):
            self._first.setdefault(("target", print_expr(d.term)), d.term.span)
        elif _PLUGIN_DECL is not None and isinstance(d, _PLUGIN_DECL):
            self.plugins.append(str(getattr(d, "module", "")))

    @classmethod
    def from_hrc(cls, text: str, file: str = "<input>", **options: Any) -> Builder:
        """A builder holding the declarations of ``text``; a syntax error raises BuildError."""
        module, diags = parse(text, file)
        errors = [d for d in diags if d.is_error]
        if module is None or errors:
            where = ""
            if errors:
                sp = errors[0].span
                where = f": {sp.file}:{sp.line}:{sp.column}: {errors[0].message}"
            raise BuildError(f"{file} does not parse{where}", tuple(diags))
        return cls.from_module(module, file=file, **options)


_DECL_TYPES = (
    ast.RobotDecl, ast.BalanceDecl, ast.ModeDecl, ast.ParamDecl, ast.TargetDecl,
    ast.ResourceDecl, ast.VarDecl, ast.DefineDecl, ast.SchemaDecl, ast.BehaviorDecl,
    ast.IncludeDecl, ast.RootDecl,
    *((_PLUGIN_DECL,) if _PLUGIN_DECL is not None else ()),
)


def to_hrc(program: Builder | ast.Module | ast.Decl | Ex | str) -> str:
    """Formatted ``.hrc`` text of a builder, an AST module or declaration, an expression,
    or source text (formatted keeping its comments: :func:`hrcdsl.lang.formatter.format_source`).
    """
    if isinstance(program, Builder):
        return program.to_hrc()
    if isinstance(program, ast.Module):
        return print_module(program)
    if isinstance(program, Ex):
        return str(program)
    if isinstance(program, str):
        from hrcdsl.lang.formatter import format_source

        return format_source(program)
    if isinstance(program, _DECL_TYPES):
        return print_decl(program) + "\n"
    raise BuilderError(f"to_hrc: cannot print a {type(program).__name__}", value=program)

"""Long-term memory (LTM): the compiled program the executive runs.

This module is the contract between the language front end
(:mod:`hrcdsl.lang`, which produces a :class:`Program`) and the attentional
executive (:mod:`hrcdsl.executive`, which consumes it). It is plain data and
imports nothing heavier than the standard library and numpy.

Everything here is *ground*: schema parameters are substituted, quantifiers
over integer ranges are expanded, parameters (``param lambda = 0.5``) are
folded into constants. A releaser or postcondition is a :class:`Condition`:
its expression tree (for explanations and graphs), the world keys it reads
(for incremental evaluation) and a compiled Python function (for speed).

World keys are canonical strings with no spaces:

* declared variables: ``tool``, ``tapped(3)``;
* derived predicates: ``busy``, ``near(hole(2))`` (see :meth:`Program.derived`);
* robot facts, one set per target ``T``: ``reached(T)`` (bool, end effector
  within the target's ``radius``), ``inside(T)`` (bool, within its ``area``)
  and ``distance(T)`` (number, metres, straight line from the end effector).

Values are ``bool``, numbers (``int``/``float``) and atoms (``str``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal, Protocol, cast

import numpy as np
import numpy.typing as npt

from hrcdsl.diagnostics import Span, fast_frozen_init
from hrcdsl.plugins.api import BehaviorSignature, SensorSignature

Value = bool | int | float | str
"""A world value: bool, number, or atom (``str``)."""

VarType = Literal["bool", "number", "atom"]


class Primitive(StrEnum):
    """The motion primitive of a behavior: the one vocabulary of every layer.

    Members compare equal to their spelling in a task file (``"reach"``), so
    they print, serialise and parse as plain strings.
    """

    REACH = "reach"
    """Drive the end effector along a planned path into the target's radius."""
    TAP = "tap"
    """Reach the target, then press down and retract (the paper's tapping)."""
    HOLD = "hold"
    """Keep the end effector at the target, compliant to the hand."""
    FOLLOW = "follow"
    """No reference of its own: fully compliant, follow the human's hand."""
    MONITOR = "monitor"
    """Never moves and needs no resource: watches the world (e.g. ``hcStream``)."""

    @property
    def moves(self) -> bool:
        """True when the behavior commands the robot (and so needs a resource)."""
        return self is not Primitive.MONITOR

    @property
    def needs_target(self) -> bool:
        """True when the behavior names a target (``reach``/``tap``/``hold``)."""
        return self in (Primitive.REACH, Primitive.TAP, Primitive.HOLD)

    @property
    def plans_path(self) -> bool:
        """True when the robot drives a planned min-jerk path to the target."""
        return self in (Primitive.REACH, Primitive.TAP)

    @property
    def finishes_target(self) -> bool:
        """True when accomplishing the behavior finishes its target for the operator."""
        return self in (Primitive.REACH, Primitive.TAP)


class Mode(StrEnum):
    """Interaction mode of the study (orthogonal to the balance ``m_h``)."""

    PASSIVE = "passive"
    """No autonomous force until the operator brings the tool into a target's area."""
    GUIDED = "guided"
    """After each accomplishment the robot waits for hand guidance before approaching."""
    PROACTIVE = "proactive"
    """The robot drives to the contention's winner at once; the operator corrects."""


MODES: tuple[Mode, ...] = tuple(Mode)
"""Every mode, in the paper's order (passive, guided, proactive)."""
PRIMITIVES: tuple[Primitive, ...] = tuple(Primitive)
"""Every primitive, in the order of the language reference."""
MOVING_PRIMITIVES: frozenset[Primitive] = frozenset(p for p in Primitive if p.moves)


@dataclass(frozen=True)
class PluginPrimitive:
    """A behavior plugin's primitive (docs/plugins.md), beside the built-in :class:`Primitive`.

    It answers the same questions (:attr:`moves`, :attr:`needs_target`,
    :attr:`plans_path`, :attr:`finishes_target`) from its ``signature``, and
    prints as its name, so every layer that reads ``spec.primitive`` treats
    both alike. ``source`` is ``"module:Class"``, where the runner finds the
    class (:func:`hrcdsl.plugins.registry.load_class`).
    """

    signature: BehaviorSignature
    source: str

    def __str__(self) -> str:
        return self.signature.name

    @property
    def value(self) -> str:
        """The spelling in a task file (like :attr:`Primitive.value`)."""
        return self.signature.name

    @property
    def moves(self) -> bool:
        """True when the behavior commands the robot (through the Cartesian reference)."""
        return self.signature.moves

    @property
    def needs_target(self) -> bool:
        """True when one of its arguments is a target."""
        return self.signature.target_index is not None

    @property
    def plans_path(self) -> bool:
        """Always False: a plugin sets its own reference."""
        return False

    @property
    def finishes_target(self) -> bool:
        """True when accomplishing it finishes its target for the operator (its signature says)."""
        return self.signature.finishes_target and self.needs_target


@dataclass(frozen=True)
class PluginSensor:
    """A sensor plugin a program runs every executive tick: its ``signature`` and ``source``."""

    signature: SensorSignature
    source: str


AnyPrimitive = Primitive | PluginPrimitive
"""A behavior's primitive: built-in or a plugin's."""


@dataclass(frozen=True, slots=True)
class Term:
    """A ground term such as ``hole(1)`` or ``tappingTask(3)``.

    Its hash, ``hash((name, args))`` as a frozen dataclass's, is computed once, when it
    is first asked for (the expansion and the executive key dictionaries by terms: each
    lookup would hash the argument tuple again; computing it when the term is made cost
    more than it saved); it is not pickled (a string's hash differs between processes),
    :meth:`__reduce__` makes the term again.
    """

    name: str
    args: tuple[int | str | Term, ...] = ()
    _hash: int = field(init=False, repr=False, compare=False, default=0)

    def __init__(self, name: str, args: tuple[int | str | Term, ...] = ()) -> None:
        _term_name(self, name)  # the slots' own setters, as fast_frozen_init stores them
        _term_args(self, args)
        _term_hash(self, 0)  # not computed yet

    def __hash__(self) -> int:
        h = self._hash
        if not h:  # (a hash of 0 is computed each time: harmless)
            h = hash((self.name, self.args))
            _term_hash(self, h)
        return h

    def __reduce__(self) -> tuple[type[Term], tuple[str, tuple[int | str | Term, ...]]]:
        return (Term, (self.name, self.args))

    def __str__(self) -> str:
        """Canonical key: ``name`` or ``name(a,b)`` with no spaces."""
        if not self.args:
            return self.name
        return f"{self.name}({','.join(str(a) for a in self.args)})"


_term_name = Term.__dict__["name"].__set__
_term_args = Term.__dict__["args"].__set__
_term_hash = Term.__dict__["_hash"].__set__


# --- ground expressions -------------------------------------------------------


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Const:
    """A literal value."""

    value: Value


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Ref:
    """Reads world key ``key`` (a variable, derived predicate or robot fact)."""

    key: str
    type: VarType


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Not:
    """Logical negation."""

    operand: Expr


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class And:
    """Conjunction; ``And(())`` is true."""

    operands: tuple[Expr, ...]


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Or:
    """Disjunction; ``Or(())`` is false."""

    operands: tuple[Expr, ...]


CompareOp = Literal["==", "!=", "<", "<=", ">", ">="]
ArithOp = Literal["+", "-", "*", "/"]


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Compare:
    """A comparison; ``==``/``!=`` work on every type, the others on numbers."""

    op: CompareOp
    left: Expr
    right: Expr


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Arith:
    """Arithmetic on numbers."""

    op: ArithOp
    left: Expr
    right: Expr


Expr = Const | Ref | Not | And | Or | Compare | Arith


def expr_deps(expr: Expr) -> frozenset[str]:
    """The world keys an expression reads."""
    out: set[str] = set()
    stack: list[Expr] = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, Ref):
            out.add(e.key)
        elif isinstance(e, Not):
            stack.append(e.operand)
        elif isinstance(e, And | Or):
            stack.extend(e.operands)
        elif isinstance(e, Compare | Arith):
            stack.append(e.left)
            stack.append(e.right)
    return frozenset(out)


def _py(expr: Expr, names: dict[str, str]) -> str:
    """Python source of ``expr``; each world key reads through a placeholder ``_k<i>``.

    ``names`` maps each key to its placeholder (filled in order of first use), so
    expressions of one shape (``tapped(1) and not busy``, ``tapped(2) and not busy``)
    have one source and share one compiled code object (:func:`compile_expr`).
    """
    if isinstance(expr, Const):
        return repr(expr.value)
    if isinstance(expr, Ref):
        name = names.get(expr.key)
        if name is None:
            name = names[expr.key] = f"_k{len(names)}"
        return f"w[{name}]"
    if isinstance(expr, Not):
        return f"(not {_py(expr.operand, names)})"
    if isinstance(expr, And | Or):
        if not expr.operands:
            return "True" if isinstance(expr, And) else "False"
        joiner = " and " if isinstance(expr, And) else " or "
        return "(" + joiner.join([_py(o, names) for o in expr.operands]) + ")"
    if isinstance(expr, Compare):
        return f"({_py(expr.left, names)} {expr.op} {_py(expr.right, names)})"
    if isinstance(expr, Arith):
        if expr.op == "/":
            return f"_div({_py(expr.left, names)}, {_py(expr.right, names)})"
        return f"({_py(expr.left, names)} {expr.op} {_py(expr.right, names)})"
    raise TypeError(f"not an expression: {expr!r}")


def _div(a: float, b: float) -> float:
    return a / b if b != 0 else float("inf") if a > 0 else float("-inf") if a < 0 else 0.0


_MAKERS: dict[str, Callable[..., Callable[[Mapping[str, Value]], Value]]] = {}
"""Compiled condition shapes: source with placeholders -> a function that, given the
world keys, returns the condition's function (closing over them)."""
_MAX_MAKERS = 4096
"""Most shapes kept (the cache is emptied when full; a shape is recompiled on next use)."""


def compile_expr(expr: Expr) -> Callable[[Mapping[str, Value]], Value]:
    """Compile a ground expression into one Python function of the world mapping.

    Division by zero yields ±inf (0/0 yields 0) rather than raising, so a
    releaser can never crash a tick. Conditions of one shape (the same tree with
    other world keys) share one code object: Python compiles each shape once, and
    each condition is a closure over its own keys (read like constants, no slower).
    """
    names: dict[str, str] = {}
    body = _py(expr, names)
    make = _MAKERS.get(body)
    if make is None:
        src = f"def _make({', '.join(names.values())}):\n    return lambda w: {body}\n"
        ns: dict[str, object] = {"_div": _div, "__builtins__": {}}
        exec(compile(src, "<hrcdsl-condition>", "exec"), ns)  # our own IR, no builtins
        if len(_MAKERS) >= _MAX_MAKERS:
            _MAKERS.clear()
        make = cast("Callable[..., Callable[[Mapping[str, Value]], Value]]", ns.pop("_make"))
        _MAKERS[body] = make
    return make(*names)


@dataclass(frozen=True)
class Condition:
    """A compiled releaser, postcondition or completion condition.

    ``text`` is the source text after substitution (``tool == tap and not busy``),
    used in explanations, traces and graphs.
    """

    expr: Expr
    text: str
    span: Span | None = None
    deps: frozenset[str] = field(init=False)
    evaluate: Callable[[Mapping[str, Value]], Value] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "deps", expr_deps(self.expr))
        object.__setattr__(self, "evaluate", compile_expr(self.expr))

    @staticmethod
    def true(span: Span | None = None) -> Condition:
        """The always-true condition."""
        return Condition(Const(True), "true", span)


# --- the schema library ---------------------------------------------------------


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Effect:
    """``key := value``, applied exactly once when a behavior is accomplished."""

    key: str
    value: Value


@dataclass(frozen=True)
class BehaviorSpec:
    """What a concrete task (behavior) does.

    ``completion`` is the behavior's accomplishment test. ``None`` means the
    primitive's own end decides (the controller reports it: a ``tap`` is done
    once its in-and-out motion finished; ``reach`` defaults to
    ``reached(target)`` in the compiler; ``follow``/``monitor``/``hold``
    without ``until`` never finish).
    """

    primitive: Primitive | PluginPrimitive
    target: Term | None
    resources: tuple[str, ...]
    completion: Condition | None
    effects: tuple[Effect, ...] = ()
    args: tuple[Value | Term, ...] = ()
    """A plugin primitive's ground arguments, in its signature's order (targets as terms)."""


@dataclass(frozen=True)
class Subtask:
    """One ``(m_i, r_i)`` pair of a schema's list, with its edge weight ``w`` (default 1)."""

    term: Term
    releaser: Condition
    weight: float = 1.0
    span: Span | None = None


@dataclass(frozen=True)
class TaskInstance:
    """A schema ``schema(m, l, p)`` instantiated for one ground term.

    Abstract when ``behavior is None`` (it has ``subtasks``), concrete (a
    behavior) otherwise. ``postcondition`` ``p``: ``None`` for an abstract task
    means "accomplished when every subtask is"; for a behavior the
    completion condition lives in :attr:`BehaviorSpec.completion`.
    """

    term: Term
    subtasks: tuple[Subtask, ...]
    postcondition: Condition | None
    behavior: BehaviorSpec | None = None
    span: Span | None = None

    @property
    def is_behavior(self) -> bool:
        """True for a concrete task."""
        return self.behavior is not None


@dataclass(frozen=True)
class TargetDef:
    """A named location.

    ``position`` (3,) in metres (world frame), ``radius`` the reach tolerance in
    metres (``reached``), ``area`` the radius of its area of interest in metres
    (``inside``).
    """

    term: Term
    position: npt.NDArray[np.float64]
    radius: float
    area: float
    span: Span | None = None


@dataclass(frozen=True)
class VariableDef:
    """A declared world variable (one ground key) and its initial value."""

    key: str
    type: VarType
    initial: Value
    span: Span | None = None


@dataclass(frozen=True)
class ResourceDef:
    """A non-shareable resource behaviors contend for (Eq. 2)."""

    name: str
    span: Span | None = None


class SchemaLibrary(Protocol):
    """Instantiates schemas on demand (argument substitution) and derived predicates."""

    def instantiate(self, term: Term) -> TaskInstance:
        """The instance of ``term``; raises ``KeyError`` when no schema or behavior matches."""
        ...

    def derived(self, key: str) -> Condition | None:
        """The defining condition of derived-predicate key ``key`` (``None`` if not derived)."""
        ...


@dataclass(frozen=True)
class StaticLibrary:
    """A :class:`SchemaLibrary` over a fixed table (for tests and generated programs)."""

    instances: Mapping[Term, TaskInstance]
    derived_conditions: Mapping[str, Condition] = field(default_factory=dict)

    def instantiate(self, term: Term) -> TaskInstance:
        """Look ``term`` up."""
        return self.instances[term]

    def derived(self, key: str) -> Condition | None:
        """Look ``key`` up."""
        return self.derived_conditions.get(key)


DEFAULT_LAMBDA = 0.5
"""Eq. 5's reliability threshold λ when the file sets none."""
DEFAULT_BALANCE = 0.5
"""``m_h`` when the file sets none (the paper's study used 50–50)."""


@dataclass(frozen=True)
class Program:
    """A compiled, checked task file: the LTM plus its declarations.

    ``params`` holds every ``param NAME = value`` (numbers, after folding);
    the executive reads ``lambda`` (λ of Eq. 5, default 0.5) and ``d_max``
    (``d_MAX`` of Eq. 4 in metres; default: the robot's, else 1.0).
    """

    root: Term
    library: SchemaLibrary
    targets: Mapping[str, TargetDef] = field(default_factory=dict)
    resources: Mapping[str, ResourceDef] = field(default_factory=dict)
    variables: Mapping[str, VariableDef] = field(default_factory=dict)
    params: Mapping[str, float] = field(default_factory=dict)
    balance: float = DEFAULT_BALANCE
    mode: Mode = Mode.PROACTIVE
    robot: str | None = None
    files: tuple[str, ...] = ()
    sensors: tuple[PluginSensor, ...] = ()
    """The sensor plugins the file loads (``plugin`` lines), run every executive tick."""

    def instantiate(self, term: Term) -> TaskInstance:
        """Instantiate ``term`` from the LTM."""
        return self.library.instantiate(term)

    def derived(self, key: str) -> Condition | None:
        """The condition defining a derived-predicate key, or ``None``."""
        return self.library.derived(key)

    @property
    def lam(self) -> float:
        """λ of Eq. 5."""
        return float(self.params.get("lambda", DEFAULT_LAMBDA))

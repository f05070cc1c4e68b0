"""The symbol tables of a program and the one name-resolution rule.

:class:`Tables` holds the declarations the checker collected (parameters and
target geometry already folded to numbers, ``var`` families expanded into
keys). The checker fills it; the compiler, the usage warnings and the
language server read it. :func:`resolve` is the single place that decides
what a lower-case name in an expression denotes, in the order

    parameter -> variable -> derived predicate -> built-in -> atom

so the checker's types and the compiler's ground expressions can never
disagree on it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from hrcdsl.diagnostics import fast_frozen_init
from hrcdsl.lang import ast
from hrcdsl.ltm import (
    DEFAULT_BALANCE,
    Mode,
    PluginPrimitive,
    PluginSensor,
    ResourceDef,
    TargetDef,
    Term,
    VariableDef,
    VarType,
)
from hrcdsl.robotmodel import Workspace

BUILTINS: dict[str, VarType] = {"reached": "bool", "inside": "bool", "distance": "number"}
"""Robot facts over a target: ``reached(T)`` within its radius, ``inside(T)`` within its
area, ``distance(T)`` straight-line end-effector distance (m)."""
KNOWN_PARAMS = frozenset({"lambda", "d_max"})
"""Parameters the executive reads (others are user constants for expressions)."""

Key = tuple[str, int]
"""A name and an arity, e.g. ``("tappingTask", 1)``."""
TaskDecl = ast.SchemaDecl | ast.BehaviorDecl
GVal = int | str | Term
"""A ground argument: integer, atom or target term."""
Type = str
"""``bool``, ``number``, ``atom``, ``any`` (an upper-case variable) or ``term``."""


def show_key(k: Key) -> str:
    """``tappingTask/1``."""
    return f"{k[0]}/{k[1]}"


@dataclass
class Tables:
    """The declarations of one program, collected from all its files."""

    params: dict[str, float] = field(default_factory=dict)
    param_decls: dict[str, ast.ParamDecl] = field(default_factory=dict)
    targets: dict[str, TargetDef] = field(default_factory=dict)
    target_decls: dict[str, ast.TargetDecl] = field(default_factory=dict)
    target_families: dict[Key, list[ast.TargetDecl]] = field(default_factory=dict)
    var_decls: dict[Key, ast.VarDecl] = field(default_factory=dict)
    var_types: dict[Key, VarType] = field(default_factory=dict)
    variables: dict[str, VariableDef] = field(default_factory=dict)
    var_keys: dict[Key, list[str]] = field(default_factory=dict)
    resources: dict[str, ResourceDef] = field(default_factory=dict)
    resource_idents: dict[str, ast.Ident] = field(default_factory=dict)
    defines: dict[Key, ast.DefineDecl] = field(default_factory=dict)
    define_types: dict[Key, Type] = field(default_factory=dict)
    tasks: dict[Key, list[TaskDecl]] = field(default_factory=dict)
    """The clauses of each task, in source (include) order: the first that matches wins."""
    patterns: dict[int, tuple[Pattern, ...]] = field(default_factory=dict)
    """``id(clause)`` -> its head's argument patterns (parameters folded)."""
    shadowed: set[int] = field(default_factory=set)
    """``id(clause)`` of the clauses an earlier clause always wins over (``W606``)."""
    var_families: dict[Key, list[ast.VarDecl]] = field(default_factory=dict)
    """Every declaration of a variable family (``var used(water)``, ``var used(coffee)``)."""
    robot: ast.RobotDecl | None = None
    balance: ast.BalanceDecl | None = None
    mode: ast.ModeDecl | None = None
    root: ast.RootDecl | None = None
    balance_value: float = DEFAULT_BALANCE
    mode_value: Mode = Mode.PROACTIVE
    workspace: Workspace | None = None
    plugins: dict[str, PluginPrimitive] = field(default_factory=dict)
    """Behavior plugins by primitive name (``plugin`` lines and the entry points used)."""
    plugin_spans: dict[str, ast.Span] = field(default_factory=dict)
    """Where each plugin primitive was loaded (its ``plugin`` line; for hover and W601)."""
    sensors: list[PluginSensor] = field(default_factory=list)
    """Sensor plugins the ``plugin`` lines load, in order."""


class Resolution(enum.Enum):
    """What a name used in an expression denotes (see :func:`resolve`)."""

    PARAM = "param"
    """A ``param`` (only without arguments): folded to its number."""
    VARIABLE = "variable"
    """A declared world variable of this arity."""
    DERIVED = "derived"
    """A ``define`` of this arity."""
    BUILTIN = "builtin"
    """``reached``, ``inside`` or ``distance`` (any arity: the caller checks it is 1)."""
    ATOM = "atom"
    """Any other name without arguments."""
    UNKNOWN = "unknown"
    """A name with arguments that is none of the above."""


def resolve(t: Tables, name: str, arity: int) -> Resolution:
    """What ``name`` with ``arity`` arguments denotes in an expression.

    The order is parameter -> variable -> derived predicate -> built-in -> atom;
    the first that matches wins.
    """
    if arity == 0 and name in t.params:
        return Resolution.PARAM
    key = (name, arity)
    if key in t.var_types:
        return Resolution.VARIABLE
    if key in t.defines:
        return Resolution.DERIVED
    if name in BUILTINS:
        return Resolution.BUILTIN
    if arity == 0:
        return Resolution.ATOM
    return Resolution.UNKNOWN


# --- head patterns ---------------------------------------------------------------------


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class Hole:
    """A variable in a head pattern; ``_`` is anonymous (matches anything, binds nothing)."""

    name: str

    @property
    def anonymous(self) -> bool:
        """True for ``_``."""
        return self.name == ANON


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class PTerm:
    """A compound head argument: ``gripper(open)``, ``gripper(X)``."""

    name: str
    args: tuple[Pattern, ...]


Pattern = int | str | Hole | PTerm
"""One head argument as the compiler matches it: an integer (a literal or an integer
``param``, folded), an atom, a variable, or a compound term of patterns."""
ANON = "_"
"""The anonymous variable."""


def match(pats: tuple[Pattern, ...], vals: tuple[GVal, ...], env: dict[str, GVal]) -> bool:
    """Match ground arguments against head patterns, binding variables into ``env``.

    Heads are linear (a named variable appears once), so no consistency check is
    needed. On ``False`` ``env`` may hold partial bindings.
    """
    stack: list[tuple[Pattern, GVal]] = list(zip(pats, vals, strict=True))
    while stack:
        p, v = stack.pop()
        if isinstance(p, Hole):
            if p.name != ANON:
                env[p.name] = v
        elif isinstance(p, PTerm):
            if not (isinstance(v, Term) and v.name == p.name and len(v.args) == len(p.args)):
                return False
            stack.extend(zip(p.args, v.args, strict=True))
        elif isinstance(p, int):
            if not (isinstance(v, int) and v == p):
                return False
        elif p != v:  # an atom
            return False
    return True


class ClauseIndex:
    """The head patterns of one task's clauses, in source order, by their first argument.

    A clause whose first head argument is a constant (an integer or an atom) can
    match only terms with that first argument and subsume only heads with that
    constant first; the others (a variable, a compound term, no arguments) are
    tried for every term. :meth:`candidates` gives the positions worth trying, in
    source order, so the first-match rule (and the shadowing check) looks at a few
    clauses instead of scanning a task with thousands of them.
    """

    def __init__(self) -> None:
        self.patterns: list[tuple[Pattern, ...]] = []
        self.clauses: list[TaskDecl] = []
        """The clause at each position."""
        self._by_first: dict[tuple[type, int | str], list[int]] = {}
        self._wild: list[int] = []

    def add(self, pats: tuple[Pattern, ...], clause: TaskDecl) -> int:
        """Append a clause and its head patterns; its position."""
        pos = len(self.patterns)
        self.patterns.append(pats)
        self.clauses.append(clause)
        key = _first_key(pats[0]) if pats else None
        if key is None:
            self._wild.append(pos)
        else:
            self._by_first.setdefault(key, []).append(pos)
        return pos

    def candidates(self, first: object) -> list[int]:
        """Positions of the clauses that may match a term (or subsume a head) whose first
        argument is ``first`` (``None``: no arguments or not a constant), ascending.
        """
        key = _first_key(first)
        if key is None:
            return self._wild
        same = self._by_first.get(key)
        if not same:
            return self._wild
        if not self._wild:
            return same
        return sorted([*same, *self._wild])


def _first_key(v: object) -> tuple[type, int | str] | None:
    """The bucket of a constant first argument (the type too: ``1`` is not ``'1'``)."""
    if type(v) is int or type(v) is str:
        return (type(v), v)
    return None


def subsumes(a: tuple[Pattern, ...], b: tuple[Pattern, ...]) -> bool:
    """True when every ground term that matches ``b`` also matches ``a`` (``a`` is as general).

    One-way matching of ``a`` onto ``b`` with ``b``'s variables taken as constants;
    exact because heads are linear.
    """
    stack: list[tuple[Pattern, Pattern]] = list(zip(a, b, strict=True))
    while stack:
        x, y = stack.pop()
        if isinstance(x, Hole):
            continue
        if isinstance(y, Hole):
            return False
        if isinstance(x, PTerm):
            if not (isinstance(y, PTerm) and y.name == x.name and len(y.args) == len(x.args)):
                return False
            stack.extend(zip(x.args, y.args, strict=True))
        elif type(x) is not type(y) or x != y:
            return False
    return True


def pattern_vars(pats: tuple[Pattern, ...]) -> list[str]:
    """The named variables of a head, in order (``_`` excluded)."""
    out: list[str] = []
    stack: list[Pattern] = list(reversed(pats))
    while stack:
        p = stack.pop()
        if isinstance(p, Hole):
            if not p.anonymous:
                out.append(p.name)
        elif isinstance(p, PTerm):
            stack.extend(reversed(p.args))
    return out

"""Static checks: declarations, names, arity, types, termination, ranges, robot workspace.

The checker walks the modules of a program (root file and includes, in
include order) and

1. collects the declarations into :class:`Tables` (folding parameters and
   target geometry to numbers, expanding ``var x(1..5)`` into keys),
   reporting duplicates and bad values;
2. checks every expression against the declarations: each lower-case name
   must resolve (variable, derived predicate, parameter, built-in, target,
   atom), arities must match, upper-case variables must be bound, types must
   agree (``bool``, ``number``, ``atom``; upper-case variables are ``any``);
3. rejects recursive schemas (any cycle in the schema-reference graph, see
   :func:`cyclic_components`) and recursive derived predicates;
4. determines the root task;
5. checks the robot's workspace (:mod:`hrcdsl.robotmodel`).

The ground checks (every key that the expansion from the root produces
exists; ``E202``/``E503`` on ground terms) and the usage warnings run in
:mod:`hrcdsl.lang.compiler` after these succeed.

Every finding is a :class:`~hrcdsl.diagnostics.Diagnostic`; nothing raises.
"""

from __future__ import annotations

import difflib
import itertools
import math
from collections.abc import Collection, Iterable, Sequence
from typing import NamedTuple, cast

import numpy as np

from hrcdsl.diagnostics import Diagnostic, Span
from hrcdsl.lang import ast
from hrcdsl.lang.compiler import PreGround, _arith, _is_num
from hrcdsl.lang.graphs import cyclic_components, topological_order
from hrcdsl.lang.parser import KEYWORDS
from hrcdsl.lang.postconditions import check_postconditions
from hrcdsl.lang.printer import print_expr
from hrcdsl.lang.reach import NearPaths
from hrcdsl.lang.report import Reporter
from hrcdsl.lang.suggest import NameIndex, did_you_mean
from hrcdsl.lang.tables import (
    ANON,
    BUILTINS,
    ClauseIndex,
    GVal,
    Hole,
    Key,
    Pattern,
    PTerm,
    Resolution,
    Tables,
    Type,
    resolve,
    show_key,
    subsumes,
)
from hrcdsl.lang.visitor import NodeVisitor
from hrcdsl.ltm import (
    DEFAULT_LAMBDA,
    MODES,
    And,
    Arith,
    Compare,
    Const,
    Expr,
    Mode,
    Not,
    Or,
    PluginPrimitive,
    PluginSensor,
    Primitive,
    Ref,
    ResourceDef,
    TargetDef,
    Term,
    Value,
    VariableDef,
    VarType,
)
from hrcdsl.robotmodel import (
    RobotInfo,
    known_robots,
    robot_file_info,
    robot_file_path,
    robot_info,
)

MAX_RANGE = 100_000
"""Largest integer range accepted in a quantifier, ``for`` or ``var`` declaration."""
MAX_KEYS = 1_000_000
"""Most world-variable keys one ``var`` declaration may create."""
_EXACT = 2**53
"""Integers below this in magnitude survive the float folding of arguments unchanged."""


class RefRecord(NamedTuple):
    """A resolved name use, for the symbol index.

    A named tuple (as :class:`~hrcdsl.diagnostics.Span`), made with ``tuple.__new__``
    (:data:`_new_ref`): a large check records one per name use (several per schema).
    Attribute names, ``repr``, equality among records and hashing are the frozen
    dataclass's it was.
    """

    kind: str
    name: str
    arity: int
    span: Span
    ground: str | None = None
    """The ground key when the use has constant arguments (``hole(1)``)."""


_new_ref = tuple.__new__
"""``_new_ref(RefRecord, (kind, name, arity, span, ground))``: a record without the
generated ``__new__``'s Python frame (all five fields given)."""


class Checker(NodeVisitor):
    """Runs the static checks over a program's modules; see the module docstring.

    The passes dispatch over the AST node classes (:class:`~hrcdsl.lang.visitor.NodeVisitor`):
    ``collect_<Decl>`` (1), ``check_<Decl>`` (2), and ``visit_<Expr>`` (the type of an
    expression, reporting what is wrong with it).
    """

    def __init__(self, modules: Sequence[ast.Module], *, suggest: bool = True,
                 external_writes: Collection[str] = frozenset()) -> None:
        self.modules = modules
        self.external_writes = frozenset(external_writes)
        """Variables written from outside the effects (sensor plugins): W607 treats them as
        able to take any value."""
        self.suggest = suggest
        """Whether messages suggest a close name (off when only syntax errors are shown)."""
        self._indexes: dict[str, NameIndex] = {}
        self._arity_index: dict[str, dict[str, set[int]]] = {}
        self.rep = Reporter()
        self.t = Tables()
        self.refs: list[RefRecord] = []
        self.used_params: set[str] = set()
        self.root_term: Term | None = None
        self._used_vars: set[str] = set()
        self._task_edges: dict[Key, list[tuple[Key, Span]]] = {}
        self._first_decl: dict[tuple[str, str], Span] = {}
        self._listed_names: set[str] = set()
        self._no_refs = 0
        self._resolved: dict[Key, Resolution] = {}
        """:func:`resolve` of each name and arity met in pass 2 (and later)."""
        self._target_names: set[str] = set()
        self._plugin_failed = False
        self._kept: set[int] = set()
        """``id()`` of every clause kept by :meth:`_clauses` (not a duplicate)."""
        self.decl_params: frozenset[str] = frozenset()
        """Parameters used by declarations (pass 1), as opposed to schemas and behaviors."""
        self.pre_ground: dict[int, PreGround] = {}
        """``id(condition)`` -> its ground expression, for the conditions (releasers,
        postconditions, completions) without variables that the type walk could ground
        (:class:`~hrcdsl.lang.compiler.PreGround`; the library takes them, one walk not two)."""
        self._g: Expr | None = None
        """The ground expression of the expression just typed (``None``: none; see
        :meth:`_expect_cond`). Every ``visit_`` method sets it on each path without an error."""
        self._g_reads: list[str] = []
        self._g_params: list[str] = []
        self._g_derived: list[tuple[str, Term]] = []
        self._g_ops: list[Expr] | None = None
        self._gk_simple = False
        """Whether the last :meth:`_ground_key` read only integer and atom arguments."""

    # --- reporting -----------------------------------------------------------------

    @property
    def diags(self) -> list[Diagnostic]:
        """The findings so far, in the order found."""
        return self.rep.diags

    def error(
        self, code: str, msg: str, span: Span, notes: Sequence[tuple[str, Span | None]] = ()
    ) -> None:
        """Record an error (unless the reporter is quiet)."""
        self.rep.error(code, msg, span, notes)

    def warn(
        self, code: str, msg: str, span: Span, notes: Sequence[tuple[str, Span | None]] = ()
    ) -> None:
        """Record a warning (unless the reporter is quiet)."""
        self.rep.warn(code, msg, span, notes)

    @property
    def has_errors(self) -> bool:
        """True when an error was recorded."""
        return self.rep.has_errors

    def _arities(self, kind: str, name: str) -> set[int]:
        """The declared arities of ``name`` as a ``task``, ``target``, ``variable`` or
        ``derived`` predicate (indexed once per check, after collection: no scan per use).
        """
        by_name = self._arity_index.get(kind)
        if by_name is None:
            t = self.t
            sources: dict[str, Iterable[Key]] = {
                "task": t.tasks,
                "target": t.target_families,
                "variable": t.var_types,
                "derived": t.defines,
            }
            keys = sources[kind]
            by_name = {}
            for n, a in keys:
                by_name.setdefault(n, set()).add(a)
            self._arity_index[kind] = by_name
        return by_name.get(name, set())

    def _suggest_kind(self, kind: str, name: str) -> str:
        """`` (did you mean 'x'?)`` among the declared names of ``kind`` (bounded work).

        Kinds: ``task``, ``target``, ``resource``, ``variable``, ``value`` (variables,
        derived predicates and built-ins). Indexed once per check, after collection.
        """
        if not self.suggest or self.rep.is_quiet:
            return ""
        index = self._indexes.get(kind)
        if index is None:
            t = self.t
            names: Iterable[str] = {
                "task": lambda: (n for (n, _a) in t.tasks),
                "target": lambda: (n for (n, _a) in t.target_families),
                "resource": lambda: iter(t.resources),
                "variable": lambda: (n for (n, _a) in t.var_types),
                "value": lambda: itertools.chain(
                    (n for (n, _a) in t.var_types), (n for (n, _a) in t.defines), BUILTINS
                ),
            }[kind]()
            index = self._indexes[kind] = NameIndex(names)
        return did_you_mean(index.closest(name))

    def _ref(self, r: RefRecord) -> None:
        """Record a resolved use for the symbol index (not while only inferring a type)."""
        if not self._no_refs:
            self.refs.append(r)

    def _dup(self, kind: str, name: str, span: Span) -> bool:
        first = self._first_decl.get((kind, name))
        if first is not None:
            self.error(
                "E206",
                f"duplicate {kind} '{name}' "
                f"(first declared at {first.file}:{first.line}:{first.column}); "
                "rename or remove one",
                span,
                [("first declared here", first)],
            )
            return True
        self._first_decl[(kind, name)] = span
        return False

    # --- entry point ---------------------------------------------------------------

    def run(self) -> None:
        """All static checks, in order."""
        decls = [d for m in self.modules for d in m.items]
        for d in decls:
            self._collect(d)
        self._target_names = {n for (n, _a) in self.t.target_families}
        self._sensor_writes()
        self._clauses()
        self.decl_params = frozenset(self.used_params)
        self._define_cycles_and_types()
        for d in decls:
            self._check_decl(d)
        self._termination()
        has_schema = any(isinstance(d, ast.SchemaDecl) for d in decls)
        if not has_schema:
            span = self.modules[0].span if self.modules else Span("<input>", 1, 1, 1, 1)
            self.error(
                "E104",
                "the program has no schema; write at least one "
                "'schema(name, [(task, releaser)], postcondition).'",
                Span(span.file, 1, 1, 1, 2),
            )
        else:
            self._find_root(decls)
        self._robot()
        self._param_ranges()

    def postcondition_warnings(self) -> list[Diagnostic]:
        """``W607``: postconditions nothing can make true (after :meth:`run`, on a program
        without errors; :mod:`hrcdsl.lang.postconditions`). Sensor plugins' writes and
        loaded behavior plugins' effects count as setters.
        """
        rep = Reporter()
        decls = [d for m in self.modules for d in m.items]
        plugin_writes = {w.name for s in self.t.sensors for w in s.signature.writes}
        plugin_writes |= {w.name for p in self.t.plugins.values() for w in p.signature.effects}
        check_postconditions(decls, self.t, rep.warn, self.external_writes | plugin_writes)
        return rep.diags

    # --- constant folding ----------------------------------------------------------

    def fold_number(self, e: ast.Expr, what: str) -> float | None:
        """Evaluate a constant numeric expression (numbers, parameters, + - * /)."""
        if isinstance(e, ast.Num):
            return _float(e.value)
        if isinstance(e, ast.Neg):
            v = self.fold_number(e.operand, what)
            return None if v is None else -v
        if isinstance(e, ast.Arith):
            a = self.fold_number(e.left, what)
            b = self.fold_number(e.right, what)
            if a is None or b is None:
                return None
            if e.op == "+":
                return a + b
            if e.op == "-":
                return a - b
            if e.op == "*":
                return a * b
            if b == 0:
                self.error("E302", f"division by zero in {what}", e.span)
                return None
            return a / b
        if isinstance(e, ast.Call) and not e.args:
            if e.name in self.t.params:
                self.used_params.add(e.name)
                self._ref(_new_ref(RefRecord, ("param", e.name, 0, e.name_span, None)))
                return self.t.params[e.name]
            self.error(
                "E203",
                f"'{e.name}' is not a parameter; {what} must be a number "
                "or a 'param' declared before it" + _suggest(e.name, self.t.params),
                e.span,
            )
            return None
        if isinstance(e, ast.Var):
            self.error("E205", f"unbound variable '{e.name}' in {what}; use a number", e.span)
            return None
        self.error("E302", f"{what} must be a number, not {_describe(e)}", e.span)
        return None

    def fold_int(self, e: ast.Expr, what: str, scope: frozenset[str] = frozenset()) -> int | None:
        """A constant integer (``None`` after reporting when it is not one)."""
        if scope and _mentions_var(e, scope):
            return None
        v = self.fold_number(e, what)
        if v is None:
            return None
        if not math.isfinite(v) or v != int(v):
            self.error("E503", f"{what} must be an integer, got {v:g}", e.span)
            return None
        return int(v)

    def fold_value(self, e: ast.Expr, what: str) -> Value | None:
        """A constant initial value: ``true``/``false``, a number or an atom."""
        if isinstance(e, ast.Bool):
            return e.value
        if isinstance(e, ast.Call) and not e.args and e.name not in self.t.params:
            return e.name
        v = self.fold_number(e, what)
        if v is None:
            return None
        if isinstance(e, ast.Num) and isinstance(e.value, int):
            return e.value
        return v

    def ground_args(self, args: Sequence[ast.Expr], what: str) -> tuple[GVal, ...] | None:
        """Constant arguments of a declared term (``hole(1)``, ``grid(2, a)``)."""
        out: list[GVal] = []
        ok = True
        for a in args:
            if isinstance(a, ast.Call) and not a.args and a.name not in self.t.params:
                out.append(a.name)
            elif isinstance(a, ast.Call) and a.args:
                inner = self.ground_args(a.args, what)
                if inner is None:
                    ok = False
                else:
                    out.append(Term(a.name, inner))
            else:
                v = self.fold_int(a, f"an argument of {what}")
                if v is None:
                    ok = False
                else:
                    out.append(v)
        return tuple(out) if ok else None

    # --- 1. collection -------------------------------------------------------------

    def _collect(self, d: ast.Decl) -> None:
        self.dispatch("collect_", d)

    def collect_RobotDecl(self, d: ast.RobotDecl) -> None:
        """Pass 1: collect a ``RobotDecl`` into the tables."""
        if not self._dup("robot declaration", "robot", d.span):
            self.t.robot = d

    def collect_BalanceDecl(self, d: ast.BalanceDecl) -> None:
        """Pass 1: collect a ``BalanceDecl`` into the tables."""
        if not self._dup("balance declaration", "balance", d.span):
            self.t.balance = d
            v = self.fold_number(d.value, "balance")
            if v is not None:
                self.t.balance_value = v

    def collect_ModeDecl(self, d: ast.ModeDecl) -> None:
        """Pass 1: collect a ``ModeDecl`` into the tables."""
        if not self._dup("mode declaration", "mode", d.span):
            self.t.mode = d
            if d.mode.name in MODES:
                self.t.mode_value = Mode(d.mode.name)
            else:
                self.error(
                    "E506",
                    f"unknown mode '{d.mode.name}'; use passive, guided or proactive",
                    d.mode.span,
                )

    def collect_RootDecl(self, d: ast.RootDecl) -> None:
        """Pass 1: collect a ``RootDecl`` into the tables."""
        if not self._dup("root declaration", "root", d.span):
            self.t.root = d

    def collect_ParamDecl(self, d: ast.ParamDecl) -> None:
        """Pass 1: collect a ``ParamDecl`` into the tables."""
        name = d.name.name
        if not self._dup("parameter", name, d.name.span):
            v = self.fold_number(d.value, f"parameter '{name}'")
            if v is not None:
                if not math.isfinite(v):
                    self.error("E501", f"parameter '{name}' must be finite", d.value.span)
                self.t.params[name] = v
                self.t.param_decls[name] = d

    def collect_TargetDecl(self, d: ast.TargetDecl) -> None:
        """Pass 1: collect a ``TargetDecl`` into the tables."""
        self._collect_target(d)

    def collect_ResourceDecl(self, d: ast.ResourceDecl) -> None:
        """Pass 1: collect a ``ResourceDecl`` into the tables."""
        for n in d.names:
            if not self._dup("resource", n.name, n.span):
                self.t.resources[n.name] = ResourceDef(n.name, n.span)
                self.t.resource_idents[n.name] = n

    def collect_VarDecl(self, d: ast.VarDecl) -> None:
        """Pass 1: collect a ``VarDecl`` into the tables."""
        self._collect_var(d)

    def collect_DefineDecl(self, d: ast.DefineDecl) -> None:
        """Pass 1: collect a ``DefineDecl`` into the tables."""
        t = self.t
        key = (d.name.name, len(d.params))
        if key in t.var_decls:
            self._dup("predicate", show_key(key), d.name.span)
        elif not self._dup("predicate", show_key(key), d.name.span):
            t.defines[key] = d

    def collect_PluginDecl(self, d: ast.PluginDecl) -> None:
        """Pass 1: load a plugin module (docs/plugins.md); ``E403``/``E404`` when it fails."""
        from hrcdsl.plugins.registry import PluginError, load_module

        t = self.t
        try:
            found = load_module(d.module, KEYWORDS, d.span.file)
        except PluginError as exc:
            self.error(exc.code, f"cannot load plugin '{d.module}': {exc}", d.span)
            self._plugin_failed = True
            return
        for cls, source in found.behaviors:
            name = cls.signature.name
            first = t.plugin_spans.get(name)
            old = t.plugins.get(name)
            if old is not None and old.source != source and first is not None:
                self.error("E206", f"plugin primitive '{name}' is loaded twice "
                           f"({old.source} and {source})", d.span, [("first loaded here", first)])
                continue
            t.plugins[name] = PluginPrimitive(cls.signature, source)
            t.plugin_spans.setdefault(name, d.span)
        for scls, ssource in found.sensors:
            if all(s.source != ssource for s in t.sensors):
                t.sensors.append(PluginSensor(scls.signature, ssource))
                t.plugin_spans.setdefault("sensor:" + scls.signature.name, d.span)

    def _sensor_writes(self) -> None:
        """Every variable a loaded sensor writes is declared with its type (``E211``)."""
        for sensor in self.t.sensors:
            span = self.t.plugin_spans["sensor:" + sensor.signature.name]
            for w in sensor.signature.writes:
                self._declared_write(f"sensor '{sensor.signature.name}'", w.name, w.type, span)

    def _declared_write(self, who: str, name: str, vtype: str, span: Span) -> None:
        types = {ty for (n, _a), ty in self.t.var_types.items() if n == name}
        if not types:
            self.error("E211", f"{who} writes '{name}' ({vtype}), but the file declares no such "
                       f"variable; declare it with 'var {name} = ...'"
                       + self._suggest_kind("variable", name), span)
        elif vtype not in types:
            self.error("E211", f"{who} writes '{name}' as {_article(vtype)}, but the file "
                       f"declares it {_article(sorted(types)[0])}", span)

    def plugin(self, name: str, span: Span) -> PluginPrimitive | None:
        """The plugin primitive ``name`` (loaded, else an entry point); E210/E403/E404 if none."""
        from hrcdsl.plugins.registry import PluginError, entry_point_behavior, entry_point_names

        t = self.t
        prim = t.plugins.get(name)
        if prim is not None:
            return prim
        try:
            ep = entry_point_behavior(name, KEYWORDS)
        except PluginError as exc:
            self.error(exc.code, f"cannot load plugin primitive '{name}': {exc}", span)
            return None
        if ep is not None:
            cls, source = ep
            prim = t.plugins[name] = PluginPrimitive(cls.signature, source)
            return prim
        if self._plugin_failed:  # its plugin line is the error (E403/E404), not this use
            return None
        known = [p.value for p in Primitive] + sorted(t.plugins)
        close = (NameIndex([*known, *entry_point_names()]).closest(name)
                 if self.suggest and not self.rep.is_quiet else None)
        loaded = f"; plugins: {', '.join(sorted(t.plugins))}" if t.plugins else ""
        self.error(
            "E210",
            f"unknown primitive '{name}'; the built-in ones are "
            f"{', '.join(p.value for p in Primitive)}{loaded} (load a plugin with "
            f"'plugin \"package.module\"', docs/plugins.md)" + did_you_mean(close),
            span,
        )
        return None

    def collect_SchemaDecl(self, d: ast.SchemaDecl | ast.BehaviorDecl) -> None:
        """Pass 1: collect a ``SchemaDecl`` (or ``BehaviorDecl``) clause into the tables."""
        self.t.tasks.setdefault((d.head.name, d.head.arity), []).append(d)

    collect_BehaviorDecl = collect_SchemaDecl

    def _collect_target(self, d: ast.TargetDecl) -> None:
        t = self.t
        args = self.ground_args(d.term.args, f"target '{d.term.name}'")
        if args is None:
            return
        term = Term(d.term.name, args)
        key = str(term)
        if self._dup("target", key, d.term.span):
            return
        pos = [self.fold_number(p, f"the position of target {key}") for p in d.position]
        radius = self.fold_number(d.radius, f"the radius of target {key}")
        area = None if d.area is None else self.fold_number(d.area, f"the area of target {key}")
        fam = (term.name, len(args))
        t.target_families.setdefault(fam, []).append(d)
        t.target_decls[key] = d
        if any(p is None for p in pos) or radius is None or (d.area is not None and area is None):
            return
        xyz = [float(p) for p in pos if p is not None]
        if not all(math.isfinite(p) for p in xyz):
            self.error("E502", f"target {key} has a non-finite position", d.span)
            return
        if not (math.isfinite(radius) and radius > 0):
            self.error(
                "E502",
                f"target {key} has radius {radius:g} m; "
                "the radius must be a positive number of metres",
                d.radius.span,
            )
            return
        if area is None:
            area = 2.0 * radius
            if not math.isfinite(area):
                self.error(
                    "E502",
                    f"target {key} has radius {_num(radius)} m, so its default area (2 x radius) "
                    "is infinite; give the radius in metres (or an 'area')",
                    d.radius.span,
                )
                return
        elif not (math.isfinite(area) and area > 0):
            self.error(
                "E502",
                f"target {key} has area {area:g} m; "
                "the area radius must be a positive number of metres",
                d.area.span if d.area is not None else d.span,
            )
            return
        position = np.array(xyz, dtype=np.float64)
        position.setflags(write=False)  # shared by every consumer of the Program
        t.targets[key] = TargetDef(term, position, float(radius), float(area), d.term.span)

    def _collect_var(self, d: ast.VarDecl) -> None:
        t = self.t
        key = (d.name.name, len(d.indices))
        family = bool(d.indices) and key in t.var_decls
        if not family and self._dup(
            "variable", show_key(key) if d.indices else d.name.name, d.name.span
        ):
            return
        init = self.fold_value(d.initial, f"the initial value of '{d.name.name}'")
        if init is None:
            return
        vtype: VarType = (
            "bool" if isinstance(init, bool) else "atom" if isinstance(init, str) else "number"
        )
        if family and t.var_types[key] != vtype:
            first = t.var_decls[key].name.span
            self.error(
                "E302",
                f"'{print_expr(ast.Call(d.name.name, tuple(_index_expr(i) for i in d.indices)))}'"
                f" would be {_article(vtype)} variable, but the family '{show_key(key)}' (first "
                f"declared at {first.file}:{first.line}:{first.column}) holds "
                f"{t.var_types[key]} values; one family has one type",
                d.initial.span,
                [("first declared here", first)],
            )
            return
        axes: list[list[GVal]] = []
        for idx in d.indices:
            if isinstance(idx, ast.Range):
                lo = self.fold_int(idx.lo, "a range bound")
                hi = self.fold_int(idx.hi, "a range bound")
                if lo is None or hi is None:
                    return
                if hi < lo:
                    self.warn(
                        "W603",
                        f"empty range {lo}..{hi}: '{d.name.name}' declares no keys",
                        idx.span,
                    )
                if hi - lo + 1 > MAX_RANGE:
                    self.error(
                        "E503",
                        f"range {lo}..{hi} is too large (at most {MAX_RANGE} values)",
                        idx.span,
                    )
                    return
                axes.append(list(range(lo, hi + 1)))
            else:
                a = self.ground_args([idx], f"variable '{d.name.name}'")
                if a is None:
                    return
                axes.append([a[0]])
        total = math.prod(len(a) for a in axes) if axes else 1
        if total > MAX_KEYS:
            self.error(
                "E503", f"'{d.name.name}' would declare {total} keys (at most {MAX_KEYS})", d.span
            )
            return
        keys: list[str] = []
        for combo in itertools.product(*axes):
            k = str(Term(d.name.name, tuple(combo)))
            if family and k in t.variables:
                first = t.variables[k].span or d.name.span
                self.error(
                    "E206",
                    f"duplicate variable '{k}' (first declared at {first.file}:{first.line}:"
                    f"{first.column}); rename or remove one",
                    d.name.span,
                    [("first declared here", first)],
                )
                return
            keys.append(k)
        if family and len(t.var_keys[key]) + len(keys) > MAX_KEYS:
            self.error("E503", f"'{d.name.name}' would declare over {MAX_KEYS} keys in all", d.span)
            return
        for k in keys:
            t.variables[k] = VariableDef(k, vtype, init, d.name.span)
        t.var_families.setdefault(key, []).append(d)
        if family:
            t.var_keys[key].extend(keys)
            return
        t.var_decls[key] = d
        t.var_types[key] = vtype
        t.var_keys[key] = keys

    # --- 2. derived predicates -----------------------------------------------------

    def _define_cycles_and_types(self) -> None:
        t = self.t
        deps: dict[Key, list[Key]] = {}
        for k, d in t.defines.items():
            deps[k] = [c for c in _calls(d.body) if c in t.defines]
        for comp in cyclic_components(list(t.defines), lambda k: deps.get(k, [])):
            names = " -> ".join(show_key(k) for k in [*comp, comp[0]])
            first = t.defines[comp[0]]
            self.error(
                "E307",
                f"derived predicates define each other in a cycle ({names}); "
                "a derived predicate may use only predicates that do not use it",
                first.name.span,
            )
            for k in comp:
                t.define_types[k] = "any"
        # types in dependency order (definitions may come in any order)
        for k in topological_order(list(t.defines), lambda k: deps.get(k, [])):
            if k in t.define_types:
                continue
            d = t.defines[k]
            scope = frozenset(p.name for p in d.params)
            ty = self._infer(d.body, scope)
            t.define_types[k] = ty if ty is not None else "any"

    # --- 3. expressions ------------------------------------------------------------

    def _infer(self, e: ast.Expr, scope: frozenset[str]) -> Type | None:
        """The static type of ``e`` (``None`` when it has none), reporting and recording nothing."""
        self._no_refs += 1
        try:
            with self.rep.quiet():
                return self._type(e, scope)
        finally:
            self._no_refs -= 1

    def expect(self, e: ast.Expr, scope: frozenset[str], want: Type, what: str) -> None:
        """Check that ``e`` has type ``want``."""
        fn = self._visits.get(type(e))
        ty = fn(self, e, scope) if fn is not None else self.visit(e, scope)
        if ty is not None and ty != want and ty != "any":
            self.error(
                "E302",
                f"{what} must be {_article(want)}, but {_describe(e)} is {_article(ty)}",
                e.span,
            )

    def _expect_cond(self, e: ast.Expr, scope: frozenset[str], what: str) -> None:
        """:meth:`expect` a condition of type bool, keeping its ground expression when the
        walk could build it (no variable, no quantifier; :attr:`pre_ground`).

        The ground expression equals what :meth:`CompiledLibrary.ground
        <hrcdsl.lang.compiler.CompiledLibrary.ground>` builds, under any binding: each
        ``visit_`` method builds it only where grounding cannot fail (else ``None``, and the
        library grounds the condition itself, reporting what it finds).
        """
        reads, params, derived = self._g_reads, self._g_params, self._g_derived
        reads.clear()
        np_, nd = len(params), len(derived)  # rarely any: appended to, not cleared
        fn = self._visits.get(type(e))  # self.expect(e, scope, "bool", what), inline
        ty = fn(self, e, scope) if fn is not None else self.visit(e, scope)
        if ty is not None and ty != "bool" and ty != "any":
            self.error(
                "E302",
                f"{what} must be {_article('bool')}, but {_describe(e)} is {_article(ty)}",
                e.span,
            )
        g = self._g
        if g is not None:
            self.pre_ground[id(e)] = PreGround(
                e,
                g,
                tuple(reads),
                tuple(params[np_:]) if len(params) > np_ else (),
                tuple(derived[nd:]) if len(derived) > nd else (),
            )

    def _type(self, e: ast.Expr, scope: frozenset[str]) -> Type | None:
        """The static type of ``e`` in ``scope``, reporting what is wrong (``None``: error)."""
        fn = self._visits.get(type(e))
        if fn is None:
            return self.visit(e, scope)  # caches the method for the class
        return fn(self, e, scope)

    def visit_Num(self, e: ast.Num, scope: frozenset[str]) -> Type | None:
        """The type of a ``Num``."""
        self._g = Const(e.value)
        return "number"

    def visit_Bool(self, e: ast.Bool, scope: frozenset[str]) -> Type | None:
        """The type of a ``Bool``."""
        self._g = Const(e.value)
        return "bool"

    def visit_Var(self, e: ast.Var, scope: frozenset[str]) -> Type | None:
        """The type of a ``Var``."""
        self._g = None
        if e.name not in scope:
            self._unbound(e)
            return None
        self._used_vars.add(e.name)
        return "any"


    def visit_Not(self, e: ast.Not, scope: frozenset[str]) -> Type | None:
        """The type of a ``Not``."""
        self.expect(e.operand, scope, "bool", "the operand of 'not'")
        x = self._g
        if x is not None:  # as the compiler grounds it: folded on a constant
            self._g = Const(not x.value) if isinstance(x, Const) and isinstance(
                x.value, bool) else Not(x)
        return "bool"

    def visit_BoolOp(self, e: ast.BoolOp, scope: frozenset[str]) -> Type | None:
        """The type of a ``BoolOp``."""
        ops: list[Expr] | None = []
        visits = self._visits
        for o in e.operands:  # self.expect(o, scope, "bool", ...), inline
            fn = visits.get(type(o))
            ty = fn(self, o, scope) if fn is not None else self.visit(o, scope)
            if ty is not None and ty != "bool" and ty != "any":
                self.error(
                    "E302",
                    f"an operand of '{e.op}' must be {_article('bool')}, but {_describe(o)} is "
                    f"{_article(ty)}",
                    o.span,
                )
            g = self._g
            if g is None:
                ops = None
            elif ops is not None:
                ops.append(g)
        self._g = None if ops is None else And(tuple(ops)) if e.op == "and" else Or(tuple(ops))
        return "bool"

    def visit_Compare(self, e: ast.Compare, scope: frozenset[str]) -> Type | None:
        """The type of a ``Compare``."""
        lt = self._type(e.left, scope)
        lg = self._g
        rt = self._type(e.right, scope)
        rg = self._g
        if lg is None or rg is None or (e.op not in ("==", "!=") and (
            (isinstance(lg, Const) and not _is_num(lg.value))
            or (isinstance(rg, Const) and not _is_num(rg.value))
        )):
            self._g = None  # grounding reports the ordering of a non-number
        else:
            self._g = Compare(e.op, lg, rg)
        if e.op in ("==", "!="):
            if lt and rt and "any" not in (lt, rt) and lt != rt:
                self.error(
                    "E302",
                    f"cannot compare {_article(lt)} with {_article(rt)} "
                    f"('{print_expr(e.left)}' {e.op} '{print_expr(e.right)}')",
                    e.span,
                )
        else:
            for side, ty in ((e.left, lt), (e.right, rt)):
                if ty and ty not in ("number", "any"):
                    self.error(
                        "E302",
                        f"'{e.op}' compares numbers, but {_describe(side)} is {_article(ty)}",
                        side.span,
                    )
        return "bool"

    def _numeric_operands(
        self, op: str, operands: Sequence[ast.Expr], scope: frozenset[str]
    ) -> Type:
        """``number``, checking each operand; :attr:`_g_ops`: the operands' ground expressions
        (``None`` where one has none or grounding would reject it as not a number).
        """
        gs: list[Expr] | None = []
        for o in operands:
            ty = self._type(o, scope)
            g = self._g
            if g is None or (isinstance(g, Const) and not _is_num(g.value)) or (
                isinstance(g, Ref) and g.type != "number"
            ):
                gs = None
            elif gs is not None:
                gs.append(g)
            if ty and ty not in ("number", "any"):
                self.error(
                    "E302",
                    f"'{op}' needs numbers, but {_describe(o)} is {_article(ty)}",
                    o.span,
                )
        self._g_ops = gs
        return "number"

    def visit_Arith(self, e: ast.Arith, scope: frozenset[str]) -> Type | None:
        """The type of a ``Arith``."""
        ty = self._numeric_operands(e.op, (e.left, e.right), scope)
        gs = self._g_ops
        if gs is None:
            self._g = None
        else:  # as the compiler grounds it: folded on constants
            a, b = gs
            self._g = (
                Const(_arith(e.op, a.value, b.value))  # type: ignore[arg-type]
                if isinstance(a, Const) and isinstance(b, Const)
                else Arith(e.op, a, b)
            )
        return ty

    def visit_Neg(self, e: ast.Neg, scope: frozenset[str]) -> Type | None:
        """The type of a ``Neg``."""
        ty = self._numeric_operands("-", (e.operand,), scope)
        gs = self._g_ops
        if gs is None:
            self._g = None
        else:
            x = gs[0]
            self._g = Const(-x.value) if isinstance(x, Const) else Arith(  # type: ignore[operator]
                "-", Const(0), x)
        return ty

    def visit_Quant(self, e: ast.Quant, scope: frozenset[str]) -> Type | None:
        """The type of a ``Quant``."""
        self._range(e.range, scope, "quantifier")
        if e.var in scope:
            self.error(
                "E206",
                f"variable '{e.var}' is already bound here; use another name",
                e.var_span,
            )
        self.expect(e.body, scope | {e.var}, "bool", f"the body of '{e.kind}'")
        self._g = None  # the library expands the range
        return "bool"

    def _range(self, r: ast.Range, scope: frozenset[str], what: str) -> None:
        for b in (r.lo, r.hi):
            ty = self._type(b, scope)
            if ty and ty not in ("number", "any"):
                self.error(
                    "E503", f"a {what} range bound must be an integer, not {_article(ty)}", b.span
                )
            if isinstance(b, ast.Num) and isinstance(b.value, float):
                self.error(
                    "E503", f"a {what} range bound must be an integer, got {b.value:g}", b.span
                )
        if isinstance(r.lo, ast.Num) and isinstance(r.hi, ast.Num):
            lo, hi = r.lo.value, r.hi.value
            if hi < lo:
                self.warn("W603", f"empty range {lo}..{hi}: the {what} ranges over nothing", r.span)
            elif hi - lo + 1 > MAX_RANGE:
                self.error(
                    "E503", f"range {lo}..{hi} is too large (at most {MAX_RANGE} values)", r.span
                )

    def _unbound(self, e: ast.Var) -> None:
        if e.name == ANON:
            self.error(
                "E205",
                "'_' is the anonymous variable: in a head it matches any argument and binds "
                "nothing, so it has no value here; name it (X) to use the argument",
                e.span,
            )
            return
        self.error(
            "E205",
            f"unbound variable '{e.name}': upper-case names are variables and must appear in the "
            "head (schema(name(X), ...)), a 'define' parameter list or a quantifier",
            e.span,
        )

    def _call_type(self, e: ast.Call, scope: frozenset[str]) -> Type | None:
        t = self.t
        arity = len(e.args)
        key = (e.name, arity)
        what = self._resolved.get(key)
        if what is None:  # the tables are complete after pass 1: resolved once per name
            what = self._resolved[key] = resolve(t, e.name, arity)
        # self._g: the ground expression where grounding cannot fail (as CompiledLibrary._call)
        if what is Resolution.PARAM:
            self.used_params.add(e.name)
            self._ref(_new_ref(RefRecord, ("param", e.name, 0, e.name_span, None)))
            self._g = Const(t.params[e.name])
            self._g_params.append(e.name)
            return "number"
        if what is Resolution.VARIABLE:
            if arity:
                g = self._args(e, scope)
            else:  # what _args gives for no arguments, without the call
                g = e.name
                self._gk_simple = True
            if not self._no_refs:  # self._ref, inline (the most frequent use)
                self.refs.append(_new_ref(RefRecord, ("variable", e.name, arity, e.name_span, g)))
            vty = t.var_types[key]
            if g is not None and self._gk_simple and g in t.variables:
                self._g = Ref(g, vty)
                self._g_reads.append(g)
            else:  # a variable argument, or a key outside the declared range (E503)
                self._g = None
            return vty
        if what is Resolution.DERIVED:
            if arity:
                g = self._args(e, scope)
            else:
                g = e.name
                self._gk_simple = True
            self._ref(_new_ref(RefRecord, ("derived", e.name, arity, e.name_span, g)))
            dty = t.define_types.get(key, "any")
            if g is not None and self._gk_simple and dty in ("bool", "number", "atom"):
                self._g = Ref(g, cast(VarType, dty))
                self._g_reads.append(g)
                self._g_derived.append((g, _simple_term(e)))
            else:
                self._g = None
            return dty
        if what is Resolution.BUILTIN:
            if arity != 1:
                self.error(
                    "E301",
                    f"'{e.name}' takes 1 argument (a target), got {arity}",
                    e.span,
                )
                for a in e.args:
                    self._arg(a, scope)
                return BUILTINS[e.name]
            self._target_arg(e.args[0], scope, e.name)
            tk = self._simple_target(e.args[0])
            if tk is not None and tk in t.targets:
                k = f"{e.name}({tk})"
                self._g = Ref(k, BUILTINS[e.name])
                self._g_reads.append(k)
            else:  # a variable, or an undeclared ground target (E202)
                self._g = None
            return BUILTINS[e.name]
        if what is Resolution.ATOM:
            if (e.name, 0) in t.target_families:
                self.error(
                    "E302",
                    f"target '{e.name}' is not a value; use reached({e.name}), inside({e.name}) "
                    f"or distance({e.name})",
                    e.span,
                )
                return None
            self._g = Const(e.name)
            return "atom"
        # an unknown name with arguments
        others = sorted(
            a
            for a in self._arities("variable", e.name) | self._arities("derived", e.name)
            if a != arity
        )
        if others:
            kind = "variable" if any((e.name, a) in t.var_types for a in others) else "predicate"
            self.error(
                "E301",
                f"{kind} '{e.name}' takes {_nargs(others[0])}, got {arity}",
                e.span,
            )
            return None
        if key in t.target_families:
            self.error(
                "E302",
                f"target '{print_expr(e)}' is not a value; use reached({print_expr(e)}), "
                f"inside(...) or distance(...)",
                e.span,
            )
            return None
        if key in t.tasks:
            self.error(
                "E302",
                f"task '{print_expr(e)}' is not a value; tasks are listed in a schema's "
                "subtask list, conditions test variables",
                e.span,
            )
            return None
        self.error(
            "E203",
            f"undefined predicate or variable '{print_expr(e)}'; declare it with "
            f"'var {e.name}(...) = ...' or 'define {e.name}(...) = ...'"
            + self._suggest_kind("value", e.name),
            e.name_span,
        )
        for a in e.args:
            self._arg(a, scope)
        return None

    visit_Call = _call_type
    """The type of a ``Call``."""

    def _args(self, e: ast.Call, scope: frozenset[str]) -> str | None:
        """:meth:`_arg` on each argument of ``e``, then its :meth:`_ground_key` (``None``
        after an error). Integers and atoms (the common arguments) are taken here, as those
        two would take them, without a call per argument.
        """
        t = self.t
        params, var_types, families = t.params, t.var_types, t.target_families
        parts: list[str] | None = []
        ok = True
        for a in e.args:
            if isinstance(a, ast.Num):
                v = a.value
                if type(v) is int and -_EXACT < v < _EXACT:
                    if parts is not None:
                        parts.append(str(v))
                    continue
            elif (isinstance(a, ast.Call) and not a.args and a.name not in params
                  and (a.name, 0) not in var_types):
                if (a.name, 0) in families:
                    self._ref(_new_ref(RefRecord, ("target", a.name, 0, a.name_span, a.name)))
                if parts is not None:
                    parts.append(a.name)
                continue
            elif isinstance(a, ast.Call) and a.args and parts is not None:  # a target term
                if not self._arg(a, scope):
                    ok = False
                    parts = None
                    continue
                k = self._simple_target(a)  # t(3): its key, as grounding names it
                if k is None:
                    parts = None
                else:
                    parts.append(k)
                continue
            parts = None
            if not self._arg(a, scope):
                ok = False
        if not ok:
            return None
        if parts is None:
            return self._ground_key(e)
        self._gk_simple = True
        return f"{e.name}({','.join(parts)})" if parts else e.name

    def _ground_key(self, e: ast.Call) -> str | None:
        """The ground key of a term whose arguments ``_arg`` accepted (``None``: it has a
        variable or a quantifier); integers and atoms directly, anything else folded.
        """
        parts: list[str] = []
        params = self.t.params
        for a in e.args:
            if isinstance(a, ast.Num):
                v = a.value
                if type(v) is int and -_EXACT < v < _EXACT:  # folds to itself
                    parts.append(str(v))
                    continue
            elif isinstance(a, ast.Call) and not a.args and a.name not in params:
                parts.append(a.name)
                continue
            self._gk_simple = False
            if any(_mentions_var(x, None) for x in e.args):
                return None
            return self._quiet_ground(e)
        self._gk_simple = True
        return f"{e.name}({','.join(parts)})" if parts else e.name

    def _simple_target(self, a: ast.Expr) -> str | None:
        """The key of a target argument of integers and atoms (``t(3)``, ``home``), as
        grounding names it; ``None`` for anything else (a variable, a parameter, a term).
        """
        if not isinstance(a, ast.Call) or (not a.args and a.name in self.t.params):
            return None
        if not a.args:
            return a.name
        g = self._ground_key(a)
        return g if self._gk_simple else None

    def _quiet_ground(self, e: ast.Call) -> str | None:
        with self.rep.quiet():  # what is wrong with the arguments was reported by _arg()
            args = self.ground_args(e.args, "x")
        return None if args is None else str(Term(e.name, args))

    def _arg(self, a: ast.Expr, scope: frozenset[str], *, terms: bool = False) -> bool:
        """Check one argument of a variable, predicate, task or target term.

        ``terms``: an argument of a task, where a compound argument that is not a
        target is a plain term (``kuka(gripper(open))``) matched against the heads.
        """
        t = self.t
        if isinstance(a, ast.Var):
            if a.name not in scope:
                self._unbound(a)
                return False
            self._used_vars.add(a.name)
            return True
        if isinstance(a, ast.Num):
            if isinstance(a.value, float):
                self.error(
                    "E302", f"an argument must be an integer or an atom, got {a.value:g}", a.span
                )
                return False
            return True
        if isinstance(a, ast.Call) and not a.args:
            if a.name in t.params:
                self.used_params.add(a.name)
                self._ref(_new_ref(RefRecord, ("param", a.name, 0, a.name_span, None)))
                return True
            if (a.name, 0) in t.var_types:
                self.error(
                    "E302",
                    f"variable '{a.name}' cannot be an argument (arguments are integers, atoms, "
                    "targets or upper-case variables)",
                    a.span,
                )
                return False
            if (a.name, 0) in t.target_families:
                self._ref(_new_ref(RefRecord, ("target", a.name, 0, a.name_span, a.name)))
            return True
        if isinstance(a, ast.Call):
            if terms and a.name not in self._target_names:
                return all([self._arg(x, scope, terms=True) for x in a.args])
            return self._target_term(a, scope)
        if isinstance(a, ast.Arith | ast.Neg):
            ok = True
            for sub in (a.left, a.right) if isinstance(a, ast.Arith) else (a.operand,):
                ty = self._type(sub, scope)
                if ty and ty not in ("number", "any"):
                    self.error(
                        "E302",
                        f"arithmetic needs numbers, but {_describe(sub)} is {_article(ty)}",
                        sub.span,
                    )
                    ok = False
            return ok
        self.error(
            "E302",
            "an argument must be an integer, an atom, a target or an upper-case variable, "
            f"not {_describe(a)}",
            a.span,
        )
        return False

    def _target_term(self, a: ast.Call, scope: frozenset[str]) -> bool:
        t = self.t
        arity = len(a.args)
        key = (a.name, arity)
        if key in t.target_families:
            ok = all(self._arg(x, scope) for x in a.args)
            g = self._ground_key(a) if ok else None
            self._ref(_new_ref(RefRecord, ("target", a.name, arity, a.name_span, g)))
            return ok
        others = sorted(self._arities("target", a.name))
        if others:
            self.error(
                "E301", f"target '{a.name}' takes {_nargs(others[0])}, got {arity}", a.span
            )
            return False
        self.error(
            "E202",
            f"undefined target '{print_expr(a)}'; declare it with "
            f"'target {a.name}(...) at (x, y, z) radius r'" + self._suggest_kind("target", a.name),
            a.name_span,
        )
        return False

    def _target_arg(self, a: ast.Expr, scope: frozenset[str], builtin: str) -> None:
        if isinstance(a, ast.Var):
            if a.name not in scope:
                self._unbound(a)
            else:
                self._used_vars.add(a.name)
            return
        if isinstance(a, ast.Call):
            if not a.args and (a.name, 0) not in self.t.target_families:
                self.error(
                    "E202",
                    f"undefined target '{a.name}' in {builtin}(...); declare it with "
                    f"'target {a.name} at (x, y, z) radius r'"
                    + self._suggest_kind("target", a.name),
                    a.name_span,
                )
                return
            if not a.args:
                self._ref(_new_ref(RefRecord, ("target", a.name, 0, a.name_span, a.name)))
                return
            self._target_term(a, scope)
            return
        self.error("E302", f"{builtin}(...) takes a target, not {_describe(a)}", a.span)

    # --- declarations --------------------------------------------------------------

    def _head(self, head: ast.Call) -> frozenset[str]:
        """The variables a clause's head binds (its pattern was checked by :meth:`_clauses`)."""
        names: list[str] = []
        stack: list[ast.Expr] = list(head.args)
        while stack:
            a = stack.pop()
            if isinstance(a, ast.Var) and a.name != ANON:
                names.append(a.name)
            elif isinstance(a, ast.Call):
                stack.extend(a.args)
        return frozenset(names)

    # --- 1b. clauses: head patterns and the first-match rule ----------------------

    def _clauses(self) -> None:
        """Head patterns of every clause; ``E206`` for a repeated head, ``W606`` for a shadowed one.

        Clauses of one task are tried in source order and the first whose head
        matches wins (Prolog's rule), so a specific clause must come before a
        general one. A clause whose head an earlier clause's head subsumes can
        never be chosen: ``W606``; a clause with the same head as an earlier one
        (up to renaming variables) is a duplicate: ``E206``.
        """
        t = self.t
        for clauses in t.tasks.values():
            if len(clauses) == 1:  # nothing to compare it with: no index to build
                only = clauses[0]
                pats1 = self._head_pattern(only)
                if pats1 is not None:
                    t.patterns[id(only)] = pats1
                self._kept.add(id(only))
                continue
            kept: list[ast.SchemaDecl | ast.BehaviorDecl] = []
            index = ClauseIndex()  # the kept clauses that have patterns
            for d in clauses:
                pats = self._head_pattern(d)
                if pats is None:
                    kept.append(d)
                    continue
                dup = False
                for pos in index.candidates(pats[0] if pats else None):
                    op = index.patterns[pos]
                    if not subsumes(op, pats):
                        continue
                    other = index.clauses[pos]
                    first = other.head.span
                    kind = "schema" if isinstance(other, ast.SchemaDecl) else "behavior"
                    if subsumes(pats, op):
                        self.error(
                            "E206",
                            f"duplicate task '{print_expr(d.head)}': {kind} "
                            f"'{print_expr(other.head)}' (at {first.file}:{first.line}:"
                            f"{first.column}) already defines it; rename or remove one",
                            d.head.name_span,
                            [("first defined here", first)],
                        )
                        dup = True
                    elif id(d) not in t.shadowed:
                        t.shadowed.add(id(d))
                        self.warn(
                            "W606",
                            f"clause '{print_expr(d.head)}' can never be chosen: the earlier "
                            f"{kind} '{print_expr(other.head)}' (at {first.file}:{first.line}:"
                            f"{first.column}) matches every term it matches, and the first "
                            "matching clause wins; put the specific clause first",
                            d.head.name_span,
                            [("chosen instead", first)],
                        )
                    break
                if not dup:
                    t.patterns[id(d)] = pats
                    kept.append(d)
                    index.add(pats, d)
            clauses[:] = kept
            self._kept.update(id(c) for c in kept)

    def _head_pattern(self, d: ast.SchemaDecl | ast.BehaviorDecl) -> tuple[Pattern, ...] | None:
        """The argument patterns of a clause's head (``None`` after reporting a bad argument)."""
        seen: set[str] = set()
        bad = [False]
        out = [self._pattern(a, d, seen, bad) for a in d.head.args]
        if bad[0] or any(p is None for p in out):
            return None
        return tuple(p for p in out if p is not None)

    def _pattern(
        self, a: ast.Expr, d: ast.SchemaDecl | ast.BehaviorDecl, seen: set[str], bad: list[bool]
    ) -> Pattern | None:
        """The pattern of one head argument of clause ``d`` (``bad[0]`` set on a repeated
        variable).

        (A method, not a recursive closure: a closure that calls itself is a reference
        cycle that holds the checker until the cyclic GC runs.)
        """
        if isinstance(a, ast.Var):
            if a.name != ANON:
                if a.name in seen:
                    self.error(
                        "E206",
                        f"variable '{a.name}' appears twice in the head of {_clause(d)}; "
                        "use '_' for an argument you do not need",
                        a.span,
                    )
                    bad[0] = True
                seen.add(a.name)
            return Hole(a.name)
        if isinstance(a, ast.Num) and isinstance(a.value, int):
            return a.value
        if isinstance(a, ast.Call) and not a.args:
            if a.name not in self.t.params:
                return a.name
            self.used_params.add(a.name)
            self._ref(_new_ref(RefRecord, ("param", a.name, 0, a.name_span, None)))
            v = self.t.params[a.name]
            if math.isfinite(v) and v == int(v):
                return int(v)
            self.error(
                "E302",
                f"parameter '{a.name}' = {_num(v)} is not an integer, so it cannot be a head "
                "argument",
                a.span,
            )
            return None
        if isinstance(a, ast.Call):
            parts = [self._pattern(x, d, seen, bad) for x in a.args]
            if any(p is None for p in parts):
                return None
            return PTerm(a.name, tuple(p for p in parts if p is not None))
        self.error(
            "E302",
            "a head argument must be an upper-case variable, an integer, an atom or a "
            f"compound term of these, not {_describe(a)}",
            a.span,
        )
        return None

    def _unused_head_vars(self, head: ast.Call, scope: frozenset[str]) -> None:
        for a in head.args:
            if (
                isinstance(a, ast.Var)
                and a.name in scope
                and a.name not in self._used_vars
                and not a.name.startswith("_")
            ):
                self.warn(
                    "W604",
                    f"variable '{a.name}' is never used in '{print_expr(head)}'; use it or "
                    "write an atom or '_'-prefixed name",
                    a.span,
                )

    def _task_ref(self, call: ast.Call, scope: frozenset[str], src: Key | None) -> None:
        t = self.t
        arity = len(call.args)
        key = (call.name, arity)
        if src is not None:
            self._listed_names.add(call.name)
        for a in call.args:
            if not (isinstance(a, ast.Num) and type(a.value) is int):  # _arg accepts those
                self._arg(a, scope, terms=True)
        if key in t.tasks:
            kind = "schema" if isinstance(t.tasks[key][0], ast.SchemaDecl) else "behavior"
            g = self._ground_key(call) if len(t.tasks[key]) > 1 else None
            self._ref(_new_ref(RefRecord, (kind, call.name, arity, call.name_span, g)))
            if src is not None:
                self._task_edges.setdefault(src, []).append((key, call.span))
            return
        others = sorted(self._arities("task", call.name))
        if others:
            self.error(
                "E301", f"task '{call.name}' takes {_nargs(others[0])}, got {arity}", call.span
            )
            return
        self.error(
            "E201",
            f"undefined task '{print_expr(call)}': no schema or behavior is named '{call.name}'"
            + self._suggest_kind("task", call.name),
            call.name_span,
        )

    def _check_decl(self, d: ast.Decl) -> None:
        self.dispatch("check_", d)

    def check_DefineDecl(self, d: ast.DefineDecl) -> None:
        """Pass 2: check a ``DefineDecl``."""
        scope = frozenset(p.name for p in d.params)
        self._used_vars = set()
        self._type(d.body, scope)
        for p in d.params:
            if p.name not in self._used_vars and not p.name.startswith("_"):
                self.warn("W604", f"parameter '{p.name}' of '{d.name.name}' is never used", p.span)

    def check_SchemaDecl(self, d: ast.SchemaDecl) -> None:
        """Pass 2: check a ``SchemaDecl``."""
        key = (d.head.name, len(d.head.args))
        if id(d) not in self._kept:  # a duplicate clause (E206)
            return
        scope = self._head(d.head)
        self._used_vars = set()
        self._task_edges.setdefault(key, [])
        for en in d.entries:
            sub_scope = scope
            sub = en
            if isinstance(en, ast.ForEach):
                self._range(en.range, scope, "'for'")
                if en.var.name in scope:
                    self.error(
                        "E206", f"variable '{en.var.name}' is already bound here", en.var.span
                    )
                sub_scope = scope | {en.var.name}
                sub = en.subtask
            assert isinstance(sub, ast.Subtask)
            self._task_ref(sub.task, sub_scope, key)
            self._expect_cond(sub.releaser, sub_scope, "a releaser")
            if sub.weight is not None:
                self.expect(sub.weight, sub_scope, "number", "an edge weight")
                if isinstance(sub.weight, ast.Num):  # fold_number of a number, no error
                    w: float | None = _float(sub.weight.value)
                elif _mentions_var(sub.weight, None):
                    w = None
                else:
                    with self.rep.quiet():  # type errors were reported by expect()
                        w = self.fold_number(sub.weight, "an edge weight")
                if w is not None and not (math.isfinite(w) and w >= 0):
                    self.error(
                        "E505",
                        f"edge weight {w:g} must be a finite number >= 0 (default 1)",
                        sub.weight.span,
                    )
        self._expect_cond(d.postcondition, scope, "a postcondition")
        self._unused_head_vars(d.head, scope)

    def check_BehaviorDecl(self, d: ast.BehaviorDecl) -> None:
        """Pass 2: check a ``BehaviorDecl``."""
        t = self.t
        if id(d) not in self._kept:  # a duplicate clause (E206)
            return
        scope = self._head(d.head)
        self._used_vars = set()
        if d.plugin:
            self._plugin_behavior(d, scope)
            return
        if d.target is not None:
            self._target_arg(d.target, scope, d.primitive)
        elif Primitive(d.primitive).needs_target:
            self.error(
                "E303",
                f"'{d.primitive}' needs a target: write 'behavior {print_expr(d.head)} "
                f"{d.primitive} TARGET on RESOURCE'",
                d.primitive_span,
            )
        for r in d.resources:
            if r.name in t.resources:
                self._ref(_new_ref(RefRecord, ("resource", r.name, 0, r.span, None)))
            else:
                self.error(
                    "E204",
                    f"undefined resource '{r.name}'; declare it with 'resource {r.name}'"
                    + self._suggest_kind("resource", r.name),
                    r.span,
                )
        if Primitive(d.primitive).moves and not d.resources:
            self.error(
                "E304",
                f"behavior '{print_expr(d.head)}' moves the robot ({d.primitive}) but uses no "
                "resource, so nothing arbitrates it (Eq. 2); add 'on arm' (and 'resource arm')",
                d.head.span,
            )
        if d.until is not None:
            self._expect_cond(d.until, scope, "a completion condition ('until')")
        for ef in d.effects:
            self._effect(ef, scope)
        # a behavior's arguments name its instances (monitorTapping(3)), so an
        # argument it does not use is fine: no W604 here

    def _plugin_behavior(self, d: ast.BehaviorDecl, scope: frozenset[str]) -> None:
        """Pass 2 for a behavior whose primitive is a plugin's: arity, kinds, resources, effects."""
        t = self.t
        prim = self.plugin(d.primitive, d.primitive_span)
        for r in d.resources:
            if r.name in t.resources:
                self._ref(_new_ref(RefRecord, ("resource", r.name, 0, r.span, None)))
            else:
                self.error("E204", f"undefined resource '{r.name}'; declare it with 'resource "
                           f"{r.name}'" + self._suggest_kind("resource", r.name), r.span)
        if d.until is not None:
            self._expect_cond(d.until, scope, "a completion condition ('until')")
        for ef in d.effects:
            self._effect(ef, scope)
        if prim is None:
            return
        sig = prim.signature
        self._ref(_new_ref(RefRecord, ("plugin", sig.name, len(sig.args), d.primitive_span, None)))
        if len(d.args) != len(sig.args):
            self.error("E301", f"'{sig.name}' takes {_nargs(len(sig.args))} "
                       f"({sig.usage()}), got {len(d.args)}",
                       d.args[len(sig.args)].span if len(d.args) > len(sig.args) and sig.args
                       else d.primitive_span)
        for a, spec in zip(d.args, sig.args, strict=False):
            what = f"argument '{spec.name}' of {sig.name}(...)"
            if spec.kind == "target":
                self._target_arg(a, scope, sig.name)
            elif spec.kind == "number":
                self.expect(a, scope, "number", what)
            elif isinstance(a, ast.Num | ast.Bool):
                self.error("E302", f"{what} must be an atom, not {_describe(a)}", a.span)
            else:
                self.expect(a, scope, "atom", what)
        for res in sig.resources:
            if res not in t.resources:
                self.error("E204", f"plugin primitive '{sig.name}' needs resource '{res}'; "
                           f"declare it with 'resource {res}'", d.primitive_span)
        if sig.moves and not d.resources and not sig.resources:
            self.error(
                "E304",
                f"behavior '{print_expr(d.head)}' moves the robot ({sig.name}) but uses no "
                "resource, so nothing arbitrates it (Eq. 2); add 'on arm' (and 'resource arm')",
                d.head.span,
            )
        for w in sig.effects:
            self._declared_write(f"plugin primitive '{sig.name}'", w.name, w.type,
                                 d.primitive_span)

    def check_RootDecl(self, d: ast.RootDecl) -> None:
        """Pass 2: check a ``RootDecl``."""
        # a variable among the arguments is reported as unbound by _task_ref
        self._task_ref(d.term, frozenset(), None)

    def _effect(self, ef: ast.Effect, scope: frozenset[str]) -> None:
        t = self.t
        key = (ef.target.name, ef.target.arity)
        if key not in t.var_types:
            others = sorted(self._arities("variable", ef.target.name))
            if others:
                self.error(
                    "E301",
                    f"variable '{ef.target.name}' takes {_nargs(others[0])}, got {ef.target.arity}",
                    ef.target.span,
                )
            else:
                self.error(
                    "E203",
                    f"effect on undeclared variable '{print_expr(ef.target)}'; declare it with "
                    f"'var {ef.target.name}{'(...)' if ef.target.args else ''} = ...'"
                    + self._suggest_kind("variable", ef.target.name),
                    ef.target.name_span,
                )
            return
        g = self._args(ef.target, scope)
        self._ref(_new_ref(
            RefRecord, ("variable", ef.target.name, ef.target.arity, ef.target.name_span, g)))
        want = t.var_types[key]
        if not _is_constant(ef.value):
            self.error(
                "E305",
                f"the value of an effect must be a constant (true/false, a number, an atom, a "
                f"parameter or a head variable), not {_describe(ef.value)}",
                ef.value.span,
            )
            return
        ty = self._type(ef.value, scope)
        if ty is not None and ty not in ("any", want):
            self.error(
                "E302",
                f"'{print_expr(ef.target)}' is {_article(want)} variable, but the effect assigns "
                f"{_article(ty)} ({print_expr(ef.value)})",
                ef.value.span,
            )

    # --- 4. termination ------------------------------------------------------------

    def _termination(self) -> None:
        edges = self._task_edges
        succ = {k: [e for e, _ in es] for k, es in edges.items()}
        none: list[Key] = []
        for comp in cyclic_components(list(edges), lambda k: succ.get(k, none)):
            cycle = [*comp, comp[0]]
            path = " -> ".join(show_key(k) for k in cycle)
            nxt = comp[1] if len(comp) > 1 else comp[0]
            span = next((s for e, s in edges[comp[0]] if e == nxt), None)
            if span is None:  # pragma: no cover - the edge exists by construction
                span = self.t.tasks[comp[0]][0].head.span
            self.error(
                "E306",
                f"expansion never terminates: the schemas are recursive ({path}); the working "
                "memory allocates every subtask down to behaviors, so a task may not list itself, "
                "directly or indirectly",
                span,
            )

    # --- 5. root -------------------------------------------------------------------

    def _find_root(self, decls: Sequence[ast.Decl]) -> None:
        t = self.t
        if t.root is not None:
            call = t.root.term
            key = (call.name, call.arity)
            if key not in t.tasks:
                return  # reported by _check_decl
            args = self.ground_args(call.args, f"root '{call.name}'")
            if args is not None:
                self.root_term = Term(call.name, args)
            # the root is always reached: its parameters are used
            self.decl_params |= {n for n, _a in _calls(call) if n in t.params}
            return
        listed = {k for edges in self._task_edges.values() for k, _ in edges}
        listed_names = {k[0] for k in listed} | self._listed_names
        candidates: list[ast.SchemaDecl] = []
        for d in decls:
            if isinstance(d, ast.SchemaDecl):
                key = (d.head.name, d.head.arity)
                if d.head.name not in listed_names and d in t.tasks.get(key, []):
                    candidates.append(d)
        if not candidates:
            first = next(d for d in decls if isinstance(d, ast.SchemaDecl))
            self.error(
                "E208",
                "no root task: every schema is listed as a subtask of another; "
                "add 'root NAME' to say where the working memory starts",
                first.head.span,
            )
            return
        if len(candidates) > 1:
            names = ", ".join(print_expr(c.head) for c in candidates[:8])
            if len(candidates) > 8:
                names += f", and {len(candidates) - 8} more"
            self.error(
                "E209",
                f"several schemas could be the root ({names}): none lists the others; "
                f"add 'root {candidates[0].head.name}' (or list them under one schema)",
                candidates[1].head.span,
                [(f"candidate '{print_expr(c.head)}'", c.head.span) for c in candidates[:8]],
            )
            return
        head = candidates[0].head
        if any(isinstance(a, ast.Var) for a in head.args):
            self.error(
                "E208",
                f"the top schema '{print_expr(head)}' has parameters, so it cannot be the root by "
                f"itself; add 'root {head.name}(...)' with constant arguments",
                head.span,
            )
            return
        args = self.ground_args(head.args, "the root")
        if args is not None:
            self.root_term = Term(head.name, args)

    # --- 6. robot and parameters ---------------------------------------------------

    def _robot(self) -> None:
        t = self.t
        if t.robot is None:
            return
        name = t.robot.name.name
        if t.robot.file:
            info: RobotInfo | None = robot_file_info(robot_file_path(name, t.robot.span.file))
        else:
            info = robot_info(name)
        if info is None:
            known = known_robots()
            listing = (
                f"known robots: {', '.join(known)}"
                if known
                else "no robot configurations are installed (hrcdsl/robots/*.toml)"
            )
            self.error(
                "E207",
                f"unknown robot '{name}'; {listing}" + _suggest(name, known),
                t.robot.name.span,
            )
            return
        if info.problem is not None:
            self.error("E207", f"robot '{name}': {info.problem}", t.robot.name.span)
            return
        if info.workspace is None:
            self.warn(
                "W605",
                f"robot '{name}' has no [workspace] table in "
                f"{name if t.robot.file else f'robots/{name}.toml'}, so target "
                "reachability is not checked",
                t.robot.name.span,
            )
            return
        t.workspace = info.workspace
        points = {key: tuple(float(v) for v in td.position[:3]) for key, td in t.targets.items()}
        pruner = NearPaths(info.workspace, list(points.values()))
        for key, why in info.workspace.unreachable_targets(points, pruner):
            p = points[key]
            if why is not None:
                decl = t.target_decls[key]
                self.error(
                    "E504",
                    f"target {key} at ({p[0]:g}, {p[1]:g}, {p[2]:g}) {why} ({name}); "
                    "move the target or choose another robot",
                    decl.span,
                )

    def _param_ranges(self) -> None:
        t = self.t
        if t.balance is not None and not (0.0 <= t.balance_value <= 1.0):
            self.error(
                "E501",
                f"balance (m_h of Eq. 3) is {t.balance_value:g} but must lie in [0, 1] "
                "(0: accessibility only, 1: human guidance only)",
                t.balance.value.span,
            )
        lam = t.params.get("lambda")
        if lam is not None and not (0.0 <= lam < 1.0):
            self.error(
                "E501",
                f"param lambda (λ of Eq. 5) is {lam:g} but must lie in [0, 1)",
                t.param_decls["lambda"].value.span,
            )
        dmax = t.params.get("d_max")
        if dmax is not None and not (dmax > 0):
            self.error(
                "E501",
                f"param d_max (d_MAX of Eq. 4, m) is {dmax:g} but must be positive",
                t.param_decls["d_max"].value.span,
            )

    def final_params(self) -> dict[str, float]:
        """Parameters for the :class:`~hrcdsl.ltm.Program`: the file's plus defaults."""
        out = dict(self.t.params)
        out.setdefault("lambda", DEFAULT_LAMBDA)
        if "d_max" not in out:
            ws = self.t.workspace
            out["d_max"] = ws.d_max if ws is not None and ws.d_max is not None else 1.0
        return out


# --- helpers --------------------------------------------------------------------------


def _calls(e: ast.Expr) -> list[Key]:
    out: list[Key] = []
    stack: list[object] = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, ast.Call):
            out.append((x.name, x.arity))
        stack.extend(ast.children(x))
    return out


def _mentions_var(e: ast.Expr, names: frozenset[str] | None) -> bool:
    stack: list[object] = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, ast.Var) and (names is None or x.name in names):
            return True
        if isinstance(x, ast.Quant) and names is None:
            return True
        stack.extend(ast.children(x))
    return False


def _simple_term(e: ast.Call) -> Term:
    """The ground term of a call whose arguments are integers, atoms and terms of these
    (``near(t(3))``), as :meth:`Checker._args` accepted them.
    """
    return Term(e.name, tuple([
        cast(int, a.value) if isinstance(a, ast.Num)
        else _simple_term(a) if isinstance(a, ast.Call) and a.args
        else cast(ast.Call, a).name
        for a in e.args
    ]))


def _clause(d: ast.SchemaDecl | ast.BehaviorDecl) -> str:
    """``schema 'name'`` or ``behavior 'name'``, for a message about a clause."""
    return f"{'schema' if isinstance(d, ast.SchemaDecl) else 'behavior'} '{d.head.name}'"


def _is_constant(e: ast.Expr) -> bool:
    if isinstance(e, ast.Num | ast.Bool | ast.Var):
        return True
    if isinstance(e, ast.Call):
        return not e.args
    if isinstance(e, ast.Neg):
        return _is_constant(e.operand)
    if isinstance(e, ast.Arith):
        return _is_constant(e.left) and _is_constant(e.right)
    return False


def _suggest(name: str, candidates: Iterable[str]) -> str:
    """A suggestion among a few names (parameters so far, robots): scored in full."""
    close = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.75)
    return did_you_mean(close[0] if close else None)


def _index_expr(i: ast.Expr | ast.Range) -> ast.Expr:
    """An index as an expression for printing (a range ``a..b`` shown by its bounds' call)."""
    if isinstance(i, ast.Range):
        return ast.Call(f"{print_expr(i.lo)}..{print_expr(i.hi)}")
    return i


def _float(v: int | float) -> float:
    """``float(v)``; an integer too large for a float is infinite (reported as non-finite)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def _num(v: float) -> str:
    """A number for a message: ``2.5``, ``1e+308``; abbreviated when very long."""
    text = f"{v:g}"
    return text if len(text) <= 24 else text[:21] + "..."


def _article(ty: str) -> str:
    return {"bool": "a bool", "number": "a number", "atom": "an atom", "term": "a term"}.get(ty, ty)


def _nargs(n: int) -> str:
    return f"{n} argument" + ("" if n == 1 else "s")


def _describe(e: ast.Expr) -> str:
    text = print_expr(e)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"'{text}'"

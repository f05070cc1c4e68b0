"""The compiler: checked declarations -> a :class:`~hrcdsl.ltm.SchemaLibrary`.

:class:`CompiledLibrary` instantiates a schema or behavior for a ground term
on demand (matching the term against the clause heads and substituting the
arguments), caching every instance. Grounding an expression

* expands quantifiers ``all/any I in a..b`` into ``And``/``Or``;
* folds parameters to ``Const``;
* turns declared variables into ``Ref("tapped(3)", "bool")``;
* turns derived predicates into ``Ref("near(hole(2))", ...)`` whose defining
  condition :meth:`CompiledLibrary.derived` returns;
* turns the built-ins into robot-fact refs: ``reached(T)`` and ``inside(T)``
  (bool), ``distance(T)`` (number, m).

Each ground expression becomes a :class:`~hrcdsl.ltm.Condition`, i.e. one
compiled Python function (not a tree walked every tick).

A condition without variables (the releasers and postconditions of a schema whose
head has no arguments, ``tool == tap and not done(3)``) is grounded by the checker's
type walk already (:class:`PreGround`); the library takes that expression instead
of walking the condition a second time.

At check time :func:`expand` instantiates the whole tree from the root, so
every ground problem (an undeclared ``hole(6)``, an index outside
``tapped(1..5)``) is a diagnostic before anything runs, and computes the
usage warnings. At run time the instantiation depth is capped
(:data:`MAX_EXPANSION_DEPTH`) as a second line of defence against
non-terminating expansion.
"""

from __future__ import annotations

import functools
import math
import re
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from hrcdsl.diagnostics import Diagnostic, Severity, Span, fast_frozen_init
from hrcdsl.errors import ProgramError
from hrcdsl.lang import ast
from hrcdsl.lang.parser import gc_paused
from hrcdsl.lang.printer import Template, format_value, print_expr, render, template
from hrcdsl.lang.report import abbreviate_numbers
from hrcdsl.lang.tables import (
    BUILTINS,
    KNOWN_PARAMS,
    ClauseIndex,
    GVal,
    Key,
    Resolution,
    Tables,
    TaskDecl,
    match,
    resolve,
    show_key,
)
from hrcdsl.ltm import (
    And,
    AnyPrimitive,
    Arith,
    BehaviorSpec,
    Compare,
    Condition,
    Const,
    Effect,
    Expr,
    Not,
    Or,
    PluginPrimitive,
    Primitive,
    Ref,
    Subtask,
    TaskInstance,
    Term,
    Value,
    VarType,
    expr_deps,
)
from hrcdsl.plugins.api import Writes

MAX_EXPANSION_DEPTH = 256
"""Deepest task nesting the library instantiates (root = 0)."""
MAX_INSTANCES = 1_000_000
"""Most task instances one check expands."""
MAX_CONDITION_SIZE = 200_000
"""Most nodes in one ground condition (quantifier expansion)."""


class GroundError(ProgramError):
    """A problem found while grounding (carries one diagnostic)."""

    def __init__(self, diag: Diagnostic) -> None:
        super().__init__(
            f"{diag.span.file}:{diag.span.line}:{diag.span.column}: {diag.message}", (diag,)
        )
        self.diag = diag


def _fail(code: str, msg: str, span: Span) -> GroundError:
    return GroundError(Diagnostic(code, Severity.ERROR, abbreviate_numbers(msg), span))


_KEY_TOKEN = re.compile(r"\s*(?:(-?\d+)|([A-Za-z_][A-Za-z0-9_]*)|(.))")


def parse_key(key: str) -> Term | int | str | None:
    """Parse a canonical key such as ``near(hole(2))`` back into a term (``None`` if malformed)."""
    if len(key) > 10_000:
        return None
    toks: list[tuple[str, str]] = []
    for m in _KEY_TOKEN.finditer(key):
        if m.group(1) is not None:
            toks.append(("int", m.group(1)))
        elif m.group(2) is not None:
            toks.append(("name", m.group(2)))
        elif m.group(3) is not None and m.group(3).strip():
            toks.append(("p", m.group(3)))
    out, pos = _key_value(toks, 0)
    return out if pos == len(toks) else None


def _key_value(toks: list[tuple[str, str]], pos: int) -> tuple[Term | int | str | None, int]:
    """The value starting at token ``pos`` of a key, and the position after it.

    (A module function, not a closure over ``pos``: a recursive closure is a reference
    cycle, garbage only the cyclic GC frees, made on every call.)
    """
    if pos >= len(toks):
        return None, pos
    kind, text = toks[pos]
    pos += 1
    if kind == "int":
        return int(text), pos
    if kind != "name":
        return None, pos
    if pos < len(toks) and toks[pos] == ("p", "("):
        pos += 1
        args: list[GVal] = []
        while True:
            v, pos = _key_value(toks, pos)
            if v is None:
                return None, pos
            args.append(v)
            if pos < len(toks) and toks[pos] == ("p", ","):
                pos += 1
                continue
            if pos < len(toks) and toks[pos] == ("p", ")"):
                pos += 1
                return Term(text, tuple(args)), pos
            return None, pos
    return text, pos


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class _GCond:
    """A grounded condition not yet compiled.

    Its text, printed when it is compiled, is ``text`` when ``src`` is ``None``, else
    ``print_expr(src, env)`` (rendered from ``src``'s template, :meth:`CompiledLibrary._compile`).
    """

    expr: Expr
    src: ast.Expr | None
    env: Mapping[str, GVal]
    span: Span | None
    text: str = ""
    deps: tuple[str, ...] | None = None
    """The world keys ``expr`` reads, in grounding order, repeats kept (``None``: not
    recorded; :func:`~hrcdsl.ltm.expr_deps` gives them)."""


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class PreGround:
    """A condition the checker's type walk already grounded (:class:`~hrcdsl.lang.checker.Checker`).

    Built only for an expression without variables or quantifiers whose every name resolved
    without a ground error, so its ground expression is the same under every head binding;
    :meth:`CompiledLibrary._cond` takes it instead of grounding ``src`` again (one walk, not
    two). What grounding would also have done is kept beside it: the parameters it reads
    (for W601) and the derived predicates it names, grounded by the library in this order.
    """

    src: ast.Expr
    expr: Expr
    reads: tuple[str, ...]
    """The world keys ``expr`` reads (its :attr:`_GCond.deps`)."""
    params: tuple[str, ...]
    derived: tuple[tuple[str, Term], ...]
    """``(key, term)`` of each derived predicate named, in grounding order."""


@fast_frozen_init
@dataclass(frozen=True, slots=True)
class _GInst:
    """A grounded instance: what :meth:`CompiledLibrary.instantiate` compiles."""

    term: Term
    span: Span
    subtasks: tuple[tuple[Term, _GCond, float, Span], ...]
    post: _GCond | None
    behavior: (
        tuple[AnyPrimitive, Term | None, tuple[str, ...], _GCond | None, tuple[Effect, ...],
              tuple[Value | Term, ...]] | None
    )
    clause: int = 0
    """``id()`` of the clause chosen (for the per-clause W602)."""


@dataclass
class CompiledLibrary:
    """The schema library of a checked program (implements :class:`~hrcdsl.ltm.SchemaLibrary`).

    Two stages per task term, both cached: *grounding* (match a clause,
    substitute, expand quantifiers, fold parameters, resolve every key -- the
    check-time expansion does this for the whole tree, reporting any error)
    and *compiling* (one :class:`~hrcdsl.ltm.Condition`, i.e. one Python
    function, per releaser/postcondition), done by :meth:`instantiate`.
    """

    tables: Tables = field(repr=False)
    _ground: dict[Term, _GInst] = field(default_factory=dict, repr=False)
    _instances: dict[Term, TaskInstance] = field(default_factory=dict, repr=False)
    _depth: dict[Term, int] = field(default_factory=dict, repr=False)
    _derived_ground: dict[str, _GCond | None] = field(default_factory=dict, repr=False)
    _derived: dict[str, Condition] = field(default_factory=dict, repr=False)
    _conditions: dict[tuple[str, Span | None], list[Condition]] = field(
        default_factory=dict, repr=False
    )
    _templates: dict[int, tuple[ast.Expr, Template]] = field(default_factory=dict, repr=False)
    _budget: int = field(default=MAX_CONDITION_SIZE, repr=False)
    _define_names: frozenset[str] | None = field(default=None, repr=False)
    _clauses: dict[Key, ClauseIndex] = field(default_factory=dict, repr=False)
    _reads: list[str] = field(default_factory=list, repr=False)
    """The world keys the condition being grounded reads so far (its :attr:`_GCond.deps`)."""
    used_params: set[str] = field(default_factory=set, repr=False)
    """Parameters the grounded conditions and arguments read (for W601)."""
    pre_ground: Mapping[int, PreGround] = field(default_factory=dict, repr=False)
    """``id(expr)`` -> the condition the checker grounded already (:attr:`Checker.pre_ground`)."""

    # --- SchemaLibrary ----------------------------------------------------------------

    def instantiate(self, term: Term) -> TaskInstance:
        """The instance of ``term``; ``KeyError`` when no schema or behavior matches it.

        Raises :class:`GroundError` (a :class:`~hrcdsl.errors.ProgramError`) when the
        expansion is deeper than :data:`MAX_EXPANSION_DEPTH`.
        """
        inst = self._instances.get(term)
        if inst is not None:
            return inst
        # the instance is a few dozen long-lived objects and no cycles: pausing the
        # cyclic GC keeps a tree's allocation (one call per task) from triggering full
        # passes over the whole program
        with gc_paused():
            return self._instantiate(term)

    def _instantiate(self, term: Term) -> TaskInstance:
        g = self.ground_instance(term)
        c = self._compile
        behavior = None
        if g.behavior is not None:
            prim, target, resources, completion, effects, args = g.behavior
            behavior = BehaviorSpec(
                prim, target, resources, None if completion is None else c(completion), effects,
                args,
            )
        inst = TaskInstance(
            term,
            tuple(Subtask(t, c(r), w, sp) for t, r, w, sp in g.subtasks),
            None if g.post is None else c(g.post),
            behavior,
            g.span,
        )
        self._instances[term] = inst
        return inst

    def derived(self, key: str) -> Condition | None:
        """The ground condition defining derived-predicate key ``key`` (``None`` if not derived)."""
        cond = self._derived.get(key)
        if cond is not None:
            return cond
        g = self.derived_ground(key)
        if g is None:
            return None
        cond = self._compile(g)
        self._derived[key] = cond
        return cond

    # --- grounding -------------------------------------------------------------------

    def ground_instance(self, term: Term) -> _GInst:
        """The grounded (not yet compiled) instance of ``term``; see :meth:`instantiate`."""
        g = self._ground.get(term)
        if g is not None:
            return g
        clause, env = self._match(term)
        depth = self._depth.setdefault(term, 0)
        if depth > MAX_EXPANSION_DEPTH:
            raise _fail(
                "E308",
                f"expansion deeper than {MAX_EXPANSION_DEPTH} levels at '{term}'",
                clause.head.span,
            )
        g = self._build(term, clause, env)
        below = depth + 1
        depths = self._depth
        for st in g.subtasks:
            if depths.setdefault(st[0], below) > below:  # one lookup for a new subtask
                depths[st[0]] = below
        self._ground[term] = g
        return g

    def derived_ground(self, key: str) -> _GCond | None:
        """The grounded body of derived-predicate key ``key`` (``None`` if not derived)."""
        if key in self._derived_ground:
            return self._derived_ground[key]
        names = self._define_names
        if names is None:
            names = self._define_names = frozenset(n for n, _a in self.tables.defines)
        if key.partition("(")[0] not in names:  # a variable or robot fact: no parse needed
            self._derived_ground[key] = None
            return None
        parsed = parse_key(key)
        if isinstance(parsed, str):
            parsed = Term(parsed)
        if not isinstance(parsed, Term):
            return None
        return self._ground_define(key, parsed)

    def _ground_define(self, key: str, parsed: Term) -> _GCond | None:
        """:meth:`derived_ground` of ``key``, the canonical key of term ``parsed``."""
        if key in self._derived_ground:
            return self._derived_ground[key]
        d = self.tables.defines.get((parsed.name, len(parsed.args)))
        if d is None:
            return None
        env: dict[str, GVal] = {p.name: a for p, a in zip(d.params, parsed.args, strict=True)}
        saved, reads = self._budget, self._reads
        self._budget = MAX_CONDITION_SIZE
        self._reads = []
        try:
            expr = self.ground(d.body, env)
            g = _GCond(expr, d.body, env, d.body.span, "", tuple(self._reads))
        finally:
            self._budget, self._reads = saved, reads
        self._derived_ground[key] = g
        return g

    def _compile(self, g: _GCond) -> Condition:
        if g.src is None:
            text = g.text
        else:  # print_expr(g.src, g.env), from the source expression's template
            tpl = self._templates.get(id(g.src))
            if tpl is None or tpl[0] is not g.src:
                tpl = self._templates[id(g.src)] = (g.src, template(g.src))
            text = render(tpl[1], g.env)
        # one Condition per (expression, text, span): looked up by text and span, the
        # expression compared only on a hit (hashing every expression tree cost more)
        same = self._conditions.get((text, g.span))
        if same is None:
            same = self._conditions[(text, g.span)] = []
        for c in same:
            if c.expr == g.expr:
                return c
        c = Condition(g.expr, text, g.span)
        same.append(c)
        return c

    # --- matching -------------------------------------------------------------------

    def _match(self, term: Term) -> tuple[TaskDecl, dict[str, GVal]]:
        """The first clause (in source order) whose head matches ``term``, and its bindings."""
        key = (term.name, len(term.args))
        index = self._clauses.get(key)
        if index is None:
            clauses = self.tables.tasks.get(key)
            if not clauses:
                raise KeyError(str(term))
            if len(clauses) == 1:  # one clause: nothing to choose, no index to build
                only = clauses[0]
                env: dict[str, GVal] = {}
                if not term.args or match(self.tables.patterns[id(only)], term.args, env):
                    return only, env
                raise KeyError(str(term))
            index = self._clauses[key] = ClauseIndex()
            patterns = self.tables.patterns
            for c in clauses:
                index.add(patterns[id(c)], c)
        first = term.args[0] if term.args else None
        if len(index.patterns) == 1:  # one clause: nothing to choose
            positions: Iterable[int] = (0,)
        elif isinstance(first, bool):  # not a GVal; matches like an int: try every clause
            positions = range(len(index.patterns))
        else:
            positions = index.candidates(first)
        for pos in positions:
            env = {}
            if match(index.patterns[pos], term.args, env):
                return index.clauses[pos], env
        raise KeyError(str(term))

    # --- building instances --------------------------------------------------------

    def _build(self, term: Term, clause: TaskDecl, env: dict[str, GVal]) -> _GInst:
        if isinstance(clause, ast.SchemaDecl):
            subtasks: list[tuple[Term, _GCond, float, Span]] = []
            for en in clause.entries:
                if isinstance(en, ast.ForEach):
                    lo, hi = self._range(en.range, env)
                    for i in range(lo, hi + 1):
                        subtasks.append(self._subtask(en.subtask, {**env, en.var.name: i}))
                else:
                    subtasks.append(self._subtask(en, env))
            post = self._cond(clause.postcondition, env)
            return _GInst(term, clause.head.span, tuple(subtasks), post, None, id(clause))
        return _GInst(term, clause.head.span, (), None, self._behavior(clause, env), id(clause))

    def _subtask(self, st: ast.Subtask, env: dict[str, GVal]) -> tuple[Term, _GCond, float, Span]:
        t = self.term(st.task, env)
        weight = 1.0
        if st.weight is not None:
            w = self._number(self.ground(st.weight, env), st.weight.span, "an edge weight")
            if not (math.isfinite(w) and w >= 0):
                raise _fail(
                    "E505", f"edge weight {w:g} must be a finite number >= 0", st.weight.span
                )
            weight = float(w)
        return (t, self._cond(st.releaser, env), weight, st.span)

    def _behavior(
        self, b: ast.BehaviorDecl, env: dict[str, GVal]
    ) -> tuple[AnyPrimitive, Term | None, tuple[str, ...], _GCond | None, tuple[Effect, ...],
              tuple[Value | Term, ...]]:
        if b.plugin:
            return self._plugin_behavior(b, env)
        target: Term | None = None
        if b.target is not None:
            target = self._target(b.target, env)
        completion: _GCond | None = None
        if b.until is not None:
            completion = self._cond(b.until, env)
        elif b.primitive == Primitive.REACH and target is not None:
            key = f"reached({target})"
            span = b.target.span if b.target is not None else b.span
            completion = _GCond(Ref(key, "bool"), None, {}, span, key, (key,))
        effects = self._effects(b, env)
        resources = tuple(r.name for r in b.resources)
        prim = _PRIMITIVES.get(b.primitive)
        if prim is None:  # pragma: no cover - the checker accepted the spelling
            prim = Primitive(b.primitive)
        return (prim, target, resources, completion, effects, ())

    def _plugin_behavior(
        self, b: ast.BehaviorDecl, env: dict[str, GVal]
    ) -> tuple[AnyPrimitive, Term | None, tuple[str, ...], _GCond | None, tuple[Effect, ...],
               tuple[Value | Term, ...]]:
        """A plugin primitive's behavior: ground arguments by kind, its resources first."""
        prim = self.tables.plugins[b.primitive]
        sig = prim.signature
        args: list[Value | Term] = []
        for a, spec in zip(b.args, sig.args, strict=True):
            if spec.kind == "target":
                args.append(self._target(a, env))
            elif spec.kind == "number":
                args.append(self._number(self.ground(a, env), a.span,
                                         f"argument '{spec.name}' of {sig.name}(...)"))
            else:
                v = self._constant(self.ground(a, env), a.span)
                if not isinstance(v, str) or isinstance(v, bool):
                    raise _fail("E302", f"argument '{spec.name}' of {sig.name}(...) must be an "
                                f"atom, not {format_value(v)}", a.span)
                args.append(v)
        ti = sig.target_index
        target = args[ti] if ti is not None else None
        assert target is None or isinstance(target, Term)
        completion = None if b.until is None else self._cond(b.until, env)
        resources = tuple(dict.fromkeys((*sig.resources, *(r.name for r in b.resources))))
        return (prim, target, resources, completion, self._effects(b, env), tuple(args))

    def _effects(self, b: ast.BehaviorDecl, env: dict[str, GVal]) -> tuple[Effect, ...]:
        effects: list[Effect] = []
        for ef in b.effects:
            key = self._var_key(ef.target, env)
            want = self.tables.variables[key].type
            v = self._constant(self.ground(ef.value, env), ef.value.span)
            if _vtype(v) != want:
                raise _fail(
                    "E302",
                    f"'{key}' is {_art(want)} variable, but the effect assigns {format_value(v)}",
                    ef.value.span,
                )
            effects.append(Effect(key, v))
        return tuple(effects)

    def _cond(self, e: ast.Expr, env: dict[str, GVal]) -> _GCond:
        self._budget = MAX_CONDITION_SIZE
        pre = self.pre_ground.get(id(e))
        if pre is not None and pre.src is e:
            try:  # the derived predicates it names, grounded in the walk's order
                for k, term in pre.derived:
                    if self._ground_define(k, term) is None:  # pragma: no cover - it exists
                        raise KeyError(k)
            except (GroundError, KeyError):
                pass  # the walk below fails there too, having done what it does before
            else:
                if pre.params:
                    self.used_params.update(pre.params)
                return _GCond(pre.expr, e, env, e.span, "", pre.reads)
        reads = self._reads = []
        return _GCond(self.ground(e, env), e, env, e.span, "", tuple(reads))

    def _spend(self, n: int, span: Span) -> None:
        """Charge ``n`` nodes to the grounding budget of the current condition."""
        self._budget -= n
        if self._budget < 0:
            self._budget = MAX_CONDITION_SIZE
            raise _fail(
                "E308",
                "condition too large after expanding quantifiers "
                f"(more than {MAX_CONDITION_SIZE} terms); use fewer or smaller ranges",
                span,
            )

    def _range(self, r: ast.Range, env: Mapping[str, GVal]) -> tuple[int, int]:
        lo = self._int(self.ground(r.lo, env), r.lo.span)
        hi = self._int(self.ground(r.hi, env), r.hi.span)
        if hi - lo + 1 > MAX_CONDITION_SIZE:
            raise _fail("E503", f"range {lo}..{hi} is too large", r.span)
        return lo, hi

    def _int(self, e: Expr, span: Span) -> int:
        if (
            isinstance(e, Const)
            and isinstance(e.value, int | float)
            and not isinstance(e.value, bool)
        ):
            v = e.value
            if math.isfinite(v) and v == int(v):
                return int(v)
        raise _fail("E503", "a range bound must be a constant integer", span)

    def _number(self, e: Expr, span: Span, what: str) -> float:
        if (
            isinstance(e, Const)
            and isinstance(e.value, int | float)
            and not isinstance(e.value, bool)
        ):
            return float(e.value)
        raise _fail("E302", f"{what} must be a constant number", span)

    def _constant(self, e: Expr, span: Span) -> Value:
        if isinstance(e, Const):
            return e.value
        raise _fail("E305", "the value of an effect must be a constant", span)

    def ground(self, e: ast.Expr, env: Mapping[str, GVal]) -> Expr:
        """The ground :mod:`hrcdsl.ltm` expression of ``e`` under ``env``."""
        rule = _GROUND.get(type(e))
        if rule is None:
            raise TypeError(f"not an expression: {e!r}")  # pragma: no cover
        return rule(self, e, env)

    def _checked(self, e: ast.Expr, env: Mapping[str, GVal], op: str) -> Expr:
        x = self.ground(e, env)
        if op not in ("==", "!=") and isinstance(x, Const) and not _is_num(x.value):
            raise _fail(
                "E302", f"'{op}' compares numbers, but this is {format_value(x.value)}", e.span
            )
        return x

    def _numeric(self, e: ast.Expr, env: Mapping[str, GVal], op: str) -> Expr:
        x = self.ground(e, env)
        if isinstance(x, Const) and not _is_num(x.value):
            raise _fail(
                "E302", f"'{op}' needs numbers, but this is {format_value(x.value)}", e.span
            )
        if isinstance(x, Ref) and x.type != "number":
            raise _fail("E302", f"'{op}' needs numbers, but '{x.key}' is {_art(x.type)}", e.span)
        return x

    def _call(self, e: ast.Call, env: Mapping[str, GVal]) -> Expr:
        t = self.tables
        arity = len(e.args)
        key: Key = (e.name, arity)
        what = resolve(t, e.name, arity)
        if what is Resolution.PARAM:
            self.used_params.add(e.name)
            return Const(t.params[e.name])
        if what is Resolution.VARIABLE:
            k = self._var_key(e, env)
            self._reads.append(k)
            return Ref(k, t.var_types[key])
        if what is Resolution.DERIVED:
            term = self.term(e, env)
            k = str(term)
            self._reads.append(k)
            ty = t.define_types.get(key, "any")
            g = self._ground_define(k, term)
            if g is None:  # pragma: no cover - the define exists
                raise _fail("E203", f"undefined predicate '{k}'", e.span)
            dty = _expr_type(g.expr)
            vt: VarType = ty if ty in ("bool", "number", "atom") else dty  # type: ignore[assignment]
            return Ref(k, vt)
        if what is Resolution.BUILTIN and arity == 1:
            target = self._target(e.args[0], env)
            k = f"{e.name}({target})"
            self._reads.append(k)
            return Ref(k, BUILTINS[e.name])
        if what is Resolution.ATOM:
            return Const(e.name)
        raise _fail("E203", f"undefined predicate or variable '{show_key(key)}'", e.name_span)

    def arg(self, e: ast.Expr, env: Mapping[str, GVal]) -> GVal:
        """A ground argument: an integer, an atom or a term."""
        if isinstance(e, ast.Var):
            v = env.get(e.name)
            if v is None:
                raise _fail("E205", f"unbound variable '{e.name}'", e.span)
            return v
        if isinstance(e, ast.Num):
            if isinstance(e.value, int):
                return e.value
            raise _fail(
                "E302", f"an argument must be an integer or an atom, got {e.value:g}", e.span
            )
        if isinstance(e, ast.Call):
            if not e.args:
                if e.name in self.tables.params:
                    self.used_params.add(e.name)
                    pv = self.tables.params[e.name]
                    if math.isfinite(pv) and pv == int(pv):
                        return int(pv)
                    raise _fail(
                        "E302", f"parameter '{e.name}' = {pv:g} is not an integer argument", e.span
                    )
                return e.name
            return self.term(e, env)
        x = self.ground(e, env)
        if isinstance(x, Const) and _is_num(x.value):
            v2 = x.value
            if isinstance(v2, int | float) and math.isfinite(v2) and v2 == int(v2):
                return int(v2)
        raise _fail("E302", "an argument must evaluate to an integer or an atom", e.span)

    def term(self, e: ast.Call, env: Mapping[str, GVal]) -> Term:
        """The ground term of a call (``tappingTask(3)``, ``hole(1)``)."""
        arg = self.arg
        return Term(e.name, tuple([arg(a, env) for a in e.args]))

    def _target(self, e: ast.Expr, env: Mapping[str, GVal]) -> Term:
        v = self.arg(e, env)
        term = v if isinstance(v, Term) else Term(str(v))
        if str(term) not in self.tables.targets:
            fam = [k for k, td in self.tables.targets.items() if td.term.name == term.name]
            listing = f"; declared: {', '.join(sorted(fam)[:8])}" if fam else ""
            raise _fail("E202", f"undefined target '{term}'{listing}", e.span)
        return term

    def _var_key(self, e: ast.Call, env: Mapping[str, GVal]) -> str:
        if e.args:  # str(self.term(e, env)) without the term
            arg = self.arg
            key = f"{e.name}({','.join([str(arg(a, env)) for a in e.args])})"
        else:
            key = e.name
        if key not in self.tables.variables:
            fam = (e.name, len(e.args))
            decls = self.tables.var_families.get(fam) or [self.tables.var_decls[fam]]
            shown = ", ".join(f"'{_declared(d)}'" for d in decls[:8])
            more = f" and {len(decls) - 8} more" if len(decls) > 8 else ""
            raise _fail(
                "E503",
                f"'{key}' is outside the declared range of {shown}{more}",
                e.span,
            )
        return key


_PRIMITIVES: dict[str, Primitive] = {p.value: p for p in Primitive}
"""Each primitive by its spelling (``Primitive(x)`` without the enum's lookup machinery)."""


def _declared(d: ast.VarDecl) -> str:
    """``tapped(1..5)``: a variable declaration's head as written."""
    idx = ", ".join(
        print_expr(i) if not isinstance(i, ast.Range) else f"{print_expr(i.lo)}..{print_expr(i.hi)}"
        for i in d.indices
    )
    return f"{d.name.name}({idx})"


def _g_num(lib: CompiledLibrary, e: ast.Num, env: Mapping[str, GVal]) -> Expr:
    """A number is itself."""
    return Const(e.value)


def _g_bool(lib: CompiledLibrary, e: ast.Bool, env: Mapping[str, GVal]) -> Expr:
    """``true``/``false`` are themselves."""
    return Const(e.value)


def _g_var(lib: CompiledLibrary, e: ast.Var, env: Mapping[str, GVal]) -> Expr:
    """A bound variable's value (a target is not a value)."""
    v = env.get(e.name)
    if v is None:
        raise _fail("E205", f"unbound variable '{e.name}'", e.span)
    if isinstance(v, Term):
        raise _fail("E302", f"'{e.name}' is the target {v}, not a value", e.span)
    return Const(v)


def _g_not(lib: CompiledLibrary, e: ast.Not, env: Mapping[str, GVal]) -> Expr:
    """``not``, folded on a constant."""
    x = _GROUND[type(e.operand)](lib, e.operand, env)
    if isinstance(x, Const) and isinstance(x.value, bool):
        return Const(not x.value)
    return Not(x)


def _g_boolop(lib: CompiledLibrary, e: ast.BoolOp, env: Mapping[str, GVal]) -> Expr:
    """``and``/``or``."""
    rules = _GROUND
    ops = tuple([rules[type(o)](lib, o, env) for o in e.operands])
    return And(ops) if e.op == "and" else Or(ops)


def _g_compare(lib: CompiledLibrary, e: ast.Compare, env: Mapping[str, GVal]) -> Expr:
    """A comparison (ordering only between numbers)."""
    return Compare(e.op, lib._checked(e.left, env, e.op), lib._checked(e.right, env, e.op))


def _g_arith(lib: CompiledLibrary, e: ast.Arith, env: Mapping[str, GVal]) -> Expr:
    """``+ - * /``, folded on constants."""
    a = lib._numeric(e.left, env, e.op)
    b = lib._numeric(e.right, env, e.op)
    if isinstance(a, Const) and isinstance(b, Const):
        return Const(_arith(e.op, a.value, b.value))  # type: ignore[arg-type]
    return Arith(e.op, a, b)


def _g_neg(lib: CompiledLibrary, e: ast.Neg, env: Mapping[str, GVal]) -> Expr:
    """Unary minus, folded on a constant."""
    x = lib._numeric(e.operand, env, "-")
    if isinstance(x, Const):
        return Const(-x.value)  # type: ignore[operator]
    return Arith("-", Const(0), x)


def _g_quant(lib: CompiledLibrary, e: ast.Quant, env: Mapping[str, GVal]) -> Expr:
    """``all``/``any`` expanded into ``And``/``Or`` over the range."""
    lo, hi = lib._range(e.range, env)
    lib._spend(max(0, hi - lo + 1), e.span)
    body = tuple([lib.ground(e.body, {**env, e.var: i}) for i in range(lo, hi + 1)])
    return And(body) if e.kind == "all" else Or(body)


_GROUND: dict[type, Callable[[CompiledLibrary, Any, Mapping[str, GVal]], Expr]] = {
    ast.Num: _g_num,
    ast.Bool: _g_bool,
    ast.Var: _g_var,
    ast.Call: CompiledLibrary._call,  # a name, resolved by tables.resolve
    ast.Not: _g_not,
    ast.BoolOp: _g_boolop,
    ast.Compare: _g_compare,
    ast.Arith: _g_arith,
    ast.Neg: _g_neg,
    ast.Quant: _g_quant,
}
"""The grounding rule of each AST expression class (a table, not a visitor object: the
library holds no helper that points back at it, so it is freed without the cyclic GC)."""


# --- check-time expansion ---------------------------------------------------------------


@dataclass
class Expansion:
    """What the whole tree from the root uses (for the usage warnings)."""

    instances: int = 0
    reads: set[str] = field(default_factory=set)
    writes: set[str] = field(default_factory=set)
    targets: set[str] = field(default_factory=set)
    resources: set[str] = field(default_factory=set)
    tasks: set[Key] = field(default_factory=set)
    clauses: set[int] = field(default_factory=set)
    """``id()`` of every clause chosen for some instance."""


def expand(
    lib: CompiledLibrary, root: Term, root_span: Span | None = None
) -> tuple[Expansion, list[Diagnostic]]:
    """Instantiate every task reachable from ``root`` (breadth first) and its derived predicates.

    ``root_span``: where the root is named (the ``root`` declaration), for its diagnostics.
    """
    diags: list[Diagnostic] = []
    seen_diag: set[tuple[str, Span, str]] = set()
    usage = Expansion()
    for sensor in lib.tables.sensors:  # a sensor writes its variables every tick
        usage.writes.update(_plugin_keys(lib.tables, sensor.signature.writes))
    queue: deque[tuple[Term, Span | None]] = deque([(root, root_span)])
    queued: set[Term] = {root}
    derived_done: set[str] = set()

    def note(d: Diagnostic) -> None:
        k = (d.code, d.span, d.message)
        if k not in seen_diag:
            seen_diag.add(k)
            diags.append(d)

    def deps(c: _GCond | None) -> None:
        if c is None:
            return
        ks = c.deps
        if ks is not None:
            for k in ks:
                if k not in derived_done:
                    break
            else:  # every key noted already (the common case): nothing to walk
                return
        pending = list(expr_deps(c.expr) if ks is None else ks)
        while pending:
            k = pending.pop()
            if k in derived_done:  # read, its target and its definition noted already
                continue
            usage.reads.add(k)
            if k.startswith(("reached(", "inside(", "distance(")):
                usage.targets.add(k[k.index("(") + 1 : -1])
            try:
                dc = lib.derived_ground(k)
            except GroundError as exc:
                note(exc.diag)
                derived_done.add(k)
                continue
            derived_done.add(k)
            if dc is not None:
                pending.extend(expr_deps(dc.expr) if dc.deps is None else dc.deps)

    popleft, enqueue = queue.popleft, queue.append
    add_task, add_clause, add_queued = usage.tasks.add, usage.clauses.add, queued.add
    ground_instance = lib.ground_instance
    while queue:
        term, span = popleft()
        usage.instances += 1
        if usage.instances > MAX_INSTANCES:
            note(
                Diagnostic(
                    "E308",
                    Severity.ERROR,
                    f"the expansion from the root has more than {MAX_INSTANCES} tasks",
                    span or Span("<input>", 1, 1, 1, 2),
                )
            )
            break
        try:
            inst = ground_instance(term)
        except KeyError:
            clauses = lib.tables.tasks.get((term.name, len(term.args)), [])
            heads = ", ".join(print_expr(c.head) for c in clauses)
            where = span or Span("<input>", 1, 1, 1, 2)
            msg = f"no schema or behavior matches '{term}' (defined: {heads})"
            notes: tuple[tuple[str, Span | None], ...] = ()
            atom = _lowercase_parameter(clauses, term)
            if atom is not None:
                # the likely mistake is at the head: report it there
                msg += (
                    f"; '{atom.name}' in the head is an atom (lower case), which matches only "
                    f"'{atom.name}': write '{atom.name[:1].upper() + atom.name[1:]}' for a "
                    "parameter"
                )
                notes = ((f"'{term}' is listed here", where),)
                where = atom.span
            note(Diagnostic("E201", Severity.ERROR, abbreviate_numbers(msg), where, notes))
            continue
        except GroundError as exc:
            d = exc.diag
            if span is not None:
                d = Diagnostic(
                    d.code,
                    d.severity,
                    d.message,
                    d.span,
                    (*d.notes, (f"while instantiating '{term}', listed here", span)),
                )
            note(d)
            continue
        add_task((term.name, len(term.args)))
        add_clause(inst.clause)
        deps(inst.post)
        if inst.behavior is not None:
            _prim, target, resources, completion, effects, _args = inst.behavior
            deps(completion)
            if target is not None:
                usage.targets.add(str(target))
            usage.resources.update(resources)
            usage.writes.update(e.key for e in effects)
            if isinstance(_prim, PluginPrimitive):
                usage.writes.update(_plugin_keys(lib.tables, _prim.signature.effects))
        for sub, releaser, _w, sub_span in inst.subtasks:
            deps(releaser)
            n = len(queued)
            add_queued(sub)
            if len(queued) != n:  # new (one hash, not two)
                enqueue((sub, sub_span))
    return usage, diags


def _plugin_keys(t: Tables, writes: Iterable[Writes]) -> list[str]:
    """The declared variable keys a plugin may write (every key of each named family)."""
    names = {w.name for w in writes}
    return [k for (n, _a), keys in t.var_keys.items() if n in names for k in keys]


@dataclass(frozen=True)
class StaticUses:
    """What the checker saw used anywhere in the program text (reachable or not)."""

    params: frozenset[str] = frozenset()
    """Parameters used anywhere."""
    decl_params: frozenset[str] = frozenset()
    """Parameters used by declarations (targets, variables, heads, other parameters)."""
    names: frozenset[tuple[str, str, int]] = frozenset()
    """``(kind, name, arity)`` of every resolved use (``variable``, ``derived``)."""
    names_of: Callable[[], frozenset[tuple[str, str, int]]] | None = field(
        default=None, compare=False, repr=False
    )
    """Builds :attr:`names` on first use instead (when set): only a declaration that the
    root never reaches asks, and the program's references are many."""

    @functools.cached_property
    def used(self) -> frozenset[tuple[str, str, int]]:
        """:attr:`names`, built by :attr:`names_of` when that is set."""
        return self.names if self.names_of is None else self.names_of()


def usage_warnings(
    tables: Tables, usage: Expansion, static: StaticUses, lib: CompiledLibrary | None = None
) -> list[Diagnostic]:
    """W601 (unused declarations) and W602 (clauses unreachable from the root).

    A declaration used only by code the root never reaches gets a W601 that says so.
    """
    out: list[Diagnostic] = []
    only = "is used only by tasks unreachable from the root"

    def w(code: str, msg: str, span: Span) -> None:
        out.append(Diagnostic(code, Severity.WARNING, msg, span))

    for key, td in tables.target_decls.items():
        if key in tables.targets and key not in usage.targets:
            w(
                "W601",
                f"target {key} is never used by the tasks reachable from the root",
                td.term.span,
            )
    for fam, vd in tables.var_decls.items():
        keys = tables.var_keys.get(fam, [])
        if keys and not any(k in usage.reads or k in usage.writes for k in keys):
            if ("variable", fam[0], fam[1]) in static.used:
                w("W601", f"variable '{vd.name.name}' {only}", vd.name.span)
            else:
                w("W601", f"variable '{vd.name.name}' is never read or written", vd.name.span)
    for name, ident in tables.resource_idents.items():
        if name not in usage.resources:
            w(
                "W601",
                f"resource '{name}' is not used by any behavior reachable from the root",
                ident.span,
            )
    for fam, dd in tables.defines.items():
        used = any(k == fam[0] or k.startswith(fam[0] + "(") for k in usage.reads)
        if not used:
            shown = show_key(fam) if fam[1] else fam[0]
            if ("derived", fam[0], fam[1]) in static.used:
                w("W601", f"derived predicate '{shown}' {only}", dd.name.span)
            else:
                w("W601", f"derived predicate '{shown}' is never used", dd.name.span)
    reached_params = static.decl_params | (lib.used_params if lib is not None else static.params)
    for name, pd in tables.param_decls.items():
        if name in KNOWN_PARAMS or name in reached_params:
            continue
        if name in static.params:
            w("W601", f"parameter '{name}' {only}", pd.name.span)
        else:
            w(
                "W601",
                f"parameter '{name}' is never used (the executive reads only lambda and d_max)",
                pd.name.span,
            )
    for tkey, clauses in tables.tasks.items():
        for c in clauses:
            if id(c) in usage.clauses or id(c) in tables.shadowed:
                continue
            kind = "schema" if isinstance(c, ast.SchemaDecl) else "behavior"
            why = ": no task the root expands chooses this clause" if tkey in usage.tasks else ""
            w(
                "W602",
                f"{kind} '{print_expr(c.head)}' is unreachable from the root{why}",
                c.head.span,
            )
    return out


# --- small helpers ----------------------------------------------------------------------


def _lowercase_parameter(clauses: list[TaskDecl], term: Term) -> ast.Call | None:
    """A lower-case atom of a one-clause head where ``term`` has another value (``id``)."""
    if len(clauses) != 1:
        return None
    for pat, val in zip(clauses[0].head.args, term.args, strict=True):
        if isinstance(pat, ast.Call) and not pat.args and val != pat.name:
            return pat
    return None


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _vtype(v: Value) -> VarType:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, str):
        return "atom"
    return "number"


def _art(t: str) -> str:
    return "an atom" if t == "atom" else f"a {t}"


def _arith(op: str, a: float, b: float) -> float:
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    return a / b if b != 0 else (math.inf if a > 0 else -math.inf if a < 0 else 0.0)


def _expr_type(e: Expr) -> VarType:
    if isinstance(e, Const):
        return _vtype(e.value)
    if isinstance(e, Ref):
        return e.type
    if isinstance(e, Arith):
        return "number"
    return "bool"

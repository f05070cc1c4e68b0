"""W607: a schema postcondition that nothing can ever make true.

World variables change only through behaviors' ``then`` effects (and, with
sensor plugins, through sensors that write them). So the values a variable
family can ever hold are its initial values and the constants its effects
assign. The check evaluates each postcondition over those *possible values*
(an over-approximation: each use of a variable may take any of them
independently) and warns when ``true`` is not among the results:

* a variable no effect writes keeps its initial value(s);
* a variable an effect writes may take that effect's value (a head variable or
  anything not folded to a constant: any value);
* the built-in robot facts ``reached``, ``inside``, ``distance`` and any name in
  ``external`` (variables written by sensors, Executive.set_variable) may take
  any value;
* parameters are their numbers, atoms themselves, upper-case variables any value,
  derived predicates their body's possible values.

A postcondition written as the literal ``false`` is deliberate ("never
accomplished, runs until stopped") and is not reported. The check is sound:
when it warns, no run can make the postcondition true (tested by a property
against brute force); it may miss a postcondition that is unsatisfiable only
because the same variable appears twice (``x and not x``).

Pure: reads the AST and the checker's :class:`~hrcdsl.lang.tables.Tables`.
"""

from __future__ import annotations

import itertools
import operator
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass, field

from hrcdsl.diagnostics import Span
from hrcdsl.lang import ast
from hrcdsl.lang.printer import print_expr
from hrcdsl.lang.tables import Key, Resolution, Tables, resolve

Value = bool | int | float | str
Values = frozenset[Value] | None
"""The values an expression may take; ``None``: any value (unknown)."""

MAX_COMBOS = 256
"""Above this many operand combinations an expression counts as 'any value'."""

CODE = "W607"

Warn = Callable[[str, str, Span, Sequence[tuple[str, Span | None]]], None]

_CMP: dict[str, Callable[[Value, Value], bool]] = {
    "==": operator.eq, "!=": operator.ne, "<": operator.lt, "<=": operator.le,
    ">": operator.gt, ">=": operator.ge,
}
_ARITH: dict[str, Callable[[float, float], float]] = {
    "+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv,
}


@dataclass
class _Writes:
    """What the effects of every behavior assign to each variable family."""

    values: dict[Key, set[Value]] = field(default_factory=dict)
    anything: set[Key] = field(default_factory=set)
    """Families an effect assigns a non-constant (a head variable): any value."""


def _effect_writes(behaviors: Iterable[ast.BehaviorDecl], t: Tables) -> _Writes:
    w = _Writes()
    for b in behaviors:
        for ef in b.effects:
            key = (ef.target.name, ef.target.arity)
            vals = _eval(ef.value, t, None, {})
            if vals is None:
                w.anything.add(key)
            else:
                w.values.setdefault(key, set()).update(vals)
    return w


class _Domain:
    """The possible values of each variable family (module docstring)."""

    def __init__(self, t: Tables, writes: _Writes, external: Collection[str]) -> None:
        self.t = t
        self.writes = writes
        self.external = frozenset(external)
        self._of: dict[Key, Values] = {}
        self._initial: dict[Key, frozenset[Value]] = {}

    def initial(self, key: Key) -> frozenset[Value]:
        """The initial values of family ``key``'s keys (computed once per family: a family
        has as many keys as its ranges, and every postcondition on it asks).
        """
        init = self._initial.get(key)
        if init is None:
            init = self._initial[key] = frozenset(
                self.t.variables[k].initial for k in self.t.var_keys.get(key, ())
                if k in self.t.variables)
        return init

    def of(self, key: Key) -> Values:
        if key in self._of:
            return self._of[key]
        vals: Values = None
        if key[0] not in self.external and key not in self.writes.anything:
            init = self.initial(key)
            if key in self.t.var_decls and init:  # else declared elsewhere (a plugin): unknown
                vals = init | frozenset(self.writes.values.get(key, ()))
        self._of[key] = vals
        return vals


def _eval(e: ast.Expr, t: Tables, dom: _Domain | None, seen: dict[Key, Values]) -> Values:
    """The values ``e`` may take (``None``: any); ``dom`` ``None``: variables are unknown.

    ``seen`` memoises the values of each name and arity (module docstring: they do
    not depend on the arguments), so each is resolved once per check.
    """
    if type(e) is ast.Call:  # the most common node (every postcondition `done(I)`)
        key = (e.name, e.arity)
        if key in seen:
            return seen[key]
        return _eval_call(e, key, t, dom, seen)
    if isinstance(e, (ast.Bool, ast.Num)):
        return frozenset({e.value})
    if isinstance(e, ast.Var):
        return None
    if isinstance(e, ast.Not):
        v = _eval(e.operand, t, dom, seen)
        return None if v is None else frozenset(not x for x in v if isinstance(x, bool))
    if isinstance(e, ast.BoolOp):
        parts = [_eval(o, t, dom, seen) for o in e.operands]
        may_true = [p is None or True in p for p in parts]
        may_false = [p is None or False in p for p in parts]
        if e.op == "and":
            t_ok, f_ok = all(may_true), any(may_false)
        else:
            t_ok, f_ok = any(may_true), all(may_false)
        return frozenset(v for v, ok in ((True, t_ok), (False, f_ok)) if ok)
    if isinstance(e, ast.Compare):
        return _combine(_CMP[e.op], [_eval(e.left, t, dom, seen), _eval(e.right, t, dom, seen)])
    if isinstance(e, ast.Arith):
        return _combine(_ARITH[e.op], [_eval(e.left, t, dom, seen), _eval(e.right, t, dom, seen)])
    if isinstance(e, ast.Neg):
        return _combine(operator.neg, [_eval(e.operand, t, dom, seen)])
    if isinstance(e, ast.Quant):
        body = _eval(e.body, t, dom, seen)
        lo, hi = _eval(e.range.lo, t, dom, seen), _eval(e.range.hi, t, dom, seen)
        if body is None:
            return None
        nonempty = (lo is not None and hi is not None and len(lo) == 1 and len(hi) == 1
                    and _num(next(iter(hi))) >= _num(next(iter(lo))))
        if nonempty:
            return body
        return body | {e.kind == "all"}  # an empty range: all → true, any → false
    return None


def _num(v: Value) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else float("nan")


def _eval_call(
    e: ast.Call, key: Key, t: Tables, dom: _Domain | None, seen: dict[Key, Values]
) -> Values:
    """The values of name and arity ``key`` (that of ``e``), recorded in ``seen``."""
    r = resolve(t, e.name, e.arity)
    vals: Values = None  # built-in robot facts, unknown names
    if r is Resolution.PARAM:
        vals = frozenset({t.params[e.name]})
    elif r is Resolution.ATOM:
        vals = frozenset({e.name})
    elif r is Resolution.VARIABLE:
        vals = None if dom is None else dom.of(key)
    elif r is Resolution.DERIVED:  # each define once per check (its parameters are any value)
        seen[key] = None  # a cycle (E307 elsewhere) reads as any value
        vals = _eval(t.defines[key].body, t, dom, seen)
    seen[key] = vals
    return vals


def _combine(fn: Callable[..., Value], parts: Sequence[Values]) -> Values:
    if any(p is None for p in parts):
        return None
    sets = [sorted(p, key=repr) for p in parts if p is not None]
    if any(not s for s in sets):
        return frozenset()
    if len(list(itertools.islice(itertools.product(*sets), MAX_COMBOS + 1))) > MAX_COMBOS:
        return None
    out: set[Value] = set()
    for combo in itertools.product(*sets):
        try:
            out.add(fn(*combo))
        except (TypeError, ZeroDivisionError, ValueError, OverflowError):
            return None
    return frozenset(out)


def _variables(e: ast.Expr, t: Tables, seen: set[Key]) -> list[Key]:
    """The variable families ``e`` reads, through derived predicates, in order of use."""
    out: list[Key] = []
    _walk_variables(e, t, seen, out)
    return out


def _walk_variables(x: object, t: Tables, seen: set[Key], out: list[Key]) -> None:
    """:func:`_variables` of node ``x`` into ``out`` (a module function, not a closure that
    calls itself: that would be a reference cycle, left to the cyclic GC on every call).
    """
    if isinstance(x, ast.Call):
        key = (x.name, x.arity)
        r = resolve(t, x.name, x.arity)
        if r is Resolution.VARIABLE and key not in out:
            out.append(key)
        elif r is Resolution.DERIVED and key not in seen:
            seen.add(key)
            _walk_variables(t.defines[key].body, t, seen, out)
        for a in x.args:
            _walk_variables(a, t, seen, out)
        return
    for name in getattr(x, "__dataclass_fields__", {}):
        if name != "span":
            v = getattr(x, name)
            for item in v if isinstance(v, tuple) else (v,):
                if isinstance(item, ast.Expr | ast.Range):
                    _walk_variables(item, t, seen, out)


def _show(vals: Iterable[Value]) -> str:
    def one(v: Value) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float) and v.is_integer():
            return str(int(v))
        return str(v)

    shown = sorted({one(v) for v in vals})
    return shown[0] if len(shown) == 1 else "one of " + ", ".join(shown)


def check_postconditions(decls: Sequence[ast.Decl], t: Tables, warn: Warn,
                         external: Collection[str] = frozenset()) -> None:
    """Warn ``W607`` for every schema postcondition nothing can make true (module docstring).

    ``external`` are the names of variables that something outside the
    program's effects writes (sensor plugins, ``Executive.set_variable``):
    they may take any value.
    """
    behaviors = [d for d in decls if isinstance(d, ast.BehaviorDecl)]
    dom = _Domain(t, _effect_writes(behaviors, t), external)
    found: dict[str, list[tuple[ast.SchemaDecl, list[tuple[str, Span | None]]]]] = {}
    memo: dict[Key, Values] = {}
    for d in decls:
        if not isinstance(d, ast.SchemaDecl):
            continue
        post = d.postcondition
        if isinstance(post, ast.Bool):
            continue  # `true` is accomplished at once; `false` is deliberate: never
        vals = _eval(post, t, dom, memo)
        if vals is None or True in vals:
            continue
        why: list[str] = []
        notes: list[tuple[str, Span | None]] = []
        for key in _variables(post, t, set()):
            vs = dom.of(key)
            if vs is None:
                continue
            name = key[0]
            written = dom.writes.values.get(key)
            init = _show(dom.initial(key))
            how = ("no effect writes it" if not written
                   else f"effects only ever set it to {_show(written)}")
            why.append(f"'{name}' starts {init} and {how}")
            decl = t.var_decls.get(key)
            if decl is not None:
                notes.append((f"'{name}' declared here", decl.name.span))
        reason = "; ".join(why) if why else "it is false for every value its parts can take"
        found.setdefault(reason if why else f"{reason}#{id(d)}", []).append((d, notes))
    for reason, hits in found.items():  # one warning per cause, the other schemas as notes
        d, notes = hits[0]
        also: list[tuple[str, Span | None]] = [
            (f"the postcondition of schema '{print_expr(o.head)}' can never become true either",
             o.postcondition.span) for o, _n in hits[1:]]
        warn(
            CODE,
            f"postcondition '{print_expr(d.postcondition)}' of schema '{print_expr(d.head)}' can "
            f"never become true: {reason.split('#')[0]}; add a behavior effect "
            "(then ... := ...) or a sensor that can make it true",
            d.postcondition.span,
            notes + also,
        )

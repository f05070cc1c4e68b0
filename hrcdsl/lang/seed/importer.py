"""SEED long-term memory -> ``.hrc`` source (``hrcdsl import seed``).

SEED's LTM is a Prolog file of ``schema(Inst, [[Sub, Weight, [R1, ..., Rk]], ...])``
clauses and ``goal(Inst, [Keys])`` facts. Each entry becomes a subtask with
edge weight ``w_{i,b}`` (Eq. 1) and releaser ``R1 and ... and Rk``; a goal
becomes the postcondition (no goal: ``false``, never accomplished, as in
SEED); a leaf ``schema(x(_), [])`` becomes a behavior, through a behavior map
when one is given, else a ``monitor``. WM keys become ``.hrc`` variables by
one convention (docs/seed.md):

* every ground constant used as an argument (``water``, ``human``,
  ``gripper(open)``, ``3``) gets an integer code, listed in the header;
* a key is a chain of slots (``a.b``, ``[a|b]``, ``a.b.c``); a slot that is an
  atom, number or variable is one argument; a slot ``f(X, Y)`` contributes its
  functor to the variable's name and its arguments as arguments;
* all-simple keys of n slots are ``wm(A1, ..., An)``; others are named
  ``wm_`` + one part per slot (the functor, or ``x`` for a simple slot):
  ``water.used`` -> ``wm(1, 2)``, ``hand.Obj`` -> ``wm(3, Obj)``,
  ``go(Pos).arrived`` -> ``wm_go_x(Pos, 4)``.

Whatever cannot be said in ``.hrc`` is dropped with a located warning
(``S2xx``) naming the SEED line; nothing is dropped silently.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from hrcdsl.diagnostics import Diagnostic, Severity, Span
from hrcdsl.errors import HrcError
from hrcdsl.lang.parser import KEYWORDS
from hrcdsl.lang.seed.reader import (
    CONS,
    NIL,
    Atom,
    Clause,
    Compound,
    Num,
    ReadError,
    Str,
    Term,
    Var,
    list_items,
    read_clauses,
    show,
)
from hrcdsl.ltm import MOVING_PRIMITIVES, PRIMITIVES

# SEED's own behaviours that act on the WM or LTM at run time
_DYNAMIC_BUILTINS = {
    ("set", 3): "sets a WM variable at run time",
    ("send", 4): "sends a message at run time",
    ("postGoal", 1): "posts a goal at run time",
    ("forget", 1): "removes a WM subtree at run time",
    ("fg", 1): "removes a WM subtree at run time",
    ("listing", 0): "prints / saves the LTM (on-line learning)",
    ("$", 1): "evaluates a releaser expression at run time",
    ("repeattask", 0): "repeats a taught task (on-line learning)",
}

_WHOLE_CLAUSE = {"S201", "S202", "S203", "S204", "S207", "S214", "S215"}

_KEYWORDS = frozenset(KEYWORDS) | {p.value for p in PRIMITIVES}
_NAME_RE = re.compile(r"[a-z][A-Za-z0-9_]*")
_VAR_RE = re.compile(r"[A-Z_][A-Za-z0-9_]*")


class SeedImportError(HrcError):
    """The SEED file (or the behavior map) cannot be read; carries one diagnostic."""

    def __init__(self, diagnostic: Diagnostic, warnings: tuple[Diagnostic, ...] = ()) -> None:
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic
        self.warnings = warnings
        """The S2xx warnings found before the error (what was dropped)."""


@dataclass(frozen=True)
class Stats:
    """Top-level clauses read / mapped into the ``.hrc`` / dropped with a warning."""

    read: int
    mapped: int
    dropped: int


@dataclass(frozen=True)
class ImportResult:
    """The ``.hrc`` text, the warnings (S2xx) and the clause counts."""

    text: str
    warnings: tuple[Diagnostic, ...]
    stats: Stats
    codes: Mapping[str, int]
    """SEED constant (Prolog text) -> its ``.hrc`` integer code."""


# ---------------------------------------------------------------- behavior map


@dataclass(frozen=True)
class LeafMap:
    """How one SEED leaf becomes a behavior (a ``[behaviors.NAME]`` table)."""

    primitive: str = "monitor"
    target: str | None = None
    resources: tuple[str, ...] = ()
    effects: tuple[str, ...] = ()


@dataclass(frozen=True)
class TargetDecl:
    """One ``[targets."TERM"]`` table: position (m), radius (m), optional area (m)."""

    term: str
    at: tuple[float, float, float]
    radius: float
    area: float | None = None


@dataclass(frozen=True)
class BehaviorMap:
    """A parsed behavior map (TOML; see docs/seed.md)."""

    robot: str = "iiwa"
    balance: float | None = None
    mode: str | None = None
    targets: tuple[TargetDecl, ...] = ()
    leaves: Mapping[str, LeafMap] = field(default_factory=dict)
    file: str = "<map>"


def _map_error(file: str, msg: str) -> SeedImportError:
    return SeedImportError(Diagnostic("S101", Severity.ERROR, msg, Span.point(file, 1, 1)))


def parse_behavior_map(text: str, file: str = "<map>") -> BehaviorMap:
    """Parse a behavior-map TOML text; any problem raises :class:`SeedImportError`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _map_error(file, f"behavior map is not valid TOML: {exc}") from None
    known = {"robot", "balance", "mode", "targets", "behaviors"}
    extra = sorted(set(data) - known)
    if extra:
        raise _map_error(
            file,
            f"unknown key(s) {', '.join(extra)} in the behavior map "
            f"(expected {', '.join(sorted(known))})",
        )
    robot = data.get("robot", "iiwa")
    if not isinstance(robot, str) or not _NAME_RE.fullmatch(robot):
        raise _map_error(file, "'robot' must be a robot name such as \"iiwa\"")
    balance = data.get("balance")
    if balance is not None and (not isinstance(balance, int | float) or not 0 <= balance <= 1):
        raise _map_error(file, "'balance' must be a number in [0, 1]")
    mode = data.get("mode")
    if mode is not None and mode not in ("passive", "guided", "proactive"):
        raise _map_error(file, "'mode' must be passive, guided or proactive")
    targets: list[TargetDecl] = []
    tdata = data.get("targets", {})
    if not isinstance(tdata, dict):
        raise _map_error(file, "'targets' must be a table of target tables")
    for term, t in tdata.items():
        if not isinstance(t, dict):
            raise _map_error(file, f"target {term!r} must be a table with 'at' and 'radius'")
        at = t.get("at")
        if (
            not isinstance(at, list)
            or len(at) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in at)
        ):
            raise _map_error(file, f"target {term!r}: 'at' must be [x, y, z] in metres")
        radius = t.get("radius")
        if not isinstance(radius, int | float) or radius <= 0:
            raise _map_error(file, f"target {term!r}: 'radius' must be a positive number (m)")
        area = t.get("area")
        if area is not None and (not isinstance(area, int | float) or area <= 0):
            raise _map_error(file, f"target {term!r}: 'area' must be a positive number (m)")
        targets.append(
            TargetDecl(
                term,
                (float(at[0]), float(at[1]), float(at[2])),
                float(radius),
                None if area is None else float(area),
            )
        )
    leaves: dict[str, LeafMap] = {}
    bdata = data.get("behaviors", {})
    if not isinstance(bdata, dict):
        raise _map_error(file, "'behaviors' must be a table of leaf tables")
    for name, b in bdata.items():
        if not isinstance(b, dict):
            raise _map_error(file, f"behavior {name!r} must be a table")
        bad = sorted(set(b) - {"primitive", "target", "resource", "effects"})
        if bad:
            raise _map_error(file, f"behavior {name!r}: unknown key(s) {', '.join(bad)}")
        prim = b.get("primitive", "monitor")
        if prim not in PRIMITIVES:
            raise _map_error(
                file, f"behavior {name!r}: primitive must be one of {', '.join(PRIMITIVES)}"
            )
        target = b.get("target")
        if target is not None and not isinstance(target, str):
            raise _map_error(file, f"behavior {name!r}: 'target' must be a string term")
        if prim in ("reach", "tap", "hold") and target is None:
            raise _map_error(file, f"behavior {name!r}: primitive {prim} needs a 'target'")
        res = b.get("resource", [])
        res = [res] if isinstance(res, str) else res
        if not isinstance(res, list) or not all(
            isinstance(r, str) and _NAME_RE.fullmatch(r) for r in res
        ):
            raise _map_error(
                file, f"behavior {name!r}: 'resource' must be a name or a list of names"
            )
        eff = b.get("effects", [])
        if not isinstance(eff, list) or not all(isinstance(e, str) for e in eff):
            raise _map_error(file, f"behavior {name!r}: 'effects' must be a list of WM keys")
        leaves[name] = LeafMap(prim, target, tuple(res), tuple(eff))
    return BehaviorMap(
        robot, None if balance is None else float(balance), mode, tuple(targets), leaves, file
    )


# ---------------------------------------------------------------- expressions


@dataclass(frozen=True)
class _Key:
    family: str
    args: tuple[str, ...]  # variable names or integer codes as text


class _E:
    """A tiny boolean expression tree, printed with minimal parentheses."""

    __slots__ = ("items", "op")

    def __init__(self, op: str, items: tuple[Any, ...] = ()) -> None:
        self.op = op  # true false key eq and or not
        self.items = items


TRUE = _E("true")
FALSE = _E("false")


def _and(parts: Sequence[_E]) -> _E:
    ps = [p for p in parts if p.op != "true"]
    if any(p.op == "false" for p in ps):
        return FALSE
    if not ps:
        return TRUE
    return ps[0] if len(ps) == 1 else _E("and", tuple(ps))


def _or(parts: Sequence[_E]) -> _E:
    ps = [p for p in parts if p.op != "false"]
    if any(p.op == "true" for p in ps):
        return TRUE
    if not ps:
        return FALSE
    return ps[0] if len(ps) == 1 else _E("or", tuple(ps))


def _not(e: _E) -> _E:
    if e.op == "true":
        return FALSE
    if e.op == "false":
        return TRUE
    return _E("not", (e,))


_PREC = {"or": 1, "and": 2, "not": 3, "eq": 4}


def _fmt(e: _E, ctx: int = 0) -> str:
    if e.op in ("true", "false"):
        return e.op
    if e.op == "key":
        k: _Key = e.items[0]
        return k.family + ("(" + ", ".join(k.args) + ")" if k.args else "")
    if e.op == "eq":
        s = f"{e.items[0]} == {e.items[1]}"
    elif e.op == "not":
        s = "not " + _fmt(e.items[0], 4)
    else:
        # 'and' inside 'or' is parenthesised for the reader (not needed by the grammar)
        s = f" {e.op} ".join(_fmt(x, _PREC[e.op] + (2 if e.op == "or" else 0)) for x in e.items)
    p = _PREC[e.op]
    return f"({s})" if p < ctx else s


# ---------------------------------------------------------------- the importer


def _is_cons_pair(t: Term) -> bool:
    return isinstance(t, Compound) and t.name in (".", CONS) and len(t.args) == 2


def _vars(t: Term, out: list[str]) -> list[str]:
    if isinstance(t, Var):
        out.append(t.name)
    elif isinstance(t, Compound):
        for a in t.args:
            _vars(a, out)
    return out


def _ground(t: Term) -> bool:
    return not _vars(t, [])


def _unify(a: Term, b: Term, s: dict[str, Term]) -> bool:
    """Unify ``a`` and ``b`` (no occurs check) extending ``s``; False when they clash."""

    def walk(t: Term) -> Term:
        while isinstance(t, Var) and t.name in s:
            t = s[t.name]
        return t

    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        x, y = walk(x), walk(y)
        if x == y:
            continue
        if isinstance(x, Var):
            if x.name != "_":
                s[x.name] = y
            continue
        if isinstance(y, Var):
            if y.name != "_":
                s[y.name] = x
            continue
        if isinstance(x, Compound) and isinstance(y, Compound):
            if x.name != y.name or len(x.args) != len(y.args):
                return False
            stack.extend(zip(x.args, y.args, strict=True))
            continue
        return False
    return True


def _subsumes(general: tuple[Term, ...], specific: tuple[Term, ...]) -> bool:
    """True when every instance of head ``specific`` is an instance of head ``general``."""
    s: dict[str, Term] = {}
    stack = list(zip(general, specific, strict=True))
    while stack:
        g, t = stack.pop()
        if isinstance(g, Var):
            if g.name == "_":
                continue
            if g.name in s:
                if s[g.name] != t:
                    return False
            else:
                s[g.name] = t
            continue
        if isinstance(t, Var):
            return False
        if isinstance(g, Compound) and isinstance(t, Compound):
            if g.name != t.name or len(g.args) != len(t.args):
                return False
            stack.extend(zip(g.args, t.args, strict=True))
            continue
        if g != t:
            return False
    return True


def _rename(t: Term, tag: str) -> Term:
    if isinstance(t, Var):
        return Var(t.name + tag) if t.name != "_" else t
    if isinstance(t, Compound):
        return Compound(t.name, tuple(_rename(a, tag) for a in t.args))
    return t


def _head_parts(t: Term) -> tuple[str, tuple[Term, ...]] | None:
    if isinstance(t, Atom):
        return t.name, ()
    if isinstance(t, Compound) and t.name not in (CONS, ".", "-"):
        return t.name, t.args
    return None


@dataclass
class _Schema:  # mutable while importing: args get fresh variable names
    name: str
    args: tuple[Term, ...]
    entries: list[tuple[Term, Term, Term, Clause]] | None  # None: a leaf
    clause: Clause
    tname: str = ""


class _Importer:
    def __init__(self, file: str, bmap: BehaviorMap | None) -> None:
        self.file = file
        self.bmap = bmap
        self.warnings: list[Diagnostic] = []
        self.codes: dict[str, int] = {}
        self.names: dict[tuple[str, str], str] = {}
        self.used_names: set[str] = set()
        self.families: dict[tuple[str, int], list[set[int] | None]] = {}
        self.fresh = 0
        self.prefix = "wm"
        self.goal_used: set[int] = set()
        self.pnames: dict[int, str] = {}
        self.rendered: set[int] = set()
        self.used_params: set[str] = set()
        self.used_targets: set[str] = set()
        self.dropped: set[int] = set()

    # -- diagnostics
    def warn(self, code: str, at: Clause | tuple[int, int], msg: str) -> None:
        if isinstance(at, Clause) and code in _WHOLE_CLAUSE:
            self.dropped.add(id(at))
        line, col = (at.line, at.column) if isinstance(at, Clause) else at
        self.warnings.append(
            Diagnostic(code, Severity.WARNING, msg, Span.point(self.file, line, col))
        )

    # -- names and codes
    def name(self, raw: str, kind: str = "task") -> str:
        """A unique, valid ``.hrc`` name for a SEED name (per kind: task, target, param)."""
        key = (kind, raw)
        if key in self.names:
            return self.names[key]
        base = _mangle(raw)
        if kind == "param":
            # parameters live beside tasks (a task and a parameter may share a name) but
            # apart from what an expression names: variables, targets, built-ins
            if base in ("lambda", "d_max", "reached", "inside", "distance"):
                base += "_"
            if base == self.prefix or base.startswith(self.prefix + "_"):
                base = "c_" + base
            taken = self.used_params | self.used_targets
        elif kind == "target":
            taken = self.used_names | self.used_params
        else:
            taken = self.used_names
        out, k = base, 2
        while out in taken:
            out, k = f"{base}_{k}", k + 1
        {"param": self.used_params, "target": self.used_targets}.get(kind, self.used_names).add(out)
        if kind == "target":
            self.used_names.add(out)
        self.names[key] = out
        return out

    def code(self, t: Term) -> int:
        txt = show(t)
        if txt not in self.codes:
            self.codes[txt] = len(self.codes) + 1
            if isinstance(t, Num):
                pn = "n" + str(t.value).replace("-", "m").replace(".", "_")
            elif isinstance(t, Compound):
                pn = _mangle("_".join([t.name, *(show(a) for a in t.args)]).replace(" ", ""))
            else:
                pn = show(t).strip("'\"")
            self.pnames[self.codes[txt]] = self.name(pn or "c", "param")
        return self.codes[txt]

    def render(self, a: str) -> str:
        """An argument as written in expressions and calls: a code as its parameter's name."""
        if not a.isdigit():
            return a
        self.rendered.add(int(a))
        return self.pnames[int(a)]

    def var(self, v: Var, env: dict[str, str]) -> str | None:
        return env.get(v.name)

    def arg(self, t: Term, env: dict[str, str]) -> str | None:
        """A task/key argument: a bound variable's name or a ground term's code."""
        if isinstance(t, Var):
            return env.get(t.name)
        if _ground(t):
            return str(self.code(t))
        return None

    # -- keys and releasers
    def key(self, t: Term, env: dict[str, str], where: Clause, what: str) -> _E:
        slots: list[Term] = []
        cur = t
        while _is_cons_pair(cur):
            assert isinstance(cur, Compound)
            slots.append(cur.args[0])
            cur = cur.args[1]
        if cur != NIL or not slots:
            slots.append(cur)
        parts: list[str] = []
        args: list[str] = []
        for s in slots:
            if isinstance(s, Compound) and s.name not in (CONS, "."):
                parts.append(_mangle(s.name))
                for a in s.args:
                    r = self.arg(a, env)
                    if r is None:
                        return self._bad_key(t, a, where, what)
                    args.append(r)
            elif isinstance(s, Atom | Num | Str | Var):
                parts.append("x")
                r = self.arg(s, env)
                if r is None:
                    return self._bad_key(t, s, where, what)
                args.append(r)
            else:
                return self._bad_key(t, s, where, what)
        family = (
            self.prefix if all(p == "x" for p in parts) else self.prefix + "_" + "_".join(parts)
        )
        dom = self.families.setdefault((family, len(args)), [set() for _ in args])
        for i, arg in enumerate(args):
            d = dom[i]
            if d is not None:
                if arg.isdigit():
                    d.add(int(arg))
                else:
                    dom[i] = None
        return _E("key", (_Key(family, tuple(self.render(a) for a in args)),))

    def _bad_key(self, key: Term, part: Term, where: Clause, what: str) -> _E:
        if isinstance(part, Var):
            self.warn(
                "S209",
                where,
                f"{what}: key '{show(key)}' has variable {part.name} bound "
                f"only at run time (not by the head); SEED never finds such a key set, "
                f"so it reads as false",
            )
        else:
            self.warn(
                "S209",
                where,
                f"{what}: key '{show(key)}' has a part '{show(part)}' that "
                f"is not a constant, variable or flat compound; read as false",
            )
        return FALSE

    def condition(self, items: Term, env: dict[str, str], where: Clause, what: str) -> _E:
        lst = list_items(items)
        if lst is None:
            self.warn(
                "S208", where, f"{what}: '{show(items)}' is not a list of WM keys; read as false"
            )
            return FALSE
        return _and([self.literal(x, env, where, what) for x in lst])

    def literal(self, x: Term, env: dict[str, str], where: Clause, what: str) -> _E:
        if isinstance(x, Str | Atom) and (x.value if isinstance(x, Str) else x.name) in (
            "TRUE",
            "FALSE",
        ):
            return TRUE if (x.value if isinstance(x, Str) else x.name) == "TRUE" else FALSE
        if isinstance(x, Compound) and x.name == "-" and len(x.args) == 1:
            return _not(self.literal(x.args[0], env, where, what))
        if isinstance(x, Compound) and x.name == "-" and len(x.args) == 2:
            pass  # fall through: not a key
        elif isinstance(x, Atom | Num | Var) or (isinstance(x, Compound) and _ok_key(x)):
            return self.key(x, env, where, what)
        if isinstance(x, Str):
            self.warn(
                "S208",
                where,
                f'{what}: string {show(x)} is not a WM key (only "TRUE" '
                f'and "FALSE" are); read as false',
            )
            return FALSE
        self.warn("S208", where, f"{what}: '{show(x)}' is not a WM key; read as false")
        return FALSE


def _goal_text(gc: Clause) -> str:
    t = gc.term
    return show(t.args[0]) if isinstance(t, Compound) and t.args else show(t)


def _mangle(raw: str) -> str:
    """``raw`` as a valid ``.hrc`` name: kept when it is one, else escaped (``$`` -> ``q_x24``)."""
    if _NAME_RE.fullmatch(raw) and raw not in _KEYWORDS:
        return raw
    parts = [
        ch if (ch.isascii() and (ch.isalnum() or ch == "_")) else f"x{ord(ch):02x}" for ch in raw
    ]
    base = "".join(parts) or "x"
    if not (base[0].isascii() and base[0].islower()):
        base = "q_" + base
    if base in _KEYWORDS:
        base += "_"
    return base


def _ok_key(x: Compound) -> bool:
    return x.name not in ("-", ",", ";", "->", ":-", "\\+", "=", "{}")


# ---------------------------------------------------------------- driver


def import_seed(text: str, file: str = "<seed>", bmap: BehaviorMap | None = None) -> ImportResult:
    """Translate a SEED LTM text into ``.hrc`` source; see the module docstring."""
    try:
        clauses = read_clauses(text)
    except ReadError as exc:
        raise SeedImportError(
            Diagnostic("S100", Severity.ERROR, exc.message, Span.point(file, exc.line, exc.column))
        ) from None
    imp = _Importer(file, bmap)
    mapped = 0
    schemas: list[_Schema] = []
    goals: dict[tuple[str, int], list[tuple[tuple[Term, ...], Term, Clause]]] = {}
    for c in clauses:
        t = c.term
        if isinstance(t, Compound) and t.name == ":-" and len(t.args) == 1:
            d = t.args[0]
            if isinstance(d, Compound) and d.name == "op" and len(d.args) == 3:
                mapped += 1
                continue
            if isinstance(d, Compound) and d.name == "dynamic":
                imp.warn(
                    "S201",
                    c,
                    f"directive ':- {show(d)}' dropped: it lets SEED assert and "
                    f"retract clauses at run time (on-line learning, dynamic WM), which a "
                    f".hrc program does not do",
                )
            elif isinstance(d, Compound) and d.name == CONS:
                imp.warn(
                    "S201",
                    c,
                    f"directive ':- {show(d)}' dropped: consulted Prolog files "
                    f"are not followed (import each LTM file on its own)",
                )
            else:
                imp.warn(
                    "S201",
                    c,
                    f"directive ':- {show(d)}' dropped: directives run Prolog "
                    f"code, which has no .hrc equivalent",
                )
            continue
        if isinstance(t, Compound) and t.name == ":-" and len(t.args) == 2:
            h = t.args[0]
            hp = _head_parts(h)
            if hp and hp[0] in ("schema", "goal") and len(hp[1]) == 2:
                inst = hp[1][0]
                imp.warn(
                    "S202",
                    c,
                    f"rule '{show(inst)[:60]}' ({hp[0]}/2 with a body ':- ...') "
                    f"dropped: its instance is computed at run time by Prolog code "
                    f"(keys known only at run time)",
                )
            else:
                nm = f"{hp[0]}/{len(hp[1])}" if hp else show(h)[:40]
                imp.warn(
                    "S203",
                    c,
                    f"rule for '{nm}' dropped: only schema/2 and goal/2 facts are "
                    f"SEED's long-term memory",
                )
            continue
        hp = _head_parts(t)
        if hp is None or hp[0] not in ("schema", "goal") or len(hp[1]) != 2:
            nm = f"{hp[0]}/{len(hp[1])}" if hp else show(t)[:40]
            imp.warn(
                "S203",
                c,
                f"fact '{nm}' dropped: only schema/2 and goal/2 facts are SEED's long-term memory",
            )
            continue
        inst, body = hp[1]
        ip = _head_parts(inst)
        if ip is None or ip[0] in (CONS, "[]"):
            imp.warn(
                "S204",
                c,
                f"{hp[0]}/2 with instance '{show(inst)}' dropped: the instance "
                f"must be an atom or a compound term",
            )
            continue
        if hp[0] == "goal":
            glist = goals.setdefault((ip[0], len(ip[1])), [])
            shadow = next((g for g in glist if _subsumes(g[0], ip[1])), None)
            if shadow is not None:
                imp.warn(
                    "S215",
                    c,
                    f"goal '{show(inst)}' dropped: it is never chosen, the goal at line "
                    f"{shadow[2].line} matches every instance it does and SEED takes the first",
                )
                continue
            glist.append((ip[1], body, c))
            mapped += 1
            continue
        items = list_items(body)
        if items is None:
            imp.warn(
                "S204",
                c,
                f"schema '{show(inst)}' dropped: its second argument must be a "
                f"list of [Subtask, Weight, Releasers] entries",
            )
            continue
        entries: list[tuple[Term, Term, Term, Clause]] = []
        ok = True
        for e in items:
            el = list_items(e)
            if el is None or len(el) != 3:
                imp.warn(
                    "S205",
                    c,
                    f"schema '{show(inst)}': entry '{show(e)[:60]}' dropped: an "
                    f"entry is [Subtask, Weight, [Releasers]]",
                )
                continue
            entries.append((el[0], el[1], el[2], c))
        if not ok:  # pragma: no cover - kept for clarity
            continue
        schemas.append(_Schema(ip[0], ip[1], entries if items else None, c))
        mapped += 1
    if not schemas:
        raise SeedImportError(
            Diagnostic(
                "S102",
                Severity.ERROR,
                f"no schema/2 fact in {len(clauses)} clauses: not a SEED "
                f"long-term memory (SEED's LTM lists schema(Instance, "
                f"[[Sub, Weight, Releasers], ...]))",
                Span.point(file, clauses[0].line if clauses else 1, 1),
            ),
            tuple(imp.warnings),
        )
    text_out = _emit(imp, schemas, goals, file)
    for glist in goals.values():
        for _args, _body, gc in glist:
            if id(gc) not in imp.goal_used:
                imp.warn(
                    "S214",
                    gc,
                    f"goal '{_goal_text(gc)}' "
                    f"dropped: no schema clause of that name and arity uses it",
                )
    dropped = len(imp.dropped)
    return ImportResult(
        text_out,
        tuple(sorted(imp.warnings, key=lambda d: (d.span.line, d.code))),
        Stats(len(clauses), len(clauses) - dropped, dropped),
        dict(imp.codes),
    )


def _emit(
    imp: _Importer,
    schemas: list[_Schema],
    goals: dict[tuple[str, int], list[tuple[tuple[Term, ...], Term, Clause]]],
    file: str,
) -> str:
    # 1. specialisation: SEED (Prolog) takes the first clause whose head matches. Clauses of
    # one name/arity that overlap are given distinct names (name_1, name_2, ...) with general
    # heads, and every call lists each clause that can match, guarded by the match (folded
    # when the call is ground), until .hrc expresses specialisation itself (issue 13 item 5).
    kept: list[_Schema] = []
    by_sig: dict[tuple[str, int], list[_Schema]] = {}
    split: set[tuple[str, int]] = set()
    for s in schemas:
        sig = (s.name, len(s.args))
        bad_head = next((a for a in s.args if not isinstance(a, Var) and not _ground(a)), None)
        if bad_head is not None:
            imp.warn(
                "S207",
                s.clause,
                f"schema '{s.name}/{len(s.args)}' dropped: head argument "
                f"'{show(bad_head)}' is a compound with variables",
            )
            continue
        vs = [a.name for a in s.args if isinstance(a, Var) and a.name != "_"]
        if len(vs) != len(set(vs)):
            imp.warn(
                "S207",
                s.clause,
                f"schema '{s.name}/{len(s.args)}' dropped: a variable appears twice in its head",
            )
            continue
        shadow = next((k for k in by_sig.get(sig, []) if _subsumes(k.args, s.args)), None)
        if shadow is not None:
            imp.warn(
                "S215",
                s.clause,
                f"schema '{show(Compound(s.name, s.args) if s.args else Atom(s.name))}' dropped: "
                f"it is never chosen, the clause at line {shadow.clause.line} matches every "
                f"instance it does and SEED takes the first match",
            )
            continue
        for k in by_sig.get(sig, []):
            if _unify(
                Compound("h", tuple(_rename(a, "#1") for a in s.args)),
                Compound("h", tuple(_rename(a, "#2") for a in k.args)),
                {},
            ):
                if sig not in split:
                    imp.warn(
                        "S206",
                        s.clause,
                        f"schema '{show(Compound(s.name, s.args) if s.args else Atom(s.name))}'"
                        f" overlaps the clause at line {k.clause.line}; SEED takes the first "
                        f"match, so the clauses of '{s.name}/{len(s.args)}' become "
                        f"{_mangle(s.name)}_1, {_mangle(s.name)}_2, ... and each call is "
                        f"guarded by the match (issue 13 item 5)",
                    )
                split.add(sig)
                break
        kept.append(s)
        by_sig.setdefault(sig, []).append(s)
    if not kept:
        raise SeedImportError(
            Diagnostic(
                "S103",
                Severity.ERROR,
                f"none of the {len(schemas)} schema/2 facts can be imported (see the warnings)",
                Span.point(file, schemas[0].clause.line, schemas[0].clause.column),
            ),
            tuple(imp.warnings),
        )
    sigs = set(by_sig)
    # a call with a variable where no clause has one (object(X) with only object(tea), ...)
    # could reach an instance no clause matches: such a name/arity is split too, so that every
    # instance exists and only the matching clause is released
    for s in kept:
        for sub, _w, _r, _c in s.entries or []:
            sp = _head_parts(sub)
            if sp is None or (sp[0], len(sp[1])) not in by_sig or not _vars(sub, []):
                continue
            sig = (sp[0], len(sp[1]))
            if sig not in split and not any(
                all(
                    isinstance(h, Var) or (not isinstance(a, Var) and _unify(h, a, {}))
                    for h, a in zip(k.args, sp[1], strict=True)
                )
                for k in by_sig[sig]
            ):
                split.add(sig)
                imp.warn(
                    "S206",
                    s.clause,
                    f"subtask '{show(sub)}' may name an instance no clause of "
                    f"'{sp[0]}/{len(sp[1])}' matches; its clauses become {_mangle(sp[0])}_1, "
                    f"{_mangle(sp[0])}_2, ... and each call is guarded by the match",
                )
    back = _back_edges(kept, by_sig)
    # names of tasks first (so WM families avoid them)
    for s in kept:
        s.tname = imp.name(s.name)
    for sig in split:
        for i, k in enumerate(by_sig[sig]):
            k.tname = f"{k.tname}_{i + 1}"
            while k.tname in imp.used_names:
                k.tname += "_"
            imp.used_names.add(k.tname)
    targets = imp.bmap.targets if imp.bmap else ()
    target_names = {t.term.split("(")[0].strip() for t in targets}
    while any(
        n == imp.prefix or n.startswith(imp.prefix + "_") for n in imp.used_names | target_names
    ):
        imp.prefix += "k"
    imp.used_names.add(imp.prefix)

    schema_lines: list[str] = []
    behavior_lines: list[str] = []
    called: set[tuple[str, int]] = set()
    implicit: dict[tuple[str, int], Clause] = {}
    unmapped_leaves: list[str] = []
    resources: set[str] = set()
    uses_map = imp.bmap is not None

    for s in kept:
        env: dict[str, str] = {}
        head_args: list[str] = []
        hargs: list[Term] = []
        for a in s.args:
            if isinstance(a, Var):
                if a.name == "_" or not _VAR_RE.fullmatch(a.name):
                    imp.fresh += 1
                    nm = f"_A{imp.fresh}"
                else:
                    nm = a.name
                env[nm] = nm
                head_args.append(nm)
                hargs.append(Var(nm))
            else:
                head_args.append(str(imp.code(a)))
                hargs.append(a)
        s.args = tuple(hargs)
        tname = s.tname
        shown = show(Compound(s.name, s.args)) if s.args else s.name
        used: set[str] = set()
        post = _goal_of(imp, s.name, s.args, env, goals, shown)
        if (s.name, len(s.args)) in split:  # general head; the match guards the calls
            for i, ha in enumerate(head_args):
                if ha.isdigit():
                    imp.fresh += 1
                    head_args[i] = f"_C{imp.fresh}"
        _collect_vars(post, used)
        if s.entries is None:
            behavior_lines.append(
                _behavior(
                    imp, s, tname, head_args, env, post, used, resources, unmapped_leaves, shown
                )
            )
            continue
        rows: list[str] = []
        for sub, w, rels, c in s.entries:
            sp = _head_parts(sub)
            what = f"schema '{shown}', subtask '{show(sub)}'"
            if sp is None:
                imp.warn("S205", c, f"{what} dropped: a subtask must be an atom or compound term")
                continue
            sargs: list[str] = []
            bad = False
            for a in sp[1]:
                r = imp.arg(a, env)
                if r is None:
                    bad = True
                    if isinstance(a, Var):
                        imp.warn(
                            "S205",
                            c,
                            f"{what} dropped: variable {a.name} is not bound by "
                            f"the head (bound only at run time)",
                        )
                    else:
                        imp.warn(
                            "S205",
                            c,
                            f"{what} dropped: argument '{show(a)}' is a compound with variables",
                        )
                    break
                sargs.append(r)
            if bad:
                continue
            sig = (sp[0], len(sp[1]))
            if ((s.name, len(s.args)), sig) in back:
                imp.warn(
                    "S216",
                    c,
                    f"{what} dropped: it closes a cycle of schemas ({sp[0]}/{len(sp[1])} lists "
                    f"{s.name}/{len(s.args)} again); hrcdsl's working memory allocates every "
                    f"subtask down to behaviors, so a task may not list itself (E306)",
                )
                continue
            if sig not in sigs:
                if sig not in implicit:
                    imp.warn(
                        "S210",
                        c,
                        f"{what}: no schema clause defines '{sp[0]}/{len(sp[1])}'; "
                        f"it becomes a monitor behavior that never finishes",
                    )
                    implicit[sig] = c
            elif (
                sig not in split
                and all(a.isdigit() for a in sargs)
                and not any(
                    _unify(
                        Compound("h", tuple(Num(int(a)) for a in sargs)),
                        Compound("h", tuple(_code_term(imp, x) for x in k.args)),
                        {},
                    )
                    for k in by_sig[sig]
                )
            ):
                imp.warn(
                    "S205",
                    c,
                    f"{what} dropped: no clause of '{sp[0]}/{len(sp[1])}' matches "
                    f"it (SEED would find no semantics)",
                )
                continue
            called.add(sig)
            if isinstance(w, Num) and w.value >= 0:
                weight = w.value
            else:
                imp.warn("S205", c, f"{what}: weight '{show(w)}' is not a number >= 0; using 1")
                weight = 1
            rel = imp.condition(rels, env, c, f"{what} releaser")
            _collect_vars(rel, used)
            used.update(a for a in sargs if not a.isdigit())
            wtxt = "" if weight == 1 else f", {_num(weight)}"
            argtxt = "(" + ", ".join(imp.render(a) for a in sargs) + ")" if sargs else ""
            if sig in split:
                earlier: list[_E] = []
                for k in by_sig[sig]:
                    m = _match(imp, k.args, sargs)
                    guard = _and([*(_not(x) for x in earlier), m])
                    earlier.append(m)
                    if guard.op != "false":
                        rows.append(f"({k.tname}{argtxt}, {_fmt(_and([rel, guard]))}{wtxt})")
                    if m.op == "true":
                        break
            else:
                name_ = by_sig[sig][0].tname if sig in by_sig else imp.name(sp[0])
                rows.append(f"({name_}{argtxt}, {_fmt(rel)}{wtxt})")
        head = tname + ("(" + ", ".join(_hide_unused(head_args, used)) + ")" if head_args else "")
        schema_lines.append(f"% {file}:{s.clause.line}: {shown}")
        if not rows:
            schema_lines.append(f"schema({head}, [], {_fmt(post)}).")
        else:
            pad = " " * 7
            body = (",\n" + pad + " ").join(rows)
            schema_lines.append(f"schema({head},\n{pad}[{body}],\n{pad}{_fmt(post)}).")
        schema_lines.append("")
    for sig in implicit:
        args = [f"_I{i + 1}" for i in range(sig[1])]
        behavior_lines.append(
            f"behavior {imp.name(sig[0])}" + (f"({', '.join(args)})" if args else "") + " monitor"
        )
    # root: SEED's WM starts from 'alive'
    root = None
    if ("alive", 0) in sigs:
        root = by_sig[("alive", 0)][0].tname
    else:
        abstract = [s for s in kept if s.entries is not None]
        tops = [s for s in abstract if (s.name, len(s.args)) not in called] or abstract
        if tops:
            root = _root_term(imp, tops[0])
            imp.warn(
                "S211",
                tops[0].clause,
                f"no 'alive' schema (SEED's root); '{root}' (the first schema no other "
                f"lists) is the root",
            )
        else:
            root = imp.name("seed_alive")
            imp.warn(
                "S211",
                (1, 1),
                f"no schema with subtasks: a root '{root}' listing every leaf is made",
            )
    return _assemble(
        imp, file, schema_lines, behavior_lines, root, resources, unmapped_leaves, uses_map, kept
    )


def _back_edges(
    kept: list[_Schema], by_sig: dict[tuple[str, int], list[_Schema]]
) -> set[tuple[tuple[str, int], tuple[str, int]]]:
    """Edges ``schema -> subtask`` (by name/arity) that close a cycle, found depth first from
    ``alive`` and then in file order; dropping them makes the schema graph acyclic (E306).
    """
    graph: dict[tuple[str, int], list[tuple[str, int]]] = {}
    for s in kept:
        out = graph.setdefault((s.name, len(s.args)), [])
        for sub, _w, _r, _c in s.entries or []:
            sp = _head_parts(sub)
            if sp is not None and (sp[0], len(sp[1])) in by_sig:
                out.append((sp[0], len(sp[1])))
    order = [("alive", 0)] if ("alive", 0) in graph else []
    order += [g for g in graph if g not in order]
    state: dict[tuple[str, int], int] = {}  # 1 on the stack, 2 done
    back: set[tuple[tuple[str, int], tuple[str, int]]] = set()
    for start in order:
        if start in state:
            continue
        state[start] = 1
        stack = [(start, iter(graph.get(start, [])))]
        while stack:
            u, it = stack[-1]
            v = next(it, None)
            if v is None:
                state[u] = 2
                stack.pop()
            elif state.get(v) == 1:
                back.add((u, v))
            elif v not in state:
                state[v] = 1
                stack.append((v, iter(graph.get(v, []))))
    return back


def _match(imp: _Importer, head: tuple[Term, ...], call: list[str]) -> _E:
    """The condition under which a call with arguments ``call`` matches a clause head."""
    conds: list[_E] = []
    for h, a in zip(head, call, strict=True):
        if isinstance(h, Var):
            continue
        c = imp.code(h)
        if a.isdigit():
            conds.append(TRUE if int(a) == c else FALSE)
        else:
            conds.append(_E("eq", (a, imp.render(str(c)))))
    return _and(conds)


def _root_term(imp: _Importer, s: _Schema) -> str:
    args = [str(imp.code(a)) if _ground(a) else "1" for a in s.args]
    return s.tname + ("(" + ", ".join(args) + ")" if args else "")


def _code_term(imp: _Importer, t: Term) -> Term:
    return Var("_") if isinstance(t, Var) else Num(imp.code(t))


def _num(v: int | float) -> str:
    return repr(v)


def _collect_vars(e: _E, out: set[str]) -> None:
    if e.op == "key":
        out.update(a for a in e.items[0].args if not a.isdigit())
    elif e.op == "eq":
        out.update(str(a) for a in e.items if not str(a).isdigit())
    else:
        for x in e.items:
            if isinstance(x, _E):
                _collect_vars(x, out)


def _hide_unused(args: list[str], used: set[str]) -> list[str]:
    return [a if (a.isdigit() or a.startswith("_") or a in used) else "_" + a for a in args]


def _walk(t: Term, subst: dict[str, Term]) -> Term:
    seen: set[str] = set()
    while isinstance(t, Var) and t.name in subst and t.name not in seen:
        seen.add(t.name)
        t = subst[t.name]
    if isinstance(t, Compound):
        return Compound(t.name, tuple(_walk(a, subst) for a in t.args))
    return t


def _goal_of(
    imp: _Importer,
    name: str,
    hargs: tuple[Term, ...],
    env: dict[str, str],
    goals: dict[tuple[str, int], list[tuple[tuple[Term, ...], Term, Clause]]],
    shown: str,
) -> _E:
    """SEED's getGoal: the first goal clause whose head matches the instance (postcondition p).

    The result is ``(m1 and g1) or (not m1 and m2 and g2) or ...`` where ``m_i`` says that
    clause i's head matches (equalities on the schema's head variables) and ``g_i`` is its
    key conjunction; no matching clause: ``false``.
    """
    alts: list[_E] = []
    earlier: list[_E] = []
    for gargs, gbody, gc in goals.get((name, len(hargs)), []):
        imp.goal_used.add(id(gc))
        subst: dict[str, Term] = {}
        g_r = tuple(_rename(a, "#g") for a in gargs)
        if not _unify(Compound("h", g_r), Compound("h", hargs), subst):
            continue
        conds: list[_E] = []
        ok = True
        for hv, nm in env.items():
            t = _walk(Var(hv), subst)
            if isinstance(t, Var):
                if t.name in env and env[t.name] != nm and nm < env[t.name]:
                    conds.append(_E("eq", (nm, env[t.name])))
            elif _ground(t):
                conds.append(_E("eq", (nm, imp.render(str(imp.code(t))))))
            else:
                ok = False
        if not ok:
            imp.warn(
                "S212",
                gc,
                f"goal for '{shown}': its head binds a variable to a compound "
                f"with variables; this goal clause is not used",
            )
            continue
        body_env: dict[str, str] = {}
        for gv in {v for a in g_r for v in _vars(a, [])}:
            t = _walk(Var(gv), subst)
            if isinstance(t, Var) and t.name in env:
                body_env[gv[:-2]] = env[t.name]
            elif not isinstance(t, Var) and _ground(t):
                body_env[gv[:-2]] = str(imp.code(t))
        cond = imp.condition(gbody, body_env, gc, f"goal of '{shown}'")
        match = _and(conds)
        alts.append(_and([*(_not(m) for m in earlier), match, cond]))
        earlier.append(match)
        if match.op == "true":
            break
    return _or(alts)


def _behavior(
    imp: _Importer,
    s: _Schema,
    tname: str,
    head_args: list[str],
    env: dict[str, str],
    post: _E,
    used: set[str],
    resources: set[str],
    unmapped: list[str],
    shown: str,
) -> str:
    spec = None
    if imp.bmap is not None:
        spec = imp.bmap.leaves.get(f"{s.name}/{len(s.args)}") or imp.bmap.leaves.get(s.name)
    dyn = _DYNAMIC_BUILTINS.get((s.name, len(s.args)))
    if dyn and spec is None:
        imp.warn(
            "S213",
            s.clause,
            f"leaf '{shown}' is a SEED built-in that {dyn}; it becomes a "
            f"monitor and that run-time effect is dropped",
        )
    parts = []
    if spec is None:
        unmapped.append(shown)
        parts.append("monitor")
        if post.op != "false":
            parts.append("until " + _fmt(post))
    else:
        # $1, $2, ... name the leaf's arguments
        aenv = dict(env)
        for i, a in enumerate(s.args):
            if isinstance(a, Var) and a.name != "_":
                aenv[f"ARG__{i + 1}"] = env[a.name]
            elif isinstance(a, Var):
                aenv[f"ARG__{i + 1}"] = head_args[i]
            else:
                aenv[f"ARG__{i + 1}"] = head_args[i]
        parts.append(spec.primitive)
        if spec.target is not None:
            tt = _parse_map_term(imp, spec.target, f"behavior '{s.name}' target")
            parts.append(_map_target(imp, tt, aenv, shown))
        res = spec.resources or (("arm",) if spec.primitive in MOVING_PRIMITIVES else ())
        if res:
            parts.append("on " + ", ".join(res))
            resources.update(res)
        if spec.primitive == "monitor" and post.op != "false":
            parts.append("until " + _fmt(post))
        effs = []
        for e in spec.effects:
            neg = e.strip().startswith("-")
            et = _parse_map_term(imp, e.strip().lstrip("-").strip(), f"behavior '{s.name}' effect")
            k = imp.key(et, aenv, s.clause, f"behavior map effect '{e}' of '{shown}'")
            if k.op == "key":
                effs.append(f"{_fmt(k)} := {'false' if neg else 'true'}")
                _collect_vars(k, used)
        if effs:
            parts.append("then " + ", ".join(effs))
        if spec.target is not None:
            used.update(
                aenv[f"ARG__{i + 1}"] for i in range(len(s.args)) if f"${i + 1}" in spec.target
            )
    _collect_vars(post, used)
    for p in parts:
        used.update(re.findall(r"\b[A-Z_][A-Za-z0-9_]*\b", p))
    head = tname + ("(" + ", ".join(_hide_unused(head_args, used)) + ")" if head_args else "")
    line = f"behavior {head} " + " ".join(parts)
    if len(line) > 100:  # one clause per line: 'until' and 'then' on their own
        first = [p for p in parts if not p.startswith(("until ", "then "))]
        rest = [p for p in parts if p.startswith(("until ", "then "))]
        line = f"behavior {head} " + " ".join(first) + "".join("\n    " + p for p in rest)
    return f"% {imp.file}:{s.clause.line}: {shown}\n{line}"


def _parse_map_term(imp: _Importer, text: str, what: str) -> Term:
    src = re.sub(r"\$(\d+)", r"ARG__\1", text) + " ."
    try:
        cs = read_clauses(src)
    except ReadError as exc:
        raise _map_error(
            imp.bmap.file if imp.bmap else "<map>",
            f"{what}: '{text}' is not a term ({exc.message})",
        ) from None
    if len(cs) != 1:
        raise _map_error(
            imp.bmap.file if imp.bmap else "<map>", f"{what}: '{text}' is not one term"
        )
    return cs[0].term


def _map_target(imp: _Importer, t: Term, env: dict[str, str], shown: str) -> str:
    hp = _head_parts(t)
    if hp is None:
        raise _map_error(
            imp.bmap.file if imp.bmap else "<map>",
            f"target '{show(t)}' of '{shown}' must be an atom or compound term",
        )
    args = []
    for a in hp[1]:
        r = imp.arg(a, env)
        if r is None:
            raise _map_error(
                imp.bmap.file if imp.bmap else "<map>",
                f"target '{show(t)}' of '{shown}': argument '{show(a)}' is neither a "
                f"constant nor $N",
            )
        args.append(r)
    return imp.name(hp[0], "target") + ("(" + ", ".join(args) + ")" if args else "")


def _assemble(
    imp: _Importer,
    file: str,
    schema_lines: list[str],
    behavior_lines: list[str],
    root: str | None,
    resources: set[str],
    unmapped: list[str],
    uses_map: bool,
    kept: list[_Schema],
) -> str:
    out: list[str] = []
    out.append(f"% Imported from the SEED long-term memory {file}")
    out.append("% by 'hrcdsl import seed' (docs/seed.md); edit freely.")
    if unmapped:
        why = "no behavior map was given" if not uses_map else "the behavior map does not list them"
        out.append(f"% {len(unmapped)} leaves are 'monitor' behaviors because {why}:")
        line = "%   "
        for u in unmapped:
            if len(line) + len(u) > 96:
                out.append(line.rstrip(", "))
                line = "%   "
            line += u + ", "
        out.append(line.rstrip(", "))
    out.append("")
    bm = imp.bmap
    out.append(f"robot {bm.robot if bm else 'iiwa'}")
    if bm and bm.balance is not None:
        out.append(f"balance {bm.balance!r}")
    if bm and bm.mode:
        out.append(f"mode {bm.mode}")
    if root:
        out.append(f"root {root}")
    out.append("")
    if imp.codes:
        out.append("% SEED constants, one integer each (task heads use the numbers: a parameter")
        out.append("% in a head is not folded yet, issue 13 item 1)")
        heads_only: list[str] = []
        for txt, n in imp.codes.items():
            decl = f"param {imp.pnames[n]} = {n}"
            if n not in imp.rendered:  # only in heads: a comment, not an unused parameter
                heads_only.append(f"{n} = {txt}")
                continue
            if imp.pnames[n] != txt:
                decl += f"    % {txt}"
            out.append(decl)
        if heads_only:
            line = "% only in heads:"
            for item in heads_only:
                if len(line) + len(item) > 96:
                    out.append(line.rstrip(","))
                    line = "%  "
                line += f" {item},"
            out.append(line.rstrip(","))
        out.append("")
    if bm and bm.targets:
        for t in bm.targets:
            tt = _parse_map_term(imp, t.term, "target")
            name = _map_target(imp, tt, {}, "the behavior map")
            at = ", ".join(_num(v) for v in t.at)
            area = f" area {_num(t.area)}" if t.area is not None else ""
            out.append(f"target {name} at ({at}) radius {_num(t.radius)}{area}")
        out.append("")
    if resources:
        out.append("resource " + ", ".join(sorted(resources)))
        out.append("")
    n = max(1, len(imp.codes))
    if imp.families:
        out.append("% WM keys (SEED: true when non-zero)")
    for (fam, _ar), dom in sorted(imp.families.items()):
        idx = []
        for d in dom:
            if d is None or not d:
                idx.append(f"1..{n}")
            else:
                lo, hi = min(d), max(d)
                idx.append(str(lo) if lo == hi else f"{lo}..{hi}")
        out.append(f"var {fam}" + (f"({', '.join(idx)})" if idx else "") + " = false")
    if imp.families:
        out.append("")
    out.extend(schema_lines)
    out.extend(behavior_lines)
    if not any(s.entries is not None for s in kept) and behavior_lines:
        calls = []
        for s in kept:
            args = ", ".join(str(imp.code(a)) if _ground(a) else "1" for a in s.args)
            calls.append(f"({s.tname}{'(' + args + ')' if s.args else ''}, true)")
        out.append("")
        out.append("schema(" + imp.name("seed_alive") + ", [" + ", ".join(calls) + "], false).")
    return "\n".join(out).rstrip() + "\n"

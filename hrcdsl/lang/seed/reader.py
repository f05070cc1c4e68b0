"""A small Prolog term reader for SEED's long-term memory files.

SEED (the reference paper's executive) keeps its long-term memory as Prolog
clauses read by ECLiPSe. This reader covers what those files use: atoms
(plain, symbolic, ``'quoted'``), variables, numbers, ``"strings"``, compound
terms, lists (``[a, b]``, ``[H|T]``), ``{}``, comments (``%`` and
``/* */``) and operators, including ones declared with ``:- op(P, T, N)``
while reading. SEED's own declarations (``op(500, xfy, .)`` and
``op(600, fx, -)``) are in force from the start, so a file that omits them
reads as SEED reads it.

It is bounded and never raises anything but :class:`ReadError`: at most
20 000 000 characters, nesting at most 1 000 levels, no NUL bytes.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field

MAX_CHARS = 20_000_000
MAX_DEPTH = 1_000


class ReadError(Exception):
    """Input that is not a SEED/Prolog clause file: a message and a 1-based position."""

    def __init__(self, message: str, line: int = 1, column: int = 1) -> None:
        super().__init__(message)
        self.message = message
        self.line = line
        self.column = column


# ---------------------------------------------------------------- terms


@dataclass(frozen=True)
class Atom:
    """A Prolog atom (``water``, ``'Map2Memory.prolog'``, ``[]``)."""

    name: str


@dataclass(frozen=True)
class Var:
    """A variable (``Obj``, ``_15314``, ``_``)."""

    name: str


@dataclass(frozen=True)
class Num:
    """An integer or float literal."""

    value: int | float


@dataclass(frozen=True)
class Str:
    """A double-quoted string (``"TRUE"``)."""

    value: str


@dataclass(frozen=True)
class Compound:
    """``name(args...)``; lists are ``'[|]'(Head, Tail)`` ending in ``Atom('[]')``."""

    name: str
    args: tuple[Term, ...]


Term = Atom | Var | Num | Str | Compound

NIL = Atom("[]")
CONS = "[|]"


@dataclass(frozen=True)
class Clause:
    """One top-level term and the 1-based line/column where it starts."""

    term: Term
    line: int
    column: int
    end_line: int


# ---------------------------------------------------------------- lexer

_SYMBOL_CHARS = set("+-*/\\^<>=~:.?@#&$")
_SOLO = set("!;")
_PUNCT = set("()[]{},|")


class _Tok:
    """One token (a plain slotted class: the lexer makes millions on a large file)."""

    __slots__ = ("col", "funct", "kind", "line", "pre_ws", "text", "value")

    def __init__(
        self,
        kind: str,  # atom, qatom, var, num, str, punct, end, eof
        text: str,
        value: object,
        line: int,
        col: int,
        pre_ws: bool,  # layout before the token
        funct: bool = False,  # an atom immediately followed by '('
    ) -> None:
        self.kind = kind
        self.text = text
        self.value = value
        self.line = line
        self.col = col
        self.pre_ws = pre_ws
        self.funct = funct


_NUM_RE = re.compile(r"\d+(?:\.\d+)?(?:[eE][+-]?\d+)?")
_NAME_RE = re.compile(r"\w*")
_LAYOUT_RE = re.compile(r"(?:[ \t\r\n\f\v]+|%[^\n]*)+")


class _Lexer:
    def __init__(self, text: str) -> None:
        self.s = text
        self.i = 0
        self.line = 1
        self.lstart = 0

    def _pos(self, i: int) -> tuple[int, int]:
        return self.line, i - self.lstart + 1

    def _advance_to(self, j: int) -> None:
        s = self.s
        k = s.find("\n", self.i, j)
        while k != -1:
            self.line += 1
            self.lstart = k + 1
            k = s.find("\n", k + 1, j)
        self.i = j

    def _skip_layout(self) -> bool:
        s, n = self.s, len(self.s)
        start = self.i
        while self.i < n:
            m = _LAYOUT_RE.match(s, self.i)
            if m is not None:
                self._advance_to(m.end())
            elif s.startswith("/*", self.i):
                line, col = self._pos(self.i)
                j = s.find("*/", self.i + 2)
                if j == -1:
                    raise ReadError("unterminated '/* ... */' comment", line, col)
                self._advance_to(j + 2)
            else:
                break
        return self.i > start

    def _quoted(self, q: str) -> str:
        s, n = self.s, len(self.s)
        line, col = self._pos(self.i)
        j = self.i + 1
        out: list[str] = []
        while True:
            if j >= n:
                raise ReadError(
                    f"unterminated quoted {'atom' if q == chr(39) else 'string'}", line, col
                )
            c = s[j]
            if c == q:
                if j + 1 < n and s[j + 1] == q:
                    out.append(q)
                    j += 2
                    continue
                break
            if c == "\\" and j + 1 < n:
                e = s[j + 1]
                out.append({"n": "\n", "t": "\t", "\\": "\\", "'": "'", '"': '"'}.get(e, e))
                j += 2
                continue
            out.append(c)
            j += 1
        self._advance_to(j + 1)
        return "".join(out)

    def next(self) -> _Tok:
        ws = self._skip_layout()
        s, n = self.s, len(self.s)
        if self.i >= n:
            line, col = self._pos(self.i)
            return _Tok("eof", "", None, line, col, ws)
        line, col = self._pos(self.i)
        c = s[self.i]
        start = self.i
        if "0" <= c <= "9":
            m = _NUM_RE.match(s, self.i)
            assert m is not None  # an ASCII digit always starts a number
            txt = m.group(0)
            self._advance_to(m.end())
            val: int | float = float(txt) if any(ch in txt for ch in ".eE") else int(txt)
            return _Tok("num", txt, val, line, col, ws)
        if c.isalpha() or c == "_":
            m = _NAME_RE.match(s, self.i)
            if m is None or not m.group(0):
                raise ReadError(f"unexpected character {c!r}", line, col)
            self._advance_to(m.end())
            txt = m.group(0)
            kind = "var" if (txt[0].isupper() or txt[0] == "_") else "atom"
            if not txt[0].isascii():
                kind = "atom"
            return self._tok(kind, txt, txt, line, col, ws)
        if c == "'":
            v = self._quoted("'")
            return self._tok("qatom", s[start : self.i], v, line, col, ws)
        if c == '"':
            v = self._quoted('"')
            return _Tok("str", s[start : self.i], v, line, col, ws)
        if c == "`":
            v = self._quoted("`")
            return _Tok("str", s[start : self.i], v, line, col, ws)
        if c in _PUNCT:
            self._advance_to(self.i + 1)
            return _Tok("punct", c, c, line, col, ws)
        if c in _SOLO:
            self._advance_to(self.i + 1)
            return self._tok("atom", c, c, line, col, ws)
        if c in _SYMBOL_CHARS:
            j = self.i
            while j < n and s[j] in _SYMBOL_CHARS:
                j += 1
            txt = s[self.i : j]
            if txt == "." and (j >= n or s[j] in " \t\r\n%\f\v"):
                self._advance_to(j)
                return _Tok("end", ".", ".", line, col, ws)
            self._advance_to(j)
            return self._tok("atom", txt, txt, line, col, ws)
        raise ReadError(f"unexpected character {c!r}", line, col)

    def _tok(self, kind: str, text: str, value: object, line: int, col: int, ws: bool) -> _Tok:
        funct = self.i < len(self.s) and self.s[self.i] == "("
        return _Tok(kind, text, value, line, col, ws, funct)


# ---------------------------------------------------------------- operators


@dataclass
class OpTable:
    """Prefix and infix operators: name -> (priority, type)."""

    prefix: dict[str, tuple[int, str]] = field(default_factory=dict)
    infix: dict[str, tuple[int, str]] = field(default_factory=dict)

    @staticmethod
    def seed() -> OpTable:
        """Standard Prolog operators plus SEED's ``op(500, xfy, .)`` and ``op(600, fx, -)``."""
        t = OpTable()
        for p, typ, names in [
            (1200, "xfx", ":- -->"),
            (1100, "xfy", "; |"),
            (1050, "xfy", "->"),
            (1000, "xfy", ","),
            (700, "xfx", "= \\= == \\== @< @> @=< @>= =.. is =:= =\\= < > =< >="),
            (500, "yfx", "+ - /\\ \\/"),
            (400, "yfx", "* / // rem mod << >>"),
            (200, "xfx", "**"),
            (200, "xfy", "^"),
            (500, "xfy", "."),
        ]:
            for nm in names.split():
                t.infix[nm] = (p, typ)
        for p, typ, names in [
            (1200, "fx", ":- ?-"),
            (1150, "fx", "dynamic discontiguous"),
            (900, "fy", "\\+"),
            (200, "fy", "\\ +"),
            (600, "fx", "-"),
        ]:
            for nm in names.split():
                t.prefix[nm] = (p, typ)
        return t

    def declare(self, priority: int, typ: str, name: str) -> None:
        """Apply ``op(priority, typ, name)``; priority 0 removes the operator."""
        table = self.prefix if typ in ("fx", "fy") else self.infix
        if typ in ("xf", "yf"):
            return  # postfix operators are not used by SEED; ignored
        if priority == 0:
            table.pop(name, None)
        else:
            table[name] = (priority, typ)


# ---------------------------------------------------------------- parser


class _Parser:
    def __init__(self, text: str, ops: OpTable) -> None:
        self.lx = _Lexer(text)
        self.ops = ops
        self.tok = self.lx.next()
        self.depth = 0

    def _adv(self) -> _Tok:
        t = self.tok
        self.tok = self.lx.next()
        return t

    def _err(self, msg: str, t: _Tok | None = None) -> ReadError:
        t = t or self.tok
        return ReadError(msg, t.line, t.col)

    def _expect(self, text: str, opened: _Tok | None = None) -> _Tok:
        if self.tok.kind == "punct" and self.tok.text == text:
            return self._adv()
        got = "end of file" if self.tok.kind == "eof" else repr(self.tok.text)
        where = f" (to close the {opened.text!r} at {opened.line}:{opened.col})" if opened else ""
        raise self._err(f"expected {text!r}{where}, found {got}")

    def _is_term_start(self, t: _Tok) -> bool:
        if t.kind in ("atom", "qatom", "var", "num", "str"):
            return True
        return t.kind == "punct" and t.text in "([{"

    def parse(self, maxp: int) -> Term:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self._err(f"terms nested deeper than {MAX_DEPTH} levels")
        try:
            left, lp = self._primary(maxp)
            return self._infix(left, lp, maxp)
        finally:
            self.depth -= 1

    def _infix(self, left: Term, lp: int, maxp: int) -> Term:
        while True:
            t = self.tok
            if t.kind == "atom" or (t.kind == "punct" and t.text in ",|"):
                name = t.text
                if t.kind == "punct" and name == "|":
                    name = ";"
                op = self.ops.infix.get(name)
                if op is None:
                    return left
                p, typ = op
                la = p - 1 if typ[0] == "x" else p
                ra = p - 1 if typ[2] == "x" else p
                if p > maxp or lp > la:
                    return left
                self._adv()
                right = self.parse(ra)
                left, lp = Compound(name, (left, right)), p
                continue
            return left

    def _args(self) -> tuple[Term, ...]:
        opened = self._expect("(")
        args = [self.parse(999)]
        while self.tok.kind == "punct" and self.tok.text == ",":
            self._adv()
            args.append(self.parse(999))
        self._expect(")", opened)
        return tuple(args)

    def _primary(self, maxp: int) -> tuple[Term, int]:
        t = self.tok
        if t.kind == "eof":
            raise self._err("unexpected end of file inside a clause (missing ')' , ']' or '.'?)")
        if t.kind == "end":
            raise self._err("unexpected '.': a term is missing")
        if t.kind == "num":
            self._adv()
            return Num(t.value), 0  # type: ignore[arg-type]
        if t.kind == "str":
            self._adv()
            return Str(str(t.value)), 0
        if t.kind == "var":
            self._adv()
            return Var(t.text), 0
        if t.kind == "punct":
            if t.text == "(":
                self._adv()
                inner = self.parse(1200)
                self._expect(")", t)
                return inner, 0
            if t.text == "[":
                self._adv()
                if self.tok.kind == "punct" and self.tok.text == "]":
                    self._adv()
                    return NIL, 0
                items = [self.parse(999)]
                while self.tok.kind == "punct" and self.tok.text == ",":
                    self._adv()
                    items.append(self.parse(999))
                tail: Term = NIL
                if self.tok.kind == "punct" and self.tok.text == "|":
                    self._adv()
                    tail = self.parse(999)
                self._expect("]", t)
                for it in reversed(items):
                    tail = Compound(CONS, (it, tail))
                return tail, 0
            if t.text == "{":
                self._adv()
                if self.tok.kind == "punct" and self.tok.text == "}":
                    self._adv()
                    return Atom("{}"), 0
                inner = self.parse(1200)
                self._expect("}", t)
                return Compound("{}", (inner,)), 0
            raise self._err(f"unexpected {t.text!r}")
        # atoms (plain, quoted, symbolic)
        name = str(t.value)
        self._adv()
        if t.funct:
            return Compound(name, self._args()), 0
        if t.kind == "atom" and name == "-" and self.tok.kind == "num" and not self.tok.pre_ws:
            n = self._adv()
            return Num(-n.value), 0  # type: ignore[operator]
        pre = self.ops.prefix.get(name) if t.kind == "atom" else None
        if pre is not None and self._is_term_start(self.tok) and not self._infix_next_as_operand():
            p, typ = pre
            if p > maxp:
                p = 999
            ra = p - 1 if typ == "fx" else p
            arg = self.parse(ra)
            return Compound(name, (arg,)), p
        p = (
            self.ops.prefix.get(name, self.ops.infix.get(name, (0, "")))[0]
            if t.kind == "atom"
            else 0
        )
        return Atom(name), (p if p <= maxp else 0)

    def _infix_next_as_operand(self) -> bool:
        # "- (a, b)" style is an operand; an infix operator right after a prefix op name
        # (e.g. "- = x") means the prefix name is an atom.
        t = self.tok
        return (
            t.kind == "atom"
            and t.text in self.ops.infix
            and not t.funct
            and t.text not in self.ops.prefix
        )

    def clause(self) -> Clause | None:
        if self.tok.kind == "eof":
            return None
        start = self.tok
        term = self.parse(1200)
        if self.tok.kind != "end":
            got = "end of file" if self.tok.kind == "eof" else repr(self.tok.text)
            raise self._err(f"expected an operator or '.' ending the clause, found {got}")
        end = self._adv()
        return Clause(term, start.line, start.col, end.line)


def _check_text(text: str) -> None:
    if len(text) > MAX_CHARS:
        raise ReadError(f"file too large: {len(text)} characters (limit {MAX_CHARS:,})")
    k = text.find("\x00")
    if k != -1:
        line = text.count("\n", 0, k) + 1
        raise ReadError(
            "binary file (NUL byte): not a Prolog text", line, k - text.rfind("\n", 0, k)
        )


def read_clauses(text: str, ops: OpTable | None = None) -> list[Clause]:
    """All clauses of ``text``; ``:- op(P, T, N)`` directives take effect as they are read.

    Raises :class:`ReadError` (with a 1-based line and column) on any input
    that is not a well-formed clause file.
    """
    _check_text(text)
    table = ops or OpTable.seed()
    p = _Parser(text, table)
    out: list[Clause] = []
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 8 * MAX_DEPTH + 2000))
    try:
        while True:
            c = p.clause()
            if c is None:
                return out
            out.append(c)
            _apply_op_directive(c.term, table)
    except RecursionError:
        raise ReadError(
            f"terms nested deeper than {MAX_DEPTH} levels", p.tok.line, p.tok.col
        ) from None
    finally:
        sys.setrecursionlimit(old)


def _apply_op_directive(t: Term, table: OpTable) -> None:
    if not (isinstance(t, Compound) and t.name == ":-" and len(t.args) == 1):
        return
    d = t.args[0]
    if not (isinstance(d, Compound) and d.name == "op" and len(d.args) == 3):
        return
    pr, ty, nm = d.args
    if not (
        isinstance(pr, Num)
        and isinstance(pr.value, int)
        and isinstance(ty, Atom)
        and ty.name in ("xfx", "xfy", "yfx", "fy", "fx", "xf", "yf")
    ):
        return
    names = list_items(nm) if isinstance(nm, Compound) and nm.name == CONS else [nm]
    for n in names or []:
        if isinstance(n, Atom) and 0 <= pr.value <= 1200:
            table.declare(pr.value, ty.name, n.name)


def list_items(t: Term) -> list[Term] | None:
    """The elements of a proper list, or None when ``t`` is not one."""
    out: list[Term] = []
    while isinstance(t, Compound) and t.name == CONS and len(t.args) == 2:
        out.append(t.args[0])
        t = t.args[1]
    return out if t == NIL else None


def show(t: Term) -> str:
    """Prolog-like text of a term (for messages and the legend)."""
    if isinstance(t, Atom):
        return (
            t.name
            if re.fullmatch(r"[a-z][A-Za-z0-9_]*|\[\]|[+\-*/\\^<>=~:.?@#&$]+", t.name)
            else "'" + t.name.replace("'", "''") + "'"
        )
    if isinstance(t, Var):
        return t.name
    if isinstance(t, Num):
        return repr(t.value)
    if isinstance(t, Str):
        return '"' + t.value + '"'
    if t.name == CONS:
        items: list[str] = []
        cur: Term = t
        while isinstance(cur, Compound) and cur.name == CONS and len(cur.args) == 2:
            items.append(show(cur.args[0]))
            cur = cur.args[1]
        return "[" + ", ".join(items) + ("" if cur == NIL else "|" + show(cur)) + "]"
    if t.name == "." and len(t.args) == 2:
        return f"{show(t.args[0])}.{show(t.args[1])}"
    if t.name == "-" and len(t.args) == 1:
        return "-" + show(t.args[0])
    return show(Atom(t.name)) + "(" + ", ".join(show(a) for a in t.args) + ")"

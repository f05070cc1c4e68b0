"""The direct parser: recursive descent over one regular-expression scan, the AST built in place.

The first stage of the parser's fast path (:mod:`hrcdsl.lang.parser`). It
reads declarations one after another and builds exactly the nodes and spans
that lark's LALR(1) parse with :class:`~hrcdsl.lang.parser._Builder` builds;
at the first declaration it does not take (a syntax error, a behavior
plugin, a word whose contextual reading needs the LALR state, nesting too
deep), it stops, and :class:`~hrcdsl.lang.lalr.FastParser` parses the rest
of the text from that declaration's first token (which may raise
:class:`~hrcdsl.lang.lalr.Fallback`: lark then re-parses, so every message is
lark's). That split is exact: a declaration is only taken when the token
after it is the end or a declaration keyword (the same token lark's
contextual lexer reads there), and the LALR parse of the text after a
complete declaration is that of a fresh text (the grammar is ``item*``; the
``ParseCache`` relies on the same).

Why it is faster than the LALR loop (``bench/compile.py``): no token objects
(the scan gives each token's text and start offset; a line and column are
computed only where a span needs them, from a cursor on the current line),
no parser stacks and no rule callbacks (a node is built where its last token
is read), one function per precedence level only where an operator is
actually met, spans made with ``tuple.__new__`` (:class:`Span` is a named
tuple).

Contextual keywords (lark's ``lexer="contextual"``): a word is a keyword only
where the LALR state accepts that keyword. Here a word is read as a keyword
only at positions where the grammar accepts it (``schema`` after a
declaration, ``and`` after an operand, ``true`` where an operand starts, ...)
and as a name where only a name (or an operand) can start; every other word
where no name can stand (which lark might split into a keyword and a name:
``android`` after an operand is ``and roid``) makes the declaration go to
the LALR parser. ``tests/lang/test_direct.py`` compares both on generated
programs full of keyword-like names and on every example.
"""

from __future__ import annotations

import bisect
import itertools
import re
from collections.abc import Callable
from typing import Any

from hrcdsl.diagnostics import Span, fast_maker
from hrcdsl.lang import ast

MAX_DEPTH = 64
"""Deepest expression nesting accepted: deeper goes to the LALR parser, which reports it (also
bounds Python's own parser in :mod:`hrcdsl.ltm`; :mod:`hrcdsl.lang.parser` re-exports it)."""

DECL_KEYWORDS = (
    "robot",
    "balance",
    "mode",
    "param",
    "target",
    "resource",
    "var",
    "define",
    "schema",
    "behavior",
    "include",
    "plugin",
    "root",
)
"""The words that start a declaration (the keywords lark accepts after a complete one)."""
DECL_WORDS = frozenset(DECL_KEYWORDS)

PRIMITIVES = frozenset(("reach", "tap", "hold", "follow", "monitor"))
_CMP = frozenset(("==", "!=", "<=", ">=", "<", ">"))
_PUNCT = ("..", ":=", "==", "!=", "<=", ">=", "(", ")", "[", "]", ",", ".", ":", "=",
          "<", ">", "+", "-", "*", "/")
_BLANK = " \t\f\r\n"
_ARG_END = frozenset((",", ")"))
_OPERAND_WORDS = frozenset(("true", "false", "not", "all", "any"))
"""The keywords that can start an operand (every other word there is a name)."""

_TOKEN = (
    r"[a-z][A-Za-z0-9_]*+"  # NAME (or a keyword)
    r"|\.\.|[:=!<>]=|[()\[\],.:=<>+\-*/]"  # punctuation, the two-character ones first
    r"|[0-9]+(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?"  # NUMBER
    r"|[A-Z_][A-Za-z0-9_]*+"  # VAR
    r'|"[^"\n]*+"'  # STRING
    r"|(?s:.)"  # anything else: one character (never taken)
)
"""A token: the lexer's alternatives (they start with different characters, so their order,
chosen for speed, does not matter, but for the punctuation's: longest first). The possessive
``*+`` (nothing after a run of these characters can match one of them, so giving one back
never helps) spares the regular-expression engine its backtracking records: about 20 % of
the scan."""
_LEX = re.compile(r"(?:" + _TOKEN + r")[ \t\f\r\n]*+(?:%[^\n]*+[ \t\f\r\n]*+)*+")
"""One lexeme: a token with the blanks and comments after it."""
_TOKEN_RE = re.compile(_TOKEN)
_LEADING = re.compile(r"(?:[ \t\f\r\n]+|%[^\n]*)*")

# the precedence levels of the expression grammar (grammar/hrc.lark), loosest first
_EXPR, _OR, _AND, _NOT, _CMPL, _ADD, _MUL, _UNARY = 0, 1, 2, 3, 4, 5, 6, 7
"""``_EXPR``: where an ``expr`` starts (the same operators as ``_OR``, and a quantifier)."""
_BINARY: dict[str, int] = {
    "or": _OR, "and": _AND, **dict.fromkeys(_CMP, _CMPL),
    "+": _ADD, "-": _ADD, "*": _MUL, "/": _MUL,
}
"""The binary operators and their levels (the right operand binds one level tighter;
``==`` ... take sums, so ``_CMPL + 1 == _ADD``)."""

# the nodes' constructors (diagnostics.fast_maker: the same nodes, built faster)
_Arith = fast_maker(ast.Arith)
_BalanceDecl = fast_maker(ast.BalanceDecl)
_BehaviorDecl = fast_maker(ast.BehaviorDecl)
_Bool = fast_maker(ast.Bool)
_BoolOp = fast_maker(ast.BoolOp)
_Call = fast_maker(ast.Call)
_Compare = fast_maker(ast.Compare)
_DefineDecl = fast_maker(ast.DefineDecl)
_Effect = fast_maker(ast.Effect)
_ForEach = fast_maker(ast.ForEach)
_Ident = fast_maker(ast.Ident)
_IncludeDecl = fast_maker(ast.IncludeDecl)
_ModeDecl = fast_maker(ast.ModeDecl)
_Neg = fast_maker(ast.Neg)
_Not = fast_maker(ast.Not)
_Num = fast_maker(ast.Num)
_ParamDecl = fast_maker(ast.ParamDecl)
_PluginDecl = fast_maker(ast.PluginDecl)
_Quant = fast_maker(ast.Quant)
_Range = fast_maker(ast.Range)
_ResourceDecl = fast_maker(ast.ResourceDecl)
_RobotDecl = fast_maker(ast.RobotDecl)
_RootDecl = fast_maker(ast.RootDecl)
_SchemaDecl = fast_maker(ast.SchemaDecl)
_Subtask = fast_maker(ast.Subtask)
_TargetDecl = fast_maker(ast.TargetDecl)
_Var = fast_maker(ast.Var)
_VarDecl = fast_maker(ast.VarDecl)


class _Decline(Exception):
    """The declaration being read is left to the LALR parser."""


def tokens(text: str, pos: int, end: int) -> tuple[list[str], list[int]]:
    """The tokens of ``text[pos:end]`` and their start offsets, with ``""`` at the end.

    The blanks and comments after a token are scanned with it (one lexeme per
    token, so offsets are a running sum of lengths) and stripped off again:
    blanks with ``str.rstrip``, the few lexemes with a comment by matching
    the token alone. No token is empty, so ``""`` marks the end.
    """
    pos = _LEADING.match(text, pos, end).end()  # type: ignore[union-attr]
    lexemes = _LEX.findall(text, pos, end)
    starts = list(itertools.accumulate(map(len, lexemes), initial=pos))
    toks = list(map(str.rstrip, lexemes, itertools.repeat(_BLANK)))
    toks.append("")
    c = text.find("%", pos, end)
    while c >= 0:  # a comment (or a '%' in a string): cut the lexeme it is in to its token
        i = bisect.bisect_right(starts, c) - 1
        toks[i] = _TOKEN_RE.match(text, starts[i], end).group()  # type: ignore[union-attr]
        c = text.find("%", starts[i + 1], end)
    return toks, starts


def parse_prefix(
    text: str, pos: int, end: int, first_line: int, file: str
) -> tuple[list[Any], int | None, int]:
    """The declarations at the start of ``text[pos:end]`` that this parser takes.

    Returns ``(declarations, offset, line)``: ``offset`` is where the first
    declaration not taken starts (``None`` when all of the text was taken)
    and ``line`` its line number.
    """
    V, P = tokens(text, pos, end)
    line0 = text.rfind("\n", 0, pos) + 1
    LS = [line0]
    nl = text.find("\n", pos, end)
    while nl >= 0:  # line starts (one C call per line)
        LS.append(nl + 1)
        nl = text.find("\n", nl + 1, end)
    LS.append(end + 1)  # a sentinel past every offset (bisect_right gives the same lines)
    bis: Callable[[list[int], int], int] = bisect.bisect_right
    # The line cursor: cl is the number of the line from offset cs (its start) to cn (the
    # next line's start). Positions are only looked up for the current token k, and k
    # only grows, so the cursor only moves forward, once per line (by a bisection: blank
    # and comment lines are skipped at once); a bisection per lookup was 12 % of a parse.
    cl, cs, cn = first_line, LS[0], LS[1]

    def to_line(p: int) -> None:
        """Move the cursor to the line of offset ``p``."""
        nonlocal cl, cs, cn
        j = bis(LS, p) - 1
        cl, cs, cn = first_line + j, LS[j], LS[j + 1]
    f = file
    k = 0  # the current token
    dep = 1  # nesting depth of the expression just built
    SpanC = Span
    new = tuple.__new__
    Call, Num, BoolOp, Compare, Arith = _Call, _Num, _BoolOp, _Compare, _Arith

    def tok_span() -> Span:
        """The span of token ``k`` (tokens never span lines)."""
        p = P[k]
        if p >= cn:
            to_line(p)
        col = p - cs + 1
        return new(SpanC, (f, cl, col, cl, col + len(V[k])))

    def at() -> tuple[int, int]:
        """``(line, column)`` of token ``k``."""
        p = P[k]
        if p >= cn:
            to_line(p)
        return cl, p - cs + 1

    def expect(t: str) -> None:
        nonlocal k
        if V[k] != t:
            raise _Decline
        k += 1

    def name_tok() -> tuple[str, Span]:
        """A NAME where only a name can stand (every word is then a name)."""
        nonlocal k
        w = V[k]
        if not ("a" <= w < "{"):
            raise _Decline
        sp = tok_span()
        k += 1
        return w, sp

    def term() -> ast.Call:
        """``NAME [ "(" expr ("," expr)* ")" ]`` (the ``term`` and ``head`` rules)."""
        nonlocal k, dep
        w = V[k]
        if not ("a" <= w < "{"):
            raise _Decline
        p = P[k]
        if p >= cn:
            to_line(p)
        col = p - cs + 1
        ln = cl
        nspan = new(SpanC, (f, ln, col, ln, col + len(w)))
        k += 1
        if V[k] != "(":
            dep = 1
            return Call(w, (), nspan, nspan)
        k += 1
        args: tuple[Any, ...] = ()  # mostly one argument: one tuple, no list
        d = 1
        while True:
            a = V[k]
            if "0" <= a < ":" and V[k + 1] in _ARG_END:  # a number alone: as climb() reads it
                p = P[k]
                if p >= cn:
                    to_line(p)
                c = p - cs + 1
                value = int(a) if a.isdigit() and len(a) <= 4000 else float(a)
                args += (Num(value, new(SpanC, (f, cl, c, cl, c + len(a)))),)
                k += 1
            else:
                args += (climb(_EXPR),)
                if dep > d:
                    d = dep
            if V[k] != ",":
                break
            k += 1
        if V[k] != ")":
            raise _Decline
        q = P[k]
        if q >= cn:
            to_line(q)
        k += 1
        d += 1
        if d > MAX_DEPTH:
            raise _Decline
        dep = d
        return Call(w, args, new(SpanC, (f, ln, col, cl, q - cs + 2)), nspan)

    def rng() -> ast.Range:
        """``range: expr ".." expr``."""
        nonlocal dep
        lo = climb(_EXPR)
        d = dep
        expect("..")
        hi = climb(_EXPR)
        if dep > d:
            d = dep
        d += 1
        if d > MAX_DEPTH:
            raise _Decline
        dep = d
        a, b = lo.span, hi.span
        return _Range(lo, hi, new(SpanC, (f, a.line, a.column, b.end_line, b.end_column)))

    def quantifier() -> ast.Quant:
        """``(ALL | ANY) VAR IN range ":" expr``."""
        nonlocal k, dep
        kind = V[k]
        sl, sc = at()
        k += 1
        var = V[k]
        if not ("A" <= var < "[" or "_" <= var < "`"):
            raise _Decline
        var_span = tok_span()
        k += 1
        expect("in")  # only IN is accepted after the variable: any other word goes to lark
        r = rng()
        d = dep
        expect(":")
        body = climb(_EXPR)
        if dep > d:
            d = dep
        d += 1
        if d > MAX_DEPTH:
            raise _Decline
        dep = d
        b = body.span
        span = new(SpanC, (f, sl, sc, b.end_line, b.end_column))
        return _Quant(kind, var, r, body, span, var_span)  # type: ignore[arg-type]

    def climb(minl: int) -> Any:
        """An expression whose binary operators all bind at least as tight as ``minl``.

        Operators: ``or`` (n-ary), ``and`` (n-ary), ``not`` (prefix), the
        comparisons (one, not associative), ``+ -``, ``* /`` (left
        associative), unary ``-``: the grammar's ``or_expr`` ... ``unary``.
        """
        nonlocal k, dep
        w = V[k]
        left: Any
        # --- the operand (with its prefix operators)
        if "a" <= w < "{":  # a word (w < "{": its first letter is at most z)
            if w not in _OPERAND_WORDS:
                if V[k + 1] != "(":  # a bare name: the most common operand
                    p = P[k]
                    if p >= cn:
                        to_line(p)
                    col = p - cs + 1
                    nspan = new(SpanC, (f, cl, col, cl, col + len(w)))
                    left = Call(w, (), nspan, nspan)
                    k += 1
                    dep = 1
                else:
                    left = term()
            elif w == "true" or w == "false":
                left = _Bool(w == "true", tok_span())
                k += 1
                dep = 1
            elif w == "not":
                if minl > _NOT:  # lark reads a name `not` here
                    raise _Decline
                sl, sc = at()
                k += 1
                x = climb(_NOT)
                d = dep + 1
                if d > MAX_DEPTH:
                    raise _Decline
                dep = d
                b = x.span
                left = _Not(x, new(SpanC, (f, sl, sc, b.end_line, b.end_column)))
            else:  # all, any
                if minl != _EXPR:  # a name here for lark (no quantifier can start)
                    raise _Decline
                return quantifier()  # its body takes every operator after it
        elif "0" <= w < ":":
            p = P[k]
            if p >= cn:
                to_line(p)
            col = p - cs + 1
            # an integer literal longer than Python converts exactly is a float (inf)
            value: int | float = int(w) if w.isdigit() and len(w) <= 4000 else float(w)
            left = Num(value, new(SpanC, (f, cl, col, cl, col + len(w))))
            k += 1
            dep = 1
        elif "A" <= w < "[" or "_" <= w < "`":
            left = _Var(w, tok_span())
            k += 1
            dep = 1
        elif w == "(":
            k += 1
            left = climb(_EXPR)
            if V[k] != ")":
                raise _Decline
            k += 1
        elif w == "-":
            sl, sc = at()
            k += 1
            x = climb(_UNARY)
            d = dep + 1
            if d > MAX_DEPTH:
                raise _Decline
            dep = d
            b = x.span
            left = _Neg(x, new(SpanC, (f, sl, sc, b.end_line, b.end_column)))
        else:
            raise _Decline
        # --- the binary operators after it
        while True:
            op = V[k]
            level = _BINARY.get(op)
            if level is None or level < minl:
                return left
            d = dep
            if level <= _AND:  # `and`, `or`: n-ary
                operands = [left]
                while V[k] == op:
                    k += 1
                    right = climb(level + 1)
                    operands.append(right)
                    if dep > d:
                        d = dep
                a, b = left.span, right.span
                left = BoolOp(
                    op,  # type: ignore[arg-type]
                    tuple(operands), new(SpanC, (f, a.line, a.column, b.end_line, b.end_column)),
                )
            else:
                k += 1
                right = climb(level + 1)
                if dep > d:
                    d = dep
                a, b = left.span, right.span
                if level == _CMPL:
                    if V[k] in _CMP:  # comparisons do not chain: lark reports it
                        raise _Decline
                    left = Compare(
                        op,  # type: ignore[arg-type]
                        left, right, new(SpanC, (f, a.line, a.column, b.end_line, b.end_column)),
                    )
                else:
                    left = Arith(
                        op,  # type: ignore[arg-type]
                        left, right, new(SpanC, (f, a.line, a.column, b.end_line, b.end_column)),
                    )
            d += 1
            if d > MAX_DEPTH:
                raise _Decline
            dep = d

    def subtask() -> ast.Subtask:
        """``LPAR term "," expr ["," expr] RPAR``."""
        nonlocal k
        p = P[k]  # the "("
        if p >= cn:
            to_line(p)
        ln, col = cl, p - cs + 1
        k += 1
        w = V[k]
        task: ast.Call
        if "a" <= w < "{" and V[k + 1] == ",":  # a task without arguments: as term() builds it
            p = P[k]
            if p >= cn:
                to_line(p)
            c = p - cs + 1
            nspan = new(SpanC, (f, cl, c, cl, c + len(w)))
            task = Call(w, (), nspan, nspan)
            k += 1
        else:
            task = term()
            if V[k] != ",":
                raise _Decline
        k += 1
        releaser = climb(_EXPR)
        weight = None
        if V[k] == ",":
            k += 1
            weight = climb(_EXPR)
        if V[k] != ")":
            raise _Decline
        q = P[k]
        if q >= cn:
            to_line(q)
        k += 1
        return _Subtask(task, releaser, weight, new(SpanC, (f, ln, col, cl, q - cs + 2)))

    def entry() -> ast.Subtask | ast.ForEach:
        nonlocal k
        w = V[k]
        if w == "(":
            return subtask()
        if w != "for":
            raise _Decline
        sl, sc = at()
        k += 1
        var = V[k]
        if not ("A" <= var < "[" or "_" <= var < "`"):
            raise _Decline
        ident = _Ident(var, tok_span())
        k += 1
        expect("in")
        r = rng()
        expect(":")
        if V[k] != "(":
            raise _Decline
        sub = subtask()
        b = sub.span
        return _ForEach(
            ident, r, sub, new(SpanC, (f, sl, sc, b.end_line, b.end_column))
        )

    def decl() -> Any:
        """One declaration, from its keyword (token ``k``) to its last token."""
        nonlocal k
        w = V[k]
        sl, sc = at()
        k += 1
        if w == "schema":
            if V[k] != "(":
                raise _Decline
            k += 1
            head = term()
            if V[k] != "," or V[k + 1] != "[":
                raise _Decline
            k += 2
            entries = []
            if V[k] != "]":
                entries.append(subtask() if V[k] == "(" else entry())
                while V[k] == ",":
                    k += 1
                    entries.append(subtask() if V[k] == "(" else entry())
            if V[k] != "]" or V[k + 1] != ",":
                raise _Decline
            k += 2
            post = climb(_EXPR)
            if V[k] != ")" or V[k + 1] != ".":
                raise _Decline
            k += 1
            stop = tok_span()
            k += 1
            return _SchemaDecl(
                head, tuple(entries), post,
                new(SpanC, (f, sl, sc, stop.end_line, stop.end_column)),
            )
        if w == "behavior":
            return behavior(sl, sc)
        if w == "var" or w == "define":
            name, nspan = name_tok()
            indices: list[Any] = []
            if V[k] == "(":
                k += 1
                while True:
                    if w == "var":  # index: range | expr
                        x = climb(_EXPR)
                        if V[k] == "..":
                            k += 1
                            d = dep
                            hi = climb(_EXPR)
                            d = max(d, dep) + 1
                            if d > MAX_DEPTH:
                                raise _Decline
                            a, b = x.span, hi.span
                            x = _Range(
                                x, hi, new(SpanC, (f, a.line, a.column, b.end_line, b.end_column))
                            )
                        indices.append(x)
                    else:  # a parameter: VAR
                        v = V[k]
                        if not ("A" <= v < "[" or "_" <= v < "`"):
                            raise _Decline
                        indices.append(_Ident(v, tok_span()))
                        k += 1
                    if V[k] != ",":
                        break
                    k += 1
                expect(")")
            expect("=")
            value = climb(_EXPR)
            b = value.span
            span = new(SpanC, (f, sl, sc, b.end_line, b.end_column))
            if w == "var":
                return _VarDecl(_Ident(name, nspan), tuple(indices), value, span)
            return _DefineDecl(_Ident(name, nspan), tuple(indices), value, span)
        if w == "param":
            name, nspan = name_tok()
            expect("=")
            value = climb(_EXPR)
            b = value.span
            return _ParamDecl(
                _Ident(name, nspan), value,
                new(SpanC, (f, sl, sc, b.end_line, b.end_column)),
            )
        if w == "balance":
            value = climb(_EXPR)
            b = value.span
            return _BalanceDecl(
                value, new(SpanC, (f, sl, sc, b.end_line, b.end_column))
            )
        if w == "target":
            t = term()
            expect("at")
            expect("(")
            e1 = climb(_EXPR)
            expect(",")
            e2 = climb(_EXPR)
            expect(",")
            e3 = climb(_EXPR)
            expect(")")
            expect("radius")
            radius = climb(_EXPR)
            last = radius
            area = None
            if V[k] == "area":
                k += 1
                area = last = climb(_EXPR)
            b = last.span
            return _TargetDecl(
                t, (e1, e2, e3), radius, area,
                new(SpanC, (f, sl, sc, b.end_line, b.end_column)),
            )
        if w == "resource" or w == "mode":
            names = [_Ident(*name_tok())]
            while w == "resource" and V[k] == ",":
                k += 1
                names.append(_Ident(*name_tok()))
            b = names[-1].span
            span = new(SpanC, (f, sl, sc, b.end_line, b.end_column))
            if w == "mode":
                return _ModeDecl(names[0], span)
            return _ResourceDecl(tuple(names), span)
        if w == "root":
            t = term()
            b = t.span
            return _RootDecl(t, new(SpanC, (f, sl, sc, b.end_line, b.end_column)))
        # robot, include, plugin: a file name (robot: or a name)
        v = V[k]
        is_str = v[:1] == '"' and len(v) >= 2
        if not is_str and not (w == "robot" and "a" <= v[:1] <= "z"):
            raise _Decline
        b = tok_span()
        k += 1
        span = new(SpanC, (f, sl, sc, b.end_line, b.end_column))
        if w == "robot":
            return _RobotDecl(_Ident(v[1:-1] if is_str else v, b), is_str, span)
        if w == "include":
            return _IncludeDecl(v[1:-1], span)
        return _PluginDecl(v[1:-1], span)

    def behavior(sl: int, sc: int) -> ast.BehaviorDecl:
        """``BEHAVIOR head primitive [term] [ON NAME ("," NAME)*] [UNTIL expr] [THEN effect ...]``.

        A plugin's primitive (a name after the head) goes to the LALR parser.
        """
        nonlocal k
        head = term()
        prim = V[k]
        if prim not in PRIMITIVES:
            raise _Decline
        prim_span = last = tok_span()
        k += 1
        target = None
        w = V[k]
        if w and w not in DECL_WORDS and w != "on" and w != "until" and w != "then":
            target = term()  # a name here is the target (raises unless it is a name)
            last = target.span
        resources: list[ast.Ident] = []
        if V[k] == "on":
            k += 1
            resources.append(_Ident(*name_tok()))
            while V[k] == ",":
                k += 1
                resources.append(_Ident(*name_tok()))
            last = resources[-1].span
        until = None
        if V[k] == "until":
            k += 1
            until = climb(_EXPR)
            last = until.span
        effects: list[ast.Effect] = []
        if V[k] == "then":
            k += 1
            while True:
                t = term()
                expect(":=")
                value = climb(_EXPR)
                a, b = t.span, value.span
                span = new(SpanC, (f, a.line, a.column, b.end_line, b.end_column))
                effects.append(_Effect(t, value, span))
                if V[k] != ",":
                    break
                k += 1
            last = effects[-1].span
        return _BehaviorDecl(
            head, prim, target, tuple(resources), until, tuple(effects),
            new(SpanC, (f, sl, sc, last.end_line, last.end_column)), prim_span,
        )

    items: list[Any] = []
    while True:
        first = k
        w = V[k]
        if not w:
            return items, None, first_line
        if w not in DECL_WORDS:
            break
        try:
            item = decl()
        except (_Decline, RecursionError):
            break
        nxt = V[k]
        if nxt and nxt not in DECL_WORDS:  # lark might read it as part of this declaration
            break
        items.append(item)
    p = P[first]
    return items, p, first_line + bis(LS, p) - 1

"""Parsing: text -> :class:`~hrcdsl.lang.ast.Module` plus syntax diagnostics.

The grammar (``grammar/hrc.lark``, shipped as package data) is compiled once
into an LALR(1) parser with lark's contextual lexer. The AST is built *while*
parsing (lark's tree-less mode with an inline transformer), so no parse tree
is materialised and no recursion happens on deep input; each node's span is
computed from its first and last token. The fast path builds the same AST
without lark's loop: :func:`~hrcdsl.lang.direct.parse_prefix` (recursive
descent over one regular-expression scan, nodes built in place; about twice
as fast again) takes the declarations it can, and
:class:`~hrcdsl.lang.lalr.FastParser` (lark's tables and callbacks driven by
one loop, about twice as fast as lark's own; the one module that reaches into
lark's internals) parses from the first one it leaves. Any error is
re-parsed by lark itself, so every message is lark's.
:class:`ParseCache` re-parses only the declarations an edit changed.

Errors never escape as exceptions. A syntax error becomes an ``E100``
diagnostic whose message names what was expected in words; the parser then
resumes at the next line that starts a declaration (``schema``,
``behavior``, ``target``, ...), so one file reports several independent
errors (at most :data:`MAX_SYNTAX_ERRORS`). Expressions nested deeper than
:data:`MAX_DEPTH` are rejected (``E102``) so that later, recursive phases
can never overflow the stack; files over :data:`MAX_FILE_CHARS` characters
are rejected (``E103``).
"""

from __future__ import annotations

import contextlib
import difflib
import functools
import gc
import importlib.resources
import itertools
import re
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, cast

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from hrcdsl.diagnostics import Diagnostic, Severity, Span
from hrcdsl.lang import ast
from hrcdsl.lang.direct import DECL_KEYWORDS, MAX_DEPTH, PRIMITIVES, parse_prefix
from hrcdsl.lang.lalr import ContextualLexer, Fallback, FastParser

MAX_SYNTAX_ERRORS = 20
"""Syntax errors reported per file before giving up."""
MAX_FILE_CHARS = 20_000_000
"""Largest accepted file (characters)."""

KEYWORDS: tuple[str, ...] = (
    "robot",
    "balance",
    "mode",
    "param",
    "target",
    "at",
    "radius",
    "area",
    "resource",
    "var",
    "define",
    "include",
    "plugin",
    "root",
    "schema",
    "behavior",
    "for",
    "in",
    "on",
    "until",
    "then",
    "all",
    "any",
    "or",
    "and",
    "not",
    "true",
    "false",
)
"""The reserved words of ``grammar/hrc.lark`` besides the primitives (tests/lsp keep
them in sync with the grammar); the language server, the SEED importer and the
parser's recovery read this one list."""

_ITEM_START = re.compile(r"^[ \t]*(?:" + "|".join(DECL_KEYWORDS) + r")\b", re.MULTILINE)

_READABLE: dict[str, str] = {
    "NAME": "a name",
    "VAR": "a variable",
    "NUMBER": "a number",
    "STRING": 'a quoted file name ("file.hrc")',
    "$END": "end of file",
    "PRIMITIVE": "a motion primitive (reach, tap, hold, follow, monitor)",
}
_EXPR_START = frozenset({"NUMBER", "NAME", "VAR", "TRUE", "FALSE", "NOT", "LPAR", "MINUS"})
_VALUE_START = frozenset({"NUMBER", "NAME", "VAR", "LPAR"})
_DECL_TOKENS = frozenset({kw.upper() if kw != "var" else "VARKW" for kw in DECL_KEYWORDS})
_PRIMITIVES = frozenset(p.upper() for p in PRIMITIVES)
_BINOPS = frozenset(
    {"AND", "OR", "EQ", "NE", "LE", "GE", "LT", "GT", "PLUS", "MINUS", "STAR", "SLASH"}
)


@functools.cache
def _fast() -> FastParser:
    lark, _, _ = _parser()
    lexer = ContextualLexer(lark.lexer_conf)
    return FastParser(lark, lexer.spaced_re, lexer.keywords, lexer.punct)


def _fast_parse(text: str, pos: int, end: int, line: int | None = None) -> list[Any]:
    """The declarations of ``text[pos:end]`` by the fast path; raises :class:`Fallback`.

    :func:`~hrcdsl.lang.direct.parse_prefix` takes the declarations it can,
    :class:`~hrcdsl.lang.lalr.FastParser` parses the rest from the first one
    it left; ``line`` is the line number at ``pos`` (default: counted).
    """
    first_line = text.count("\n", 0, pos) + 1 if line is None else line
    items, rest, rest_line = parse_prefix(text, pos, end, first_line, _parser()[2].file)
    if rest is None:
        return items
    return items + cast(list[Any], _fast().parse(text, rest, end, rest_line))


@functools.cache
def _parser() -> tuple[Lark, dict[str, str], _Builder]:
    text = (importlib.resources.files("hrcdsl") / "grammar" / "hrc.lark").read_text("utf-8")
    builder = _Builder()
    lark = Lark(
        text,
        parser="lalr",
        lexer=ContextualLexer,
        transformer=builder,
        maybe_placeholders=False,
    )
    names: dict[str, str] = {}
    for term in lark.terminals:
        pat = term.pattern
        if pat.type == "str":
            names[term.name] = f"'{pat.value}'"
    names.update(_READABLE)
    return lark, names, builder


# --- AST construction -------------------------------------------------------------


_PARSE_LOCK = threading.Lock()

_new = tuple.__new__
"""``_new(Span, (file, line, column, end_line, end_column))``: a span without the Python frame
of ``Span.__new__`` (the builder's leaves run once per token)."""


class _TooDeep(Exception):
    def __init__(self, span: Span) -> None:
        super().__init__("too deep")
        self.span = span


_MAX_INT_DIGITS = 4000
"""Longest integer literal kept exact (Python refuses to convert over 4300 digits)."""

_PUNCT = frozenset({"LPAR", "RPAR", "COMMA", "DOT", "LSQB", "RSQB", "EQUAL", "COLON"})


def _tok_span(file: str, t: Token) -> Span:
    line = t.line or 1
    col = t.column or 1
    end_line = t.end_line or line
    end_col = t.end_column or col + max(1, len(t))
    return _new(Span, (file, line, col, end_line, end_col))


def _span_of(file: str, items: Sequence[object]) -> Span:
    """From the start of the first item (token or node) to the end of the last one."""
    first = last = None
    for it in items:
        if it is not None:
            first = it
            break
    for it in reversed(items):
        if it is not None:
            last = it
            break
    if first is None or last is None:
        return Span(file, 1, 1, 1, 1)
    if isinstance(first, Token):
        line, col = first.line or 1, first.column or 1
    else:
        sp = first.span  # type: ignore[attr-defined]
        line, col = sp.line, sp.column
    if isinstance(last, Token):
        end_line, end_col = last.end_line or line, last.end_column or col + 1
    else:
        sp = last.span  # type: ignore[attr-defined]
        end_line, end_col = sp.end_line, sp.end_column
    return _new(Span, (file, line, col, end_line, end_col))


def _sem(children: Sequence[object]) -> list[Any]:
    return [
        c
        for c in children
        if c is not None and not (isinstance(c, Token) and (c.type in _PUNCT or "ANON" in c.type))
    ]


class _Builder(Transformer[Token, Any]):
    """Inline transformer: builds AST nodes bottom-up during the LALR parse."""

    def __init__(self) -> None:
        super().__init__()
        self.file = "<input>"
        self.depth: dict[int, int] = {}
        """Nesting depth of each expression node built in the current parse (by id)."""

    def _node(self, node: Any, kids: Sequence[object]) -> Any:
        depth = self.depth
        d = 1
        for k in kids:
            if k is not None and not isinstance(k, Token):
                d = max(d, depth.get(id(k), 1) + 1)
        if d > MAX_DEPTH:
            sp = node.span
            raise _TooDeep(Span(sp.file, sp.line, sp.column, sp.line, sp.column + 1))
        depth[id(node)] = d
        return node

    def _ident(self, t: Token) -> ast.Ident:
        return ast.Ident(str(t), _tok_span(self.file, t))

    # expressions
    # the leaves below run once per token: spans are built inline (a token from
    # either lexer always carries its full position)
    def number(self, c: list[Any]) -> ast.Num:
        t = c[0]  # a Token (Any: its position fields are always set here)
        s: str = t.value
        # an integer literal longer than Python converts exactly is a float (inf)
        value: int | float = int(s) if s.isdigit() and len(s) <= _MAX_INT_DIGITS else float(s)
        return ast.Num(value, _new(Span, (self.file, t.line, t.column, t.end_line, t.end_column)))

    def true(self, c: list[Any]) -> ast.Bool:
        return ast.Bool(True, _tok_span(self.file, c[0]))

    def false(self, c: list[Any]) -> ast.Bool:
        return ast.Bool(False, _tok_span(self.file, c[0]))

    def var(self, c: list[Any]) -> ast.Var:
        t = c[0]
        return ast.Var(t.value, _new(Span, (self.file, t.line, t.column, t.end_line, t.end_column)))

    def term(self, c: list[Any]) -> ast.Call:
        f = self.file
        name = c[0]
        nspan = _new(Span, (f, name.line, name.column, name.end_line, name.end_column))
        n = len(c)
        if n == 1:  # a bare name: the most common node (depth 1 by default)
            return ast.Call(name.value, (), nspan, nspan)
        if n == 4:  # NAME ( expr ): one argument, the next most common
            arg = c[2]
            last = c[3]
            span = _new(Span, (f, name.line, name.column, last.end_line, last.end_column))
            node = ast.Call(name.value, (arg,), span, nspan)
            d = self.depth.get(id(arg), 1) + 1
            if d > MAX_DEPTH:
                raise _TooDeep(Span(f, span.line, span.column, span.line, span.column + 1))
            self.depth[id(node)] = d
            return node
        args = tuple(x for x in c[1:] if x is not None and not isinstance(x, Token))
        node = ast.Call(name.value, args, _span_of(f, c), nspan)
        return cast(ast.Call, self._node(node, args))

    def head(self, c: list[Any]) -> ast.Call:
        return self.term(c)

    def not_(self, c: list[Any]) -> ast.Not:
        return cast(ast.Not, self._node(ast.Not(c[1], _span_of(self.file, c)), c))

    def neg(self, c: list[Any]) -> ast.Neg:
        return cast(ast.Neg, self._node(ast.Neg(c[1], _span_of(self.file, c)), c))

    def _boolop(self, op: str, c: list[Any]) -> ast.BoolOp:
        operands = tuple(x for x in c if not isinstance(x, Token))
        node = ast.BoolOp(op, operands, _span_of(self.file, c))  # type: ignore[arg-type]
        return cast(ast.BoolOp, self._node(node, operands))

    def or_expr(self, c: list[Any]) -> ast.BoolOp:
        return self._boolop("or", c)

    def and_expr(self, c: list[Any]) -> ast.BoolOp:
        return self._boolop("and", c)

    def compare(self, c: list[Any]) -> ast.Compare:
        node = ast.Compare(str(c[1]), c[0], c[2], _span_of(self.file, c))  # type: ignore[arg-type]
        return cast(ast.Compare, self._node(node, c))

    def arith(self, c: list[Any]) -> ast.Arith:
        node = ast.Arith(str(c[1]), c[0], c[2], _span_of(self.file, c))  # type: ignore[arg-type]
        return cast(ast.Arith, self._node(node, c))

    def range(self, c: list[Any]) -> ast.Range:
        s = _sem(c)
        return cast(ast.Range, self._node(ast.Range(s[0], s[-1], _span_of(self.file, c)), s))

    def quantifier(self, c: list[Any]) -> ast.Quant:
        f = self.file
        kind, var = c[0], c[1]
        rng = next(x for x in c if isinstance(x, ast.Range))
        body = c[-1]
        node = ast.Quant(str(kind), str(var), rng, body, _span_of(f, c), _tok_span(f, var))  # type: ignore[arg-type]
        return cast(ast.Quant, self._node(node, [rng, body]))

    # declarations
    def start(self, c: list[Any]) -> list[Any]:
        return [x for x in c if x is not None]

    def primitive(self, c: list[Any]) -> Token:
        return cast(Token, c[0])

    def robot_decl(self, c: list[Any]) -> ast.RobotDecl:
        tok = c[1]
        if tok.type == "STRING":
            ident = ast.Ident(str(tok)[1:-1], _tok_span(self.file, tok))
            return ast.RobotDecl(ident, True, _span_of(self.file, c))
        return ast.RobotDecl(self._ident(tok), False, _span_of(self.file, c))

    def balance_decl(self, c: list[Any]) -> ast.BalanceDecl:
        return ast.BalanceDecl(c[1], _span_of(self.file, c))

    def mode_decl(self, c: list[Any]) -> ast.ModeDecl:
        return ast.ModeDecl(self._ident(c[1]), _span_of(self.file, c))

    def param_decl(self, c: list[Any]) -> ast.ParamDecl:
        s = _sem(c)
        return ast.ParamDecl(self._ident(s[1]), s[-1], _span_of(self.file, c))

    def target_decl(self, c: list[Any]) -> ast.TargetDecl:
        s = [x for x in _sem(c) if not isinstance(x, Token)]
        area = s[5] if len(s) > 5 else None
        return ast.TargetDecl(s[0], (s[1], s[2], s[3]), s[4], area, _span_of(self.file, c))

    def resource_decl(self, c: list[Any]) -> ast.ResourceDecl:
        names = tuple(self._ident(t) for t in _sem(c[1:]))
        return ast.ResourceDecl(names, _span_of(self.file, c))

    def var_decl(self, c: list[Any]) -> ast.VarDecl:
        s = _sem(c)
        name = self._ident(s[1])
        indices = tuple(x for x in s[2:-1] if not isinstance(x, Token))
        return ast.VarDecl(name, indices, s[-1], _span_of(self.file, c))

    def define_decl(self, c: list[Any]) -> ast.DefineDecl:
        s = _sem(c)
        name = self._ident(s[1])
        params = tuple(self._ident(t) for t in s[2:-1] if isinstance(t, Token) and t.type == "VAR")
        return ast.DefineDecl(name, params, s[-1], _span_of(self.file, c))

    def include_decl(self, c: list[Any]) -> ast.IncludeDecl:
        return ast.IncludeDecl(str(c[1])[1:-1], _span_of(self.file, c))

    def plugin_decl(self, c: list[Any]) -> ast.PluginDecl:
        return ast.PluginDecl(str(c[1])[1:-1], _span_of(self.file, c))

    def plugin_call(self, c: list[Any]) -> _PluginCall:
        return _PluginCall(self.term(c))

    def root_decl(self, c: list[Any]) -> ast.RootDecl:
        return ast.RootDecl(c[1], _span_of(self.file, c))

    def subtask(self, c: list[Any]) -> ast.Subtask:
        s = [x for x in _sem(c) if not isinstance(x, Token)]
        weight = s[2] if len(s) > 2 else None
        return ast.Subtask(s[0], s[1], weight, _span_of(self.file, c))

    def foreach(self, c: list[Any]) -> ast.ForEach:
        s = _sem(c)
        var = next(t for t in s if isinstance(t, Token) and t.type == "VAR")
        rng = next(x for x in s if isinstance(x, ast.Range))
        return ast.ForEach(self._ident(var), rng, s[-1], _span_of(self.file, c))

    def schema_decl(self, c: list[Any]) -> ast.SchemaDecl:
        s = [x for x in _sem(c) if not isinstance(x, Token)]
        entries = tuple(s[1:-1])
        return ast.SchemaDecl(s[0], entries, s[-1], _span_of(self.file, c))

    def effect(self, c: list[Any]) -> ast.Effect:
        s = [x for x in _sem(c) if not isinstance(x, Token)]
        return ast.Effect(s[0], s[-1], _span_of(self.file, c))

    def behavior_decl(self, c: list[Any]) -> ast.BehaviorDecl:
        f = self.file
        s = _sem(c)
        head: ast.Call = s[1]
        if isinstance(s[2], _PluginCall):
            return self._plugin_behavior(head, s[2].call, s[3:], c)
        prim: Token = s[2]
        target, resources, until, effects = self._behavior_clauses(s[3:], "target")
        return ast.BehaviorDecl(
            head,
            str(prim),
            target,
            resources,
            until,
            effects,
            _span_of(f, c),
            _tok_span(f, prim),
        )

    def _plugin_behavior(self, head: ast.Call, call: ast.Call, rest: list[Any],
                         c: list[Any]) -> ast.BehaviorDecl:
        _, resources, until, effects = self._behavior_clauses(rest, "")
        return ast.BehaviorDecl(
            head, call.name, None, resources, until, effects,
            _span_of(self.file, c), call.name_span, call.args, True,
        )

    def _behavior_clauses(
        self, rest: list[Any], section: str,
    ) -> tuple[ast.Call | None, tuple[ast.Ident, ...], ast.Expr | None, tuple[ast.Effect, ...]]:
        """A behavior's target (read only while ``section`` is ``"target"``) and its
        ``on`` / ``until`` / ``then`` clauses from the items after the primitive.
        """
        target: ast.Call | None = None
        resources: list[ast.Ident] = []
        until: ast.Expr | None = None
        effects: list[ast.Effect] = []
        for x in rest:
            if isinstance(x, Token) and x.type in ("ON", "UNTIL", "THEN"):
                section = x.type
            elif section == "target" and isinstance(x, ast.Call):
                target = x
            elif section == "ON" and isinstance(x, Token):
                resources.append(self._ident(x))
            elif section == "UNTIL":
                until = x
            elif section == "THEN" and isinstance(x, ast.Effect):
                effects.append(x)
        return target, tuple(resources), until, tuple(effects)


@dataclass(frozen=True, slots=True)
class _PluginCall:
    """A behavior plugin's primitive and its arguments, before ``behavior_decl`` takes it apart."""

    call: ast.Call

    @property
    def span(self) -> Span:
        """The call's span."""
        return self.call.span


# --- the driver with error recovery -----------------------------------------------


def _found(tok: Token, names: dict[str, str]) -> str:
    if tok.type == "$END":
        return "end of file"
    text = _printable(str(tok))
    if tok.type == "NAME" and f"'{tok}'" in names.values():
        return f"keyword '{text}'"
    if tok.type in ("NAME", "VAR", "NUMBER", "STRING"):
        return f"{_READABLE[tok.type].removeprefix('a ').removeprefix('an ')} '{text}'"
    if tok.type.isupper() and str(tok).isalpha():
        return f"keyword '{text}'"
    return f"'{text}'"


def _printable(s: str) -> str:
    out = []
    for ch in s[:40]:
        out.append(
            ch
            if ch.isprintable()
            else f"\\x{ord(ch):02x}"
            if ord(ch) < 256
            else f"\\u{ord(ch):04x}"
        )
    return "".join(out)


def describe_expected(expected: set[str] | frozenset[str], names: dict[str, str]) -> str:
    """Readable 'expected' list: ``')' or ','``, ``an expression``, ``a declaration``."""
    exp = set(expected)
    words: list[str] = []
    if exp >= _DECL_TOKENS:
        exp -= _DECL_TOKENS
        exp.discard("$END")
        words.append("a declaration (schema, behavior, target, var, ...)")
    if exp >= _VALUE_START:
        exp -= _EXPR_START
        exp -= {"ALL", "ANY"}
        words.append("an expression")
    if exp >= _PRIMITIVES:
        exp -= _PRIMITIVES
        exp.discard("NAME")  # a plugin's primitive (docs/plugins.md)
        words.append(_READABLE["PRIMITIVE"])
    if _BINOPS & exp and len(exp) > 4:
        exp -= _BINOPS
        words.append("an operator")
    words.extend(sorted(names.get(e, e.lower()) for e in exp))
    if not words:
        return "something else"
    if len(words) == 1:
        return words[0]
    if len(words) > 8:
        words = [*words[:7], "..."]
    return ", ".join(words[:-1]) + " or " + words[-1]


_QUANT_BEFORE = re.compile(r"\b(all|any)\s*$")
_COMMENT = re.compile(r"%[^\n]*")


def _end_of_previous_token(text: str, pos: int) -> tuple[int, int, str] | None:
    """``(line, column after it, its last character)`` of the last token before ``pos``.

    Comments and blanks are skipped; ``None`` when there is none.
    """
    start = max(0, pos - 4096)  # bounded work per diagnostic
    before = text[start:pos]
    lines = before.split("\n")
    for back, raw in enumerate(reversed(lines)):
        code = _COMMENT.sub("", raw).rstrip()
        if code:
            line = text.count("\n", 0, pos) + 1 - back
            col = (
                len(code)
                + 1
                + (
                    len(text[:start]) - (text.rfind("\n", 0, start) + 1)
                    if back == len(lines) - 1
                    else 0
                )
            )
            return line, col, code[-1]
    return None


def _hint(tok: Token, exp_set: set[str], text: str) -> str:
    """A suggestion for a common slip: ``=`` for ``==``, a quantifier inside ``and``."""
    if tok.type == "EQUAL" and "EQ" in exp_set:
        return " (did you mean '=='? '=' only gives a 'param', 'var' or 'define' its value)"
    if tok.type == "VAR" and tok.start_pos is not None:
        m = _QUANT_BEFORE.search(text, max(0, tok.start_pos - 64), tok.start_pos)
        if m is not None:
            return (
                f" (a quantifier inside 'and', 'or', 'not' or a comparison needs parentheses: "
                f"'... and ({m.group(1)} {tok} in a..b: ...)')"
            )
    return ""


_PLUGIN_BEFORE = re.compile(
    r"\bbehavior\s+[a-z][A-Za-z0-9_]*(?:\s*\([^()%]*\))?\s+([a-z][A-Za-z0-9_]*)\s*$")
_BUILTIN_WORDS = PRIMITIVES


def _plugin_slip(tok: Token, exp_set: set[str], text: str) -> str | None:
    """The word after a behavior head that the parser took for a plugin's primitive, if the
    token after it shows it was meant as a built-in primitive (``behavior b jump x``).
    """
    if (tok.type == "$END" or tok.start_pos is None or not text
            or not {"LPAR", "ON", "UNTIL", "THEN"} <= exp_set):
        return None
    m = _PLUGIN_BEFORE.search(text, max(0, tok.start_pos - 200), tok.start_pos)
    if m is None or m.group(1) in _BUILTIN_WORDS:
        return None
    return m.group(1)


def _error_diag(
    file: str, err: UnexpectedInput, names: dict[str, str], text: str = ""
) -> tuple[Diagnostic, int]:
    line = err.line if isinstance(err.line, int) and err.line > 0 else 1
    col = err.column if isinstance(err.column, int) and err.column > 0 else 1
    pos = err.pos_in_stream if isinstance(err.pos_in_stream, int) else 0
    if isinstance(err, UnexpectedToken):
        tok = err.token
        exp_set = set(err.expected)
        if err.interactive_parser is not None:
            # LALR merges states, so err.expected can list tokens that are not
            # acceptable here; ask the parser which tokens really advance it
            try:
                exp_set = set(err.interactive_parser.accepts()) or exp_set
            except Exception:  # pragma: no cover - best effort only
                exp_set = set(err.expected)
        expected = describe_expected(exp_set, names)
        if tok.type == "$END":
            msg = f"unexpected end of file; expected {expected}"
            span = Span(file, line, col, line, col + 1)
        else:
            msg = f"unexpected {_found(tok, names)}; expected {expected}"
            span = _tok_span(file, tok)
            pos = tok.start_pos if tok.start_pos is not None else pos
            msg += _hint(tok, exp_set, text)
            closing = exp_set & {"RPAR", "RSQB", "DOT"}
            prev = _end_of_previous_token(text, pos) if closing and text else None
            if prev is not None and prev[0] < span.line:
                # what is missing is missing at the end of the previous line, not here
                pl, pc, _last = prev
                msg = (
                    f"expected {expected} at the end of line {pl}; found "
                    f"{_found(tok, names)} on line {span.line}"
                )
                span = Span(file, pl, pc, pl, pc + 1)
        plugin = _plugin_slip(tok, exp_set, text)
        if plugin is not None:
            msg = (f"unexpected {_found(tok, names)} after '{plugin}'; expected "
                   f"{_READABLE['PRIMITIVE']} and its target, or a plugin's primitive with its "
                   f"arguments in parentheses ('{plugin}(...)', docs/plugins.md)")
        if tok.type == "NAME" and exp_set >= _DECL_TOKENS:
            close = difflib.get_close_matches(str(tok), DECL_KEYWORDS, n=1, cutoff=0.6)
            if close:
                msg += f" (did you mean '{close[0]}'?)"
        if exp_set == {"DOT"}:
            msg += " (a schema ends with ').')"
    elif isinstance(err, UnexpectedCharacters):
        ch = err.char if isinstance(err.char, str) else "?"
        expected = describe_expected(set(err.allowed or ()), names)
        msg = f"unexpected character '{_printable(ch)}'; expected {expected}"
        two = text[pos : pos + 2] if text else ""
        if two in ("&&", "||"):
            msg += f" (did you mean '{'and' if two == '&&' else 'or'}'?)"
        span = Span(file, line, col, line, col + 1)
    elif isinstance(err, UnexpectedEOF):
        msg = f"unexpected end of file; expected {describe_expected(set(err.expected), names)}"
        span = Span(file, line, col, line, col + 1)
    else:  # pragma: no cover - lark has no other subclasses
        msg = "syntax error"
        span = Span(file, line, col, line, col + 1)
    return Diagnostic("E100", Severity.ERROR, msg, span), pos


def _blank(text: str, start: int, end: int) -> str:
    """``text`` with everything outside ``[start, end)`` replaced by spaces (newlines kept)."""
    head = re.sub(r"[^\n]", " ", text[:start])
    tail = re.sub(r"[^\n]", " ", text[end:]) if end < len(text) else ""
    return head + text[start:end] + tail


def _parse_region(text: str, file: str, start: int, end: int) -> list[ast.Decl]:
    lark, _, builder = _parser()
    # the inline transformer keeps per-parse state (file name, depths), so one
    # parse runs at a time (the language server may check from several threads)
    with _PARSE_LOCK:
        builder.file = file
        builder.depth = {}
        try:
            try:
                return cast(list[ast.Decl], _fast_parse(text, start, end))
            except (Fallback, _TooDeep, RecursionError):
                pass
            # a syntax error (or too deep): lark itself parses again, so that the
            # exception and its message are exactly lark's
            builder.depth = {}
            region = text if (start == 0 and end >= len(text)) else _blank(text, start, end)
            return cast(list[ast.Decl], lark.parse(region))
        finally:
            builder.depth = {}


_GC_LOCK = threading.Lock()
_gc_depth = 0
_gc_was_enabled = False


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector while a check builds its (acyclic) trees.

    The AST, tables and instances are many small objects and no cycles; with the
    collector running, its repeated full passes over the growing heap made large
    checks about 2x slower (bench/compile.py). On leaving, the objects made
    meanwhile go straight to the oldest generation (``gc.freeze()`` then
    ``gc.unfreeze()``: two list splices) instead of one young collection that
    would walk every one of them once more (about 15 % of a 10 000-schema check);
    skipped when someone else holds frozen objects. Nesting and concurrent
    pauses from several threads are fine: the collector runs again, as before
    the first pause, when the last one ends.
    """
    global _gc_depth, _gc_was_enabled
    with _GC_LOCK:
        if _gc_depth == 0:
            _gc_was_enabled = gc.isenabled()
            gc.disable()
        _gc_depth += 1
    try:
        yield
    finally:
        with _GC_LOCK:
            _gc_depth -= 1
            if _gc_depth == 0:
                if gc.get_freeze_count() == 0:
                    gc.freeze()
                    gc.unfreeze()
                if _gc_was_enabled:
                    gc.enable()


class ParseCache:
    """Parsed top-level declaration chunks of earlier parses, for re-parsing edited text.

    A file is split before every line that starts a declaration (where the
    parser's error recovery restarts too); each chunk's declarations are kept
    under ``(chunk text, first line)``, per file, so after a one-line edit only
    the edited chunk is parsed again. Only the chunks of each file's latest
    parse are kept. Correctness: when every chunk parses on its own, the whole
    text parses to exactly the concatenation (the grammar is ``item*``, LALR(1)
    is deterministic and the keyword-or-name decision at a chunk's first token
    is the same in both); when any chunk fails (a syntax error, or a line
    inside a declaration that happens to begin with a declaration word), the
    whole text is parsed as without a cache, so diagnostics are identical.
    Safe to share between threads.
    """

    def __init__(self) -> None:
        self._files: dict[str, dict[tuple[str, int], tuple[ast.Decl, ...]]] = {}
        self._lock = threading.Lock()
        self.hits = 0
        """Chunks taken from the cache (for tests and benchmarks)."""
        self.misses = 0
        """Chunks that had to be parsed."""

    def clear(self, file: str | None = None) -> None:
        """Forget ``file``'s chunks (every file's when ``None``)."""
        with self._lock:
            if file is None:
                self._files.clear()
            else:
                self._files.pop(file, None)

    def parse(self, text: str, file: str) -> tuple[ast.Module | None, list[Diagnostic]]:
        """Exactly :func:`parse` ``(text, file)``, reusing unchanged chunks."""
        if len(text) > MAX_FILE_CHARS:
            return _parse(text, file)
        with self._lock:
            old = self._files.get(file, {})
        new: dict[tuple[str, int], tuple[ast.Decl, ...]] = {}
        items: list[ast.Decl] = []
        failed = False
        hits = misses = 0
        for chunk, line in _chunks(text):
            key = (chunk, line)
            got = old.get(key)
            if got is None:
                got = new.get(key)
            if got is None:
                misses += 1
                got = _parse_chunk(chunk, file, line)
                if got is None:
                    failed = True
                    continue
            else:
                hits += 1
            new[key] = got
            items.extend(got)
        with self._lock:
            self._files[file] = new
            self.hits += hits
            self.misses += misses
        if failed:
            return _parse(text, file)
        return ast.Module(file, tuple(items), Span(file, 1, 1, 1, 1)), []


def _chunks(text: str) -> Iterator[tuple[str, int]]:
    """``(chunk, first line)``: ``text`` cut before each line that starts a declaration."""
    cuts = [m.start() for m in _ITEM_START.finditer(text)]
    if not cuts or cuts[0] != 0:
        cuts.insert(0, 0)
    cuts.append(len(text))
    line = 1
    for a, b in itertools.pairwise(cuts):
        if a == b:
            continue
        chunk = text[a:b]
        yield chunk, line
        line += chunk.count("\n")


def _parse_chunk(chunk: str, file: str, line: int) -> tuple[ast.Decl, ...] | None:
    """The declarations of one chunk starting at ``line``; ``None`` on any error."""
    _, _, builder = _parser()
    with _PARSE_LOCK:
        builder.file = file
        builder.depth = {}
        try:
            return tuple(_fast_parse(chunk, 0, len(chunk), line))
        except (Fallback, _TooDeep, RecursionError):
            return None
        finally:
            builder.depth = {}


def parse(
    text: str, file: str = "<input>", cache: ParseCache | None = None
) -> tuple[ast.Module | None, list[Diagnostic]]:
    """Parse ``text``; returns the module (``None`` if nothing could be parsed) and diagnostics.

    With a ``cache`` (:class:`ParseCache`), declarations unchanged since the
    cache's previous parse of ``file`` are reused; the result is the same.
    Never raises for any input string.
    """
    with gc_paused():
        return _parse(text, file) if cache is None else cache.parse(text, file)


def _parse(text: str, file: str) -> tuple[ast.Module | None, list[Diagnostic]]:
    diags: list[Diagnostic] = []
    if len(text) > MAX_FILE_CHARS:
        diags.append(
            Diagnostic(
                "E103",
                Severity.ERROR,
                f"file too large ({len(text)} characters; the limit is {MAX_FILE_CHARS})",
                Span(file, 1, 1, 1, 2),
            )
        )
        return None, diags
    _, names, _ = _parser()
    starts: list[int] = []  # where declarations start: found at the first error only
    items: list[ast.Decl] = []
    pos = 0
    failed = False
    while True:
        try:
            items.extend(_parse_region(text, file, pos, len(text)))
            break
        except (UnexpectedInput, _TooDeep, RecursionError) as err:
            failed = True
            if isinstance(err, _TooDeep):
                d = Diagnostic(
                    "E102",
                    Severity.ERROR,
                    f"expression nested too deeply (more than {MAX_DEPTH} levels); "
                    "split it with 'define'",
                    err.span,
                )
                epos = _offset(text, err.span.line, err.span.column)
            elif isinstance(err, RecursionError):
                d = Diagnostic(
                    "E102", Severity.ERROR, "input nested too deeply", Span(file, 1, 1, 1, 2)
                )
                diags.append(d)
                break
            else:
                d, epos = _error_diag(file, err, names, text)
            diags.append(d)
            if len(diags) >= MAX_SYNTAX_ERRORS:
                break
            if not starts:
                starts = [
                    m.start() + len(m.group(0)) - len(m.group(0).lstrip())
                    for m in _ITEM_START.finditer(text)
                ]
            # the broken item: the last declaration start before the error (or at it,
            # when the unexpected token is itself a declaration keyword: then the
            # previous item was left unterminated)
            before = [s for s in starts if pos <= s < epos]
            at_error = epos in starts
            item_start = before[-1] if before else pos
            if item_start > pos:
                with contextlib.suppress(UnexpectedInput, _TooDeep, RecursionError):
                    items.extend(_parse_region(text, file, pos, item_start))
            nxt = [s for s in starts if (s >= epos if at_error else s > epos)]
            nxt = [s for s in nxt if s > item_start]
            if not nxt:
                break
            pos = nxt[0]
    if failed and not items:
        return ast.Module(file, (), Span(file, 1, 1, 1, 1)), diags
    return ast.Module(file, tuple(items), Span(file, 1, 1, 1, 1)), diags


def _offset(text: str, line: int, column: int) -> int:
    off = 0
    for _ in range(line - 1):
        nl = text.find("\n", off)
        if nl < 0:
            return len(text)
        off = nl + 1
    return off + column - 1

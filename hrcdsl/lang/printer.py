"""Pretty-printer: AST -> canonical source text.

``parse(print_module(m))`` gives back ``m`` (modulo spans); the property tests
check this. :func:`print_expr` with an ``env`` substitutes upper-case
variables, which is how a ground :class:`~hrcdsl.ltm.Condition` gets its
``text`` (``tool == tap and reached(hole(3))``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from hrcdsl.lang import ast

# binding strength: larger binds tighter
_PREC_QUANT = 0
_PREC_OR = 1
_PREC_AND = 2
_PREC_NOT = 3
_PREC_CMP = 4
_PREC_SUM = 5
_PREC_PROD = 6
_PREC_NEG = 7
_PREC_ATOM = 8


def _prec(e: ast.Expr) -> int:
    if isinstance(e, ast.Quant):
        return _PREC_QUANT
    if isinstance(e, ast.BoolOp):
        return _PREC_OR if e.op == "or" else _PREC_AND
    if isinstance(e, ast.Not):
        return _PREC_NOT
    if isinstance(e, ast.Compare):
        return _PREC_CMP
    if isinstance(e, ast.Arith):
        return _PREC_SUM if e.op in "+-" else _PREC_PROD
    if isinstance(e, ast.Neg):
        return _PREC_NEG
    return _PREC_ATOM


def format_number(v: int | float) -> str:
    """A number as it is written back (``repr`` round-trips floats; infinity is ``1e999``)."""
    if isinstance(v, bool):  # pragma: no cover - bools are ast.Bool
        return "true" if v else "false"
    if isinstance(v, float) and math.isinf(v):
        return "1e999" if v > 0 else "-1e999"
    return repr(v)


def format_value(v: object) -> str:
    """A ground argument or value as source text."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return format_number(v)
    return str(v)


def print_expr(e: ast.Expr, env: Mapping[str, object] | None = None) -> str:
    """Source text of ``e``; variables bound in ``env`` are replaced by their values."""
    return _expr(e, env or {})


def _wrap(e: ast.Expr, env: Mapping[str, object], min_prec: int) -> str:
    s = _expr(e, env)
    return f"({s})" if _prec(e) < min_prec else s


def _expr(e: ast.Expr, env: Mapping[str, object]) -> str:
    if isinstance(e, ast.Num):
        return format_number(e.value)
    if isinstance(e, ast.Bool):
        return "true" if e.value else "false"
    if isinstance(e, ast.Var):
        if e.name in env:
            return format_value(env[e.name])
        return e.name
    if isinstance(e, ast.Call):
        if not e.args:
            return e.name
        return f"{e.name}({', '.join(_expr(a, env) for a in e.args)})"
    if isinstance(e, ast.Not):
        return f"not {_wrap(e.operand, env, _PREC_NOT)}"
    if isinstance(e, ast.BoolOp):
        p = _prec(e)
        # nested boolean operators keep their parentheses so the tree shape survives
        return f" {e.op} ".join(_wrap(o, env, p + 1) for o in e.operands)
    if isinstance(e, ast.Compare):
        return f"{_wrap(e.left, env, _PREC_SUM)} {e.op} {_wrap(e.right, env, _PREC_SUM)}"
    if isinstance(e, ast.Arith):
        p = _prec(e)
        return f"{_wrap(e.left, env, p)} {e.op} {_wrap(e.right, env, p + 1)}"
    if isinstance(e, ast.Neg):
        return f"-{_wrap(e.operand, env, _PREC_NEG)}"
    if isinstance(e, ast.Quant):
        inner = {k: v for k, v in env.items() if k != e.var}
        return f"{e.kind} {e.var} in {_range(e.range, env)}: {_expr(e.body, inner)}"
    raise TypeError(f"not an expression: {e!r}")  # pragma: no cover


class Slot(str):
    """A variable's place in a :func:`template`: its name (a ``str`` subclass, told apart
    from the literal text around it by its type).
    """

    __slots__ = ()


Template = tuple[str, ...]
"""Literal text and :class:`Slot` parts; :func:`render` joins them."""


def template(e: ast.Expr) -> Template:
    """``e`` printed once for any ``env``: ``render(template(e), env) == print_expr(e, env)``.

    Each upper-case variable that ``env`` could replace is a :class:`Slot` (a variable a
    quantifier in ``e`` binds is printed by name, as :func:`print_expr` does); the rest is
    the text :func:`print_expr` writes, adjacent pieces joined.
    """
    parts: list[str] = []
    _tpl(e, frozenset(), parts)
    out: list[str] = []
    for p in parts:
        if out and type(p) is str and type(out[-1]) is str:
            out[-1] += p
        else:
            out.append(p)
    return tuple(out)


def render(tpl: Template, env: Mapping[str, object]) -> str:
    """The text of a :func:`template` with ``env``'s values in its slots."""
    if len(tpl) == 1 and type(tpl[0]) is str:
        return tpl[0]
    return "".join([
        p if type(p) is str else (format_value(env[p]) if p in env else str(p)) for p in tpl
    ])


def _tpl_wrap(e: ast.Expr, bound: frozenset[str], min_prec: int, out: list[str]) -> None:
    if _prec(e) < min_prec:
        out.append("(")
        _tpl(e, bound, out)
        out.append(")")
    else:
        _tpl(e, bound, out)


def _tpl(e: ast.Expr, bound: frozenset[str], out: list[str]) -> None:  # mirrors _expr
    if isinstance(e, ast.Num):
        out.append(format_number(e.value))
    elif isinstance(e, ast.Bool):
        out.append("true" if e.value else "false")
    elif isinstance(e, ast.Var):
        out.append(e.name if e.name in bound else Slot(e.name))
    elif isinstance(e, ast.Call):
        out.append(e.name)
        if e.args:
            out.append("(")
            for i, a in enumerate(e.args):
                if i:
                    out.append(", ")
                _tpl(a, bound, out)
            out.append(")")
    elif isinstance(e, ast.Not):
        out.append("not ")
        _tpl_wrap(e.operand, bound, _PREC_NOT, out)
    elif isinstance(e, ast.BoolOp):
        p = _prec(e)
        for i, o in enumerate(e.operands):
            if i:
                out.append(f" {e.op} ")
            _tpl_wrap(o, bound, p + 1, out)
    elif isinstance(e, ast.Compare):
        _tpl_wrap(e.left, bound, _PREC_SUM, out)
        out.append(f" {e.op} ")
        _tpl_wrap(e.right, bound, _PREC_SUM, out)
    elif isinstance(e, ast.Arith):
        p = _prec(e)
        _tpl_wrap(e.left, bound, p, out)
        out.append(f" {e.op} ")
        _tpl_wrap(e.right, bound, p + 1, out)
    elif isinstance(e, ast.Neg):
        out.append("-")
        _tpl_wrap(e.operand, bound, _PREC_NEG, out)
    elif isinstance(e, ast.Quant):
        out.append(f"{e.kind} {e.var} in ")
        _tpl_wrap(e.range.lo, bound, _PREC_SUM, out)
        out.append("..")
        _tpl_wrap(e.range.hi, bound, _PREC_SUM, out)
        out.append(": ")
        _tpl(e.body, bound | {e.var}, out)
    else:
        raise TypeError(f"not an expression: {e!r}")  # pragma: no cover


def _range(r: ast.Range, env: Mapping[str, object]) -> str:
    return f"{_wrap(r.lo, env, _PREC_SUM)}..{_wrap(r.hi, env, _PREC_SUM)}"


def _index(i: ast.Range | ast.Expr) -> str:
    return _range(i, {}) if isinstance(i, ast.Range) else print_expr(i)


def _entry(en: ast.Entry) -> str:
    if isinstance(en, ast.ForEach):
        return f"for {en.var.name} in {_range(en.range, {})}: {_entry(en.subtask)}"
    parts = [print_expr(en.task), print_expr(en.releaser)]
    if en.weight is not None:
        parts.append(print_expr(en.weight))
    return f"({', '.join(parts)})"


def print_decl(d: ast.Decl) -> str:
    """One declaration as canonical source (one line, schemas over several)."""
    if isinstance(d, ast.RobotDecl):
        return f'robot "{d.name.name}"' if d.file else f"robot {d.name.name}"
    if isinstance(d, ast.BalanceDecl):
        return f"balance {print_expr(d.value)}"
    if isinstance(d, ast.ModeDecl):
        return f"mode {d.mode.name}"
    if isinstance(d, ast.ParamDecl):
        return f"param {d.name.name} = {print_expr(d.value)}"
    if isinstance(d, ast.TargetDecl):
        x, y, z = (print_expr(p) for p in d.position)
        s = f"target {print_expr(d.term)} at ({x}, {y}, {z}) radius {print_expr(d.radius)}"
        if d.area is not None:
            s += f" area {print_expr(d.area)}"
        return s
    if isinstance(d, ast.ResourceDecl):
        return "resource " + ", ".join(n.name for n in d.names)
    if isinstance(d, ast.VarDecl):
        idx = f"({', '.join(_index(i) for i in d.indices)})" if d.indices else ""
        return f"var {d.name.name}{idx} = {print_expr(d.initial)}"
    if isinstance(d, ast.DefineDecl):
        ps = f"({', '.join(p.name for p in d.params)})" if d.params else ""
        return f"define {d.name.name}{ps} = {print_expr(d.body)}"
    if isinstance(d, ast.SchemaDecl):
        entries = ",\n        ".join(_entry(e) for e in d.entries)
        return (
            f"schema({print_expr(d.head)},\n       [{entries}],\n       "
            f"{print_expr(d.postcondition)})."
        )
    if isinstance(d, ast.BehaviorDecl):
        s = f"behavior {print_expr(d.head)} {d.primitive}"
        if d.args:
            s += f"({', '.join(print_expr(a) for a in d.args)})"
        if d.target is not None:
            s += f" {print_expr(d.target)}"
        if d.resources:
            s += " on " + ", ".join(r.name for r in d.resources)
        if d.until is not None:
            s += f" until {print_expr(d.until)}"
        if d.effects:
            s += " then " + ", ".join(
                f"{print_expr(ef.target)} := {print_expr(ef.value)}" for ef in d.effects
            )
        return s
    if isinstance(d, ast.IncludeDecl):
        return f'include "{d.path}"'
    if isinstance(d, ast.PluginDecl):
        return f'plugin "{d.module}"'
    if isinstance(d, ast.RootDecl):
        return f"root {print_expr(d.term)}"
    raise TypeError(f"not a declaration: {d!r}")  # pragma: no cover


def print_module(m: ast.Module) -> str:
    """The whole module, one declaration per line."""
    return "".join(print_decl(d) + "\n" for d in m.items)

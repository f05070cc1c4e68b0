r"""The task language front end: grammar, AST, checker, compiler.

Phases (one module each): :mod:`~hrcdsl.lang.parser` (text -> AST,
syntax diagnostics), :mod:`~hrcdsl.lang.loader` (includes),
:mod:`~hrcdsl.lang.checker` (static checks), :mod:`~hrcdsl.lang.compiler`
(the schema library, ground checks), :mod:`~hrcdsl.lang.symbols` (the
index the language server uses), :mod:`~hrcdsl.lang.printer`.

>>> r = check_source("schema(s, [(b, true)], done).\n"
...                  "behavior b monitor until done\n"
...                  "var done = false\n")
>>> r.ok, str(r.program.root)
(True, 's')
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from hrcdsl.diagnostics import Diagnostic, Severity, Span
from hrcdsl.errors import ProgramError
from hrcdsl.lang import ast
from hrcdsl.lang.checker import Checker
from hrcdsl.lang.compiler import (
    CompiledLibrary,
    Expansion,
    StaticUses,
    expand,
    parse_key,
    usage_warnings,
)
from hrcdsl.lang.loader import (
    FileTooLarge,
    Loaded,
    decode,
    load_module,
    load_program,
    read_root,
    too_large,
)
from hrcdsl.lang.parser import ParseCache, gc_paused
from hrcdsl.lang.symbols import Reference, Symbol, SymbolIndex, build_index
from hrcdsl.lang.tables import Tables, match
from hrcdsl.ltm import PluginPrimitive, PluginSensor, Program, Term
from hrcdsl.robotmodel import robot_file_path

__all__ = [
    "CheckResult",
    "ParseCache",
    "Reference",
    "Symbol",
    "SymbolIndex",
    "check_file",
    "check_module",
    "check_source",
    "load",
]


@dataclass(frozen=True)
class CheckResult:
    """Everything the checker found about one program."""

    diagnostics: tuple[Diagnostic, ...]
    """Sorted by file, line, column."""
    program: Program | None
    """The compiled program; ``None`` when there are errors."""
    modules: Mapping[str, ast.Module]
    """File path -> AST for the root file and every include that parsed."""
    symbol_source: SymbolIndex | Callable[[], SymbolIndex] = field(
        default_factory=SymbolIndex, repr=False, compare=False
    )
    """The symbol index, or a function building it on first use of :attr:`symbols`."""

    plugins: Mapping[str, PluginPrimitive] = field(default_factory=dict, compare=False)
    """The plugin primitives the program loaded or used, by name (docs/plugins.md)."""

    @functools.cached_property
    def symbols(self) -> SymbolIndex:
        """Definitions and references (:mod:`hrcdsl.lang.symbols`), built on first access."""
        src = self.symbol_source
        return src if isinstance(src, SymbolIndex) else src()

    @property
    def ok(self) -> bool:
        """True when no diagnostic is an error."""
        return not any(d.severity is Severity.ERROR for d in self.diagnostics)

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        """The error diagnostics."""
        return tuple(d for d in self.diagnostics if d.is_error)


_INPUT_CODES = frozenset({"E100", "E101", "E102", "E103"})


def _sorted(diags: list[Diagnostic]) -> tuple[Diagnostic, ...]:
    uniq: dict[tuple[object, ...], Diagnostic] = {}
    for d in diags:
        uniq.setdefault((d.code, d.span, d.message), d)
    return tuple(
        sorted(uniq.values(), key=lambda d: (d.span.file, d.span.line, d.span.column, d.code))
    )


def check_source(
    text: str,
    file: str = "<input>",
    *,
    read: Callable[[str], str] | None = None,
    cache: ParseCache | None = None,
) -> CheckResult:
    """Parse, check and compile the program whose root file ``file`` has text ``text``.

    ``read(path)`` returns the text of an included file (default: read it from
    disk as UTF-8). ``cache`` (a :class:`ParseCache` kept between calls, as the
    language server does) lets a re-check parse only the declarations that
    changed since the previous check of each file; the result is the same as
    without it (``None``: parse everything). Never raises for a user's
    mistake: every problem is a diagnostic.
    """
    with gc_paused():
        return _check(text, file, read, cache)


def check_module(module: ast.Module, *, read: Callable[[str], str] | None = None) -> CheckResult:
    """:func:`check_source` on a module already built as an AST (``hrcdsl.lang.builder``).

    The same checker and compiler run; diagnostics carry the nodes' spans.
    Includes are read with ``read`` (default: from disk), relative to ``module.file``.
    """
    with gc_paused():
        return _checked(load_module(module, read), module.file)


def _check(
    text: str, file: str, read: Callable[[str], str] | None, cache: ParseCache | None
) -> CheckResult:
    return _checked(load_program(text, file, read, cache=cache), file)


def _checked(
    loaded: Loaded,
    file: str,
    make_checker: Callable[..., Checker] = Checker,
    make_library: Callable[[Tables], CompiledLibrary] = CompiledLibrary,
    expander: Callable[
        [CompiledLibrary, Term, Span | None], tuple[Expansion, list[Diagnostic]]
    ] = expand,
) -> CheckResult:
    """The check of loaded modules; ``make_checker`` builds the :class:`Checker`,
    ``make_library`` the :class:`CompiledLibrary` of the ground expansion and
    ``expander`` runs that expansion (:func:`~hrcdsl.lang.compiler.expand`).

    (The incremental re-check, :mod:`hrcdsl.lang.incremental`, passes ones that reuse results.)
    """
    diags = list(loaded.diags)
    syntax_broken = any(d.code in _INPUT_CODES for d in diags)
    # after a syntax error only the syntax errors are shown: no suggestions to compute
    checker = make_checker(
        loaded.order if loaded.order else [ast.Module(file, ())], suggest=not syntax_broken
    )
    checker.run()
    if not syntax_broken:
        # after a syntax error the declarations are incomplete, so the semantic
        # findings would be mostly noise: report only what the parser found
        diags.extend(checker.diags)
    program: Program | None = None
    t = checker.t
    if not syntax_broken and not any(d.is_error for d in diags) and checker.root_term is not None:
        lib = make_library(t)
        # what the type walk grounded already: for the expansion only (the program's
        # library grounds nothing more from the root, so it need not keep them)
        lib.pre_ground = checker.pre_ground
        root_span = t.root.term.span if t.root is not None else None
        usage, ground = expander(lib, checker.root_term, root_span)
        lib.pre_ground = {}
        diags.extend(ground)
        if not any(d.is_error for d in diags):
            refs = checker.refs
            static = StaticUses(
                frozenset(checker.used_params),
                checker.decl_params,
                names_of=lambda: frozenset((r.kind, r.name, r.arity) for r in refs),
            )
            diags.extend(usage_warnings(t, usage, static, lib))
            diags.extend(checker.postcondition_warnings())
            program = Program(
                root=checker.root_term,
                library=lib,
                targets=dict(t.targets),
                resources=dict(t.resources),
                variables=dict(t.variables),
                params=checker.final_params(),
                balance=t.balance_value,
                mode=t.mode_value,
                robot=_robot_ref(t.robot),
                files=tuple(loaded.modules),
                sensors=tuple(t.sensors),
            )
    modules = dict(loaded.modules)
    checker_refs = checker.refs
    var_types = dict(t.var_types)

    def site(kind: str, name: str, arity: int, ground: str) -> Span | None:
        if kind == "variable":
            v = t.variables.get(ground)
            return v.span if v is not None else None
        term = parse_key(ground)
        if not isinstance(term, Term):
            return None
        for c in t.tasks.get((name, arity), []):
            pats = t.patterns.get(id(c))
            if pats is not None and match(pats, term.args, {}):
                return c.head.name_span
        return None

    plugins = dict(t.plugins)
    extra = plugin_symbols(t.plugins, t.sensors, t.plugin_spans)

    def symbols() -> SymbolIndex:
        refs = [(r.kind, r.name, r.arity, r.span, r.ground) for r in checker_refs]
        return build_index(modules.values(), refs, var_types, site, extra)

    return CheckResult(_sorted(diags), program, modules, symbols, plugins)


def check_file(path: str | os.PathLike[str]) -> CheckResult:
    """:func:`check_source` on a file; a missing or unreadable root file raises ``UsageError``."""
    name = os.fspath(path)
    try:
        data = read_root(name)
    except FileTooLarge:
        return CheckResult((too_large(name),), None, {}, SymbolIndex())
    text, diag = decode(data, name)
    if text is None:
        assert diag is not None
        return CheckResult((diag,), None, {}, SymbolIndex())
    return check_source(text, name)


def load(path: str | os.PathLike[str]) -> Program:
    """The compiled program of task file ``path``.

    Raises :class:`~hrcdsl.errors.ProgramError` (with the diagnostics) when the
    file has errors, :class:`~hrcdsl.errors.UsageError` when it cannot be read.
    """
    result = check_file(path)
    if result.program is None:
        errors = result.errors
        first = errors[0] if errors else None
        where = (
            f": {first.span.file}:{first.span.line}:{first.span.column}: {first.message}"
            if first
            else ""
        )
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise ProgramError(
            f"{os.fspath(path)} has {len(errors)} error{'s' if len(errors) != 1 else ''}"
            f"{where}{more}; "
            f"run 'hrcdsl check {os.fspath(path)}'",
            result.diagnostics,
        )
    return result.program


def plugin_detail(prim: PluginPrimitive) -> str:
    """The hover text of a plugin primitive: its call, what it needs and writes, its doc."""
    sig = prim.signature
    lines = [f"{sig.usage()}    % plugin primitive ({prim.source.rsplit('/', 1)[-1]})"]
    facts = ["moves the robot" if sig.moves else "does not move the robot",
             f"step at the {sig.rate} rate"]
    if sig.resources:
        facts.append("needs " + ", ".join(sig.resources))
    if sig.effects:
        facts.append("writes " + ", ".join(f"{w.name} ({w.type})" for w in sig.effects))
    if sig.finishes_target:
        facts.append("finishes its target")
    lines.append("% " + "; ".join(facts))
    if sig.doc:
        lines.append("% " + sig.doc)
    lines.extend(f"%   {a.name}: {a.kind}" + (f" - {a.doc}" if a.doc else "") for a in sig.args)
    return "\n".join(lines)


def plugin_symbols(plugins: Mapping[str, PluginPrimitive], sensors: list[PluginSensor],
                   spans: Mapping[str, Span]) -> list[Symbol]:
    """Definitions for the language server: each plugin primitive and sensor, at its line."""
    out: list[Symbol] = []
    for name, prim in plugins.items():
        span = spans.get(name) or Span(f"<entry point {prim.source}>", 1, 1, 1, 1)
        out.append(Symbol("plugin", name, len(prim.signature.args), span, span,
                          plugin_detail(prim)))
    for s in sensors:
        sig = s.signature
        span = spans.get("sensor:" + sig.name) or Span(f"<entry point {s.source}>", 1, 1, 1, 1)
        writes = ", ".join(f"{w.name} ({w.type})" for w in sig.writes)
        detail = f"sensor {sig.name}: writes {writes} every {sig.rate} tick" + (
            f"\n% {sig.doc}" if sig.doc else "")
        out.append(Symbol("sensor", sig.name, 0, span, span, detail))
    return out


def _robot_ref(decl: ast.RobotDecl | None) -> str | None:
    """What :attr:`Program.robot` holds: a shipped name, or a robot file's absolute path."""
    if decl is None:
        return None
    if decl.file:
        return robot_file_path(decl.name.name, decl.span.file)
    return decl.name.name

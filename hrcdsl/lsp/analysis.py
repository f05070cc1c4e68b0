"""The pure core of the language server: one checked snapshot and its queries.

:func:`analyze` runs the same checker as ``hrcdsl check``
(:func:`hrcdsl.lang.check_source`) on an editor buffer, reading included
files from other open buffers first and from disk otherwise, and keeps
every file's text so spans in any of them can be converted. The query
functions (diagnostics, hover, definition, references, completion,
document symbols) take an :class:`Analysis` and LSP positions and return
lsprotocol values; they know nothing of pygls, so they are tested
in-process, and :mod:`hrcdsl.lsp.server` only wires them to messages.

All span conversions go through :class:`~hrcdsl.lsp.positions.LineIndex`.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from lsprotocol import types as lsp

from hrcdsl import ltm
from hrcdsl.diagnostics import Diagnostic, Severity, Span
from hrcdsl.lang import CheckResult, ParseCache, Reference, Symbol, ast
from hrcdsl.lang.incremental import CheckCache
from hrcdsl.lang.loader import read_disk as _lang_read_disk
from hrcdsl.lang.loader import resolve
from hrcdsl.lang.parser import KEYWORDS as _lang_keywords
from hrcdsl.lang.printer import print_expr
from hrcdsl.lsp.documents import path_key
from hrcdsl.lsp.positions import Encoding, LineIndex

SOURCE = "hrcdsl"
"""The ``source`` of every published diagnostic."""

KEYWORDS: tuple[str, ...] = _lang_keywords


PRIMITIVES: tuple[str, ...] = tuple(p.value for p in ltm.PRIMITIVES)
"""Motion primitives of a behavior (:class:`hrcdsl.ltm.Primitive`)."""

BUILTINS: dict[str, str] = {
    "reached": "reached(T): the end effector is within target T's radius (bool)",
    "inside": "inside(T): the end effector is within target T's area (bool)",
    "distance": "distance(T): straight-line distance from the end effector to T (m)",
}
"""Built-in robot predicates (see :mod:`hrcdsl.ltm`)."""

MODES: tuple[str, ...] = tuple(m.value for m in ltm.MODES)
"""Values of ``mode`` (:class:`hrcdsl.ltm.Mode`)."""

_SEVERITY = {
    Severity.ERROR: lsp.DiagnosticSeverity.Error,
    Severity.WARNING: lsp.DiagnosticSeverity.Warning,
    Severity.NOTE: lsp.DiagnosticSeverity.Information,
}

_SYMBOL_KIND = {
    "schema": lsp.SymbolKind.Module,
    "behavior": lsp.SymbolKind.Function,
    "target": lsp.SymbolKind.Constant,
    "variable": lsp.SymbolKind.Variable,
    "resource": lsp.SymbolKind.Object,
    "derived": lsp.SymbolKind.Boolean,
    "param": lsp.SymbolKind.Constant,
    "plugin": lsp.SymbolKind.Function,
    "sensor": lsp.SymbolKind.Event,
}

_COMPLETION_KIND = {
    "schema": lsp.CompletionItemKind.Module,
    "behavior": lsp.CompletionItemKind.Function,
    "target": lsp.CompletionItemKind.Constant,
    "variable": lsp.CompletionItemKind.Variable,
    "resource": lsp.CompletionItemKind.Struct,
    "derived": lsp.CompletionItemKind.Function,
    "param": lsp.CompletionItemKind.Constant,
    "plugin": lsp.CompletionItemKind.Function,
    "sensor": lsp.CompletionItemKind.Event,
}


def read_disk(path: str) -> str:
    """Read an included file from disk exactly as ``hrcdsl check`` does."""
    return _lang_read_disk(path)


@dataclass(frozen=True)
class Analysis:
    """One checked snapshot of an open document.

    ``texts`` maps the path key of every file the checker read (the document
    itself included) to its text, so a span in any of them can be converted.
    """

    uri: str
    path: str
    version: int | None
    encoding: Encoding
    result: CheckResult | None
    texts: Mapping[str, str]
    uris: Mapping[str, str]
    internal_error: str | None = None
    root_uri: str | None = None
    """Set on a :func:`view_as` of an including document's check (``None``: checked alone)."""
    _indexes: dict[str, LineIndex] = field(default_factory=dict, repr=False, compare=False)

    @functools.cached_property
    def _self_key(self) -> str:
        return path_key(self.path)

    @functools.cached_property
    def checker_file(self) -> str:
        """The document's file name as the checker spelled it in spans.

        An include's resolved path may differ from the URI's path (symlinks, case).
        """
        if self.result is not None and self.path not in self.result.modules:
            for name in self.result.modules:
                if path_key(name) == self._self_key:
                    return name
        return self.path

    @property
    def deps(self) -> frozenset[str]:
        """Path keys of the files this snapshot depends on (excluding itself)."""
        return frozenset(self.texts) - {self._self_key}

    def index(self, file: str) -> LineIndex:
        """The line index of ``file``'s text as the checker saw it (empty if unknown)."""
        idx = self._indexes.get(file)
        if idx is None:
            idx = LineIndex(self.texts.get(path_key(file), ""), self.encoding)
            self._indexes[file] = idx
        return idx

    def is_self(self, file: str) -> bool:
        """Whether a span's file is this document."""
        return file == self.path or path_key(file) == self._self_key

    def uri_of(self, file: str) -> str:
        """The URI of a span's file: the open buffer's URI, else a ``file://`` URI."""
        if self.is_self(file):
            return self.uri
        key = path_key(file)
        return self.uris.get(key) or Path(os.path.abspath(file)).as_uri()

    def location(self, span: Span) -> lsp.Location:
        """The LSP location of a span in any file of the snapshot."""
        return lsp.Location(
            uri=self.uri_of(span.file), range=self.index(span.file).span_to_range(span)
        )


def checked_text(text: str) -> str:
    """The text the checker is given for a buffer: a leading BOM becomes a space."""
    return " " + text[1:] if text.startswith("\ufeff") else text


def analyze(
    uri: str,
    path: str,
    version: int | None,
    text: str,
    open_buffers: Mapping[str, tuple[str, str]],
    encoding: Encoding = "utf-16",
    *,
    read_file: Callable[[str], str] = read_disk,
    cache: ParseCache | None = None,
    checks: CheckCache | None = None,
    index: LineIndex | None = None,
) -> Analysis:
    """Check ``text`` (the buffer of ``uri``, standing for file ``path``).

    ``open_buffers`` maps path keys of other open documents to ``(uri, text)``;
    an include of one of them reads the buffer, not the disk. Never raises:
    a checker crash becomes :attr:`Analysis.internal_error`.

    A buffer that starts with a byte-order mark is checked with a space in
    its place: ``hrcdsl check`` drops the BOM when it decodes a file, and a
    space keeps every column where the editor has it.

    ``cache`` (the server keeps one for its lifetime) makes a re-check after
    an edit parse only the declarations that changed; ``checks`` (a
    :class:`~hrcdsl.lang.incremental.CheckCache`, which has its own parse
    cache) also reuses the checker's per-declaration work and the results of
    texts seen before. Diagnostics are the same as without either. ``index``: a
    line index of ``text`` already built (the open document's), used for the
    document's spans when it indexes the checked text in ``encoding``.
    """
    texts: dict[str, str] = {path_key(path): text}
    uris: dict[str, str] = {k: u for k, (u, _) in open_buffers.items()}

    def read(p: str) -> str:
        key = path_key(p)
        t = checked_text(open_buffers[key][1]) if key in open_buffers else read_file(p)
        texts[key] = t
        return t

    try:
        from hrcdsl.lang import check_source

        result: CheckResult | None = (
            checks.check(checked_text(text), path, read=read)
            if checks is not None
            else check_source(checked_text(text), path, read=read, cache=cache)
        )
        error = None
    except Exception as exc:  # a checker bug must not take the editor down
        import traceback

        result = None
        error = "".join(traceback.format_exception(exc))
    an = Analysis(uri, path, version, encoding, result, texts, uris, error)
    if index is not None and index.encoding == encoding:
        own = an.checker_file
        if index.text is texts.get(path_key(own)):
            an._indexes[own] = index
    return an


# --- diagnostics -----------------------------------------------------------------


def _includes_of(module: ast.Module | None) -> list[tuple[str, Span]]:
    items = module.items if module is not None else ()
    return [(it.path, it.span) for it in items if isinstance(it, ast.IncludeDecl)]


def _resolve(including: str, inc: str) -> str:
    return resolve(including, inc)


def _include_line_for(an: Analysis, file: str) -> Span | None:
    """The span of the include in this document through which ``file`` was included."""
    modules = an.result.modules if an.result is not None else {}
    by_key = {path_key(k): m for k, m in modules.items()}
    target = path_key(file)
    root = by_key.get(path_key(an.path))
    if root is None:
        return None
    for inc, span in _includes_of(root):
        # breadth-first from each top-level include, so the nearest include wins
        start = path_key(_resolve(an.path, inc))
        seen = {start}
        frontier = [(start, _resolve(an.path, inc))]
        while frontier:
            key, real = frontier.pop(0)
            if key == target:
                return span
            mod = by_key.get(key)
            for sub, _ in _includes_of(mod):
                nxt_real = _resolve(real, sub)
                nxt = path_key(nxt_real)
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append((nxt, nxt_real))
    return None


def _display(an: Analysis, file: str) -> str:
    try:
        return os.path.relpath(file, os.path.dirname(an.path) or ".")
    except ValueError:  # another drive on Windows
        return file


NO_FILE = "<none>"
"""The file name of a span that belongs to no file (the checker's program-wide diagnostics)."""


def to_lsp_diagnostic(an: Analysis, d: Diagnostic) -> lsp.Diagnostic:
    """One checker diagnostic as published for this document.

    A diagnostic in an included file is reported on the include line of this
    document, its message prefixed by the file and position, with the real
    location as related information.
    """
    related = [
        lsp.DiagnosticRelatedInformation(location=an.location(s), message=msg)
        for msg, s in d.notes
        if s is not None
    ]
    if d.span.file == NO_FILE or an.is_self(d.span.file):
        # a diagnostic about the program as a whole (E104) has no file: it is this document's
        file = an.path if d.span.file == NO_FILE else d.span.file
        rng = an.index(file).span_to_range(d.span)
        message = d.message
    else:
        inc = _include_line_for(an, d.span.file)
        rng = (
            an.index(an.path).span_to_range(inc)
            if inc is not None
            else lsp.Range(lsp.Position(0, 0), lsp.Position(0, 0))
        )
        message = (
            f"in included file {_display(an, d.span.file)}:{d.span.line}:{d.span.column}: "
            f"{d.message}"
        )
        related.insert(
            0, lsp.DiagnosticRelatedInformation(location=an.location(d.span), message=d.message)
        )
    notes = [msg for msg, s in d.notes if s is None]
    if notes:
        message = message + "\n" + "\n".join(notes)
    return lsp.Diagnostic(
        range=rng,
        message=message,
        severity=_SEVERITY.get(d.severity, lsp.DiagnosticSeverity.Error),
        code=d.code,
        source=SOURCE,
        related_information=related or None,
    )


@dataclass
class Converted:
    """The diagnostics of one publish, converted, for :func:`diagnostics` to reuse."""

    an: Analysis
    by_diag: dict[Diagnostic, lsp.Diagnostic] = field(default_factory=dict)


def _lines_of(d: Diagnostic, self_file: str) -> list[int] | None:
    """The lines the LSP range of ``d`` and of its notes are computed from (the first
    and last of each span); ``None`` when a span is in another file (or none).
    """
    lines = [d.span.line, d.span.end_line]
    if d.span.file != self_file:
        return None
    for _msg, s in d.notes:
        if s is not None:
            if s.file != self_file:
                return None
            lines += (s.line, s.end_line)
    return lines


def _same_lines(a: LineIndex, b: LineIndex, lines: list[int]) -> bool:
    """Whether every 1-based line in ``lines`` has the same text in both (and exists)."""
    for n in lines:
        if not (1 <= n <= a.hrc_line_count and n <= b.hrc_line_count):
            return False
        if a.hrc_line(n) != b.hrc_line(n):
            return False
    return True


def diagnostics(an: Analysis, previous: Converted | None = None) -> list[lsp.Diagnostic]:
    r"""Every diagnostic of the snapshot, converted, in the checker's order.

    ``previous``: what an earlier publish of the same document converted; an equal
    diagnostic is taken from it when its ranges come out the same: every span in
    this document, on lines with the same text as there (neither text has a ``\r``,
    so LSP lines are hrcdsl lines). ``previous`` then holds this publish's.
    """
    if an.internal_error is not None:
        last = an.internal_error.strip().splitlines()[-1]
        return [
            lsp.Diagnostic(
                range=lsp.Range(lsp.Position(0, 0), lsp.Position(0, 0)),
                message=f"internal error in the hrcdsl checker (please report it): {last}",
                severity=lsp.DiagnosticSeverity.Error,
                code="internal",
                source=SOURCE,
            )
        ]
    diags = an.result.diagnostics if an.result is not None else ()
    if an.root_uri is not None:  # a view: only what the root's check found in this file
        diags = tuple(d for d in diags if an.is_self(d.span.file))
    if previous is None:
        return [to_lsp_diagnostic(an, d) for d in diags]
    old = previous.an
    kept = previous.by_diag
    reusable = (
        old.uri == an.uri
        and old.encoding == an.encoding
        and old.root_uri == an.root_uri
        and old.checker_file == an.checker_file
    )
    if reusable:
        file = an.checker_file
        new_index, old_index = an.index(file), old.index(file)
        reusable = not (new_index.has_cr or old_index.has_cr)
    out: list[lsp.Diagnostic] = []
    now: dict[Diagnostic, lsp.Diagnostic] = {}
    for d in diags:
        got = kept.get(d) if reusable else None
        if got is not None:
            lines = _lines_of(d, file)
            if lines is None or not _same_lines(old_index, new_index, lines):
                got = None
        if got is None:
            got = to_lsp_diagnostic(an, d)
        now[d] = got
        out.append(got)
    previous.an = an
    previous.by_diag = now
    return out


def view_as(root: Analysis, uri: str, path: str, version: int | None) -> Analysis:
    """The check of ``root`` seen from a file it includes (an open library buffer).

    A library file checked on its own would report what only its includer
    provides (no schema, names declared by the includer); seen through the
    includer's check it gets exactly the diagnostics located in it, and its
    hover, definition and references resolve in the includer's context.
    """
    return Analysis(
        uri,
        path,
        version,
        root.encoding,
        root.result,
        root.texts,
        {**root.uris, path_key(root.path): root.uri},
        root.internal_error,
        root_uri=root.uri,
    )


# --- symbol queries --------------------------------------------------------------


def _lookup(an: Analysis, position: lsp.Position) -> Symbol | Reference | None:
    if an.result is None:
        return None
    symbols = an.result.symbols
    line, column = an.index(an.path).from_lsp(position)
    found = symbols.at(an.checker_file, line, column)
    if found is None and column > 1:
        # the cursor just past the end of a name (where editors put it) still counts
        found = symbols.at(an.checker_file, line, column - 1)
    return found


def _definition_of(found: Symbol | Reference | None) -> Symbol | None:
    if isinstance(found, Reference):
        return found.definition
    return found


def hover(an: Analysis, position: lsp.Position) -> lsp.Hover | None:
    """The hover of the name under the cursor: its declaration's detail."""
    found = _lookup(an, position)
    if found is None:
        return None
    sym = _definition_of(found)
    if sym is None:
        text = f"`{found.name}`: not declared"
    elif sym.kind in ("plugin", "sensor") and sym.span.file.startswith("<entry point"):
        text = f"```hrc\n{sym.detail}\n```\n*{sym.kind}* from an entry point"
    else:
        where = f"{_display(an, sym.span.file)}:{sym.span.line}"
        what = {"plugin": "plugin primitive* loaded", "sensor": "sensor* loaded"}.get(
            sym.kind, f"{sym.kind}* declared")
        text = f"```hrc\n{sym.detail}\n```\n*{what} at {where}"
    return lsp.Hover(
        contents=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=text),
        range=an.index(an.path).span_to_range(found.span),
    )


def definition(an: Analysis, position: lsp.Position) -> list[lsp.Location]:
    """Where the name under the cursor is declared (empty if nowhere)."""
    sym = _definition_of(_lookup(an, position))
    return [an.location(sym.span)] if sym is not None else []


def references(
    an: Analysis, position: lsp.Position, include_declaration: bool
) -> list[lsp.Location]:
    """Every use of the name under the cursor, and its declaration if asked."""
    sym = _definition_of(_lookup(an, position))
    if sym is None or an.result is None:
        return []
    out = [an.location(sym.span)] if include_declaration else []
    out.extend(an.location(r.span) for r in an.result.symbols.references_to(sym))
    return out


def _outline_name(sym: Symbol, decl: ast.Decl | None) -> str:
    """``tappingTask(ID)``, ``hole(1)``, ``tapped(1..5)``: the head as written."""
    name = sym.name
    if isinstance(decl, ast.SchemaDecl | ast.BehaviorDecl):
        return print_expr(decl.head)
    if isinstance(decl, ast.TargetDecl):
        return print_expr(decl.term)
    if isinstance(decl, ast.VarDecl) and decl.indices:
        idx = [
            f"{print_expr(i.lo)}..{print_expr(i.hi)}" if isinstance(i, ast.Range) else print_expr(i)
            for i in decl.indices
        ]
        return f"{name}({', '.join(idx)})"
    if isinstance(decl, ast.DefineDecl) and decl.params:
        return f"{name}({', '.join(p.name for p in decl.params)})"
    return name


def document_symbols(an: Analysis) -> list[lsp.DocumentSymbol]:
    """The outline: this document's own declarations, in source order."""
    if an.result is None:
        return []
    symbols = an.result.symbols
    module = an.result.modules.get(an.checker_file)
    decls: dict[Span, ast.Decl] = {d.span: d for d in module.items} if module else {}
    idx = an.index(an.path)
    out = []
    for sym in symbols.definitions:
        if not an.is_self(sym.span.file):
            continue
        decl_span = sym.decl_span if an.is_self(sym.decl_span.file) else sym.span
        rng = idx.span_to_range(decl_span)
        sel = idx.span_to_range(sym.span)
        out.append(
            lsp.DocumentSymbol(
                name=_outline_name(sym, decls.get(sym.decl_span)),
                kind=_SYMBOL_KIND.get(sym.kind, lsp.SymbolKind.Variable),
                range=rng,
                selection_range=sel,
                detail=sym.kind,
            )
        )
    out.sort(key=lambda d: (d.range.start.line, d.range.start.character))
    return out


def completion(an: Analysis | None) -> lsp.CompletionList:
    """Declared names of the snapshot (all files) plus keywords, primitives and built-ins."""
    items: list[lsp.CompletionItem] = []
    seen: set[str] = set()
    defs = an.result.symbols.definitions if an is not None and an.result is not None else ()
    for sym in defs:
        if sym.name in seen:
            continue
        seen.add(sym.name)
        items.append(
            lsp.CompletionItem(
                label=sym.name,
                kind=_COMPLETION_KIND.get(sym.kind, lsp.CompletionItemKind.Text),
                detail=sym.kind,
                documentation=lsp.MarkupContent(
                    kind=lsp.MarkupKind.Markdown, value=f"```hrc\n{sym.detail}\n```"
                ),
            )
        )
    from hrcdsl.plugins.registry import entry_point_names

    for name in entry_point_names():  # plugin primitives installed as entry points
        if name not in seen:
            seen.add(name)
            items.append(lsp.CompletionItem(label=name, kind=lsp.CompletionItemKind.Function,
                                            detail="plugin primitive (entry point)"))
    for word in (*KEYWORDS, *PRIMITIVES, *MODES):
        if word not in seen:
            seen.add(word)
            items.append(lsp.CompletionItem(label=word, kind=lsp.CompletionItemKind.Keyword))
    for name, doc in BUILTINS.items():
        if name not in seen:
            seen.add(name)
            items.append(
                lsp.CompletionItem(label=name, kind=lsp.CompletionItemKind.Function, detail=doc)
            )
    return lsp.CompletionList(is_incomplete=False, items=items)

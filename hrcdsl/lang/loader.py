"""Reading a program: the root file and its includes, in include order.

``include "common.hrc"`` resolves relative to the directory of the including
file. A file included twice (a diamond) is loaded once; an include that
leads back to a file being loaded is a cycle (``E402``); a missing or
unreadable file is ``E401``; bytes that are not UTF-8 are ``E101``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field

from hrcdsl.diagnostics import Diagnostic, Severity, Span
from hrcdsl.lang import ast
from hrcdsl.lang.parser import ParseCache, parse

MAX_INCLUDE_DEPTH = 32
"""Longest chain of nested includes."""

Reader = Callable[[str], str]


def decode(data: bytes, file: str) -> tuple[str | None, Diagnostic | None]:
    """UTF-8 text of ``data`` (a leading BOM is dropped) or an ``E101`` diagnostic."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        col = exc.start - (before.rfind(b"\n") + 1) + 1
        bad = data[exc.start : exc.start + 1].hex()
        return None, Diagnostic(
            "E101",
            Severity.ERROR,
            f"the file is not valid UTF-8 text (byte 0x{bad} at offset {exc.start}); "
            "save it as UTF-8",
            Span(file, line, col, line, col + 1),
        )
    return text.removeprefix("\ufeff"), None


def read_disk(path: str) -> str:
    """Default reader: the UTF-8 text of ``path`` (raises ``OSError``/``UnicodeDecodeError``)."""
    with open(path, "rb") as fh:
        data = fh.read()
    text, diag = decode(data, path)
    if text is None:
        raise _Undecodable(diag)  # type: ignore[arg-type]
    return text


class _Undecodable(Exception):
    def __init__(self, diag: Diagnostic) -> None:
        super().__init__(diag.message)
        self.diag = diag


def resolve(including: str, rel: str) -> str:
    """The path of ``rel`` included from file ``including``."""
    if os.path.isabs(rel):
        return os.path.normpath(rel)
    base = os.path.dirname(including) if not including.startswith("<") else ""
    return os.path.normpath(os.path.join(base, rel))


@dataclass
class Loaded:
    """All modules of one program (root first, then includes in include order)."""

    modules: dict[str, ast.Module] = field(default_factory=dict)
    order: list[ast.Module] = field(default_factory=list)
    diags: list[Diagnostic] = field(default_factory=list)


def load_program(
    text: str, file: str, read: Reader | None = None, *, cache: ParseCache | None = None
) -> Loaded:
    """Parse ``text`` (the root file ``file``) and, recursively, its includes.

    ``cache`` is passed to :func:`~hrcdsl.lang.parser.parse` for every file.
    """
    reader = read or read_disk
    out = Loaded()
    _load(text, file, reader, out, [file], cache)
    return out


def _load(
    text: str, file: str, reader: Reader, out: Loaded, stack: list[str], cache: ParseCache | None
) -> None:
    module, diags = parse(text, file, cache)
    out.diags.extend(diags)
    if module is None:
        return
    out.modules[file] = module
    # declarations of an included file come at the point of its include
    flush: list[ast.Decl] = []

    def emit() -> None:
        if flush:
            out.order.append(ast.Module(file, tuple(flush), module.span))
            flush.clear()

    for item in module.items:
        if not isinstance(item, ast.IncludeDecl):
            flush.append(item)
            continue
        emit()
        path = resolve(file, item.path)
        if path in stack:
            chain = " -> ".join([*stack[stack.index(path) :], path])
            out.diags.append(
                Diagnostic(
                    "E402",
                    Severity.ERROR,
                    f"include cycle: {chain}; remove one of these includes",
                    item.span,
                )
            )
            continue
        if path in out.modules:
            continue  # already loaded (a diamond), include once
        if len(stack) >= MAX_INCLUDE_DEPTH:
            out.diags.append(
                Diagnostic(
                    "E402",
                    Severity.ERROR,
                    f"includes nested more than {MAX_INCLUDE_DEPTH} deep",
                    item.span,
                )
            )
            continue
        try:
            inc_text = reader(path)
        except _Undecodable as exc:
            out.diags.append(exc.diag)
            continue
        except UnicodeDecodeError as exc:
            out.diags.append(
                Diagnostic(
                    "E101",
                    Severity.ERROR,
                    f"'{path}' is not valid UTF-8 text: {exc.reason}",
                    item.span,
                )
            )
            continue
        except Exception as exc:  # the reader is user code (e.g. the language server's buffers)
            why = exc.strerror if isinstance(exc, OSError) and exc.strerror else type(exc).__name__
            out.diags.append(
                Diagnostic(
                    "E401",
                    Severity.ERROR,
                    f"cannot include '{item.path}': {path} cannot be read ({why}); "
                    "includes are relative to the including file",
                    item.span,
                )
            )
            continue
        if not isinstance(inc_text, str):
            out.diags.append(
                Diagnostic("E401", Severity.ERROR, f"cannot include '{item.path}'", item.span)
            )
            continue
        _load(inc_text, path, reader, out, [*stack, path], cache)
    emit()

"""The trace file's header line and a reader for trace files (``docs/trace.md``).

A trace written by ``hrcdsl run --trace`` starts with one header object
(``{"format": "hrcdsl-trace", ...}``) naming the program it came from by a
SHA-256 of its source text, then one object per executive tick. Readers skip
the header; traces without one (written before it existed) still read.
Imports nothing heavy: ``hrcdsl graph`` and ``hrcdsl view`` use it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hrcdsl.errors import UsageError

FORMAT = "hrcdsl-trace"
VERSION = 2
"""The trace format version the runner writes (docs/trace.md; ``graph --at`` also reads 1)."""


def program_sha256(program: Any) -> str | None:
    """SHA-256 (hex) of the program's source files in load order, ``None`` when it has none.

    ``program`` is a :class:`hrcdsl.ltm.Program`; its ``files`` are the task
    file and its imports.
    """
    files = tuple(getattr(program, "files", ()) or ())
    if not files:
        return None
    h = hashlib.sha256()
    for f in files:
        try:
            h.update(Path(f).read_bytes())
        except OSError:
            return None
        h.update(b"\0")
    return h.hexdigest()


def header(program: Any, robot: str) -> dict[str, object]:
    """The header object: format, version, ``program_sha256``, ``program`` (path), robot, targets.

    ``targets`` maps each key to its ``position`` (m), ``radius`` (m) and
    ``area`` (m), so a viewer can draw a trace without the task file.
    """
    files = tuple(getattr(program, "files", ()) or ())
    targets: Mapping[str, Any] = getattr(program, "targets", {}) or {}
    return {
        "format": FORMAT,
        "version": VERSION,
        "program_sha256": program_sha256(program),
        "program": str(files[0]) if files else None,
        "robot": robot,
        "targets": {
            k: {"position": [float(c) for c in t.position], "radius": float(t.radius),
                "area": float(t.area)}
            for k, t in targets.items()
        },
    }


def header_line(program: Any, robot: str) -> str:
    """:func:`header` as one JSON line (with its newline)."""
    return json.dumps(header(program, robot)) + "\n"


def is_header(obj: object) -> bool:
    """True for a header object (it has ``format``), not a tick record."""
    return isinstance(obj, dict) and "format" in obj


def read_trace(
    path: str | Path, require: tuple[str, ...] = ("tick", "nodes")
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(header or {}, tick records)``; raises :class:`HrcError` naming the bad line.

    Every record must hold the keys in ``require`` (the audit, which reads only
    the kinematic fields, asks for none).
    """
    from hrcdsl.files import TRACE_FILE_LIMIT, iter_lines_bounded

    head: dict[str, Any] = {}
    records: list[dict[str, Any]] = []
    for n, line in enumerate(iter_lines_bounded(path, TRACE_FILE_LIMIT, "trace"), 1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise UsageError(f"{path}:{n}: not JSON ({exc})") from None
        if not isinstance(obj, dict):
            raise UsageError(f"{path}:{n}: a trace line must be a JSON object")
        if is_header(obj) and not records:
            head = obj
        elif any(k not in obj for k in require):
            raise UsageError(f"{path}:{n}: not a trace record (no {'/'.join(map(repr, require))})")
        else:
            records.append(obj)
    return head, records

"""Draw the working-memory graph of a task file in the paper's Fig. 8 style.

Abstract tasks are dashed ovals, behaviors solid ones; enabled nodes are
green, disabled red; each edge is labelled with its releaser, green when it
holds. Without --at the colours are those of the initial world state (no
μ: nothing has ticked yet); with --at TRACE.jsonl:N they come from tick N of
a trace written by `hrcdsl run --trace` (the title shows the tick and time).
A trace written by another program is refused.

Examples:
  hrcdsl graph examples/tapping.hrc --format svg -o tapping.svg
  hrcdsl graph examples/tapping.hrc --at run.jsonl:120 > tick120.dot

SVG needs Graphviz's `dot` on PATH (apt-get install graphviz); --format dot
works without it.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from hrcdsl.errors import UsageError


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the graph command's arguments."""
    parser.add_argument("file", metavar="FILE", help="task file (.hrc)")
    parser.add_argument("--format", choices=("dot", "svg"), default="dot", help="output format")
    parser.add_argument(
        "--at", metavar="TRACE:TICK", help="colour from tick TICK of a JSONL trace of this program"
    )
    parser.add_argument("-o", "--output", metavar="OUT", help="write here instead of stdout")


def _read_record(spec: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(header, record)`` of ``TRACE.jsonl:N``: the record whose ``tick`` is N."""
    from hrcdsl.tracefile import read_trace

    path, sep, tick_s = spec.rpartition(":")
    if not sep or not path:
        raise UsageError(f"--at expects TRACE.jsonl:TICK, got {spec!r}")
    try:
        tick = int(tick_s)
    except ValueError:
        raise UsageError(f"--at: tick must be an integer, got {tick_s!r}") from None
    if tick < 0:
        raise UsageError(f"--at: tick must be >= 0, got {tick}")
    head, records = read_trace(path)
    for rec in records:
        if rec.get("tick") == tick:
            return head, rec
    ticks = [int(r["tick"]) for r in records if isinstance(r.get("tick"), int)]
    have = f"ticks {min(ticks)}..{max(ticks)}" if ticks else "no tick records"
    raise UsageError(f"trace {path!r} has no tick {tick} (it has {have})")


def _check_same_program(path: str, head: dict[str, Any], record: dict[str, Any],
                        program: Any, ex: Any) -> None:
    """Refuse a trace written by another program (hash in the header, else node ids)."""
    from hrcdsl.tracefile import program_sha256

    want = head.get("program_sha256")
    have = program_sha256(program)
    if isinstance(want, str) and have and want != have:
        came = f" (it came from {head['program']})" if isinstance(head.get("program"), str) else ""
        raise UsageError(f"trace {path!r} was written by another program{came}: "
                         f"program_sha256 {want[:12]}… ≠ {have[:12]}… of this file")
    nodes = record.get("nodes")
    ours = {v.id for v in ex.views()}
    unknown = sorted(set(nodes) - ours) if isinstance(nodes, dict) else []
    if unknown:
        raise UsageError(f"trace {path!r} is not a trace of this program: it has WM nodes "
                         f"this program lacks ({', '.join(unknown[:3])}…)")


def run(args: argparse.Namespace) -> int:
    """Write the DOT or SVG graph."""
    from hrcdsl.executive import Executive
    from hrcdsl.executive.graph import to_dot, to_svg
    from hrcdsl.lang import load

    head, record = _read_record(args.at) if args.at else ({}, None)
    program = load(args.file)
    ex = Executive(program)
    if record is not None:
        _check_same_program(args.at.rpartition(":")[0], head, record, program, ex)
    dot = to_dot(ex, record)
    out = to_svg(dot) if args.format == "svg" else dot
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as fh:
                fh.write(out)
        except OSError as exc:
            raise UsageError(f"cannot write {args.output!r}: {exc.strerror}") from None
    else:
        sys.stdout.write(out)
    return 0

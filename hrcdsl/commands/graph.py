"""Draw the working-memory graph of a task file in the paper's Fig. 8 style.

Abstract tasks are dashed ovals, behaviors solid ones; enabled nodes are
green, disabled red; each edge is labelled with its releaser, green when it
holds. Without --at the colours are those of the initial world state; with
--at TRACE.jsonl:N they come from the N-th record (0-based) of a trace
written by `hrcdsl run --trace`.

Examples:
  hrcdsl graph examples/tapping.hrc --format svg -o tapping.svg
  hrcdsl graph examples/tapping.hrc --at run.jsonl:120 > tick120.dot

SVG needs Graphviz's `dot` on PATH (apt-get install graphviz); --format dot
works without it.
"""

from __future__ import annotations

import argparse
import json
import sys

from hrcdsl.errors import UsageError


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the graph command's arguments."""
    parser.add_argument("file", metavar="FILE", help="task file (.hrc)")
    parser.add_argument("--format", choices=("dot", "svg"), default="dot", help="output format")
    parser.add_argument(
        "--at", metavar="TRACE:TICK", help="colour from record TICK (0-based) of a JSONL trace"
    )
    parser.add_argument("-o", "--output", metavar="OUT", help="write here instead of stdout")


def _read_record(spec: str) -> dict[str, object]:
    path, sep, tick_s = spec.rpartition(":")
    if not sep or not path:
        raise UsageError(f"--at expects TRACE.jsonl:TICK, got {spec!r}")
    try:
        tick = int(tick_s)
    except ValueError:
        raise UsageError(f"--at: tick must be an integer, got {tick_s!r}") from None
    if tick < 0:
        raise UsageError(f"--at: tick must be >= 0, got {tick}")
    from hrcdsl.files import TRACE_FILE_LIMIT, iter_lines_bounded

    count = 0
    for i, line in enumerate(iter_lines_bounded(path, TRACE_FILE_LIMIT, "trace")):
        count = i + 1
        if i == tick:
            try:
                rec = json.loads(line)
            except (json.JSONDecodeError, RecursionError) as exc:
                msg = f"{path}:{i + 1}: not a JSON trace record ({exc})"
                raise UsageError(msg) from None
            if not isinstance(rec, dict):
                raise UsageError(f"{path}:{i + 1}: not a JSON trace record")
            return rec
    raise UsageError(f"trace {path!r} has no record {tick} (it has {count})")


def run(args: argparse.Namespace) -> int:
    """Write the DOT or SVG graph."""
    from hrcdsl.executive import Executive
    from hrcdsl.executive.graph import to_dot, to_svg
    from hrcdsl.lang import load

    record = _read_record(args.at) if args.at else None
    program = load(args.file)
    dot = to_dot(Executive(program), record)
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

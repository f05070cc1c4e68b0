"""Explain a tick of a recorded run.

Reads a trace v2 written by `hrcdsl run --trace` (docs/trace.md) and prints,
for the record whose tick is TICK (as for `graph --at`; default: the last),
whether the task is accomplished and, when it is not, why: the same reasons, in the same
words, as the run summary's "why not accomplished" (the yield that never
ended, the latched stop, the target never reached, the unmet postcondition,
the releaser that blocks, the contention lost). With NODE (a full node id or
its unique last segment, e.g. approach(3)) it also prints why that node is
(not) enabled and accomplished and why it won or lost each of its resources
(Eq. 2), with its μ (Eq. 1) and the parts of it.

Exit status: 0 printed, 2 an unreadable or v1 trace, a tick or node it does
not hold.

Example:
    hrcdsl run examples/tapping.hrc --duration 3 --trace run.jsonl
    hrcdsl explain run.jsonl:120 'approach(3)'
"""

from __future__ import annotations

import argparse


def configure(parser: argparse.ArgumentParser) -> None:
    """Add ``hrcdsl explain``'s arguments."""
    parser.add_argument("trace", metavar="TRACE.jsonl[:TICK]",
                        help="a trace v2 and the tick to explain (default the last)")
    parser.add_argument("node", metavar="NODE", nargs="?", default=None,
                        help="a node id or its unique last segment: why it won or lost")


def _split(spec: str) -> tuple[str, str | None]:
    path, sep, tick = spec.rpartition(":")
    if sep and path and (tick.lstrip("-").isdigit() or not tick):
        return path, tick
    return spec, None


def run(args: argparse.Namespace) -> int:
    """Print the explanation of the tick (and the node)."""
    from hrcdsl.executive.recorded import RecordError, explain_node, find_node, nodes_at, why_at
    from hrcdsl.tracefile import VERSION, read_trace

    path, tick_s = _split(args.trace)
    header, records = read_trace(path)
    if header.get("version") != VERSION or "structure" not in header:
        raise RecordError(f"{path} is not a trace v2 with a header (v1 traces hold no node "
                          "structure; record one with `hrcdsl run --trace` of this version)")
    if not records:
        raise RecordError(f"{path} holds no tick records")
    ticks = [r.get("tick") for r in records]
    if tick_s is None:
        at = len(records) - 1
    else:
        try:
            tick = int(tick_s)
        except ValueError:
            raise RecordError(f"tick must be an integer, got {tick_s!r}") from None
        if tick not in ticks:
            raise RecordError(f"{path} has no tick {tick} (it has ticks {ticks[0]} to "
                              f"{ticks[-1]})")
        at = ticks.index(tick)
    rec = records[at]
    tick = rec.get("tick", at)
    views = nodes_at(header, rec)
    node = find_node(views, args.node) if args.node is not None else None
    last = at == len(records) - 1
    why = why_at(header, rec, "at the end" if last else f"at tick {tick}")
    t = rec.get("t", rec.get("time"))
    when = f"t = {t:g} s" if isinstance(t, int | float) else "t unknown"
    status = "NOT accomplished" if why else "accomplished"
    print(f"{path}: tick {tick} of {len(records)} ({when}): task {status}"
          + (" (the last tick)" if last else ""))
    if why:
        print("why not accomplished:")
        for line in why:
            print(f"  - {line}")
    if node is not None:
        winners = {str(r): (None if w is None else str(w))
                   for r, w in (rec.get("winners") or {}).items()}
        for line in explain_node(views, node, winners):
            print(line)
    return 0

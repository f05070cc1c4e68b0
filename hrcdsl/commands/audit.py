"""Audit a run's trace against the robot's declared limits.

Reads TRACE.jsonl (a header line, then one JSON object per tick; fields in
docs/trace.md, "Trace v2") and checks every tick, with its own arithmetic and the limits
read from the robot file, for: joint positions (measured ``q`` and commanded
``q_cmd``), joint speeds (``qd``, and the change of ``q_cmd``), end-effector speed
and workspace (``ee_pose``: box, reach sphere, keep-outs) and force / stop timing
(``wrench_raw`` against a ``protective_stop`` event in ``events``). Each violation
prints as "tick N: QUANTITY = VALUE (limit LIMIT)".

Exit status: 0 clean, 1 any violation, 2 an unreadable trace or robot file.

Example:
    hrcdsl audit run.jsonl --robot iiwa
"""

from __future__ import annotations

import argparse


def configure(parser: argparse.ArgumentParser) -> None:
    """Add ``hrcdsl audit``'s arguments."""
    parser.add_argument("trace", metavar="TRACE.jsonl", help="the trace to audit")
    parser.add_argument("--robot", metavar="NAME|TOML", default=None,
                        help="robot whose limits apply (default: the trace header's robot_source, "
                             "else its robot, else iiwa)")


def run(args: argparse.Namespace) -> int:
    """Print each violation; 1 if any, 0 if clean."""
    from hrcdsl.audit import audit, read_limits, read_trace

    header, records = read_trace(args.trace)
    robot = args.robot or str(header.get("robot_source") or header.get("robot") or "iiwa")
    found = audit(records, read_limits(robot))
    for v in found:
        print(v)
    print(f"{args.trace}: {len(records)} ticks, {len(found)} violation"
          f"{'' if len(found) == 1 else 's'} ({robot})")
    return 1 if found else 0

"""Benchmark of the simulated user study (issue 6, item 7).

Runs the default study of examples/tapping.hrc (40 people x 3 modes, seed 0,
m_h = 0.5, all cores) and prints its wall time (goal: < 5 min on the 2-core
machines), the median wall time of one run and of one simulated second per
mode, the extrapolation to the 40-person study when fewer people were run,
and the Table-3-style table.

    .venv/bin/python bench/study.py [--people N] [--workers K] [--seed S] [--out DIR]

--out also writes the results folder (runs.csv, table.md, plots), as
`hrcdsl study` would.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--people", type=int, default=40)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=150.0)
    ap.add_argument("--intention", choices=("lstm", "geometric", "none"))
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()

    from hrcdsl.study import StudyConfig, default_workers, markdown_report, run_study
    from hrcdsl.study.output import prepare_out_dir, report_header, write_outputs

    cfg = StudyConfig(people=args.people, seed=args.seed, workers=args.workers,
                      duration=args.duration, intention=args.intention,
                      trace_person=0 if args.out else None)
    out = prepare_out_dir(args.out) if args.out else None
    t0 = time.perf_counter()
    res = run_study(ROOT / "examples" / "tapping.hrc", cfg, trace_dir=out)
    wall = time.perf_counter() - t0
    n = len(res.records)
    print(f"study: {args.people} people x {len(cfg.modes)} modes = {n} runs on "
          f"{res.workers} workers ({default_workers()} cores): {wall:.1f} s wall "
          f"(goal for 120 runs: < 300 s)")
    for mode in cfg.modes:
        rows = [r for r in res.records if r.mode == mode and r.ok]
        if not rows:
            continue
        per_run = statistics.median(r.wall_time for r in rows)
        per_cpu = statistics.median(r.cpu_time for r in rows)
        per_sim = statistics.median(r.cpu_time / max(r.execution_time, 1e-9) for r in rows)
        print(f"  {mode:9s}: median {per_run:6.2f} s wall, {per_cpu:6.2f} s CPU per run, "
              f"{per_sim * 1e3:6.1f} ms CPU per simulated s ({1 / per_sim:5.1f}x real time), "
              f"median execution time {statistics.median(r.execution_time for r in rows):.1f} s")
    run_wall = sum(r.wall_time for r in res.records)
    run_cpu = sum(r.cpu_time for r in res.records)
    overhead = wall - run_wall / res.workers
    print(f"  sum over runs: {run_wall:.1f} s wall, {run_cpu:.1f} s CPU "
          f"(CPU/wall {run_cpu / max(run_wall, 1e-9):.2f}: below 1 means the cores were shared); "
          f"pool overhead ≈ {overhead:.1f} s")
    est_cpu = run_cpu / n * 120 / res.workers + max(overhead, 0.0)
    print(f"  40-person study on {res.workers} idle cores, from the CPU time per run: "
          f"≈ {est_cpu:.0f} s")
    if args.people != 40:
        est = run_wall / n * 120 / res.workers + max(overhead, 0.0)
        print(f"  extrapolated 40-person study at this run's wall time per run: {est:.0f} s")
    print()
    print(markdown_report(res.summaries, res.tests, report_header(res)))
    if out is not None:
        files = write_outputs(res, out)
        print("written: " + ", ".join(str(p) for p in files.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

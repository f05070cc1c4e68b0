"""Run the simulated user study (the paper's Table 3): passive vs guided vs proactive.

A population of simulated operators (--people, default 40 as in the paper),
each with their own hand stiffness, damping, speed, reaction time, force
limit, noise and preferred target order (drawn from --seed), performs the
task in every mode (paired design: the same person in each mode). Prints the
Table-3-style Markdown table (mean ± std of the overall effort ∫‖F_h‖dt in
N·s and the execution time in s, wrong-target approaches, protective stops,
order respected) and paired Wilcoxon signed-rank tests (Pratt zeros)
between the modes, and writes into --out (default results/study-<time>/):

  runs.csv     one row per run (person, mode, metrics, the person's parameters)
  table.md     the table and the tests
  effort.png   box plot of the effort per mode
  time.png     box plot of the execution time per mode
  traces.png   person 0's hand force and approach activations per mode
  traces.csv   the same series as numbers (--keep-traces keeps the full JSONL traces)

Examples:
  hrcdsl study examples/tapping.hrc
  hrcdsl study examples/tapping.hrc --people 6 --seed 1 --out results/small
  hrcdsl study examples/tapping.hrc --modes passive,proactive --balance 0.75 --workers 2

Runs are spread over --workers processes (default all cores); the results
do not depend on the worker count (every run is seeded from --seed and the
person's index). Exit status: 0 every run ran (runs that did not accomplish
the task within --duration are listed, not fatal), 1 some run crashed,
2 bad input (a task file with errors prints its diagnostics).
"""

from __future__ import annotations

import argparse
import sys

from hrcdsl.commands.check import print_diagnostics
from hrcdsl.commands.common import require_extra


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``study`` options."""
    parser.add_argument("file", help="the task file (.hrc)")
    parser.add_argument("--people", type=int, default=40, metavar="N",
                        help="simulated operators (default 40, as in the paper)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="study seed: draws the people and seeds every run (default 0)")
    parser.add_argument("--balance", type=float, default=0.5, metavar="M_H",
                        help="m_h of Eq. 3 in [0, 1] for every run (default 0.5, the paper's)")
    parser.add_argument("--modes", default="passive,guided,proactive", metavar="LIST",
                        help="comma-separated modes, in table order (default all three)")
    parser.add_argument("--workers", type=int, metavar="K",
                        help="worker processes (default: all cores)")
    parser.add_argument("--out", metavar="DIR",
                        help="results folder (default: a new results/study-<time>/)")
    parser.add_argument("--duration", type=float, default=150.0, metavar="S",
                        help="simulated seconds before a run gives up (default 150)")
    parser.add_argument("--intention", choices=("lstm", "geometric", "none"),
                        help="intention estimator (default: the one `hrcdsl run` uses)")
    parser.add_argument("--robot", metavar="NAME|URDF", help="override the file's robot")
    parser.add_argument("--operator", metavar="ORDER",
                        help="one target order for everyone, e.g. 1,2,3,4,5 "
                             "(default: each person draws their own)")
    parser.add_argument("--keep-traces", action="store_true",
                        help="keep person 0's full per-tick JSONL traces in --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Run the study, print the table and tests, write the results folder."""
    require_extra("study", "study", "scipy", "matplotlib", "pybullet", "pinocchio")
    if args.intention in (None, "lstm"):
        require_extra("study --intention lstm", "learn", "torch")
    from hrcdsl.errors import ProgramError
    from hrcdsl.lang import load
    from hrcdsl.study import StudyConfig, run_study
    from hrcdsl.study.execute import fixed_order
    from hrcdsl.study.output import prepare_out_dir, report_header, write_outputs
    from hrcdsl.study.records import RunRecord
    from hrcdsl.study.report import markdown_report

    config = StudyConfig(
        people=args.people, seed=args.seed, balance=args.balance, modes=args.modes,
        workers=args.workers, duration=args.duration, intention=args.intention,
        robot=args.robot, order=args.operator,
    )
    try:
        program = load(args.file)  # bad files fail here, before any folder is created
    except ProgramError as exc:
        print_diagnostics(exc.diagnostics)
        raise
    if args.operator is not None:
        fixed_order(program, args.operator)  # a bad --operator fails here
    out = prepare_out_dir(args.out)
    bar = None
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=config.people * len(config.modes), unit="run", desc="study",
                   file=sys.stderr, leave=False, dynamic_ncols=True)

        def progress(done: int, total: int, rec: RunRecord) -> None:
            assert bar is not None
            bar.update(1)
            bar.set_postfix_str(f"person {rec.person} {rec.mode}", refresh=True)

    try:
        result = run_study(args.file, config, trace_dir=out, progress=progress)
    except ProgramError as exc:
        print_diagnostics(exc.diagnostics)
        raise
    finally:
        if bar is not None:
            bar.close()
    files = write_outputs(result, out, keep_traces=args.keep_traces)
    print(markdown_report(result.summaries, result.tests, report_header(result)))
    for r in result.failures:
        what = (f"crashed: {r.error}" if not r.ok else
                f"not accomplished within {config.duration:g} s" if not r.accomplished else
                "not in the person's order")
        print(f"person {r.person} {r.mode}: {what} "
              f"(accomplished {' '.join(r.order) or 'nothing'}; wanted "
              f"{' '.join(r.operator_order)})")
    print("written: " + ", ".join(str(p) for p in files.values()))
    return 1 if result.crashed else 0

"""Generate or inspect labelled interaction sequences for the intention networks.

``generate`` records sequences at 100 Hz from the simulated robot while a
simulated person acts each class on purpose (C, DC, O, DO, balanced), with
person-to-person variation and a seed; ``info`` prints a dataset's counts,
its 120-step windows and the seeded 80/20 split. The format is documented in
docs/intention.md (samples.csv, paths.csv, meta.json).

Examples:
  hrcdsl dataset generate --out data/train --sequences 400 --seed 1
  hrcdsl dataset generate --out data/heldout --sequences 120 --seed 2 --operators heldout
  hrcdsl dataset info data/train
"""

from __future__ import annotations

import argparse
import sys

from hrcdsl.commands.common import (
    check_output_dir,
    plural,
    require_extra,
    seed,
    show_progress,
)
from hrcdsl.errors import UsageError


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``generate`` and ``info`` sub-commands."""
    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    g = sub.add_parser(
        "generate",
        help="record simulated sequences into a dataset directory",
        description="Record labelled interaction sequences at 100 Hz from the simulated robot "
        "while a simulated person acts each class on purpose (C, DC, O, DO, balanced), with "
        "person-to-person variation drawn from --seed, and write them to --out "
        "(samples.csv, paths.csv, meta.json; format in docs/intention.md).",
        epilog="example: hrcdsl dataset generate --out data/train --sequences 400 --seed 1",
    )
    g.add_argument("--out", required=True, help="output directory (created)")
    g.add_argument("--sequences", type=int, default=400, help="number of sequences (default 400)")
    g.add_argument("--seed", type=seed, default=0, help="random seed >= 0 (default 0)")
    g.add_argument(
        "--operators",
        choices=("train", "heldout"),
        default="train",
        help="person parameter ranges (default train; heldout = disjoint ranges)",
    )
    g.add_argument(
        "--people", type=int, default=None, help="number of simulated persons (default sequences/8)"
    )
    g.add_argument(
        "--backend",
        choices=("pybullet", "kinematic"),
        default="pybullet",
        help="pybullet iiwa + Cartesian controller (default), or the controller's "
        "admittance point without IK/physics (faster)",
    )
    g.add_argument(
        "--physics-hz",
        type=float,
        default=1000.0,
        help="control/physics rate in Hz (default 1000; recording is 100 Hz)",
    )
    g.add_argument("--robot", default="iiwa", help="robot name (default iiwa)")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    i = sub.add_parser(
        "info",
        help="print counts, windows and the 80/20 split of a dataset",
        description="Print a dataset directory's sequence counts per class and operator, "
        "its windows of --window steps and the seeded 80/20 split.",
    )
    i.add_argument("directory")
    i.add_argument("--window", type=int, default=120, help="window length in steps (default 120)")
    i.add_argument("--seed", type=seed, default=0, help="split seed >= 0 (default 0)")


def run(args: argparse.Namespace) -> int:
    """Run ``generate`` or ``info``."""
    if args.action == "generate":
        return _generate(args)
    if args.action == "info":
        return _info(args)
    raise UsageError("say 'hrcdsl dataset generate …' or 'hrcdsl dataset info DIR'")


def _generate(args: argparse.Namespace) -> int:
    require_extra("dataset generate", "sim", "pinocchio", "tqdm")
    if args.backend == "pybullet":
        require_extra("dataset generate --backend pybullet", "sim", "pybullet")
    if args.sequences < 1:
        raise UsageError("--sequences must be >= 1")
    if args.people is not None and not 1 <= args.people <= args.sequences:
        raise UsageError("--people must be between 1 and --sequences")
    if not 100.0 <= args.physics_hz <= 10000.0:
        raise UsageError("--physics-hz must be between 100 and 10000")
    check_output_dir(args.out)
    from tqdm import tqdm

    from hrcdsl.intention.dataset import save_dataset, slice_windows, split
    from hrcdsl.intention.generate import generate

    bar = tqdm(
        total=args.sequences,
        desc="recording",
        unit="seq",
        disable=not show_progress(args.quiet),
        file=sys.stderr,
    )
    last = [0]

    def tick(k: int) -> None:
        bar.update(k - last[0])
        last[0] = k

    try:
        data = generate(
            args.sequences,
            args.seed,
            preset=args.operators,
            backend=args.backend,
            physics_hz=args.physics_hz,
            robot=args.robot,
            people=args.people,
            progress=tick,
        )
    finally:
        bar.close()
    data.meta["command"] = (
        f"hrcdsl dataset generate --out {args.out} --sequences {args.sequences} "
        f"--seed {args.seed} --operators {args.operators} --backend {args.backend} "
        f"--physics-hz {args.physics_hz:g} --robot {args.robot}"
        + (f" --people {args.people}" if args.people is not None else "")
    )
    save_dataset(args.out, data)
    win = slice_windows(data.sequences)
    tr, te = split(win, seed=0)
    print(
        f"wrote {plural(len(data.sequences), 'sequence')} ({args.backend}, {args.operators} "
        f"operators) to {args.out}: {plural(len(win), 'window')} of 120 steps, split "
        f"{len(tr)} train / {len(te)} test"
    )
    return 0


def _info(args: argparse.Namespace) -> int:
    from hrcdsl.intention.dataset import load_dataset, slice_windows, split
    from hrcdsl.intention.rule import CLASSES

    if args.window < 1:
        raise UsageError("--window must be >= 1")
    data = load_dataset(args.directory)
    seqs = data.sequences
    lengths = [len(s) for s in seqs]
    per_class = {c: sum(1 for s in seqs if s.label == k) for k, c in enumerate(CLASSES)}
    operators = sorted({s.operator for s in seqs})
    win = slice_windows(seqs, args.window)
    dropped = sum(1 for n in lengths if n < args.window)
    print(
        f"{args.directory}: {len(seqs)} sequences by {len(operators)} operator(s), "
        f"{sum(lengths)} samples, length min/median/max {min(lengths)}/"
        f"{sorted(lengths)[len(lengths) // 2]}/{max(lengths)} steps"
    )
    print("  sequences per class: " + ", ".join(f"{c} {n}" for c, n in per_class.items()))
    print(
        f"  {len(win)} windows of {args.window} steps ({dropped} sequence(s) too short, dropped): "
        + ", ".join(f"{c} {n}" for c, n in win.class_counts().items())
    )
    if len(win) >= 2:
        tr, te = split(win, seed=args.seed)
        print(f"  80/20 split (seed {args.seed}): {len(tr)} train, {len(te)} test")
    backend = (
        data.meta.get("generator", {}).get("backend")
        if isinstance(data.meta.get("generator"), dict)
        else None
    )
    if backend:
        print(f"  recorded with the {backend} back end")
    return 0

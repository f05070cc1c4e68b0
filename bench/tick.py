"""Median time of one executive tick, side by side with py_trees and BehaviorTree.CPP.

Usage: .venv/bin/python bench/tick.py [--sizes 100 1000 10000] [--changes 0.01 0.1 1.0]
       [--ticks N] [--seed S] [--incremental] [--no-py-trees] [--geometry K]

Rows: the tapping example (examples/tapping.hrc when the front end loads it,
else the same WM built in Python) and generated WMs of 1 + 3k nodes (a root
over k tasks, each a reach released by one boolean variable plus a monitor).
The peers get the same node count and shape: a parallel root over k reactive
sequences of a condition leaf reading a blackboard variable and a running
action leaf (py_trees Sequence(memory=False); BehaviorTree.CPP ReactiveSequence
with ScriptCondition leaves). Every tick moves the end effector and flips the
fraction ``--changes`` of the k releaser inputs (k · F random draws, the same
seeded sequence for all three, outside the timed region; one row per F); the
intention source is off (its inference is not the executive's cost). hrcdsl
runs in its default ``auto`` regime (``docs/executive.md``); ``--incremental``
adds a column with the incremental evaluator alone. The geometry row: k
targets, every releaser and postcondition reading ``reached``/``inside``/
``distance`` of its own target, the end effector jumping to a random point
every tick (so all k distances and many facts change; the peers have no
geometry and get no row).
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import time
from collections.abc import Callable

import numpy as np

from hrcdsl.executive import Executive, Observation
from hrcdsl.executive.programs import generated_program, geometry_program, tapping_program


def _median_us(step: Callable[[int], None], tick: Callable[[], object], n: int) -> float:
    for i in range(min(20, n)):  # warm-up
        step(i)
        tick()
    ts = []
    for i in range(n):
        step(i)
        t0 = time.perf_counter()
        tick()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts) * 1e6


def _flipper(
    k: int, seed: int, set_value: Callable[[int, bool], None], changes: float = 0.01
) -> Callable[[], None]:
    """Flips round(``changes`` · k) (at least one) randomly drawn ones of the k boolean
    releaser inputs per call (drawn with replacement, as issue 14 measured "all": k
    draws), the same seeded sequence for every peer, through ``set_value(j, value)``."""
    rng = random.Random(seed)
    vals = [True] * k
    flips = max(1, round(k * changes))

    def flip() -> None:
        for _ in range(flips):
            j = rng.randrange(k)
            vals[j] = not vals[j]
            set_value(j, vals[j])

    return flip


def bench_hrcdsl(k: int, n: int, seed: int, changes: float, regime: str = "auto") -> float:
    ex = Executive(generated_program(k, seed=seed), regime=regime)
    flip = _flipper(k, seed, lambda j, v: ex.set_variable(f"v({j})", v), changes)
    state = {"obs": Observation(0.0, np.zeros(3))}

    def step(i: int) -> None:
        flip()
        p = np.array([0.3 * np.sin(0.01 * i), 0.3 * np.cos(0.013 * i), 0.1])
        state["obs"] = Observation(0.01 * i, p)

    return _median_us(step, lambda: ex.tick(state["obs"]), n)


def bench_tapping(n: int) -> tuple[float, int, str]:
    source = "built in Python"
    try:
        from hrcdsl.lang import load

        program = load("examples/tapping.hrc")
        source = "examples/tapping.hrc"
    except Exception:
        program = tapping_program()
    ex = Executive(program)
    obs = [
        Observation(
            0.01 * i,
            np.array([0.45 + 0.2 * np.sin(0.01 * i), 0.3 * np.cos(0.01 * i), 0.3]),
        )
        for i in range(n + 20)
    ]
    it = iter(obs)
    cur = {"o": obs[0]}

    def step(i: int) -> None:
        cur["o"] = next(it)

    return _median_us(step, lambda: ex.tick(cur["o"]), n), len(ex.node_ids()), source


def bench_geometry(k: int, n: int, seed: int, regime: str = "auto") -> float:
    ex = Executive(geometry_program(k, seed=seed), regime=regime)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.6, 0.6, size=(n + 20, 3))
    cur = {"o": Observation(0.0, pts[0])}

    def step(i: int) -> None:
        cur["o"] = Observation(0.01 * i, pts[i])

    return _median_us(step, lambda: ex.tick(cur["o"]), n)


def bench_py_trees(k: int, n: int, seed: int, changes: float) -> float:
    import py_trees

    class Cond(py_trees.behaviour.Behaviour):  # type: ignore[misc]
        def __init__(self, key: str) -> None:
            super().__init__(name=key)
            self.key = key
            self.bb = self.attach_blackboard_client()
            self.bb.register_key(key=key, access=py_trees.common.Access.READ)

        def update(self) -> py_trees.common.Status:
            ok = self.bb.get(self.key)
            return py_trees.common.Status.SUCCESS if ok else py_trees.common.Status.FAILURE

    class Run(py_trees.behaviour.Behaviour):  # type: ignore[misc]
        def update(self) -> py_trees.common.Status:
            return py_trees.common.Status.RUNNING

    py_trees.blackboard.Blackboard.clear()
    writer = py_trees.blackboard.Client(name="writer")
    for j in range(k):
        writer.register_key(key=f"v{j}", access=py_trees.common.Access.WRITE)
        writer.set(f"v{j}", True)
    root = py_trees.composites.Parallel(
        name="root", policy=py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False)
    )
    for j in range(k):
        seq = py_trees.composites.Sequence(name=f"s{j}", memory=False)
        seq.add_children([Cond(f"v{j}"), Run(name=f"a{j}")])
        root.add_child(seq)
    flip = _flipper(k, seed, lambda j, v: writer.set(f"v{j}", v), changes)
    return _median_us(lambda i: flip(), root.tick_once, n)


def bench_btcpp(k: int, n: int, seed: int, changes: float) -> float:
    import behaviortreepy as bt

    f = bt.BehaviorTreeFactory()
    running = bt.NodeStatus.RUNNING
    f.register_simple_stateful_action("Run", lambda node: running, lambda node: running)
    seqs = "".join(
        f'<ReactiveSequence><ScriptCondition code="v{j}"/><Run/></ReactiveSequence>'
        for j in range(k)
    )
    xml = (
        '<root BTCPP_format="4"><BehaviorTree ID="Main">'
        f'<Parallel success_count="1" failure_count="-1">{seqs}</Parallel>'
        "</BehaviorTree></root>"
    )
    f.register_behavior_tree_from_text(xml)
    bb = bt.Blackboard.create()
    for j in range(k):
        bb.set_bool(f"v{j}", True)
    tree = f.create_tree("Main", bb)
    flip = _flipper(k, seed, lambda j, v: bb.set_bool(f"v{j}", v), changes)
    return _median_us(lambda i: flip(), tree.tick_once, n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument(
        "--changes",
        type=float,
        nargs="+",
        default=[0.01, 0.1, 1.0],
        metavar="F",
        help="fractions of the releaser inputs flipped per tick, one row each "
        "(default: 0.01 0.1 1.0)",
    )
    ap.add_argument("--ticks", type=int, default=0, help="ticks per measurement (0: by size)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--geometry", type=int, default=1000, help="targets of the geometry row (0: none)"
    )
    ap.add_argument(
        "--incremental", action="store_true", help="add a column: the incremental regime alone"
    )
    ap.add_argument(
        "--no-py-trees", action="store_true", help="skip py_trees (minutes per row at 100 000)"
    )
    args = ap.parse_args()
    for f in args.changes:
        if not 0.0 < f <= 1.0:
            ap.error(f"--changes takes fractions in (0, 1], got {f}")
    if any(s < 4 for s in args.sizes):
        ap.error("--sizes must be >= 4 nodes")

    tap_us, tap_nodes, src = bench_tapping(args.ticks or 3000)
    print(f"tapping ({src}): {tap_nodes} nodes, {tap_us:.1f} us/tick (goal <= 15 us)")
    print()
    inc_h = f" {'incr. us':>9}" if args.incremental else ""
    hdr = (
        f"{'nodes':>7} {'changes':>7} {'hrcdsl us':>10}{inc_h} {'us/node':>8} "
        f"{'py_trees us':>12} {'BT.CPP us':>10} {'vs BT.CPP':>10} {'vs py_trees':>12}"
    )
    print(hdr)
    print("-" * len(hdr))
    for size in args.sizes:
        k = max(1, (size - 1) // 3)
        nodes = 1 + 3 * k
        n = args.ticks or max(30, min(2000, 200_000 // nodes))
        for f in args.changes:
            ours = bench_hrcdsl(k, n, args.seed, f)
            inc = (
                f" {bench_hrcdsl(k, n, args.seed, f, 'incremental'):>9.1f}"
                if args.incremental
                else ""
            )
            pyt = math.nan if args.no_py_trees else bench_py_trees(k, n, args.seed, f)
            btc = bench_btcpp(k, n, args.seed, f)
            print(
                f"{nodes:>7} {f:>7.2f} {ours:>10.1f}{inc} {ours / nodes:>8.3f} {pyt:>12.1f} "
                f"{btc:>10.1f} {ours / btc:>10.3f} {ours / pyt:>12.4f}",
                flush=True,
            )
    if args.geometry:
        k = args.geometry
        n = args.ticks or max(30, min(2000, 200_000 // (3 * k)))
        geo = bench_geometry(k, n, args.seed)
        geo_i = bench_geometry(k, n, args.seed, "incremental")
        print()
        print(
            f"geometry: {k} targets all moving, {k + 1} nodes: {geo:.1f} us/tick "
            f"(incremental alone {geo_i:.1f} us/tick)"
        )
    print()
    print("ratios: hrcdsl time / peer time (medians of the same run; < 1: hrcdsl is faster)")


if __name__ == "__main__":
    main()

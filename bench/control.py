"""Control-step benchmark: median µs of FK+Jacobian, one IK step and one full controller tick.

Run: ``.venv/bin/python bench/control.py [--robots iiwa,panda] [--n 20000]``

Each figure is the median over ``--repeat`` batches of per-call time (wall clock
and, in brackets, the thread's CPU time, which is less disturbed by other
processes on a shared machine). The controller tick runs a realistic closed
loop: a perfect position-controlled robot (q = q_cmd), the operator pushing
with a slowly turning 6 N force, and a minimum-jerk reach reference.
The controller tick includes every limit, the post-IK step check (FK of the
command, workspace, joint acceleration; issue 15) among them.
Goal (issues 4, 15): one control step (admittance + IK + limits) under 30 µs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from hrcdsl.control.controller import CartesianController
from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.primitives import PrimitiveRunner
from hrcdsl.control.robot import load_robot

GOAL_US = 30.0


def timed(fn: Callable[[int], object], n: int, repeat: int) -> tuple[float, float, float]:
    """Median wall, median CPU and best-batch CPU µs per call of ``fn(i)``."""
    wall, cpu = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        for i in range(n):
            fn(i)
        wall.append((time.perf_counter_ns() - w0) / n / 1e3)
        cpu.append((time.thread_time_ns() - c0) / n / 1e3)
    return statistics.median(wall), statistics.median(cpu), min(cpu)


def bench_robot(name: str, n: int, repeat: int) -> dict[str, tuple[float, float, float]]:
    cfg = load_robot(name)
    kin = Kinematics(cfg)
    dt = 1e-3
    rng = np.random.default_rng(0)
    qs = [np.clip(cfg.home_q + rng.normal(scale=0.2, size=cfg.nq), cfg.q_min, cfg.q_max)
          for _ in range(64)]
    out: dict[str, tuple[float, float, float]] = {}
    out["FK + Jacobian"] = timed(lambda i: kin.fk_jacobian(qs[i & 63]), n, repeat)
    targets = [kin.fk(q) + rng.normal(scale=2e-4, size=3) for q in qs]
    out["IK step (DLS)"] = timed(lambda i: kin.ik_step(qs[i & 63], targets[i & 63], dt=dt),
                                 n, repeat)

    ctl = CartesianController(cfg, kin, dt)
    ctl.reset(cfg.home_q)
    pr = PrimitiveRunner()
    x0 = kin.fk(cfg.home_q)
    period = 4.0
    state = {"q": np.array(cfg.home_q), "dq": np.zeros(cfg.nq), "k": 0}
    forces = [6.0 * np.array([np.cos(a), np.sin(a), 0.0]) for a in np.linspace(0, 2 * np.pi, 97)]
    refs: list[tuple[np.ndarray, np.ndarray] | None] = []
    pr.start("reach", x0 + np.array([0.0, -0.2, -0.1]), x0, 0.0)
    for k in range(int(period / dt)):
        refs.append(pr.reference(k * dt))

    def tick(i: int) -> None:
        k = state["k"]
        if k == len(refs):  # loop the scenario: back home, same path again
            ctl.reset(cfg.home_q)
            state["q"], state["dq"], k = np.array(cfg.home_q), np.zeros(cfg.nq), 0
        o = ctl.step(k * dt, state["q"], state["dq"], forces[(k // 50) % 97], refs[k])
        state["q"], state["dq"], state["k"] = o.q_cmd, o.dq_cmd, k + 1

    out["controller step"] = timed(tick, n, repeat)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="iiwa,panda")
    ap.add_argument("--n", type=int, default=20000, help="calls per batch")
    ap.add_argument("--repeat", type=int, default=7, help="batches")
    args = ap.parse_args()
    names = [r.strip() for r in args.robots.split(",") if r.strip()]
    results = {name: bench_robot(name, args.n, args.repeat) for name in names}
    rows = list(next(iter(results.values())))
    print(f"µs per call: median wall / median thread-CPU / best-batch CPU; "
          f"{args.repeat} batches × {args.n} calls")
    head = f"{'':18}" + "".join(f"{name:>24}" for name in names)
    print(head)
    print("-" * len(head))
    for row in rows:
        cells = "".join(
            f"{'{:.1f} / {:.1f} / {:.1f}'.format(*results[n][row]):>24}" for n in names
        )
        print(f"{row:18}{cells}")
    for name in names:
        wall, cpu, best = results[name]["controller step"]
        print(f"{name}: controller step / {GOAL_US:.0f} µs goal: median wall {wall / GOAL_US:.2f}, "
              f"median CPU {cpu / GOAL_US:.2f}, best CPU {best / GOAL_US:.2f}")


if __name__ == "__main__":
    main()

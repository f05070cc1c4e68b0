"""Benchmark of the simulation stack (issue 4, item 11).

Prints, per interaction mode, the wall time of the full headless run of
examples/tapping.hrc (executive + intention + control + physics + operator)
as a real-time factor (goal: >= 15x), and the median cost of one control
step (force filter + Eq. 7 + admittance + IK; goal < 30 us) and one pybullet
physics step at 1 kHz.

    .venv/bin/python bench/sim.py [--repeat N] [--intention geometric|lstm|none] [--seed S]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _median_us(fn, n: int) -> float:
    samples = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples) * 1e6


def bench_steps(n: int = 5000) -> tuple[float, float]:
    """Median µs of one control step and one physics step on the iiwa."""
    from hrcdsl.control.controller import CartesianController
    from hrcdsl.control.kinematics import Kinematics
    from hrcdsl.control.robot import load_robot
    from hrcdsl.sim.pybullet_backend import PybulletBackend

    cfg = load_robot("iiwa")
    kin = Kinematics(cfg)
    ctl = CartesianController(cfg, kin, 1e-3)
    with PybulletBackend(cfg.urdf_path, cfg.ee_frame, tau_max=cfg.tau_max, q0=cfg.home_q) as b:
        js = b.joint_state()
        ctl.reset(js.q)
        x0 = kin.fk(cfg.home_q)
        f = np.array([5.0, 2.0, 0.0])
        k = [0]

        def control() -> None:
            k[0] += 1
            t = k[0] * 1e-3
            ref = (x0 + np.array([0.0, 0.05 * np.sin(t), 0.0]), np.zeros(3))
            ctl.step(t, js.q, js.dq, f, ref)

        for _ in range(200):
            control()
        c_us = _median_us(control, n)
        p_us = _median_us(b.step, n)
    return c_us, p_us


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--intention", default=None, choices=("lstm", "geometric", "none"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--operator", default="1,3,5,2,4")
    args = ap.parse_args(argv)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    from hrcdsl.lang import load
    from hrcdsl.runner import RunConfig, run

    c_us, p_us = bench_steps()
    print(f"control step (filter + Eq. 7 + admittance + IK), median: {c_us:7.1f} us "
          f"(goal < 30 us: {'ok' if c_us < 30 else 'MISSED'})")
    print(f"physics step (pybullet, 1 kHz iiwa), median:           {p_us:7.1f} us")
    program = load(ROOT / "examples" / "tapping.hrc")
    print(f"\nfull headless run of examples/tapping.hrc, operator {args.operator}, "
          f"seed {args.seed}:")
    print(f"{'mode':<10} {'sim s':>6} {'wall s':>7} {'x real':>7} {'cpu s':>6} {'x cpu':>6} "
          f"{'effort N*s':>10} {'taps':>4} {'in order':>8} intention")
    ok = True
    for mode in ("passive", "guided", "proactive"):
        walls, cpus, res = [], [], None
        for _ in range(args.repeat):
            cfg = RunConfig(mode=mode, seed=args.seed, operator=args.operator,  # type: ignore[arg-type]
                            intention=args.intention, duration=200.0)
            t0, c0 = time.perf_counter(), time.process_time()
            res = run(program, cfg)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        assert res is not None
        wall, cpu = statistics.median(walls), statistics.median(cpus)
        rtf, rtf_cpu = res.sim_time / wall, res.sim_time / cpu
        ok &= rtf >= 15
        print(f"{mode:<10} {res.sim_time:6.1f} {wall:7.2f} {rtf:6.1f}x {cpu:6.2f} {rtf_cpu:5.1f}x "
              f"{res.effort:10.1f} {len(res.order):4d} "
              f"{'yes' if res.in_operator_order else 'NO':>8} {res.intention}")
    print(f"\nreal-time goal (>= 15x wall for the full stack): {'ok' if ok else 'MISSED'}"
          " (on a shared machine the 'x cpu' column, simulated s per CPU s, is the steadier figure)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

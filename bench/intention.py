"""Per-tick cost of online intention scoring, batched vs one nn.LSTM per target.

For 1, 5 and 20 candidate targets, in the same run:

* ``batched cell``  — one LSTMCell call on the (n, 3) batch (what LstmIntention does);
* ``per-target LSTM`` — one ``torch.nn.LSTM`` step (seq length 1) per target, one by one;
* ``scores() total`` — the whole ``LstmIntention.scores`` tick: features of all
  candidate paths, the batched step, softmax, Δ/λ rules.

Prints medians in µs per tick and the ratio. Goal: 5 targets < 100 µs per tick.

    .venv/bin/python bench/intention.py [--model PATH] [--ticks 2000]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from hrcdsl.intention.models import LstmNet, load_model
from hrcdsl.intention.online import LstmIntention


@dataclass
class Obs:
    time: float
    ee_position: np.ndarray
    human_force: np.ndarray
    paths: dict = field(default_factory=dict)


def median_us(fn, ticks: int) -> float:
    for _ in range(50):
        fn()
    samples = []
    for _ in range(ticks):
        t0 = time.perf_counter_ns()
        fn()
        samples.append(time.perf_counter_ns() - t0)
    return statistics.median(samples) / 1e3


def measure(net: LstmNet, n: int, ticks: int, rng: np.random.Generator, x0: np.ndarray) -> None:
    cell = net.cell().eval()
    head = net.head
    h = torch.zeros(n, net.hidden)
    c = torch.zeros(n, net.hidden)
    x = torch.rand(n, 3)

    def batched() -> None:
        nonlocal h, c
        with torch.inference_mode():
            h, c = cell(x, (h, c))
            torch.softmax(head(h), dim=-1)

    lstms = [net.lstm for _ in range(n)]
    states = [(torch.zeros(1, 1, net.hidden), torch.zeros(1, 1, net.hidden)) for _ in range(n)]
    xs = [x[i].view(1, 1, 3) for i in range(n)]

    def per_target() -> None:
        with torch.inference_mode():
            for i in range(n):
                out, states[i] = lstms[i](xs[i], states[i])
                torch.softmax(head(out[0, 0]), dim=-1)

    goals = x0 + 0.3 * rng.normal(size=(n, 3))
    paths = {f"t{i}": np.linspace(x0, goals[i], 50) for i in range(n)}
    src = LstmIntention(net)
    tick = [0]

    def scores() -> None:
        tick[0] += 1
        f = np.array([8.0, 2.0, 0.0]) + rng.normal(0.0, 0.5, 3)
        src.scores(Obs(0.01 * tick[0], x0, f, paths), list(paths))

    b = median_us(batched, ticks)
    p = median_us(per_target, ticks)
    s = median_us(scores, ticks)
    print(f"{n:>7} | {b:>9.1f} µs | {p:>12.1f} µs | {p / b:>5.1f} | {s:>11.1f} µs")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=None, help="LSTM model file (default: the shipped one)")
    ap.add_argument("--ticks", type=int, default=2000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.model is None:
        from hrcdsl.intention import default_model_path

        args.model = default_model_path()
    try:
        net = load_model(args.model).model
    except Exception:
        net = LstmNet(16)
    assert isinstance(net, LstmNet)
    rng = np.random.default_rng(0)
    x0 = np.array([0.55, 0.0, 0.35])
    print(f"LSTM hidden={net.hidden}, {args.ticks} ticks per measurement, torch threads=1")
    print(
        f"{'targets':>7} | {'batched cell':>12} | {'per-target LSTM':>15} | {'ratio':>5} | "
        f"{'scores() total':>14}"
    )
    for n in (1, 5, 20):
        measure(net, n, args.ticks, rng, x0)


if __name__ == "__main__":
    main()

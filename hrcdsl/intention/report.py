"""The evaluation report (``hrcdsl train --report``) and the Table 1-like grid (``--grid``).

* :func:`grid` trains one LSTM per (hidden, train_steps) pair (paper Table 1:
  hidden 8/16/24 × steps 1/5/10/20/40/120) and returns a Markdown table with
  the best epoch, accuracy and average F1 of each.
* :func:`compare` evaluates an LSTM and an FF network on the same held-out
  windows (operators never seen in training: other seeds *and* other person
  parameter ranges), sweeps the angle-spike rate and measures the
  classification latency of the Δ/λ rule.
* :func:`inject_spikes` adds angle spikes to normalised windows: at each step
  a spike starts with probability ``rate · 0.01 s``; for 2–6 steps (20–60 ms)
  the angle feature ``d_p/π`` is replaced by a uniform random value in [0, 1].
* :func:`plot_fig5` and :func:`plot_fig6` draw the paper's Figs. 5 and 6.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hrcdsl.intention.dataset import InteractionSequence, Windows
from hrcdsl.intention.features import normalise
from hrcdsl.intention.models import Model
from hrcdsl.intention.rule import CLASSES, classify_sequence
from hrcdsl.intention.train import Evaluation, TrainConfig, evaluate, predict, train

GRID_HIDDEN = (8, 16, 24)
GRID_STEPS = (1, 5, 10, 20, 40, 120)
SPIKE_RATES = (0.0, 2.0, 5.0, 10.0, 20.0)
"""Angle-spike rates swept by the report, spikes per second."""


def inject_spikes(w: Windows, rate: float, seed: int) -> Windows:
    """A copy of ``w`` with angle spikes at ``rate`` per second (module docstring)."""
    if rate <= 0:
        return w
    rng = np.random.default_rng(seed)
    x = w.x.copy()
    n, t_len, _ = x.shape
    starts = rng.random((n, t_len)) < rate * 0.01
    for i, t in zip(*np.nonzero(starts), strict=True):
        length = int(rng.integers(2, 7))
        x[i, t : t + length, 0] = rng.random(min(length, t_len - t))
    return Windows(x, w.y, w.seq, w.operator)


def grid(
    train_set: Windows,
    test_set: Windows,
    base: TrainConfig,
    hidden: Sequence[int] = GRID_HIDDEN,
    steps: Sequence[int] = GRID_STEPS,
    progress: bool = False,
) -> str:
    """Markdown table of a Table 1-like grid (best epoch / accuracy / average F1 per cell)."""
    lines = [
        f"Grid: LSTM, up to {base.epochs} epochs each, seed {base.seed}, "
        f"{len(train_set)} training / {len(test_set)} test windows (Δ = {base.delta}, "
        f"λ = {base.lam}).",
        "",
        "| LSTM nodes | Steps | Best epoch | Accuracy (%) | Average F1 |",
        "|---|---|---|---|---|",
    ]
    for h in hidden:
        for s in steps:
            res = train(
                replace(base, kind="lstm", hidden=h, train_steps=s),
                train_set,
                test_set,
                progress=progress,
            )
            lines.append(
                f"| {h} | {s} | {res.best_epoch} | {100 * res.best.accuracy:.2f} | "
                f"{res.best.macro_f1:.2f} |"
            )
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Comparison:
    """LSTM vs FF on one held-out set, with the spike sweep (rate → (LSTM, FF))."""

    lstm: Evaluation
    ff: Evaluation
    spikes: tuple[tuple[float, Evaluation, Evaluation], ...]

    def markdown(self, title: str = "LSTM vs FF on held-out operators") -> str:
        """The report as Markdown."""
        out = [
            f"### {title}",
            "",
            f"{self.lstm.n} held-out windows of 120 steps "
            "(Δ = 40, λ = 0.5; undecided counts as wrong).",
            "",
            "| network | accuracy (%) | macro-F1 | per-step accuracy (%) | undecided "
            "| median latency (steps) |",
            "|---|---|---|---|---|---|",
        ]
        for name, ev in (("LSTM", self.lstm), ("FF", self.ff)):
            out.append(
                f"| {name} | {100 * ev.accuracy:.2f} | {ev.macro_f1:.3f} | "
                f"{100 * ev.step_accuracy:.2f} | {ev.undecided} | {ev.latency_steps:.0f} |"
            )
        out += [
            "",
            "Angle-spike robustness (spikes per second injected into d_p):",
            "",
            "| spikes/s | LSTM acc. (%) | FF acc. (%) | LSTM macro-F1 | FF macro-F1 |",
            "|---|---|---|---|---|",
        ]
        for rate, ev_l, ev_f in self.spikes:
            out.append(
                f"| {rate:g} | {100 * ev_l.accuracy:.2f} | {100 * ev_f.accuracy:.2f} | "
                f"{ev_l.macro_f1:.3f} | {ev_f.macro_f1:.3f} |"
            )
        out += [
            "",
            "LSTM confusion matrix:",
            "",
            self.lstm.table(),
            "",
            "FF confusion matrix:",
            "",
            self.ff.table(),
            "",
        ]
        return "\n".join(out)


def compare(
    lstm: Model,
    ff: Model,
    heldout: Windows,
    *,
    delta: int = 40,
    lam: float = 0.5,
    rates: Sequence[float] = SPIKE_RATES,
    seed: int = 0,
) -> Comparison:
    """Evaluate both networks on ``heldout`` and on spiked copies of it."""
    ev_l = evaluate(lstm, heldout, delta, lam)
    ev_f = evaluate(ff, heldout, delta, lam)
    sweep = []
    for r in rates:
        w = inject_spikes(heldout, r, seed)
        sweep.append((float(r), evaluate(lstm, w, delta, lam), evaluate(ff, w, delta, lam)))
    return Comparison(ev_l, ev_f, tuple(sweep))


def _inputs(
    ax_f: Any, ax_a: Any, ax_d: Any, t: npt.NDArray[np.float64], h: npt.NDArray[np.float64]
) -> None:
    ax_f.plot(t, h[:, 2], color="k")
    ax_f.set_ylabel("‖F‖ (N)")
    ax_a.plot(t, h[:, 0], color="k")
    ax_a.set_ylabel("d_p (rad)")
    ax_d.plot(t, 100 * h[:, 1], color="k")
    ax_d.set_ylabel("d_h (cm)")


COLORS = ("tab:green", "tab:blue", "tab:red", "tab:orange")


def plot_fig5(
    lstm: Model, seq: InteractionSequence, path: str | Path, delta: int = 40, lam: float = 0.5
) -> None:
    """Fig. 5: the inputs of one sequence and the LSTM's four class scores over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = seq.snapshots()
    y = predict(lstm, normalise(h)[None])[0]
    t = np.arange(len(h), dtype=np.float64)
    cls, step = classify_sequence(y, delta, lam)
    fig, axes = plt.subplots(4, 1, figsize=(7, 7), sharex=True)
    _inputs(axes[0], axes[1], axes[2], t, h)
    for k, c in enumerate(CLASSES):
        axes[3].plot(t, y[:, k], color=COLORS[k], label=c)
    axes[3].axhline(lam, color="grey", ls=":", lw=1)
    if cls is not None and step is not None:
        axes[3].axvline(step, color=COLORS[cls], ls="--", lw=1)
        axes[3].set_title(f"Δ/λ rule: {CLASSES[cls]} at step {step}", fontsize=9)
    axes[3].set_ylabel("LSTM score")
    axes[3].set_ylim(-0.02, 1.02)
    axes[3].set_xlabel("step (10 ms)")
    axes[3].legend(ncol=4, fontsize=8, loc="upper left")
    fig.suptitle(f"LSTM classification of a held-out {CLASSES[seq.label]} sequence")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_fig6(
    lstm: Model,
    ff: Model,
    seq: InteractionSequence,
    path: str | Path,
    spike_rate: float = 5.0,
    seed: int = 0,
) -> None:
    """Fig. 6: one input sequence (with angle spikes) scored by the FF and the LSTM."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = normalise(seq.snapshots())[None]
    w = inject_spikes(Windows(x, np.array([seq.label])), spike_rate, seed)
    xs = w.x
    h = xs[0] * np.array([np.pi, 0.1, 30.0])
    t = np.arange(len(h), dtype=np.float64)
    y_ff = predict(ff, xs)[0]
    y_l = predict(lstm, xs)[0]
    fig, axes = plt.subplots(5, 1, figsize=(7, 8), sharex=True)
    _inputs(axes[0], axes[1], axes[2], t, h)
    for ax, y, name in ((axes[3], y_ff, "FF"), (axes[4], y_l, "LSTM")):
        top = np.argmax(y, axis=1)
        ax.plot(t, y.max(axis=1), color="lightgrey", lw=1)
        for k, c in enumerate(CLASSES):
            m = top == k
            ax.scatter(t[m], y.max(axis=1)[m], s=4, color=COLORS[k], label=c)
        ax.set_ylabel(f"{name} top score")
        ax.set_ylim(0, 1.02)
        ax.legend(ncol=4, fontsize=8, loc="lower right", markerscale=3)
    axes[4].set_xlabel("step (10 ms)")
    fig.suptitle(
        f"A held-out {CLASSES[seq.label]} sequence, {spike_rate:g} angle spikes/s: FF vs LSTM"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

"""The paper's Fig. 3/4 scenario, run kinematically through the real executive.

Five always-enabled reach behaviors (WP1…WP5). The end effector starts
between WP1 and WP2 and moves in a straight line to WP4, passing near WP3,
over 180 steps at 120 Hz. The scripted intention score ``s_h`` of WP3–WP5
rises above λ after about 40 steps, WP4's highest; WP1/WP2 stay low (the
guidance opposes them). :func:`simulate` runs one balance setting;
``python -m hrcdsl.executive.fig4 [OUT.png]`` draws the figure (matplotlib,
Agg backend) into ``docs/figures/fig4.png``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hrcdsl.executive.executive import Executive
from hrcdsl.executive.intention import ScriptedIntention
from hrcdsl.executive.programs import WAYPOINTS, waypoints_program
from hrcdsl.executive.types import Observation

RATE = 120.0
"""Tick rate of Fig. 4 in Hz."""
STEPS = 180
"""Number of ticks (1.5 s)."""
SPLITS: tuple[tuple[str, float], ...] = (
    ("target-guided 85–15", 0.15),
    ("balanced 60–40", 0.40),
    ("human-guided 25–75", 0.75),
)
"""Fig. 4's accessibility–human splits as ``(label, m_h)``."""
KEYS = tuple(f"wp({i})" for i in range(1, 6))


def _ramp(
    peak: float, start: int = 30, end: int = 50, base: float = 0.2
) -> list[tuple[float, float]]:
    return [(start / RATE, base), (end / RATE, peak)]


INTENTION = {
    "wp(1)": [(0.0, 0.05)],
    "wp(2)": [(0.0, 0.05)],
    "wp(3)": _ramp(0.65),
    "wp(4)": _ramp(0.95),
    "wp(5)": _ramp(0.60),
}
"""Scripted ``s_h(t)`` breakpoints: WP3–WP5 cross λ = 0.5 around step 40, WP4 highest."""


@dataclass(frozen=True)
class Fig4Run:
    """One run: per step (rows) and waypoint (columns) a, h, μ and the winner's index."""

    m_h: float
    steps: npt.NDArray[np.int64]
    a: npt.NDArray[np.float64]
    h: npt.NDArray[np.float64]
    mu: npt.NDArray[np.float64]
    winner: npt.NDArray[np.int64]  # 0-based waypoint index, -1 none

    def first_win(self, wp: int) -> int | None:
        """First step from which waypoint ``wp`` (1-based) wins until the end."""
        idx = wp - 1
        lost = np.flatnonzero(self.winner != idx)
        if lost.size == 0:
            return 0
        last = int(lost[-1])
        return None if last == len(self.winner) - 1 else last + 1


def ee_path(steps: int = STEPS) -> npt.NDArray[np.float64]:
    """End-effector positions (m): from the origin (near WP1/WP2) straight to WP4."""
    goal = np.array(WAYPOINTS[3])
    s = np.linspace(0.0, 1.0, steps)[:, None]
    return s * goal


def simulate(m_h: float, steps: int = STEPS) -> Fig4Run:
    """Tick the executive through the scenario with balance ``m_h``."""
    ex = Executive(waypoints_program(balance=m_h), intention=ScriptedIntention(INTENTION))
    path = ee_path(steps)
    a = np.zeros((steps, 5))
    h = np.zeros((steps, 5))
    mu = np.zeros((steps, 5))
    win = np.full(steps, -1, dtype=np.int64)
    ids = [f"waypoints/goto({i})" for i in range(1, 6)]
    for k in range(steps):
        dec = ex.tick(Observation(k / RATE, path[k]))
        for i, nid in enumerate(ids):
            v = ex.view(nid)
            a[k, i] = v.a or 0.0
            h[k, i] = v.h or 0.0
            mu[k, i] = v.mu - v.t  # the combined bottom-up contribution c_ii (Eq. 3)
        w = dec.winners["arm"]
        win[k] = ids.index(w) if w is not None else -1
    return Fig4Run(m_h, np.arange(steps), a, h, mu, win)


def plot(out: str) -> None:
    """Draw Fig. 4 (distance stimuli, human stimuli, three activation charts) to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [(label, simulate(m)) for label, m in SPLITS]
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
    fig, axes = plt.subplots(5, 1, figsize=(7, 11), sharex=True)
    base = runs[0][1]
    for i in range(5):
        axes[0].plot(base.steps, base.a[:, i], color=colors[i], label=f"WP{i + 1}")
        axes[1].plot(base.steps, base.h[:, i], color=colors[i])
    axes[0].set_ylabel("distance stimulus a")
    axes[0].legend(ncol=5, fontsize=8, loc="lower right")
    axes[1].set_ylabel("human stimulus h")
    for ax, (label, run) in zip(axes[2:], runs, strict=True):
        for i in range(5):
            ax.plot(run.steps, run.mu[:, i], color=colors[i])
        for k in range(len(run.steps)):
            if run.winner[k] >= 0:
                ax.axvspan(k - 0.5, k + 0.5, color=colors[run.winner[k]], alpha=0.12, lw=0)
        fw = run.first_win(4)
        ax.set_ylabel(f"c_ii\n{label}")
        if fw is not None:
            ax.axvline(fw, color="k", ls=":", lw=1)
            ax.text(fw + 2, ax.get_ylim()[1] * 0.9, f"WP4 wins from step {fw}", fontsize=8)
    axes[-1].set_xlabel("time step (120 Hz)")
    fig.suptitle("Fig. 4 reproduction: activations vs accessibility and human influence")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    plot(sys.argv[1] if len(sys.argv) > 1 else "docs/figures/fig4.png")

"""Per-mode summaries (Table 3) and paired Wilcoxon signed-rank tests between modes.

The paper reports mean ± standard deviation per modality and uses the
Wilcoxon signed-rank test with Pratt's treatment of zero differences
(Pratt 1959) because its data are paired and not normally distributed; we
do the same on the per-person differences of effort and execution time.
Standard deviations are sample standard deviations (``ddof = 1``; 0 for a
single run). Runs that crashed (:attr:`RunRecord.ok` false) are left out;
runs that did not accomplish the task are kept (their time is the duration
they ran) and counted in :attr:`ModeSummary.accomplished`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from hrcdsl.study.records import RunRecord

METRICS: dict[str, str] = {"effort": "overall effort (N·s)", "execution_time": "execution time (s)"}
"""The metrics the paired tests compare, with their table labels."""


@dataclass(frozen=True)
class MeanStd:
    """Mean and sample standard deviation of ``n`` values (NaN when ``n == 0``)."""

    mean: float
    std: float
    n: int

    @staticmethod
    def of(values: Sequence[float]) -> MeanStd:
        """The mean and sample std (``ddof = 1``, 0 for one value) of ``values``."""
        a = np.asarray(values, dtype=float)
        if a.size == 0:
            return MeanStd(math.nan, math.nan, 0)
        std = float(a.std(ddof=1)) if a.size > 1 else 0.0
        return MeanStd(float(a.mean()), std, int(a.size))

    def format(self, digits: int = 2) -> str:
        """``"97.35 ± 26.48"``; one value has no spread: ``"97.35 (n = 1)"``."""
        if self.n == 0:
            return "–"
        if self.n == 1:
            return f"{self.mean:.{digits}f} (n = 1)"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}"


@dataclass(frozen=True)
class ModeSummary:
    """One row of the Table-3-style table.

    ``runs`` runs that ran (crashed ones excluded, counted in ``crashed``);
    ``effort`` N·s and ``execution_time`` s mean ± std; ``wrong_approaches``
    mean ± std per run and ``wrong_total``; ``protective_stops`` total;
    ``in_order`` runs whose targets were accomplished in the person's order;
    ``accomplished`` runs that accomplished the root task.
    """

    mode: str
    runs: int
    crashed: int
    effort: MeanStd
    execution_time: MeanStd
    wrong_approaches: MeanStd
    wrong_total: int
    protective_stops: int
    in_order: int
    accomplished: int


@dataclass(frozen=True)
class PairedTest:
    """A paired Wilcoxon signed-rank test (Pratt zeros) of ``metric`` between two modes.

    ``n`` pairs (people who ran in both modes), ``zeros`` pairs with zero
    difference, ``statistic`` scipy's W (the smaller of the signed-rank sums),
    ``p_value`` two-sided (1.0 when every difference is zero, NaN with no
    pairs), ``median_diff`` the median of ``a − b`` in the metric's unit.
    """

    metric: str
    mode_a: str
    mode_b: str
    n: int
    zeros: int
    statistic: float
    p_value: float
    median_diff: float


def summarize(records: Iterable[RunRecord], modes: Sequence[str]) -> tuple[ModeSummary, ...]:
    """One :class:`ModeSummary` per mode in ``modes`` (in that order)."""
    recs = list(records)
    out: list[ModeSummary] = []
    for mode in modes:
        rows = [r for r in recs if r.mode == mode]
        good = [r for r in rows if r.ok]
        out.append(ModeSummary(
            mode=mode,
            runs=len(good),
            crashed=len(rows) - len(good),
            effort=MeanStd.of([r.effort for r in good]),
            execution_time=MeanStd.of([r.execution_time for r in good]),
            wrong_approaches=MeanStd.of([float(r.wrong_approaches) for r in good]),
            wrong_total=sum(r.wrong_approaches for r in good),
            protective_stops=sum(r.protective_stops for r in good),
            in_order=sum(1 for r in good if r.accomplished and r.in_order),
            accomplished=sum(1 for r in good if r.accomplished),
        ))
    return tuple(out)


def wilcoxon_pratt(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, int]:
    """``(W, p, zeros)`` of the two-sided paired signed-rank test of ``a − b``, Pratt zeros.

    Wraps :func:`scipy.stats.wilcoxon` with ``zero_method="pratt"`` (zero
    differences are ranked, then their ranks dropped; scipy picks the exact
    distribution for small samples without zeros, the normal approximation
    otherwise). Degenerate inputs do not reach scipy: no pairs give
    ``(nan, nan, 0)``, all-zero differences ``(0.0, 1.0, n)``.
    """
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError("paired samples must be 1-D and of equal length")
    d = x - y
    zeros = int(np.count_nonzero(d == 0.0))
    if d.size == 0:
        return math.nan, math.nan, 0
    if zeros == d.size:
        return 0.0, 1.0, zeros
    from scipy.stats import wilcoxon

    res = wilcoxon(x, y, zero_method="pratt", alternative="two-sided")
    return float(res.statistic), float(res.pvalue), zeros


def paired_tests(records: Iterable[RunRecord], modes: Sequence[str],
                 metrics: Sequence[str] = tuple(METRICS)) -> tuple[PairedTest, ...]:
    """Tests for every pair of ``modes`` (in the given order) and every metric.

    People are paired by :attr:`RunRecord.person`; a person enters a pair's
    test only when neither of their two runs crashed.
    """
    by: dict[tuple[str, int], RunRecord] = {(r.mode, r.person): r for r in records if r.ok}
    out: list[PairedTest] = []
    for metric in metrics:
        for ma, mb in itertools.combinations(modes, 2):
            people = sorted(p for (m, p) in by if m == ma and (mb, p) in by)
            a = [float(getattr(by[(ma, p)], metric)) for p in people]
            b = [float(getattr(by[(mb, p)], metric)) for p in people]
            w, pv, zeros = wilcoxon_pratt(a, b)
            med = float(np.median(np.subtract(a, b))) if people else math.nan
            out.append(PairedTest(metric=metric, mode_a=ma, mode_b=mb, n=len(people),
                                  zeros=zeros, statistic=w, p_value=pv, median_diff=med))
    return tuple(out)

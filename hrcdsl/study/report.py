"""The Markdown report: the Table-3-style table and the significance tests."""

from __future__ import annotations

import math
from collections.abc import Sequence

from hrcdsl.study.stats import METRICS, ModeSummary, PairedTest

PAPER_TABLE_3: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "passive": ((97.35, 26.48), (93.33, 9.60)),
    "guided": ((52.44, 22.59), (89.87, 9.94)),
    "proactive": ((29.20, 12.20), (88.44, 7.86)),
}
"""Table 3 of Cacace et al. (2022), 40 people.

mode → ((effort mean, std) in N·s, (execution time mean, std) in s).
"""


MIN_PAIRS_FOR_P = 6
"""Fewest pairs for which a two-sided Wilcoxon signed-rank test can give p < 0.05.

With n pairs the smallest exact two-sided p is 2 / 2**n: 0.0625 for n = 5,
0.031 for n = 6. A p-value of fewer pairs is printed with a warning.
"""


def format_p(p: float) -> str:
    """A p-value for a table: ``< 0.001``, three decimals, or ``–`` when undefined."""
    if math.isnan(p):
        return "–"
    if p < 0.001:
        return "< 0.001"
    return f"{p:.3f}"


def _stars(p: float) -> str:
    if math.isnan(p):
        return ""
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else ""


def results_table(summaries: Sequence[ModeSummary]) -> str:
    """The Table-3-style Markdown table (mean ± std per mode and the run counts)."""
    lines = [
        "| Modality | Overall effort (N·s) | Execution time (s) | Wrong-target approaches "
        "| Protective stops | Order respected | Accomplished |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        total = s.runs + s.crashed
        crashed = f" ({s.crashed} crashed)" if s.crashed else ""
        lines.append(
            f"| {s.mode.capitalize()} | {s.effort.format()} | {s.execution_time.format()} "
            f"| {s.wrong_approaches.format()} | {s.protective_stops} "
            f"| {s.in_order}/{total} | {s.accomplished}/{total}{crashed} |"
        )
    return "\n".join(lines)


def tests_table(tests: Sequence[PairedTest]) -> str:
    """The paired Wilcoxon signed-rank tests (Pratt zeros) as a Markdown table."""
    lines = [
        "| Metric | Comparison | Pairs | Median difference | W | p |",
        "|---|---|---|---|---|---|",
    ]
    for t in tests:
        unit = "N·s" if t.metric == "effort" else "s"
        label = METRICS.get(t.metric, t.metric).split(" (")[0]
        med = "–" if math.isnan(t.median_diff) else f"{t.median_diff:+.2f} {unit}"
        w = "–" if math.isnan(t.statistic) else f"{t.statistic:g}"
        small = " (too few pairs)" if t.n < MIN_PAIRS_FOR_P and not math.isnan(t.p_value) else ""
        lines.append(
            f"| {label} | {t.mode_a.capitalize()} − {t.mode_b.capitalize()} | {t.n} "
            f"| {med} | {w} | {format_p(t.p_value)}{_stars(t.p_value)}{small} |"
        )
    return "\n".join(lines)


def small_sample_note(tests: Sequence[PairedTest]) -> str | None:
    """A warning when some test has fewer than :data:`MIN_PAIRS_FOR_P` pairs, else None."""
    n = min((t.n for t in tests), default=MIN_PAIRS_FOR_P)
    if n >= MIN_PAIRS_FOR_P:
        return None
    return (
        f"Warning: {n} pair{'s' if n != 1 else ''} per test is too small a sample for these "
        f"p-values to mean anything (with fewer than {MIN_PAIRS_FOR_P} pairs a two-sided "
        "Wilcoxon test cannot reach p < 0.05); run the study with more people "
        "(the paper had 40)."
    )


def paper_table() -> str:
    """The paper's Table 3 in the same layout (effort and time only)."""
    lines = ["| Modality | Overall effort (N·s) | Execution time (s) |", "|---|---|---|"]
    for mode, ((em, es), (tm, ts)) in PAPER_TABLE_3.items():
        lines.append(f"| {mode.capitalize()} | {em:.2f} ± {es:.2f} | {tm:.2f} ± {ts:.2f} |")
    return "\n".join(lines)


def effort_ratios(summaries: Sequence[ModeSummary]) -> dict[str, float]:
    """Mean effort of each mode divided by the passive mode's (empty without passive)."""
    by = {s.mode: s for s in summaries}
    base = by.get("passive")
    if base is None or not base.effort.n or base.effort.mean <= 0:
        return {}
    return {m: s.effort.mean / base.effort.mean for m, s in by.items() if s.effort.n}


def markdown_report(summaries: Sequence[ModeSummary], tests: Sequence[PairedTest],
                    header: str = "") -> str:
    """``table.md``: an optional header paragraph, the table, the ratios and the tests."""
    parts: list[str] = []
    if header:
        parts.append(header)
    parts.append(results_table(summaries))
    ratios = effort_ratios(summaries)
    if ratios:
        parts.append("Effort relative to Passive: " + ", ".join(
            f"{m.capitalize()} {r:.2f}" for m, r in ratios.items()) + ".")
    if tests:
        parts.append("Paired Wilcoxon signed-rank tests (Pratt's zero handling, two-sided; "
                     "* p < 0.05, ** p < 0.01, *** p < 0.001):")
        parts.append(tests_table(tests))
        note = small_sample_note(tests)
        if note:
            parts.append(note)
    return "\n\n".join(parts) + "\n"

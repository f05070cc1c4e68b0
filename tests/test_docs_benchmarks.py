"""Every benchmark table in the docs says how it was measured (issue 20, item 5).

A benchmark table is a markdown table with a timing in it (µs, a per-tick or
wall-clock column). Within the few lines before it there must be a line

    Measured with `python bench/NAME.py ARGS` on YYYY-MM-DD, MACHINE ...

naming a benchmark script that exists, the date and the machine, so that every
figure in the table can be re-measured by running that command.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md"]
TIMING = re.compile(r"\d\s*µs|µs/|ms/tick|\d\s*s wall", re.IGNORECASE)
MEASURED = re.compile(
    r"Measured with `(?:\.venv/bin/)?python (?P<script>bench/[\w./-]+\.py)(?P<args>[^`]*)`"
    r" on (?P<date>\d{4}-\d{2}-\d{2}), (?P<machine>\S.*)"
)
LOOKBACK = 8  # lines before the table's header


def tables(text: str) -> list[tuple[int, list[str]]]:
    """(index of the header line, the table's lines) of each markdown table."""
    lines = text.splitlines()
    out = []
    i = 0
    while i < len(lines):
        if lines[i].lstrip().startswith("|") and i + 1 < len(lines) and re.match(
            r"^\s*\|[\s:|-]+\|\s*$", lines[i + 1]
        ):
            j = i
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                j += 1
            out.append((i, lines[i:j]))
            i = j
        else:
            i += 1
    return out


def benchmark_tables() -> list[tuple[Path, int, list[str], list[str]]]:
    found = []
    for doc in DOCS:
        lines = doc.read_text(encoding="utf-8").splitlines()
        for start, rows in tables("\n".join(lines)):
            if any(TIMING.search(r) for r in rows):
                found.append((doc, start, rows, lines[max(0, start - LOOKBACK) : start]))
    return found


def test_the_docs_have_benchmark_tables():
    names = {doc.name for doc, *_ in benchmark_tables()}
    assert {"executive.md", "intention.md"} <= names, names


@pytest.mark.parametrize(
    "doc,start,rows,before",
    benchmark_tables(),
    ids=lambda v: v.name if isinstance(v, Path) else str(v) if isinstance(v, int) else "",
)
def test_every_benchmark_table_carries_its_command(doc, start, rows, before):
    where = f"{doc.relative_to(ROOT)}:{start + 1}"
    hits = [m for line in before if (m := MEASURED.search(line))]
    assert hits, (
        f"{where}: a benchmark table needs a line 'Measured with `python bench/X.py ...` "
        f"on YYYY-MM-DD, MACHINE' within the {LOOKBACK} lines above it"
    )
    m = hits[-1]
    assert (ROOT / m["script"]).is_file(), f"{where}: {m['script']} does not exist"
    for flag in re.findall(r"--[\w-]+", m["args"]):
        src = (ROOT / m["script"]).read_text(encoding="utf-8")
        assert f'"{flag}"' in src, f"{where}: {m['script']} has no option {flag}"


def test_the_table_finder_sees_tables_and_the_marker():
    text = "Measured with `python bench/tick.py --ticks 5` on 2026-12-16, a box.\n\n" \
        "| a | µs |\n|---|---|\n| x | 1 |\n\nprose\n"
    ((start, rows),) = tables(text)
    assert start == 2 and len(rows) == 3
    m = MEASURED.search(text.splitlines()[0])
    assert m and m["script"] == "bench/tick.py" and m["date"] == "2026-12-16"

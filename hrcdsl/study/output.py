"""Writing a study's results folder: ``runs.csv``, ``table.md``, the plots."""

from __future__ import annotations

import os
from datetime import UTC, datetime
from pathlib import Path

from hrcdsl.errors import UsageError
from hrcdsl.study.execute import StudyResult
from hrcdsl.study.records import write_csv
from hrcdsl.study.report import markdown_report


def new_results_dir(root: str | os.PathLike[str] = "results", stem: str = "study") -> Path:
    """A folder ``root/<stem>-YYYYmmdd-HHMMSS`` (``-2``, ``-3``, … if taken) that did not exist."""
    base = Path(root)
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    for i in range(1, 1000):
        cand = base / (f"{stem}-{stamp}" if i == 1 else f"{stem}-{stamp}-{i}")
        if not cand.exists():
            return cand
    raise UsageError(f"cannot find a free results folder under {base}")  # pragma: no cover


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 worker"``, ``"3 workers"``; ``many`` for irregular plurals (person → people)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


def prepare_out_dir(out: str | os.PathLike[str] | None) -> Path:
    """``out`` created (it may exist; files in it are overwritten), or a new results folder."""
    path = Path(out) if out is not None else new_results_dir()
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out {path} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the results folder {path}: {exc}") from None
    return path


def report_header(result: StudyResult) -> str:
    """The paragraph above the table: what was run (no timings: the same study, the same text)."""
    c = result.config
    intention = sorted({r.intention for r in result.records if r.intention}) or ["?"]
    order = f"order {c.order} for everyone" if c.order else "each person's own target order"
    return (
        f"Simulated study of `{result.file}`: {plural(c.people, 'person', 'people')} × "
        f"{plural(len(c.modes), 'mode')}, "
        f"seed {c.seed}, m_h = {c.balance:g}, {order}, intention {', '.join(intention)}, "
        f"duration limit {c.duration:g} s; "
        + (f"{len(result.records)} of {plural(result.total, 'run')}."
           if len(result.records) < result.total else f"{plural(len(result.records), 'run')}.")
    )


def timing_line(result: StudyResult) -> str:
    """How long this call took, on what: printed, kept out of ``table.md``."""
    c = result.config
    ran = len(result.records) - result.resumed
    where = (f"Ray at {c.address}" if c.address else
             "a local Ray runtime" if c.executor == "ray" else "a local pool")
    kept = f" ({result.resumed} resumed from runs.csv)" if result.resumed else ""
    unit = "CPU" if c.executor == "ray" else "worker"
    return (f"ran {ran} run{'' if ran == 1 else 's'}{kept} in {result.wall_time:.1f} s on "
            f"{result.workers} {unit}{'' if result.workers == 1 else 's'} of {where}")


def write_outputs(result: StudyResult, out: Path, keep_traces: bool = False) -> dict[str, Path]:
    """Write the CSV, the Markdown table and the figures into ``out``; name → path.

    The per-tick JSONL traces (≈ 5 kB a tick) are condensed into
    ``traces.csv`` and deleted unless ``keep_traces``.
    """
    from hrcdsl.study.plots import box_plot, read_trace, trace_plot, write_trace_csv

    files: dict[str, Path] = {}
    files["runs.csv"] = write_csv(result.records, out / "runs.csv")
    table = out / "table.md"
    try:
        table.write_text(markdown_report(result.summaries, result.tests, report_header(result)),
                         encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"cannot write {table}: {exc}") from None
    files["table.md"] = table
    modes = result.config.modes
    files["effort.png"] = box_plot(result.records, modes, "effort", out / "effort.png")
    files["time.png"] = box_plot(result.records, modes, "execution_time", out / "time.png")
    if result.traces:
        p = result.config.trace_person
        moving = _moving_behaviors(result.file)
        series = {m: read_trace(result.traces[m], moving) for m in modes if m in result.traces}
        files["traces.png"] = trace_plot(
            series, out / "traces.png",
            title=f"person {p}: hand force and the activations of the moving behaviors")
        files["traces.csv"] = write_trace_csv(series, out / "traces.csv")
        if not keep_traces:
            for path in result.traces.values():
                path.unlink(missing_ok=True)
    return files


def _moving_behaviors(file: str) -> tuple[str, ...] | None:
    """The node ids of the task's behaviors that move the robot (``None``: read from the traces)."""
    from hrcdsl.errors import HrcError
    from hrcdsl.executive import Executive
    from hrcdsl.executive.structure import moving_behaviors
    from hrcdsl.lang import load

    try:
        return moving_behaviors(Executive(load(file)).views())
    except (HrcError, OSError):
        return None

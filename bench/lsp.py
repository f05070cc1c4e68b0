"""Latency of live diagnostics on a 5 000-line task file (issue 14's < 50 ms target).

Measurements, all medians over several edits:

* end to end: the real server (``python -m hrcdsl.cli lsp``) in a subprocess,
  driven over stdio by pygls's LanguageClient; the time from sending a
  one-character incremental ``didChange`` to receiving the
  ``publishDiagnostics`` of that version. Edits alternate between
  introducing an error (``go7`` -> ``go7x``, E201) and fixing it; "new
  texts" fixes it by turning the ``x`` into a space, so no text repeats and
  nothing is answered from the results kept by text; "undo" deletes the
  ``x``, back to a text checked before; "line breaks" types Enter at the
  start of that line, again and again (every line below moves down one);
* a burst: edits sent every 5 ms, faster than checks: the time from the
  last edit to the diagnostics of its version, and how many versions were
  checked (stale ones are skipped, never published);
* in process: the checker alone (``hrcdsl.lang.check_source``, wall and CPU
  time; from scratch, with a ``ParseCache``, and with the server's
  ``CheckCache`` (hrcdsl.lang.incremental) after the same one-character edits),
  and the CPU time of the server's own steps around it (applying the edit,
  converting diagnostics, answering hover/definition), so the costs can be
  told apart on a loaded machine.

Usage: .venv/bin/python bench/lsp.py [--lines 5000] [--edits 9]
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import tempfile
import time
from pathlib import Path

from lsprotocol import types as lsp
from pygls.lsp.client import LanguageClient

from hrcdsl.lang import ParseCache, check_source
from hrcdsl.lang.incremental import CheckCache
from hrcdsl.lsp import analysis
from hrcdsl.lsp.documents import Document

TARGET_S = 0.050


def program(lines: int) -> str:
    """A valid program of about ``lines`` lines: independent subtasks under one root."""
    out = ["robot iiwa", "balance 0.5", "resource arm", "var tool = tap"]
    n = 0
    while len(out) < lines - 9:
        out += [
            f"target t{n} at (0.5, 0.0, 0.2) radius 0.02",
            f"var done{n} = false",
            f"schema(task{n},",
            f"       [(go{n}, tool == tap and not done{n}),",
            f"        (work{n}, reached(t{n}))],",
            f"       done{n}).",
            f"behavior go{n} reach t{n} on arm",
            f"behavior work{n} tap t{n} on arm then done{n} := true",
        ]
        n += 1
    out.append("schema(main, [" + ", ".join(f"(task{i}, true)" for i in range(n)) + "], true).")
    return "\n".join(out) + "\n"


def edited(text: str, k: int, fresh: bool) -> str:
    """The text after edits 0..k of :func:`end_to_end` (``go7`` -> ``go7x`` and a fix)."""
    at = text.index("[(go7,") + len("[(go7")
    spaces = (k + 1) // 2 if fresh else 0  # each fix so far turned an x into a space
    return text[:at] + ("x" if k % 2 == 0 else "") + " " * spaces + text[at:]


async def end_to_end(
    text: str, edits: int, *, fresh: bool = True, burst: int = 0, newline: bool = False
) -> tuple[list[float], list[int], int]:
    """Seconds from didChange to its diagnostics, the number of diagnostics each time,
    and the number of versions published.

    ``fresh``: the fix turns the ``x`` into a space (every text new); else it deletes it.
    ``burst``: instead, send that many edits 5 ms apart and time only the last one.
    ``newline``: instead, each edit inserts a line break at the start of the line.
    """
    client = LanguageClient("hrcdsl-bench", "1")
    got: dict[int | None, asyncio.Future[int]] = {}
    published: list[int | None] = []
    loop = asyncio.get_running_loop()

    @client.feature(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    def _on(params: lsp.PublishDiagnosticsParams) -> None:
        published.append(params.version)
        fut = got.get(params.version)
        if fut is not None and not fut.done():
            fut.set_result(len(params.diagnostics))

    await client.start_io(sys.executable, "-m", "hrcdsl.cli", "lsp")
    await client.initialize_async(
        lsp.InitializeParams(process_id=None, root_uri=None, capabilities=lsp.ClientCapabilities())
    )
    client.initialized(lsp.InitializedParams())
    with tempfile.TemporaryDirectory() as tmp:
        uri = (Path(tmp) / "big.hrc").as_uri()
        got[1] = loop.create_future()
        client.text_document_did_open(
            lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(uri, "hrc", 1, text))
        )
        await asyncio.wait_for(got[1], 120)
        published.clear()
        # the edit: "go7" in the use on line `line` becomes "go7x" (E201) and back
        lines = text.split("\n")
        line = next(i for i, s in enumerate(lines) if s.startswith("       [(go7,"))
        col = lines[line].index("go7") + 3
        times, counts = [], []
        n = burst or edits
        for k in range(n):
            version = k + 2
            if newline:  # Enter at the start of the line: it and all below move down
                rng = lsp.Range(lsp.Position(line + k, 0), lsp.Position(line + k, 0))
                new = "\n"
            elif k % 2 == 0:  # go7 -> go7x (E201)
                rng = lsp.Range(lsp.Position(line, col), lsp.Position(line, col))
                new = "x"
            else:  # the x becomes a space (fresh) or goes
                rng = lsp.Range(lsp.Position(line, col), lsp.Position(line, col + 1))
                new = " " if fresh else ""
            got[version] = loop.create_future()
            t0 = time.perf_counter()
            client.text_document_did_change(
                lsp.DidChangeTextDocumentParams(
                    lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
                    [lsp.TextDocumentContentChangePartial(rng, new)],
                )
            )
            if burst and k < n - 1:
                await asyncio.sleep(0.005)
                continue
            counts.append(await asyncio.wait_for(got[version], 120))
            times.append(time.perf_counter() - t0)
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    return times, counts, len(published)


def in_process(text: str, runs: int) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of ``check_source`` on ``text``, per run."""
    wall, cpu = [], []
    for _ in range(runs):
        c0, t0 = time.process_time(), time.perf_counter()
        check_source(text, "/tmp/hrcdsl-bench-big.hrc")
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def line_broken(text: str, k: int) -> str:
    """The text after edits 0..k of :func:`end_to_end` with ``newline``."""
    at = text.index("       [(go7,")
    return text[:at] + "\n" * (k + 1) + text[at:]


def in_process_cached(
    text: str, runs: int, *, incremental: bool, fresh: bool | None = True
) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of a re-check per edit (the edits of :func:`end_to_end`).

    ``incremental``: the server's :class:`CheckCache` (with ``fresh`` every text
    is new: nothing is answered from the results kept by text; ``None``: the
    line-break edits); else ``check_source`` with a ``ParseCache``.
    """
    path = "/tmp/hrcdsl-bench-big.hrc"
    cache = ParseCache()
    checks = CheckCache(cache)

    def check(t: str) -> object:
        if incremental:
            return checks.check(t, path)
        return check_source(t, path, cache=cache)

    check(text)
    wall, cpu = [], []
    for k in range(runs):
        t = edited(text, k, fresh) if fresh is not None else line_broken(text, k)
        c0, t0 = time.process_time(), time.perf_counter()
        check(t)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def server_own(text: str, runs: int) -> dict[str, list[float]]:
    """CPU seconds of the server's own steps around one check (not the checker).

    Applying a one-character incremental edit (with the line index it needs),
    converting every diagnostic of a broken copy of the file (one per block),
    and answering hover and definition at a use near the end of the file.
    """
    path = "/tmp/hrcdsl-bench-big.hrc"
    broken = text.replace("(go", "(og")  # every block's first subtask becomes undefined
    an = analysis.analyze("file://" + path, path, 1, broken, {})
    assert an.result is not None
    n_diags = len(an.result.diagnostics)
    lines = text.split("\n")
    last_use = max(i for i, s in enumerate(lines) if s.startswith("       [(go"))
    pos = lsp.Position(last_use, 10)
    good = analysis.analyze("file://" + path, path, 1, text, {})
    again = analysis.analyze(
        "file://" + path, path, 2, broken.replace("[(og7,", "[(og7x,"), {}
    )
    out: dict[str, list[float]] = {
        "edit": [], f"convert {n_diags} diagnostics": [], "same, after an edit (reused)": [],
        "hover": [],
    }
    for _ in range(runs):
        doc = Document("file://" + path, path, 1, text)
        c0 = time.process_time()
        doc.apply([lsp.TextDocumentContentChangePartial(lsp.Range(pos, pos), "x")], 2)
        _ = doc.index
        c1 = time.process_time()
        fresh = analysis.Analysis(an.uri, an.path, 1, "utf-16", an.result, an.texts, {})
        converted = analysis.Converted(fresh)
        analysis.diagnostics(fresh, converted)
        c2 = time.process_time()
        analysis.diagnostics(again, converted)
        c3 = time.process_time()
        analysis.hover(good, pos)
        analysis.definition(good, pos)
        c4 = time.process_time()
        out["edit"].append(c1 - c0)
        out[f"convert {n_diags} diagnostics"].append(c2 - c1)
        out["same, after an edit (reused)"].append(c3 - c2)
        out["hover"].append(c4 - c3)
    return out


def main() -> None:
    """Run both measurements and print medians and the ratio to the target."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=5000)
    ap.add_argument("--edits", type=int, default=9)
    args = ap.parse_args()
    text = program(args.lines)
    n_lines = text.count("\n")
    first = check_source(text, "/tmp/hrcdsl-bench-big.hrc")
    assert not first.diagnostics, first.diagnostics[:3]

    runs = max(3, args.edits // 2)
    check, cpu = in_process(text, runs)
    parsed, _ = in_process_cached(text, args.edits, incremental=False)
    inc, inc_cpu = in_process_cached(text, args.edits, incremental=True)
    undo, _ = in_process_cached(text, args.edits, incremental=True, fresh=False)
    breaks, _ = in_process_cached(text, args.edits, incremental=True, fresh=None)
    own = server_own(text, runs)
    e2e, counts, _ = asyncio.run(end_to_end(text, args.edits))
    assert counts[::2] == [1] * len(counts[::2]) and not any(counts[1::2]), counts
    e2e_undo, _, _ = asyncio.run(end_to_end(text, args.edits, fresh=False))
    e2e_breaks, counts, _ = asyncio.run(end_to_end(text, args.edits, newline=True))
    assert not any(counts), counts
    bursts = [asyncio.run(end_to_end(text, 0, burst=10)) for _ in range(3)]
    e2e_burst = [b[0][0] for b in bursts]
    small = program(100)  # the edited line is in the 8th block
    e2e_small, _, _ = asyncio.run(end_to_end(small, args.edits))

    def ms(xs: list[float]) -> str:
        return f"{statistics.median(xs) * 1000:7.1f} ms"

    print(f"file: {n_lines} lines, {len(text)} characters; medians over {args.edits} edits")
    print(f"end to end  didChange -> publishDiagnostics  {ms(e2e)}  (min {min(e2e) * 1000:.1f} ms)")
    print(f"end to end  of which the E201 edits         {ms(e2e[::2])}")
    print(f"end to end  of which the fixes (valid)       {ms(e2e[1::2])}")
    print(f"end to end  same, undo (texts seen before)  {ms(e2e_undo)}")
    print(f"end to end  same, line breaks (Enter)       {ms(e2e_breaks)}")
    print(f"end to end  same, {small.count(chr(10))}-line file           {ms(e2e_small)}")
    print(f"end to end  last of 10 edits 5 ms apart      {ms(e2e_burst)}  "
          f"({statistics.median(b[2] for b in bursts):.0f} of 10 versions published)")
    print(f"in process  check_source wall               {ms(check)}")
    print(f"in process  check_source CPU                {ms(cpu)}")
    print(f"in process  same, ParseCache, after an edit {ms(parsed)}")
    print(f"in process  CheckCache, after an edit       {ms(inc)}")
    print(f"in process  CheckCache, CPU                 {ms(inc_cpu)}")
    print(f"in process  CheckCache, CPU, E201 edits     {ms(inc_cpu[::2])}")
    print(f"in process  CheckCache, CPU, fixes (valid)  {ms(inc_cpu[1::2])}")
    print(f"in process  CheckCache, undo                {ms(undo)}")
    print(f"in process  CheckCache, line breaks         {ms(breaks)}")
    for name, xs in own.items():
        print(f"server only {name + ' CPU':32s}{ms(xs)}")
    share = statistics.median(inc) / statistics.median(e2e)
    print(f"checker (incremental) share of the end-to-end latency: {share:.0%}")
    ratio = statistics.median(e2e) / TARGET_S
    verdict = "meets" if ratio <= 1 else "misses"
    print(f"ratio to the {TARGET_S * 1000:.0f} ms target: {ratio:.2f} ({verdict} it)")


if __name__ == "__main__":
    main()

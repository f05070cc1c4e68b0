"""Fuzz of a real ``hrcdsl lsp`` over stdio (issue 12).

Hypothesis drives one server process with random documents, random
incremental edits (valid, out of range, splitting UTF-16 surrogate pairs,
reversed, huge inserts) and random JSON-RPC (valid requests with random
positions, wrong params, bodies that are not JSON). It asserts:

* the server never dies and every request is answered (result or JSON-RPC
  error) within :data:`ANSWER_S` seconds;
* its resident memory stays under :data:`RSS_BOUND_MIB` (documented in
  docs/lsp.md, "Limits");
* the diagnostics it publishes for the final version equal what
  ``hrcdsl check --format json`` says about the final text, the final text
  being computed here independently (LSP's edit rules: positions clamped to
  their line and to the document, UTF-16 units, a position inside a
  surrogate pair meaning the start of that character).

The budget is small for CI (:data:`EXAMPLES` examples, about 20 s);
``HRCDSL_FUZZ_EXAMPLES=500 pytest tests/lsp/test_fuzz.py`` runs longer.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from hrcdsl.cli import main as cli_main
from tests.lsp.raw_client import RawLspServer

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = int(os.environ.get("HRCDSL_FUZZ_EXAMPLES", "12"))
ANSWER_S = 5.0
DIAGNOSTICS_S = 30.0
RSS_BOUND_MIB = 1024

_SOURCES = sorted((ROOT / "examples").rglob("*.hrc"))
LINES = sorted(
    {
        ln
        for p in _SOURCES
        for ln in p.read_text(encoding="utf-8", errors="replace").splitlines()
        if ln.strip()
    }
)
ODD = ["😋", "é", "\t", "\u2028", "\x0c", "(", ")", ",", ".", " and ", " or ", "==", ":=",
       "\u00a0", "𝛍", "\r\n", "\n"]

# --- an independent model of LSP document edits --------------------------------------

_BREAK = re.compile(r"\r\n|\r|\n")


def _line_spans(text: str) -> list[tuple[int, int]]:
    """(start, end-without-terminator) code-point offsets of each LSP line."""
    spans, start = [], 0
    for m in _BREAK.finditer(text):
        spans.append((start, m.start()))
        start = m.end()
    spans.append((start, len(text)))
    return spans


def _offset(text: str, line: int, character: int) -> int:
    spans = _line_spans(text)
    if line < 0:
        return 0
    if line >= len(spans):
        return len(text)
    start, end = spans[line]
    units = 0
    for i in range(start, end):
        w = 2 if ord(text[i]) > 0xFFFF else 1
        if units + w > max(character, 0):
            return i
        units += w
    return end


def _position(text: str, offset: int) -> tuple[int, int]:
    spans = _line_spans(text)
    for n, (start, end) in enumerate(spans):
        nxt = spans[n + 1][0] if n + 1 < len(spans) else len(text) + 1
        if offset < nxt:
            seg = text[start : min(offset, end)]
            return n, sum(2 if ord(c) > 0xFFFF else 1 for c in seg)
    raise AssertionError("offset past the text")


def _negative(change: dict[str, Any]) -> bool:
    r = change.get("range")
    return r is not None and min(r["start"]["line"], r["start"]["character"],
                                 r["end"]["line"], r["end"]["character"]) < 0


def apply(text: str, change: dict[str, Any]) -> str:
    if "range" not in change:
        return str(change["text"])
    r = change["range"]
    a = _offset(text, r["start"]["line"], r["start"]["character"])
    b = _offset(text, r["end"]["line"], r["end"]["character"])
    a, b = min(a, b), max(a, b)
    return text[:a] + change["text"] + text[b:]


# --- strategies ----------------------------------------------------------------------

line_no = st.one_of(st.integers(0, 40), st.integers(-3, 10**6))
char_no = st.one_of(st.integers(0, 80), st.integers(-3, 10**6))
snippet = st.one_of(
    st.sampled_from(LINES).map(lambda s: s + "\n"),
    st.lists(st.sampled_from(ODD + [w + " " for w in ("schema", "target", "var", "resource",
                                                        "behavior", "include", "x", "1e308")]),
             max_size=8).map("".join),
    st.text(max_size=12),
)
huge = st.tuples(st.sampled_from(LINES), st.integers(200, 2000)).map(lambda t: (t[0] + "\n") * t[1])
position = st.fixed_dictionaries({"line": line_no, "character": char_no})
change = st.one_of(
    st.fixed_dictionaries(
        {"range": st.fixed_dictionaries({"start": position, "end": position}), "text": snippet}
    ),
    st.fixed_dictionaries(
        {"range": st.fixed_dictionaries({"start": position, "end": position}), "text": huge}
    ),
    st.fixed_dictionaries({"text": st.lists(snippet, max_size=20).map("".join)}),
)
REQUESTS = ["textDocument/hover", "textDocument/definition", "textDocument/references",
            "textDocument/completion", "textDocument/documentSymbol"]
request = st.one_of(
    st.tuples(st.just("ok"), st.sampled_from(REQUESTS), position),
    st.tuples(st.just("params"), st.sampled_from(REQUESTS),
              st.one_of(st.none(), st.integers(), st.text(max_size=5),
                        st.fixed_dictionaries({"position": st.text(max_size=3)}),
                        st.fixed_dictionaries({"line": st.integers()}))),
    st.tuples(st.just("body"), st.just(""),
              st.one_of(st.binary(max_size=40), st.just(b"{"), st.just(b"[]"), st.just(b"null"))),
    st.tuples(st.just("method"), st.text(max_size=20), st.none()),
)
step = st.one_of(change.map(lambda c: ("edit", c)), request.map(lambda r: ("request", r)))
start_text = st.lists(st.sampled_from(LINES), max_size=30).map(lambda ls: "\n".join(ls) + "\n")


# --- the server ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def server():
    s = RawLspServer()
    s.initialize()
    yield s
    assert s.proc.poll() is None, bytes(s.stderr[-3000:])
    assert s.close() == 0


def _rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


def _answered(server: RawLspServer, rid: int) -> dict[str, Any]:
    t0 = time.monotonic()
    msg = server.response(rid, timeout=ANSWER_S)
    assert time.monotonic() - t0 <= ANSWER_S
    return msg


SEVERITY = {"error": 1, "warning": 2, "information": 3, "info": 3, "hint": 4}
_counter = iter(range(10**9))


def _check_json(path: Path) -> list[dict[str, Any]]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        cli_main(["check", "--format", "json", str(path)])
    return json.loads(out.getvalue())


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="RSS read from /proc")
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    derandomize=os.environ.get("HRCDSL_FUZZ_EXAMPLES") is None,
    # CI: no shrinking (a failing example is printed as found, within the budget)
    phases=(Phase.explicit, Phase.generate) if "HRCDSL_FUZZ_EXAMPLES" not in os.environ
    else tuple(Phase),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                           HealthCheck.data_too_large],
)
@given(text=start_text, steps=st.lists(step, max_size=12))
def test_fuzz_server(server, tmp_path_factory, text, steps):
    n = next(_counter)
    path = tmp_path_factory.getbasetemp() / f"fuzz{n}.hrc"
    uri = path.as_uri()
    server.notify("textDocument/didOpen", {"textDocument": {
        "uri": uri, "languageId": "hrc", "version": 1, "text": text}})
    version = 1
    accepted = version
    for kind, arg in steps:
        if kind == "edit":
            version += 1
            if not _negative(arg):  # LSP positions are uintegers: the server drops (and logs) it
                text = apply(text, arg)
                accepted = version
            server.notify("textDocument/didChange", {
                "textDocument": {"uri": uri, "version": version}, "contentChanges": [arg]})
            continue
        what, method, params = arg
        if what == "ok":
            p: Any = {"textDocument": {"uri": uri}, "position": params}
            if method.endswith("references"):
                p["context"] = {"includeDeclaration": True}
            if method.endswith("documentSymbol"):
                p = {"textDocument": {"uri": uri}}
            msg = _answered(server, server.request(method, p))
            negative = params["line"] < 0 or params["character"] < 0
            assert ("error" in msg) == (negative and "position" in p), msg
        elif what == "params":
            msg = _answered(server, server.request(method, params))
            assert msg["error"]["code"] == -32602, msg
        elif what == "body":
            server.send_body(params)
            rid = server.request("textDocument/documentSymbol", {"textDocument": {"uri": uri}})
            assert "result" in _answered(server, rid)
        else:
            msg = _answered(server, server.request(method or "x", None))
            assert "error" in msg or "result" in msg
    assert server.proc.poll() is None, bytes(server.stderr[-3000:])
    published = server.wait_for(
        lambda m: m.get("method") == "textDocument/publishDiagnostics"
        and m["params"]["uri"] == uri and m["params"].get("version") == accepted,
        timeout=DIAGNOSTICS_S,
    )["params"]["diagnostics"]
    path.write_text(text, encoding="utf-8", newline="")
    expected = _check_json(path)
    assert [(d["code"], d["severity"]) for d in published] == [
        (e["code"], SEVERITY[e["severity"]]) for e in expected
    ]
    for d, e in zip(published, expected, strict=True):
        assert d["message"].startswith(e["message"])
        if "\r" not in text:  # hrcdsl counts lines at \n only; LSP also at \r
            lines = text.split("\n")
            ln = e["line"] - 1
            head = lines[ln][: e["column"] - 1] if ln < len(lines) else ""
            col = sum(2 if ord(c) > 0xFFFF else 1 for c in head)
            assert (d["range"]["start"]["line"], d["range"]["start"]["character"]) == (ln, col)
    server.notify("textDocument/didClose", {"textDocument": {"uri": uri}})
    assert _rss_mib(server.proc.pid) < RSS_BOUND_MIB

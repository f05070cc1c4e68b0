"""Protocol-level hostility (issue 12): every request answered, framing recovers, Ctrl-C is clean.

Spoken over a real ``hrcdsl lsp`` subprocess with :mod:`raw_client`, which can
send bytes pygls's client never would.
"""

from __future__ import annotations

import signal
import time

import pytest

from tests.lsp.raw_client import RawLspServer

URI = "file:///tmp/hostile-protocol.hrc"
TEXT = "target t at (0.5, 0, 0.3)\n"


@pytest.fixture
def server():
    s = RawLspServer()
    s.initialize()
    s.notify(
        "textDocument/didOpen",
        {"textDocument": {"uri": URI, "languageId": "hrc", "version": 1, "text": TEXT}},
    )
    yield s
    s.close()


def _hover(position):
    return {"textDocument": {"uri": URI}, "position": position}


@pytest.mark.parametrize(
    ("params", "omit", "detail"),
    [
        (_hover("x"), False, "position"),
        (_hover({"line": -1, "character": 0}), False, "line -1 is negative"),
        (_hover({"line": 0, "character": -3}), False, "character -3 is negative"),
        (None, True, "required field missing"),
        ("a string", False, "params must be an object"),
    ],
    ids=["string-position", "negative-line", "negative-character", "missing-params", "scalar"],
)
def test_wrong_params_get_invalid_params(server, params, omit, detail):
    rid = server.request("textDocument/hover", params, omit_params=omit)
    err = server.response(rid, timeout=5)["error"]
    assert err["code"] == -32602
    assert detail in err["message"]
    # and the server still works
    ok = server.request("textDocument/hover", _hover({"line": 0, "character": 8}))
    assert "result" in server.response(ok, timeout=5)


@pytest.mark.parametrize(
    ("body", "code"),
    [
        (b"{not json", -32700),
        (b"\xff\xfe\x00garbage", -32700),
        (b"[" * 100_000, -32700),
        (b"[1, 2]", -32600),
        (b'{"jsonrpc": "1.0", "id": 7, "method": "x"}', -32600),
        (b'{"jsonrpc": "2.0", "id": 8, "method": 42}', -32600),
    ],
    ids=["not-json", "not-utf8", "deep", "batch", "wrong-version", "method-not-string"],
)
def test_bad_bodies_get_json_rpc_errors(server, body, code):
    server.send_body(body)
    err = server.wait_for(lambda m: "error" in m and m["error"]["code"] == code, timeout=5)
    assert err["id"] in (None, 7, 8)
    ok = server.request("textDocument/hover", _hover({"line": 0, "character": 8}))
    assert "result" in server.response(ok, timeout=5)


def test_unknown_method_gets_method_not_found(server):
    rid = server.request("hrcdsl/noSuchThing", {})
    assert server.response(rid, timeout=5)["error"]["code"] == -32601


@pytest.mark.parametrize("delta", [-20, -1, +5])
def test_wrong_content_length_resynchronises(server, delta):
    import json

    lost = {"jsonrpc": "2.0", "id": 500, "method": "textDocument/hover",
            "params": _hover({"line": 0, "character": 8})}
    body = json.dumps(lost).encode()
    server.send_body(body, length=len(body) + delta)
    if delta > 0:
        server.send_bytes(b"\r\n" * 3)  # swallowed by the too-long length (trailing blanks)
    rid = server.request("textDocument/hover", _hover({"line": 0, "character": 8}))
    assert "result" in server.response(rid, timeout=5)
    rid2 = server.request("textDocument/documentSymbol", {"textDocument": {"uri": URI}})
    assert "result" in server.response(rid2, timeout=5)
    if delta < 0:
        assert b"resync" in server.stderr  # logged


def test_junk_between_messages_is_skipped_and_logged(server):
    server.send_bytes(b"hello there\r\nX" * 1000 + b"\r\n")
    rid = server.request("textDocument/hover", _hover({"line": 0, "character": 8}))
    assert "result" in server.response(rid, timeout=5)
    assert b"skipped" in server.stderr


def test_over_long_header_line_is_skipped(server):
    server.send_bytes(b"X" * (300 << 10) + b"\r\n")
    rid = server.request("textDocument/hover", _hover({"line": 0, "character": 8}))
    assert "result" in server.response(rid, timeout=10)


@pytest.mark.parametrize("when", ["idle", "after-open"])
def test_ctrl_c_exits_cleanly(when):
    s = RawLspServer("--log-level", "info")
    s.initialize()
    if when == "after-open":
        s.notify(
            "textDocument/didOpen",
            {"textDocument": {"uri": URI, "languageId": "hrc", "version": 1, "text": TEXT * 200}},
        )
    time.sleep(0.3)
    s.proc.send_signal(signal.SIGINT)
    rc = s.proc.wait(15)
    s.release()
    assert rc in (0, 130), bytes(s.stderr[-3000:])
    assert b"Fatal Python error" not in s.stderr
    assert b"Traceback" not in s.stderr

"""The server's stdio transport: LSP base-protocol framing that survives bad input.

pygls's own reader drops a message it cannot decode without answering, and
after one wrong ``Content-Length`` never finds a header again. This reader:

* answers every request: a body that is not JSON gets ``-32700`` (parse
  error, id null), a message that is not a JSON-RPC 2.0 object ``-32600``
  (invalid request), params of the wrong shape (a string position, a
  negative line, missing params) ``-32602`` (invalid params) with the
  request's id;
* resynchronises: a header is found anywhere in a line, so after a too-short
  (or too-long) ``Content-Length`` the next message is read normally; the
  bytes skipped are logged;
* bounds memory: a header line longer than 64 KiB is skipped, a body larger
  than :data:`MAX_BODY` is discarded unread-into-memory (answered ``-32600``);
* reads stdin on a daemon thread with unbuffered ``os.read``, so Ctrl-C or a
  client that vanishes ends the process cleanly (no interpreter abort on a
  buffered stream still in use).
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import re
import threading
from typing import Any

from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcException, JsonRpcInvalidParams
from pygls.protocol import JsonRPCProtocol

logger = logging.getLogger("hrcdsl.lsp")

MAX_BODY = 256 << 20
"""Largest message body read into memory (bytes); larger ones are discarded."""
HEADER_LINE_LIMIT = 64 << 10
"""Longest header line (bytes); a longer line is junk and skipped."""

_CONTENT_LENGTH = re.compile(rb"content-length:[ \t]*(\d{1,12})[ \t]*\r?\n?$", re.IGNORECASE)
_HEADER = re.compile(rb"^[A-Za-z][A-Za-z0-9-]*:[^\r\n]*\r?\n$")

PARSE_ERROR = -32700
INVALID_REQUEST = -32600
INVALID_PARAMS = -32602
INTERNAL_ERROR = -32603


def _feed_stdin(fd: int, loop: asyncio.AbstractEventLoop, reader: asyncio.StreamReader) -> None:
    """Copy ``fd`` into ``reader`` until end of file (runs on a daemon thread)."""
    while True:
        try:
            chunk = os.read(fd, 1 << 16)
        except OSError:
            chunk = b""
        try:
            if not chunk:
                loop.call_soon_threadsafe(reader.feed_eof)
                return
            loop.call_soon_threadsafe(reader.feed_data, chunk)
        except RuntimeError:  # the loop is closed: the server is exiting
            return


def _negative_position(value: Any, depth: int = 0) -> str | None:
    """The path of a negative ``line``/``character`` in ``value`` (LSP's uinteger), if any."""
    if depth > 16:
        return None
    if isinstance(value, dict):
        for key in ("line", "character"):
            v = value.get(key)
            if isinstance(v, int) and not isinstance(v, bool) and v < 0:
                return f"{key} {v} is negative"
        for v in value.values():
            if isinstance(v, dict | list) and (found := _negative_position(v, depth + 1)):
                return found
    elif isinstance(value, list):
        for v in value[:1000]:
            if isinstance(v, dict | list) and (found := _negative_position(v, depth + 1)):
                return found
    return None


def _describe(exc: BaseException) -> str:
    """A one-line account of a structuring failure (cattrs says which field, where)."""
    try:
        from cattrs import transform_error
        from cattrs.errors import ClassValidationError

        if isinstance(exc, ClassValidationError):
            text = "; ".join(transform_error(exc, path="params")[:3])
            return text.replace("params.params", "params")
    except ImportError:  # pragma: no cover - cattrs comes with lsprotocol
        pass
    text = str(exc)
    return text.splitlines()[0] if text else type(exc).__name__


class Transport:
    """Reads frames from a stream and hands decoded messages to a pygls protocol."""

    def __init__(self, protocol: JsonRPCProtocol) -> None:
        self.protocol = protocol
        self.skipped = 0
        """Junk bytes skipped while looking for a header (for the log and tests)."""

    # --- answers ----------------------------------------------------------------------

    def send_error(self, msg_id: Any, code: int, message: str) -> None:
        """Write a JSON-RPC error response (``msg_id`` None: the id could not be read)."""
        if not (isinstance(msg_id, int | str) and not isinstance(msg_id, bool)):
            msg_id = None
        try:
            if msg_id is None:
                # pygls leaves out fields that are None, but JSON-RPC requires "id": null here
                body = json.dumps(
                    {"jsonrpc": "2.0", "id": None, "error": {"code": code, "message": message}}
                ).encode()
                writer = self.protocol.writer
                if writer is not None:
                    writer.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)
                return
            self.protocol._send_response(
                msg_id, None, lsp.ResponseError(code=code, message=message)
            )
        except Exception:
            logger.exception("could not send the error response %s", code)

    # --- one message ------------------------------------------------------------------

    def handle_body(self, body: bytes) -> None:
        """Decode, validate and dispatch one message body; every request is answered."""
        try:
            data = json.loads(body)
        except (ValueError, RecursionError) as exc:
            logger.warning(
                "message body is not JSON (%s); if its Content-Length was wrong, "
                "the next header resynchronises the stream",
                exc,
            )
            self.send_error(None, PARSE_ERROR, f"Parse error: {exc}")
            return
        if not isinstance(data, dict) or data.get("jsonrpc") != "2.0":
            msg_id = data.get("id") if isinstance(data, dict) else None
            self.send_error(msg_id, INVALID_REQUEST, "Invalid Request: not a JSON-RPC 2.0 object")
            return
        msg_id = data.get("id")
        method = data.get("method")
        is_request = "method" in data and "id" in data
        if "method" in data and not isinstance(method, str):
            self.send_error(msg_id, INVALID_REQUEST, "Invalid Request: method must be a string")
            return
        bad_id = "id" in data and not (data["id"] is None or isinstance(data["id"], int | str))
        if bad_id or isinstance(data.get("id"), bool):
            self.send_error(None, INVALID_REQUEST, "Invalid Request: bad id")
            return
        params = data.get("params")
        problem: str | None = None
        if "params" in data and params is not None and not isinstance(params, dict | list):
            problem = "params must be an object or an array"
        elif is_request:
            # a notification's negative position is clamped to 0 like any out-of-range one
            problem = _negative_position(params)
        if problem is not None:
            if is_request:
                self.send_error(msg_id, INVALID_PARAMS, f"Invalid params: {problem}")
            else:
                logger.warning("dropped notification %s: invalid params (%s)", method, problem)
            return
        try:
            message = self.protocol.structure_message(data)
        except JsonRpcException as exc:
            text = _describe(exc.__cause__ or exc)
            if is_request:
                code = INVALID_PARAMS if isinstance(exc, JsonRpcInvalidParams) else exc.code
                self.send_error(msg_id, code, f"Invalid params for {method}: {text}")
            else:
                logger.warning("dropped message %s: %s", method, text)
            return
        except Exception as exc:
            logger.exception("could not decode message %s", method)
            if is_request:
                self.send_error(msg_id, INTERNAL_ERROR, f"Internal error: {exc}")
            return
        try:
            self.protocol.handle_message(message)
        except Exception as exc:
            logger.exception("handling %s failed", method)
            if is_request:
                self.send_error(msg_id, INTERNAL_ERROR, f"Internal error: {exc}")

    # --- the stream -------------------------------------------------------------------

    async def _readline(self, reader: asyncio.StreamReader) -> bytes | None:
        """One line (ends kept), ``b""`` at end of input, None for an over-long line (skipped)."""
        try:
            return await reader.readuntil(b"\n")
        except asyncio.IncompleteReadError as exc:
            return exc.partial
        except asyncio.LimitOverrunError as exc:
            # discard what is buffered up to (not past) the limit and keep looking
            await reader.readexactly(exc.consumed)
            self._skip(exc.consumed, "an over-long header line")
            return None

    def _skip(self, n: int, what: str) -> None:
        self.skipped += n
        logger.warning("skipped %d byte(s) of %s while looking for a header", n, what)

    async def serve(self, reader: asyncio.StreamReader, stop: threading.Event) -> None:
        """Read and dispatch messages until end of input or ``stop``."""
        while not stop.is_set():
            length: int | None = None
            while True:
                line = await self._readline(reader)
                if line is None:
                    length = None
                    continue
                if not line:
                    return
                if line.strip() == b"":
                    if length is not None:
                        break
                    if line not in (b"\r\n", b"\n"):
                        self._skip(len(line), "blank space")
                    continue
                m = _CONTENT_LENGTH.search(line)
                if m is not None:
                    if m.start() > 0:
                        self._skip(m.start(), "data before a Content-Length header (resync)")
                    length = int(m.group(1))
                elif _HEADER.match(line):
                    continue  # another header (Content-Type)
                else:
                    self._skip(len(line), "data that is not a header")
                    length = None
            if length > MAX_BODY:
                logger.warning("message of %d bytes is over the %d limit: discarded", length,
                               MAX_BODY)
                left = length
                while left > 0:
                    chunk = await reader.read(min(left, 1 << 20))
                    if not chunk:
                        return
                    left -= len(chunk)
                self.send_error(None, INVALID_REQUEST, f"message of {length} bytes is too large")
                continue
            try:
                body = await reader.readexactly(length)
            except asyncio.IncompleteReadError:
                return
            self.handle_body(body)


def serve_stdio(protocol: JsonRPCProtocol, stop: threading.Event, stdin_fd: int) -> None:
    """Run the transport on a fresh event loop until end of input, ``exit`` or Ctrl-C.

    ``KeyboardInterrupt`` and ``SystemExit`` (pygls's ``exit`` handler) propagate.
    """

    async def main() -> None:
        loop = asyncio.get_running_loop()
        reader = asyncio.StreamReader(limit=HEADER_LINE_LIMIT, loop=loop)
        threading.Thread(
            target=_feed_stdin, args=(stdin_fd, loop, reader), name="hrcdsl-stdin", daemon=True
        ).start()
        await Transport(protocol).serve(reader, stop)

    asyncio.run(main())

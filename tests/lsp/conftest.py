"""A real LSP client (pygls's LanguageClient) talking to ``hrcdsl lsp`` over stdio.

The client runs on its own event loop in a background thread, so the tests
stay plain synchronous functions; every wait has a timeout, so a hung or
crashed server fails the test instead of hanging CI.
"""

from __future__ import annotations

import asyncio
import sys
import threading
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from lsprotocol import types as lsp
from pygls.lsp.client import LanguageClient

TIMEOUT = 60.0
"""Seconds any single exchange may take (generous: CI machines can be slow)."""


class LspSession:
    """One server process and a client connected to it."""

    def __init__(
        self,
        log_file: Path,
        *extra: str,
        capabilities: lsp.ClientCapabilities | None = None,
    ) -> None:
        self.loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self._thread.start()
        self.client = LanguageClient("hrcdsl-tests", "1")
        self.published: dict[str, list[lsp.PublishDiagnosticsParams]] = defaultdict(list)
        self._cond = threading.Condition()
        self.stderr = bytearray()
        self.log_file = log_file

        @self.client.feature(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        def _diagnostics(params: lsp.PublishDiagnosticsParams) -> None:
            with self._cond:
                self.published[params.uri].append(params)
                self._cond.notify_all()

        @self.client.feature(lsp.WINDOW_SHOW_MESSAGE)
        def _message(params: lsp.ShowMessageParams) -> None:
            with self._cond:
                self.published["window/showMessage"].append(params)  # type: ignore[arg-type]

        cmd = [sys.executable, "-m", "hrcdsl.cli", "lsp", "--log-file", str(log_file), *extra]
        self.run(self.client.start_io(*cmd))
        self.process = self.client._server
        assert self.process is not None
        self.run(self._start_stderr_drain())
        self.init = self.run(
            self.client.initialize_async(
                lsp.InitializeParams(
                    process_id=None,
                    root_uri=None,
                    capabilities=capabilities or lsp.ClientCapabilities(),
                )
            )
        )
        self.notify("initialized", lsp.InitializedParams())

    async def _start_stderr_drain(self) -> None:
        async def drain() -> None:
            stream = self.process.stderr  # type: ignore[union-attr]
            while stream is not None and (chunk := await stream.read(4096)):
                self.stderr.extend(chunk)

        self._drain = asyncio.ensure_future(drain())

    # --- plumbing ---------------------------------------------------------------

    def run(self, coro: Any, timeout: float = TIMEOUT) -> Any:
        """Run a coroutine on the client's loop and wait for its result."""
        return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout)

    def notify(self, what: str, params: Any) -> None:
        """Send a notification, e.g. ``notify("text_document_did_open", params)``."""
        method = {"initialized": "initialized"}.get(what, what)

        async def send() -> None:
            getattr(self.client, method)(params)

        self.run(send())

    def request(self, what: str, params: Any, timeout: float = TIMEOUT) -> Any:
        """Send a request, e.g. ``request("text_document_hover", params)``; its result."""
        return self.run(getattr(self.client, f"{what}_async")(params), timeout)

    def wait_diagnostics(
        self, uri: str, version: int | None, timeout: float = TIMEOUT
    ) -> list[lsp.Diagnostic]:
        """The diagnostics published for exactly this document version."""

        def found() -> lsp.PublishDiagnosticsParams | None:
            for p in reversed(self.published.get(uri, [])):
                if p.version == version:
                    return p
            return None

        with self._cond:
            ok = self._cond.wait_for(lambda: found() is not None or not self.alive, timeout)
            hit = found()
        assert ok and hit is not None, (
            f"no diagnostics for {uri} v{version} within {timeout}s; "
            f"alive={self.alive}; stderr={bytes(self.stderr[-2000:])!r}"
        )
        return list(hit.diagnostics)

    def wait_next(self, uri: str, after: int, timeout: float = TIMEOUT) -> list[lsp.Diagnostic]:
        """The diagnostics of the first publication for ``uri`` after the first ``after`` ones."""
        with self._cond:
            ok = self._cond.wait_for(
                lambda: len(self.published.get(uri, [])) > after or not self.alive, timeout
            )
            got = self.published.get(uri, [])
        assert ok and len(got) > after, (
            f"no new diagnostics for {uri} within {timeout}s; alive={self.alive}; "
            f"stderr={bytes(self.stderr[-2000:])!r}"
        )
        return list(got[after].diagnostics)

    @property
    def alive(self) -> bool:
        """Whether the server process is still running."""
        return self.process is not None and self.process.returncode is None

    # --- conveniences -----------------------------------------------------------

    def open(self, uri: str, text: str, version: int = 1) -> list[lsp.Diagnostic]:
        """Open a document and return its first diagnostics."""
        self.notify(
            "text_document_did_open",
            lsp.DidOpenTextDocumentParams(
                lsp.TextDocumentItem(uri=uri, language_id="hrc", version=version, text=text)
            ),
        )
        return self.wait_diagnostics(uri, version)

    def change(
        self, uri: str, version: int, changes: list[lsp.TextDocumentContentChangeEvent]
    ) -> list[lsp.Diagnostic]:
        """Send an edit and return the diagnostics of the new version."""
        self.notify(
            "text_document_did_change",
            lsp.DidChangeTextDocumentParams(
                lsp.VersionedTextDocumentIdentifier(uri=uri, version=version), changes
            ),
        )
        return self.wait_diagnostics(uri, version)

    def close(self) -> int | None:
        """shutdown + exit; returns the server's exit code."""
        try:
            if self.alive:
                self.request("shutdown", None, timeout=20)
                self.notify("exit", None)
                self.run(asyncio.wait_for(self.process.wait(), 20), timeout=30)  # type: ignore[union-attr]
        finally:
            if self.alive:
                self.process.kill()  # type: ignore[union-attr]
            try:
                self.run(self.client.stop(), timeout=20)
            finally:
                self.loop.call_soon_threadsafe(self.loop.stop)
                self._thread.join(10)
                self.loop.close()
        return self.process.returncode if self.process is not None else None


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LspSession]:
    """One server for the whole test module (starting Python is the slow part)."""
    log = tmp_path_factory.mktemp("lsp") / "server.log"
    s = LspSession(log)
    try:
        yield s
    finally:
        if s.alive:
            s.close()


@pytest.fixture
def new_session(tmp_path: Path) -> Iterator[type[LspSession]]:
    """A factory for extra sessions (``new_session(log_path)``); each is killed at teardown."""
    started: list[LspSession] = []

    def start(log_file: Path, **kw: Any) -> LspSession:
        s = LspSession(log_file, **kw)
        started.append(s)
        return s

    yield start  # type: ignore[misc]
    for s in started:
        if s.alive:
            s.process.kill()  # type: ignore[union-attr]

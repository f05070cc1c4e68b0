"""The pygls language server: LSP messages wired to :mod:`hrcdsl.lsp.analysis`.

Document sync is incremental. Every open, change or save schedules a check
of the document (and of every open document that includes it); checks run
one at a time on a daemon worker thread so the server keeps answering while a big
file is checked, and edits that arrive during a check are coalesced: only
the newest version of each document is checked next. A
:class:`~hrcdsl.lang.ParseCache` kept for the server's lifetime makes each
re-check parse only the declarations an edit touched. Diagnostics carry the
document version they belong to, so a client (or test) can wait for
exactly the version it sent. Requests (hover, definition, ...) answer from
the latest finished check.

No handler lets an exception escape: a failure is logged to stderr and the
request answers "nothing here", so no document content can take the server
down.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import sys
import threading
from collections.abc import Callable, Generator
from typing import Any, BinaryIO, TypeVar, cast

from lsprotocol import types as lsp
from pygls.io_ import StdoutWriter
from pygls.lsp.server import LanguageServer
from pygls.protocol import LanguageServerProtocol
from pygls.protocol.language_server import lsp_method
from pygls.uris import to_fs_path

from hrcdsl import __version__
from hrcdsl.lang import ParseCache
from hrcdsl.lang.incremental import CheckCache
from hrcdsl.lsp import analysis
from hrcdsl.lsp.analysis import Analysis
from hrcdsl.lsp.documents import Document, DocumentStore, path_key
from hrcdsl.lsp.framing import serve_stdio
from hrcdsl.lsp.positions import Encoding

logger = logging.getLogger("hrcdsl.lsp")

F = TypeVar("F", bound=Callable[..., Any])
T = TypeVar("T")


class HrcProtocol(LanguageServerProtocol):
    """pygls's protocol with document sync left to :class:`DocumentStore`.

    pygls's own workspace splits lines with :meth:`str.splitlines`, which
    disagrees with LSP on form feeds and similar characters; the server
    keeps its own store, so the built-in handlers only forward to ours.
    """

    def _forward(self, method: str, params: Any) -> Generator[Any, Any, None]:
        if (handler := self.fm.features.get(method)) is not None:
            yield handler, (params,), None

    @lsp_method(lsp.TEXT_DOCUMENT_DID_OPEN)
    def lsp_text_document__did_open(
        self, params: lsp.DidOpenTextDocumentParams
    ) -> Generator[Any, Any, None]:
        """Forward to the server's handler without touching pygls's workspace."""
        yield from self._forward(lsp.TEXT_DOCUMENT_DID_OPEN, params)

    @lsp_method(lsp.TEXT_DOCUMENT_DID_CHANGE)
    def lsp_text_document__did_change(
        self, params: lsp.DidChangeTextDocumentParams
    ) -> Generator[Any, Any, None]:
        """Forward to the server's handler without touching pygls's workspace."""
        yield from self._forward(lsp.TEXT_DOCUMENT_DID_CHANGE, params)

    @lsp_method(lsp.TEXT_DOCUMENT_DID_CLOSE)
    def lsp_text_document__did_close(
        self, params: lsp.DidCloseTextDocumentParams
    ) -> Generator[Any, Any, None]:
        """Forward to the server's handler without touching pygls's workspace."""
        yield from self._forward(lsp.TEXT_DOCUMENT_DID_CLOSE, params)


def _in_daemon_thread(loop: asyncio.AbstractEventLoop, fn: Callable[[], T]) -> asyncio.Future[T]:
    """Run ``fn`` on a fresh daemon thread; its result as a future of ``loop``.

    A daemon thread (not an executor's worker) so that ``exit`` ends the
    process at once even while a check of a huge file is still running.
    """
    fut: asyncio.Future[T] = loop.create_future()

    def settle(ok: bool, value: object) -> None:
        if fut.done():
            return
        if ok:
            fut.set_result(cast(T, value))
        else:
            fut.set_exception(cast(BaseException, value))

    def work() -> None:
        try:
            result: object = fn()
            ok = True
        except BaseException as exc:
            result, ok = exc, False
        with contextlib.suppress(RuntimeError):  # the loop is closed: the server is exiting
            loop.call_soon_threadsafe(settle, ok, result)

    threading.Thread(target=work, name="hrcdsl-check", daemon=True).start()
    return fut


def _path_of(uri: str) -> str:
    """The file path a document URI stands for (the URI itself when not a file)."""
    try:
        return to_fs_path(uri) or uri
    except Exception:
        return uri


class HrcLanguageServer(LanguageServer):
    """The hrcdsl language server.

    ``debounce`` (seconds) delays each check after the last edit; 0 (the
    default) checks at once and relies on coalescing alone.
    """

    def __init__(self, *, debounce: float = 0.0) -> None:
        super().__init__(
            "hrcdsl",
            __version__,
            text_document_sync_kind=lsp.TextDocumentSyncKind.Incremental,
            protocol_cls=HrcProtocol,
        )
        self.debounce = debounce
        self.documents = DocumentStore()
        self.analyses: dict[str, Analysis] = {}
        self.parse_cache = ParseCache()
        """Parsed declarations of the latest check of each file: an edit re-parses its own."""
        self.checks = CheckCache(self.parse_cache)
        """Per-declaration checker work and recent results: the incremental re-check."""
        self._dirty: dict[str, None] = {}
        self._converted: dict[str, analysis.Converted] = {}
        """The diagnostics last published for each document, converted (reused when equal)."""
        self.shut_down = False
        """Set by the ``shutdown`` request; ``exit`` without it is an unclean end (code 1)."""
        self._drain_task: asyncio.Task[None] | None = None
        self.interrupted = False
        """Set when Ctrl-C ended :meth:`start_io` (the command exits 130)."""

    def start_io(self, stdin: BinaryIO | None = None, stdout: BinaryIO | None = None) -> None:
        """Serve on stdio through :mod:`hrcdsl.lsp.framing` until exit, end of input or Ctrl-C.

        Sets :attr:`interrupted` when Ctrl-C (SIGINT) ended it.
        """
        self._stop_event = threading.Event()
        self.protocol.set_writer(StdoutWriter(stdout or sys.stdout.buffer))
        fd = (stdin or sys.stdin.buffer).fileno()
        try:
            serve_stdio(self.protocol, self._stop_event, fd)
        except BrokenPipeError:
            logger.error("the client closed the connection; shutting down")
        except KeyboardInterrupt:
            logger.info("interrupted (Ctrl-C); shutting down")
            self.interrupted = True
        except SystemExit:
            pass
        finally:
            self.shutdown()

    @property
    def encoding(self) -> Encoding:
        """The position encoding negotiated with the client (UTF-16 unless it offered another)."""
        try:
            enc = str(self.workspace.position_encoding or "utf-16")
        except RuntimeError:
            return "utf-16"
        return cast(Encoding, enc if enc in ("utf-8", "utf-16", "utf-32") else "utf-16")

    # --- scheduling ---------------------------------------------------------------

    def schedule(self, uri: str) -> None:
        """Check ``uri`` and every open document that depends on it (coalesced)."""
        doc = self.documents.get(uri)
        self._dirty[uri] = None
        if doc is not None:
            key = path_key(doc.path)
            for other_uri, an in self.analyses.items():
                if other_uri != uri and key in an.deps:
                    self._dirty[other_uri] = None
        if self._drain_task is None or self._drain_task.done():
            self._drain_task = asyncio.ensure_future(self._drain())

    def _includer_of(self, doc: Document) -> str | None:
        """An open document whose latest own check read ``doc`` (it includes it), if any."""
        key = path_key(doc.path)
        for uri, an in self.analyses.items():
            if (
                uri != doc.uri
                and an.root_uri is None
                and key in an.deps
                and self.documents.get(uri) is not None
            ):
                return uri
        return None

    async def _drain(self) -> None:
        loop = asyncio.get_running_loop()
        while self._dirty:
            if self.debounce > 0:
                await asyncio.sleep(self.debounce)
            uri = next(iter(self._dirty))
            del self._dirty[uri]
            doc = self.documents.get(uri)
            if doc is None:
                continue
            includer = self._includer_of(doc)
            if includer is not None:
                # an included library is checked through its includer (see analysis.view_as)
                if includer not in self._dirty:
                    self._dirty[includer] = None
                continue
            text, version = doc.text, doc.version  # a snapshot: the buffer may change meanwhile
            index = doc.index  # built here once: the next edit and the publish use it too
            buffers = {
                path_key(d.path): (d.uri, d.text) for d in self.documents.all() if d.uri != uri
            }
            job = functools.partial(
                analysis.analyze,
                doc.uri,
                doc.path,
                version,
                text,
                buffers,
                self.encoding,
                checks=self.checks,
                index=index,
            )
            try:
                an = await _in_daemon_thread(loop, job)
            except Exception:
                logger.exception("checking %s failed", uri)
                continue
            current = self.documents.get(uri)
            if current is None or current.version != version or current.text is not text:
                continue  # edited meanwhile: the newer version is already scheduled
            if an.internal_error:
                logger.error("checker crashed on %s:\n%s", uri, an.internal_error)
            self.analyses[uri] = an
            self._publish(an)
            self._publish_included(an)

    def _publish_included(self, root: Analysis) -> None:
        """Publish the open buffers ``root`` included, seen through its check."""
        for key in root.deps:
            doc = self.documents.by_path_key(key)
            if doc is None or doc.uri == root.uri:
                continue
            if root.texts.get(key) != analysis.checked_text(doc.text):
                continue  # edited since the root was checked: that edit re-checks the root
            view = analysis.view_as(root, doc.uri, doc.path, doc.version)
            self.analyses[doc.uri] = view
            self._publish(view)
        # a buffer this root no longer includes goes back to being checked on its own
        for uri, an in list(self.analyses.items()):
            if an.root_uri == root.uri and path_key(an.path) not in root.deps:
                del self.analyses[uri]
                self.schedule(uri)

    def _publish(self, an: Analysis) -> None:
        converted = self._converted.get(an.uri)
        if converted is None:
            converted = self._converted[an.uri] = analysis.Converted(an)
        try:
            diags = analysis.diagnostics(an, converted)
        except Exception:
            logger.exception("converting diagnostics of %s failed", an.uri)
            self._converted.pop(an.uri, None)
            diags = []
        self.text_document_publish_diagnostics(
            lsp.PublishDiagnosticsParams(uri=an.uri, diagnostics=diags, version=an.version)
        )

    def analysis_of(self, uri: str) -> Analysis | None:
        """The latest finished check of an open document."""
        return self.analyses.get(uri)


def _guarded(default: Callable[[], object]) -> Callable[[F], F]:
    """Log and swallow any exception of a handler, answering ``default()``."""

    def wrap(fn: F) -> F:
        @functools.wraps(fn)
        def inner(*args: Any) -> Any:
            try:
                return fn(*args)
            except Exception:
                logger.exception("%s failed", fn.__name__)
                return default()

        return cast(F, inner)

    return wrap


def build_server(*, debounce: float = 0.0) -> HrcLanguageServer:
    """A server with every feature registered (not yet started)."""
    server = HrcLanguageServer(debounce=debounce)

    @server.feature(lsp.SHUTDOWN)
    def shutdown(ls: HrcLanguageServer, params: None) -> None:
        ls.shut_down = True

    @server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
    @_guarded(lambda: None)
    def did_open(ls: HrcLanguageServer, params: lsp.DidOpenTextDocumentParams) -> None:
        item = params.text_document
        ls.documents.open(
            Document(item.uri, _path_of(item.uri), item.version, item.text, ls.encoding)
        )
        ls.schedule(item.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
    @_guarded(lambda: None)
    def did_change(ls: HrcLanguageServer, params: lsp.DidChangeTextDocumentParams) -> None:
        doc = ls.documents.get(params.text_document.uri)
        if doc is None:
            logger.warning("change to a document that is not open: %s", params.text_document.uri)
            return
        doc.apply(params.content_changes, params.text_document.version)
        ls.schedule(doc.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_SAVE, lsp.SaveOptions(include_text=True))
    @_guarded(lambda: None)
    def did_save(ls: HrcLanguageServer, params: lsp.DidSaveTextDocumentParams) -> None:
        doc = ls.documents.get(params.text_document.uri)
        if doc is None:
            return
        if params.text is not None and params.text != doc.text:
            doc.text = params.text
        ls.schedule(doc.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
    @_guarded(lambda: None)
    def did_close(ls: HrcLanguageServer, params: lsp.DidCloseTextDocumentParams) -> None:
        uri = params.text_document.uri
        doc = ls.documents.close(uri)
        ls.analyses.pop(uri, None)
        ls._dirty.pop(uri, None)
        ls._converted.pop(uri, None)
        if doc is not None:
            ls.checks.clear(doc.path)
        ls.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=uri, diagnostics=[]))
        if doc is not None:
            # documents that included it now read it from disk
            key = path_key(doc.path)
            for other, an in list(ls.analyses.items()):
                if key in an.deps:
                    ls.schedule(other)

    @server.feature(lsp.TEXT_DOCUMENT_HOVER)
    @_guarded(lambda: None)
    def hover(ls: HrcLanguageServer, params: lsp.HoverParams) -> lsp.Hover | None:
        an = ls.analysis_of(params.text_document.uri)
        return analysis.hover(an, params.position) if an is not None else None

    @server.feature(lsp.TEXT_DOCUMENT_DEFINITION)
    @_guarded(list)
    def definition(ls: HrcLanguageServer, params: lsp.DefinitionParams) -> list[lsp.Location]:
        an = ls.analysis_of(params.text_document.uri)
        return analysis.definition(an, params.position) if an is not None else []

    @server.feature(lsp.TEXT_DOCUMENT_REFERENCES)
    @_guarded(list)
    def references(ls: HrcLanguageServer, params: lsp.ReferenceParams) -> list[lsp.Location]:
        an = ls.analysis_of(params.text_document.uri)
        if an is None:
            return []
        return analysis.references(an, params.position, params.context.include_declaration)

    @server.feature(
        lsp.TEXT_DOCUMENT_COMPLETION, lsp.CompletionOptions(trigger_characters=["(", ","])
    )
    @_guarded(lambda: lsp.CompletionList(is_incomplete=False, items=[]))
    def completion(ls: HrcLanguageServer, params: lsp.CompletionParams) -> lsp.CompletionList:
        return analysis.completion(ls.analysis_of(params.text_document.uri))

    @server.feature(lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    @_guarded(list)
    def document_symbol(
        ls: HrcLanguageServer, params: lsp.DocumentSymbolParams
    ) -> list[lsp.DocumentSymbol]:
        an = ls.analysis_of(params.text_document.uri)
        return analysis.document_symbols(an) if an is not None else []

    @server.feature(lsp.TEXT_DOCUMENT_FORMATTING)
    @_guarded(list)
    def formatting(
        ls: HrcLanguageServer, params: lsp.DocumentFormattingParams
    ) -> list[lsp.TextEdit]:
        # what `hrcdsl format` writes, as one edit; a buffer with syntax errors is left alone
        from hrcdsl.lang.formatter import FormatError, format_source

        doc = ls.documents.get(params.text_document.uri)
        if doc is None:
            return []
        try:
            new = format_source(doc.text, doc.path)
        except FormatError:
            return []
        if new == doc.text:
            return []
        end = doc.index.lsp_position(len(doc.text))
        return [lsp.TextEdit(range=lsp.Range(start=lsp.Position(0, 0), end=end), new_text=new)]

    return server

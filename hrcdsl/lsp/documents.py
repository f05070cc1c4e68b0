r"""Open editor buffers and their incremental edits.

The server keeps its own store instead of pygls's workspace because LSP
line breaks are ``\n``, ``\r\n`` and ``\r`` only, while pygls splits
lines with :meth:`str.splitlines` (which also breaks on form feeds,
``\x1c``–``\x1e``, ``U+0085``, ``U+2028``…), so an edit after such a
character would land on the wrong line. Edits are applied through
:class:`~hrcdsl.lsp.positions.LineIndex`, the same conversion the
diagnostics use.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field

from lsprotocol.types import (
    TextDocumentContentChangeEvent,
    TextDocumentContentChangePartial,
)

from hrcdsl.lsp.positions import Encoding, LineIndex


def path_key(path: str) -> str:
    """A canonical key for a file path (absolute, normalised, symlinks resolved)."""
    return os.path.normcase(os.path.realpath(path))


@dataclass(slots=True)
class Document:
    """One open buffer: its URI, the file path it stands for, version and text."""

    uri: str
    path: str
    version: int | None
    text: str
    encoding: Encoding = "utf-16"
    _index: LineIndex | None = field(default=None, repr=False)

    @property
    def index(self) -> LineIndex:
        """The line index of the current text (built lazily, once per version)."""
        if self._index is None or self._index.text is not self.text:
            self._index = LineIndex(self.text, self.encoding)
        return self._index

    def apply(self, changes: Iterable[TextDocumentContentChangeEvent], version: int | None) -> None:
        """Apply LSP content changes in order (each against the previous result)."""
        for change in changes:
            if isinstance(change, TextDocumentContentChangePartial):
                start, end = self.index.range_offsets(change.range)
                self.text = self.text[:start] + change.text + self.text[end:]
            else:
                self.text = change.text
            self._index = None
        self.version = version


class DocumentStore:
    """The open documents, by URI and by file path."""

    def __init__(self) -> None:
        self._by_uri: dict[str, Document] = {}
        self._by_path: dict[str, Document] = {}

    def open(self, doc: Document) -> None:
        """Add (or replace) an open document."""
        self.close(doc.uri)
        self._by_uri[doc.uri] = doc
        self._by_path[path_key(doc.path)] = doc

    def close(self, uri: str) -> Document | None:
        """Forget a document; returns it if it was open."""
        doc = self._by_uri.pop(uri, None)
        if doc is not None:
            self._by_path.pop(path_key(doc.path), None)
        return doc

    def get(self, uri: str) -> Document | None:
        """The open document with this URI, if any."""
        return self._by_uri.get(uri)

    def by_path(self, path: str) -> Document | None:
        """The open document standing for this file path, if any."""
        return self._by_path.get(path_key(path))

    def by_path_key(self, key: str) -> Document | None:
        """The open document whose :func:`path_key` is ``key``, if any."""
        return self._by_path.get(key)

    def all(self) -> list[Document]:
        """A snapshot list of the open documents."""
        return list(self._by_uri.values())

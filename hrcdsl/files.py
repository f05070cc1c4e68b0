"""Bounded reads of user-named files (stdlib only).

Every path a user names (task files, includes, robot files, traces, datasets,
models) is read through this module so that a hostile or careless path cannot
hang or exhaust the machine:

* only regular files are read: a FIFO, a character device (``/dev/zero``), a
  socket or a directory is refused *before* any byte is read (the file is
  opened with ``O_NONBLOCK`` so that opening a FIFO never blocks);
* at most ``limit + 1`` bytes are read, so a file past its limit is refused
  without reading it all;
* text is strict UTF-8; an undecodable byte is reported with its line.

Every failure is a :class:`FileReadError` (an :class:`hrcdsl.errors.HrcError`,
so the command line prints one line and exits 2). The limits each caller uses
are listed in docs/language.md ("Resource limits").
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from typing import BinaryIO

from hrcdsl.errors import HrcError

#: Robot TOML files (bytes).
ROBOT_FILE_LIMIT = 1 << 20
#: URDF files (bytes).
URDF_FILE_LIMIT = 64 << 20
#: ``samples.csv`` / ``paths.csv`` of a dataset directory (bytes, each).
DATASET_FILE_LIMIT = 1 << 30
#: ``meta.json`` of a dataset directory (bytes).
DATASET_META_LIMIT = 1 << 20
#: A JSONL trace (``run --trace``; ``graph --at``, study plots) (bytes).
TRACE_FILE_LIMIT = 1 << 30
#: One line of a trace or dataset CSV (bytes).
LINE_LIMIT = 16 << 20
#: An intention model file (``.pt``) (bytes).
MODEL_FILE_LIMIT = 64 << 20


class FileReadError(HrcError):
    """A user-named file cannot be read safely; ``path``, ``what`` and ``reason`` say why."""

    def __init__(self, path: str | os.PathLike[str], what: str, reason: str) -> None:
        self.path = os.fspath(path)
        self.what = what
        self.reason = reason
        super().__init__(f"cannot read {what} '{self.path}': {reason}")


def file_kind(mode: int) -> str:
    """What a ``st_mode`` names, for messages ("a FIFO (named pipe)", "a directory", ...)."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _limit_text(limit: int) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if limit >= size and limit % size == 0:
            return f"{limit // size} {unit}"
    return f"{limit} bytes"


def open_regular(path: str | os.PathLike[str], what: str) -> BinaryIO:
    """Open ``path`` for binary reading if it is a regular file, else :class:`FileReadError`.

    The check is made on the opened descriptor (``fstat``), so a path swapped
    for a FIFO between a check and the open cannot slip through.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise FileReadError(path, what, "no such file") from None
    except IsADirectoryError:
        raise FileReadError(path, what, "it is a directory, not a file") from None
    except OSError as exc:
        raise FileReadError(path, what, exc.strerror or str(exc)) from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = file_kind(mode)
            if kind == "a directory":
                raise FileReadError(path, what, "it is a directory, not a file")
            raise FileReadError(path, what, f"it is {kind}, not a regular file")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes_bounded(path: str | os.PathLike[str], limit: int, what: str) -> bytes:
    """The bytes of regular file ``path``, refused when it holds more than ``limit`` bytes.

    Reads at most ``limit + 1`` bytes, whatever the file's size.
    """
    with open_regular(path, what) as fh:
        try:
            data = fh.read(limit + 1)
        except OSError as exc:
            raise FileReadError(path, what, exc.strerror or str(exc)) from None
    if len(data) > limit:
        raise FileReadError(path, what, f"larger than the limit of {_limit_text(limit)}")
    return data


def _decode(data: bytes, path: str | os.PathLike[str], what: str, first_line: int = 1) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = first_line + data.count(b"\n", 0, exc.start)
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise FileReadError(
            path,
            what,
            f"line {line}, column {col}: byte 0x{data[exc.start]:02x} is not valid UTF-8",
        ) from None


def read_text_bounded(path: str | os.PathLike[str], limit: int, what: str) -> str:
    """The UTF-8 text of regular file ``path``, else :class:`FileReadError`.

    ``what`` names the file's role in messages ("task file", "robot file", …).
    A leading byte-order mark is dropped.
    """
    text = _decode(read_bytes_bounded(path, limit, what), path, what)
    return text[1:] if text.startswith("\ufeff") else text


def iter_lines_bounded(
    path: str | os.PathLike[str],
    limit: int,
    what: str,
    line_limit: int = LINE_LIMIT,
) -> Iterator[str]:
    """The UTF-8 lines (ends kept) of regular file ``path``, read lazily.

    Refuses, with a :class:`FileReadError` naming the line, a file of more than
    ``limit`` bytes, a line of more than ``line_limit`` bytes, and bytes that
    are not UTF-8. Memory stays bounded by ``line_limit`` whatever the file.
    """
    total = 0
    with open_regular(path, what) as fh:
        lineno = 0
        while True:
            try:
                raw = fh.readline(line_limit + 1)
            except OSError as exc:
                raise FileReadError(path, what, exc.strerror or str(exc)) from None
            if not raw:
                return
            lineno += 1
            total += len(raw)
            if total > limit:
                raise FileReadError(path, what, f"larger than the limit of {_limit_text(limit)}")
            if len(raw) > line_limit:
                raise FileReadError(
                    path,
                    what,
                    f"line {lineno} is longer than the limit of {_limit_text(line_limit)}",
                )
            text = _decode(raw, path, what, lineno)
            if lineno == 1 and text.startswith("\ufeff"):
                text = text[1:]
            yield text

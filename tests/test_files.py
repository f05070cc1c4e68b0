"""Bounded reads of user-named files (hrcdsl.files, issue 12)."""

from __future__ import annotations

import os
import threading

import pytest

from hrcdsl.errors import HrcError
from hrcdsl.files import (
    FileReadError,
    iter_lines_bounded,
    read_bytes_bounded,
    read_text_bounded,
)


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    result: list[BaseException] = []

    def attempt() -> None:
        try:
            read_text_bounded(fifo, 100, "task file")
        except BaseException as exc:
            result.append(exc)

    t = threading.Thread(target=attempt, daemon=True)
    t.start()
    t.join(5.0)
    assert not t.is_alive(), "opening a FIFO blocked"
    assert isinstance(result[0], FileReadError)
    assert "FIFO" in str(result[0]) and "task file" in str(result[0])


def test_dev_zero_is_refused():
    with pytest.raises(FileReadError, match=r"'/dev/zero'.*character device"):
        read_bytes_bounded("/dev/zero", 1 << 20, "trace")
    with pytest.raises(FileReadError, match="character device"):
        list(iter_lines_bounded("/dev/zero", 1 << 20, "trace"))


def test_directory_and_missing_file(tmp_path):
    with pytest.raises(FileReadError, match="directory"):
        read_text_bounded(tmp_path, 100, "robot file")
    with pytest.raises(FileReadError, match="no such file"):
        read_text_bounded(tmp_path / "nope", 100, "robot file")


def test_at_limit_is_read_and_one_past_is_refused(tmp_path):
    f = tmp_path / "f.txt"
    f.write_bytes(b"x" * 64)
    assert read_text_bounded(f, 64, "file") == "x" * 64
    with pytest.raises(FileReadError, match="larger than the limit of 63 bytes"):
        read_text_bounded(f, 63, "file")
    lines = tmp_path / "l.txt"
    lines.write_bytes(b"ab\n" * 4)  # 12 bytes
    assert list(iter_lines_bounded(lines, 12, "trace", line_limit=3)) == ["ab\n"] * 4
    with pytest.raises(FileReadError, match="larger than the limit"):
        list(iter_lines_bounded(lines, 11, "trace", line_limit=3))
    with pytest.raises(FileReadError, match="line 1 is longer than the limit of 2 bytes"):
        list(iter_lines_bounded(lines, 12, "trace", line_limit=2))


def test_bad_utf8_names_line_and_column(tmp_path):
    f = tmp_path / "f.hrc"
    f.write_bytes(b"ok\nab\xc3(\n")
    with pytest.raises(FileReadError, match=r"line 2, column 3: byte 0xc3"):
        read_text_bounded(f, 100, "task file")
    with pytest.raises(FileReadError, match=r"line 2, column 3"):
        list(iter_lines_bounded(f, 100, "trace"))


def test_bom_dropped_and_errors_are_hrc_errors(tmp_path):
    f = tmp_path / "f.txt"
    f.write_bytes(b"\xef\xbb\xbfhi")
    assert read_text_bounded(f, 100, "file") == "hi"
    assert issubclass(FileReadError, HrcError)

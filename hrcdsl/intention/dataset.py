"""Labelled interaction sequences: the on-disk format, slicing and the 80/20 split.

On-disk format (a directory; plain CSV so a lab can record real data with any tool)
-----------------------------------------------------------------------------------

``samples.csv`` — one row per sample, rows of a sequence in time order, header::

    sequence,operator,time,fx,fy,fz,x,y,z,rx,ry,rz,label

* ``sequence`` — sequence id (any string without commas); rows with the same id
  form one sequence (they must be contiguous);
* ``operator`` — who produced it (person id; used for held-out splits);
* ``time`` — s, strictly increasing within a sequence (nominally 100 Hz);
* ``fx, fy, fz`` — the human force on the end effector, N, world frame;
* ``x, y, z`` — the end-effector position, m, world frame;
* ``rx, ry, rz`` — the robot's planned-path reference ``x_d(t)`` at that
  time, m (the moving reference the shared controller tracks, Eq. 7);
* ``label`` — ``C``, ``DC``, ``O`` or ``DO`` (constant within a sequence).

``paths.csv`` (optional) — the planned polyline of each sequence, header
``sequence,index,x,y,z`` (m; ``index`` 0, 1, … in path order). A sequence
without rows here uses its recorded reference points ``(rx, ry, rz)`` as its
polyline (which covers the part of the plan travelled during the recording).

``meta.json`` (optional) — ``{"format": "hrcdsl-intention-dataset",
"version": 1, "rate_hz": 100, ...}`` plus whatever the recorder wants to keep
(the generator stores its command, seed and operator parameters).

Learning samples
----------------

:func:`slice_windows` cuts every sequence into consecutive, non-overlapping
subsequences of ``length`` steps (default 120, ≈1.2 s at 100 Hz); a remainder
shorter than ``length`` is dropped, as are sequences shorter than ``length``.
Each window's input is the normalised snapshot sequence
(:func:`hrcdsl.intention.features.normalise`) computed against that
sequence's planned path; its label is the sequence's. :func:`split` shuffles
windows with a seeded generator and keeps ``test_fraction`` (default 20 %)
for testing.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hrcdsl.files import (
    DATASET_FILE_LIMIT,
    DATASET_META_LIMIT,
    FileReadError,
    iter_lines_bounded,
    read_text_bounded,
)
from hrcdsl.intention.errors import DatasetError
from hrcdsl.intention.features import normalise, sequence_snapshots
from hrcdsl.intention.rule import CLASSES

FloatArray = npt.NDArray[np.float64]
SAMPLE_COLUMNS: tuple[str, ...] = (
    "sequence",
    "operator",
    "time",
    "fx",
    "fy",
    "fz",
    "x",
    "y",
    "z",
    "rx",
    "ry",
    "rz",
    "label",
)
PATH_COLUMNS: tuple[str, ...] = ("sequence", "index", "x", "y", "z")
FORMAT = "hrcdsl-intention-dataset"
VERSION = 1
DEFAULT_WINDOW = 120


@dataclass(frozen=True)
class InteractionSequence:
    """One labelled recording (SI units, world frame).

    ``time`` (T,) s; ``force`` (T, 3) N; ``position`` (T, 3) m; ``reference``
    (T, 3) m, the planned reference ``x_d(t)``; ``path`` (N, 3) m, the planned
    polyline; ``label`` index into :data:`~hrcdsl.intention.rule.CLASSES`.
    """

    seq_id: str
    operator: str
    label: int
    time: FloatArray
    force: FloatArray
    position: FloatArray
    reference: FloatArray
    path: FloatArray

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def snapshots(self) -> FloatArray:
        """Raw snapshots ``(T, 3)`` = (d_p rad, d_h m, ‖F‖ N) against :attr:`path`."""
        return sequence_snapshots(self.position, self.force, self.path)


@dataclass(frozen=True)
class Windows:
    """Fixed-length learning samples: ``x`` (n, L, 3) normalised, ``y`` (n,) class indices.

    ``seq`` and ``operator`` (n,) say where each window came from.
    """

    x: FloatArray
    y: npt.NDArray[np.int64]
    seq: tuple[str, ...] = ()
    operator: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.y.shape[0])

    def subset(self, idx: npt.NDArray[np.intp]) -> Windows:
        """The windows at positions ``idx``."""
        return Windows(
            self.x[idx],
            self.y[idx],
            tuple(self.seq[i] for i in idx) if self.seq else (),
            tuple(self.operator[i] for i in idx) if self.operator else (),
        )

    def class_counts(self) -> dict[str, int]:
        """Number of windows per class name."""
        return {c: int(np.sum(self.y == k)) for k, c in enumerate(CLASSES)}


@dataclass(frozen=True)
class Dataset:
    """Sequences read from (or to be written to) a dataset directory, with its metadata."""

    sequences: tuple[InteractionSequence, ...]
    meta: dict[str, Any] = field(default_factory=dict)


def _fmt(v: float) -> str:
    return f"{v:.6g}"


def save_dataset(directory: str | Path, data: Dataset) -> None:
    """Write ``data`` in the documented format to ``directory`` (created if needed)."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    with (d / "samples.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(SAMPLE_COLUMNS)
        for s in data.sequences:
            lab = CLASSES[s.label]
            for t in range(len(s)):
                w.writerow(
                    [
                        s.seq_id,
                        s.operator,
                        _fmt(s.time[t]),
                        *map(_fmt, s.force[t]),
                        *map(_fmt, s.position[t]),
                        *map(_fmt, s.reference[t]),
                        lab,
                    ]
                )
    with (d / "paths.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(PATH_COLUMNS)
        for s in data.sequences:
            for i, p in enumerate(s.path):
                w.writerow([s.seq_id, i, *map(_fmt, p)])
    meta = {"format": FORMAT, "version": VERSION, "rate_hz": 100, **data.meta}
    (d / "meta.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")


def _floats(row: dict[str, str], keys: Iterable[str], where: str, path: Path) -> list[float]:
    out: list[float] = []
    for k in keys:
        try:
            v = float(row[k])
        except (TypeError, ValueError):
            raise DatasetError(
                path, f"{where}: column {k!r} is not a number ({row.get(k)!r})"
            ) from None
        if not np.isfinite(v):
            raise DatasetError(path, f"{where}: column {k!r} is not finite")
        out.append(v)
    return out


def _csv_rows(path: Path, columns: tuple[str, ...]) -> Iterator[tuple[int, dict[str, str]]]:
    """``(line, row)`` of a dataset CSV read through bounded, strict-UTF-8 reads.

    Every malformed input (not UTF-8, a field over the csv module's limit, an
    unterminated quote, a row with missing or extra fields, a missing header
    column) is a :class:`DatasetError` naming the file and line.
    """
    try:
        lines = iter_lines_bounded(path, DATASET_FILE_LIMIT, "dataset file")
        reader = csv.reader(lines, strict=True)
        try:
            header = next(reader)
        except StopIteration:
            raise DatasetError(path, "empty file (no header)") from None
        missing = [c for c in columns if c not in header]
        if missing:
            raise DatasetError(path, f"line 1: header lacks column(s) {', '.join(missing)}")
        index = {c: header.index(c) for c in columns}
        width = len(header)
        start = reader.line_num + 1
        for fields in reader:
            line = start
            start = reader.line_num + 1
            if not fields:
                continue
            if len(fields) != width:
                raise DatasetError(
                    path,
                    f"line {line}: {len(fields)} field(s), the header has {width}",
                )
            yield line, {c: fields[i] for c, i in index.items()}
    except FileReadError as exc:
        raise DatasetError(path, exc.reason) from None
    except csv.Error as exc:
        text = str(exc)
        if "unexpected end of data" in text:
            text = "unterminated quoted field (a \" without its closing \")"
        raise DatasetError(path, f"line {reader.line_num}: {text}") from None


def _read_meta(path: Path) -> dict[str, Any]:
    try:
        text = read_text_bounded(path, DATASET_META_LIMIT, "dataset metadata")
    except FileReadError as exc:
        raise DatasetError(path, exc.reason) from None
    try:
        meta = json.loads(text)
    except ValueError as exc:
        raise DatasetError(path, f"not valid JSON ({exc})") from None
    except RecursionError:
        raise DatasetError(path, "JSON nested too deeply") from None
    if not isinstance(meta, dict):
        raise DatasetError(path, "must hold a JSON object")
    return meta


def load_dataset(directory: str | Path) -> Dataset:
    """Read a dataset directory; any malformed content is a :class:`DatasetError`.

    Files are read with :mod:`hrcdsl.files`' bounded reads (regular files only,
    ``samples.csv`` and ``paths.csv`` at most 1 GiB and 16 MiB a line,
    ``meta.json`` at most 1 MiB).
    """
    d = Path(directory)
    samples = d / "samples.csv"
    if not samples.exists():
        raise DatasetError(d, "no samples.csv in it (is this a dataset directory?)")
    meta: dict[str, Any] = {}
    if (d / "meta.json").exists():
        meta = _read_meta(d / "meta.json")
    paths: dict[str, list[tuple[int, list[float]]]] = {}
    if (d / "paths.csv").exists():
        for n, row in _csv_rows(d / "paths.csv", PATH_COLUMNS):
            try:
                idx = int(row["index"])
            except ValueError:
                raise DatasetError(
                    d / "paths.csv", f"line {n}: bad index {row['index']!r}"
                ) from None
            xyz = _floats(row, ("x", "y", "z"), f"line {n}", d / "paths.csv")
            paths.setdefault(row["sequence"], []).append((idx, xyz))
    rows: dict[str, dict[str, Any]] = {}
    order: list[str] = []
    last: str | None = None
    for n, row in _csv_rows(samples, SAMPLE_COLUMNS):
        sid = row["sequence"]
        where = f"line {n}"
        if sid != last:
            if sid in rows:
                raise DatasetError(
                    samples, f"{where}: rows of sequence {sid!r} are not contiguous"
                )
            rows[sid] = {"operator": row["operator"], "label": row["label"], "v": []}
            order.append(sid)
            last = sid
        rec = rows[sid]
        if row["label"] not in CLASSES:
            raise DatasetError(
                samples, f"{where}: label {row['label']!r} is not one of {', '.join(CLASSES)}"
            )
        if row["label"] != rec["label"]:
            raise DatasetError(samples, f"{where}: label changes within sequence {sid!r}")
        rec["v"].append(_floats(row, SAMPLE_COLUMNS[2:12], where, samples))
    seqs: list[InteractionSequence] = []
    for sid in order:
        rec = rows[sid]
        v = np.asarray(rec["v"], dtype=np.float64)
        if len(v) > 1 and not np.all(np.diff(v[:, 0]) > 0):
            raise DatasetError(samples, f"time is not strictly increasing in sequence {sid!r}")
        if sid in paths:
            pts = sorted(paths[sid])
            if [i for i, _ in pts] != list(range(len(pts))):
                raise DatasetError(d / "paths.csv", f"path of {sid!r} must have indices 0..N-1")
            path = np.asarray([p for _, p in pts], dtype=np.float64)
        else:
            path = v[:, 7:10].copy()
        seqs.append(
            InteractionSequence(
                sid,
                rec["operator"],
                CLASSES.index(rec["label"]),
                v[:, 0].copy(),
                v[:, 1:4].copy(),
                v[:, 4:7].copy(),
                v[:, 7:10].copy(),
                path,
            )
        )
    if not seqs:
        raise DatasetError(samples, "no samples")
    return Dataset(tuple(seqs), meta)


def slice_windows(
    sequences: Sequence[InteractionSequence], length: int = DEFAULT_WINDOW
) -> Windows:
    """Cut sequences into non-overlapping ``length``-step windows (remainders dropped)."""
    if length < 1:
        raise ValueError("window length must be >= 1")
    xs: list[FloatArray] = []
    ys: list[int] = []
    sq: list[str] = []
    op: list[str] = []
    for s in sequences:
        n = len(s) // length
        if n == 0:
            continue
        feats = normalise(s.snapshots())
        for k in range(n):
            xs.append(feats[k * length : (k + 1) * length])
            ys.append(s.label)
            sq.append(s.seq_id)
            op.append(s.operator)
    x = np.stack(xs) if xs else np.zeros((0, length, 3))
    return Windows(x, np.asarray(ys, dtype=np.int64), tuple(sq), tuple(op))


def split(windows: Windows, test_fraction: float = 0.2, seed: int = 0) -> tuple[Windows, Windows]:
    """Seeded random split into (train, test); the test part has ``round(n·test_fraction)``."""
    if not 0.0 < test_fraction < 1.0:
        raise ValueError("test_fraction must be in (0, 1)")
    n = len(windows)
    perm = np.random.default_rng(seed).permutation(n)
    n_test = round(n * test_fraction)
    return windows.subset(np.sort(perm[n_test:])), windows.subset(np.sort(perm[:n_test]))

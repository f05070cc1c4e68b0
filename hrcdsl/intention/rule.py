"""The Δ/λ sequence-classification rule (paper, "Operator intention estimation").

Given per-step class scores ``y_t = (y_{t,1}, …, y_{t,4})`` (the network's
softmax outputs, in the class order :data:`CLASSES` = C, DC, O, DO), a
sequence gets class ``c`` once ``y_{t,c} > λ`` (strictly) has held for ``Δ``
consecutive steps; the class assigned is the *first* one for which such a
window completes. Defaults: ``Δ = 40`` steps (0.4 s at 100 Hz), ``λ = 0.5``.

Exact conventions:

* The window is ``Δ`` steps long (the paper writes ``[t0, t0 + Δ]``; we read
  "for Δ consecutive steps" as in the brief). With 0-based step indices the
  rule fires at step ``t0 + Δ − 1``, the last step of the first complete window.
* A step with ``y_{t,c} <= λ`` (or a NaN score) breaks class ``c``'s run: its
  count restarts from zero.
* If two classes complete their windows at the same step (only possible for
  ``λ < 0.5``), the one with the lower index in :data:`CLASSES` wins.

:func:`classify_sequence` evaluates a whole sequence offline; :class:`RuleState`
is the online form (one per candidate target), updated one step at a time.
Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

CLASSES: tuple[str, str, str, str] = ("C", "DC", "O", "DO")
"""Order of every network output: Concorde, Deviation-Concorde, Opposite, Deviation-Opposite."""
DEFAULT_DELTA = 40
"""Δ [steps]: consecutive steps above λ needed (paper: 40 at 100 Hz)."""
DEFAULT_LAMBDA = 0.5
"""λ: the score threshold (strict ``>``)."""


def _check(delta: int, lam: float) -> None:
    if int(delta) != delta or delta < 1:
        raise ValueError(f"Δ must be a positive integer number of steps, got {delta}")
    if not 0.0 <= lam < 1.0:
        raise ValueError(f"λ must be in [0, 1), got {lam}")


def classify_sequence(
    y: npt.ArrayLike, delta: int = DEFAULT_DELTA, lam: float = DEFAULT_LAMBDA
) -> tuple[int | None, int | None]:
    """Offline Δ/λ rule on scores ``y`` of shape ``(T, n_classes)``.

    Returns ``(class_index, step)``: the first class whose scores exceed ``λ`` for
    ``Δ`` consecutive steps and the 0-based step at which its window completed,
    or ``(None, None)`` if no class ever does.
    """
    _check(delta, lam)
    arr = np.asarray(y, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"scores must be (T, n_classes), got shape {arr.shape}")
    above = np.nan_to_num(arr, nan=-np.inf) > lam  # (T, C)
    t_len, n_cls = above.shape
    if t_len < delta:
        return None, None
    # Run length of consecutive Trues ending at each step, per class.
    run = np.zeros_like(above, dtype=np.int64)
    count = np.zeros(n_cls, dtype=np.int64)
    for t in range(t_len):
        count = np.where(above[t], count + 1, 0)
        run[t] = count
    hits = run >= delta
    steps = np.flatnonzero(hits.any(axis=1))
    if len(steps) == 0:
        return None, None
    t_fire = int(steps[0])
    return int(np.flatnonzero(hits[t_fire])[0]), t_fire


@dataclass(slots=True)
class RuleState:
    """Online Δ/λ rule for one candidate target.

    Call :meth:`update` once per network step with that step's scores. ``current``
    is the class whose run of ``y > λ`` is at least ``Δ`` steps long *now* (it
    becomes ``None`` again as soon as that run breaks); ``first``/``first_step``
    record the class the offline rule would assign to everything seen since the
    last :meth:`reset` (sticky), and the 0-based step it fired at.
    """

    delta: int = DEFAULT_DELTA
    lam: float = DEFAULT_LAMBDA
    n_classes: int = len(CLASSES)
    counts: list[int] = field(default_factory=list)
    steps: int = 0
    current: int | None = None
    first: int | None = None
    first_step: int | None = None

    def __post_init__(self) -> None:
        _check(self.delta, self.lam)
        self.counts = [0] * self.n_classes

    def reset(self) -> None:
        """Forget everything (a new interaction starts)."""
        self.counts = [0] * self.n_classes
        self.steps = 0
        self.current = None
        self.first = None
        self.first_step = None

    def update(self, y: npt.ArrayLike) -> int | None:
        """Advance one step with scores ``y`` (n_classes,); returns :attr:`current`."""
        vals = y if isinstance(y, list) else np.asarray(y, dtype=np.float64).reshape(-1).tolist()
        if len(vals) != self.n_classes:
            raise ValueError(f"expected {self.n_classes} scores, got {len(vals)}")
        lam, delta = self.lam, self.delta
        current: int | None = None
        for c in range(self.n_classes):
            v = float(vals[c])
            n = self.counts[c] + 1 if v > lam else 0  # NaN > lam is False: a break
            self.counts[c] = n
            if n >= delta and current is None:
                current = c
        if current is not None and self.current is not None and self.counts[self.current] >= delta:
            current = self.current  # a class that keeps holding stays current
        self.current = current
        if self.first is None and current is not None:
            self.first = current
            self.first_step = self.steps
        self.steps += 1
        return current

    @property
    def current_name(self) -> str | None:
        """:attr:`current` as a class name (``"C"`` …) or ``None``."""
        return None if self.current is None else CLASSES[self.current]


def classify_batch(
    y: npt.ArrayLike, delta: int = DEFAULT_DELTA, lam: float = DEFAULT_LAMBDA
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """:func:`classify_sequence` for a batch ``(n, T, n_classes)``, vectorised over sequences.

    Returns ``(classes, steps)`` of shape ``(n,)``; ``-1`` where no class fires.
    """
    _check(delta, lam)
    arr = np.asarray(y, dtype=np.float64)
    if arr.ndim != 3:
        raise ValueError(f"scores must be (n, T, n_classes), got shape {arr.shape}")
    n, t_len, n_cls = arr.shape
    above = np.nan_to_num(arr, nan=-np.inf) > lam
    count = np.zeros((n, n_cls), dtype=np.int64)
    classes = np.full(n, -1, dtype=np.int64)
    steps = np.full(n, -1, dtype=np.int64)
    for t in range(t_len):
        count = np.where(above[:, t], count + 1, 0)
        hit = count >= delta
        new = (classes < 0) & hit.any(axis=1)
        if new.any():
            classes[new] = np.argmax(hit[new], axis=1)
            steps[new] = t
    return classes, steps


class RuleBatch:
    """:class:`RuleState` for ``K`` sequences at once (one row each), updated in one call.

    Row ``i`` behaves exactly as a :class:`RuleState` fed the same scores
    (tested against it); the arrays hold ``-1`` where a :class:`RuleState`
    holds ``None``. :meth:`select` reorders, keeps and adds rows (new rows
    start empty) when the candidate set changes; :meth:`reset_rows` restarts
    some rows.
    """

    def __init__(self, delta: int = DEFAULT_DELTA, lam: float = DEFAULT_LAMBDA,
                 n_classes: int = len(CLASSES)) -> None:
        _check(delta, lam)
        self.delta = delta
        self.lam = lam
        self.n_classes = n_classes
        self.counts = np.zeros((0, n_classes), dtype=np.int64)
        self.current = np.zeros(0, dtype=np.int64)
        self.first = np.zeros(0, dtype=np.int64)
        self.first_step = np.zeros(0, dtype=np.int64)
        self.steps = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.steps)

    def select(self, rows: list[int | None]) -> None:
        """Keep row ``rows[j]`` of the old batch as new row ``j``; ``None``: a new empty row."""
        n = len(rows)
        old = np.array([-1 if r is None else r for r in rows], dtype=np.int64)
        have = old >= 0
        src = old[have]
        counts = np.zeros((n, self.n_classes), dtype=np.int64)
        counts[have] = self.counts[src]
        self.counts = counts
        for name in ("current", "first", "first_step", "steps"):
            arr = np.full(n, 0 if name == "steps" else -1, dtype=np.int64)
            arr[have] = getattr(self, name)[src]
            setattr(self, name, arr)

    def reset_rows(self, mask: npt.NDArray[np.bool_]) -> None:
        """Restart the rows where ``mask`` is true (as :meth:`RuleState.reset`)."""
        self.counts[mask] = 0
        self.current[mask] = -1
        self.first[mask] = -1
        self.first_step[mask] = -1
        self.steps[mask] = 0

    def update(self, y: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """Advance every row with scores ``y`` ``(K, n_classes)``; returns :attr:`current`."""
        arr = np.asarray(y, dtype=np.float64)
        if arr.shape != self.counts.shape:
            raise ValueError(f"expected scores of shape {self.counts.shape}, got {arr.shape}")
        counts = self.counts
        counts += 1
        counts *= arr > self.lam  # NaN > λ is False: a break
        hit = counts >= self.delta
        if not hit.any():
            self.current = np.full(len(counts), -1, dtype=np.int64)
            self.steps += 1
            return self.current
        any_hit = hit.any(axis=1)
        lowest = np.argmax(hit, axis=1)
        prev = self.current
        rows = np.arange(len(prev))
        keep = (prev >= 0) & hit[rows, np.maximum(prev, 0)]
        current = np.where(any_hit, np.where(keep, prev, lowest), -1)
        new = (self.first < 0) & (current >= 0)
        self.first[new] = current[new]
        self.first_step[new] = self.steps[new]
        self.current = current
        self.steps += 1
        return current

    def current_names(self) -> list[str | None]:
        """:attr:`current` per row as a class name (``"C"`` …) or ``None``."""
        return [None if c < 0 else CLASSES[c] for c in self.current.tolist()]

"""'Did you mean' suggestions with bounded work per diagnostic.

:func:`closest` is :func:`difflib.get_close_matches` (``n=1``, cutoff 0.75) for
small name sets. For a large set, scoring every name for every diagnostic
would make a file full of misspellings quadratic, so :class:`NameIndex`
keeps the names by bigram: a query looks at the postings of its rarest
bigrams (at most :data:`MAX_POSTINGS` entries in all), keeps the
:data:`MAX_SCORED` names that share most bigrams with it and whose length
is within the ratio the cutoff allows, and scores only those. A name close
enough to pass the cutoff shares most of its bigrams with the query, so it
is among them in practice; the work per query is bounded whatever the set.
The ranking is one numpy sort of the postings read, and candidates whose
upper bounds of the ratio (``real_quick_ratio`` from the lengths,
``quick_ratio`` from per-name character counts) fail the cutoff are dropped
as one array operation before any is scored in Python. Before any of that, one
bound for the whole set: the query's characters that the most of each character
any name holds could match; when even that cannot reach the cutoff no name can
(a misspelling that shares few characters with every name costs no postings).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any

CUTOFF = 0.75
"""Smallest :class:`difflib.SequenceMatcher` ratio suggested."""
SMALL = 500
"""Name sets up to this size are scored in full (exactly ``get_close_matches``)."""
MAX_POSTINGS = 512
"""Most index entries one query reads."""
MAX_SCORED = 8
"""Most names one query scores."""


def _grams(name: str) -> set[str]:
    padded = f"^{name}$"
    return {padded[i : i + 2] for i in range(len(padded) - 1)}


_ALPHABET = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_"
"""The characters of a name; any other character counts in one shared column."""
_CODE = {ch: i for i, ch in enumerate(_ALPHABET)}


class NameIndex:
    """The names of one kind (tasks, targets, ...) for :meth:`closest`."""

    def __init__(self, names: Iterable[str]) -> None:
        self.names = sorted(set(names))
        self._postings: dict[str, Any] | None = None
        self._sizes: dict[str, int] = {}
        self._lens: Any = None
        self._most: Any = None
        self._chars: Any = None

    def _counts(self) -> None:
        """Each name's length and character counts (one row of ``len(_ALPHABET) + 1``
        columns per name) and the most of each character any name holds, built once.
        """
        if self._chars is None:
            import numpy as np  # only large name sets need it

            width = len(_ALPHABET) + 1
            lens = np.array([len(n) for n in self.names], dtype=np.int64)
            other = len(_ALPHABET)
            codes = np.array([_CODE.get(ch, other) for ch in "".join(self.names)], dtype=np.int64)
            rows = np.repeat(np.arange(len(self.names), dtype=np.int64), lens)
            counts = np.bincount(rows * width + codes, minlength=len(self.names) * width)
            self._chars = counts.reshape(len(self.names), width)
            self._lens = lens
            self._most = self._chars.max(axis=0)

    def _index(self) -> dict[str, Any]:
        """Bigram -> the indices of the names holding it (ascending int32 arrays), built once
        (on the first query that gets past the character bound).
        """
        if self._postings is None:
            import numpy as np

            lists: dict[str, list[int]] = {}
            for i, n in enumerate(self.names):
                for g in _grams(n):
                    lists.setdefault(g, []).append(i)
            self._postings = {g: np.array(v, dtype=np.int32) for g, v in lists.items()}
            self._sizes = {g: len(v) for g, v in lists.items()}
        return self._postings

    def closest(self, name: str) -> str | None:
        """The most similar name (ratio >= :data:`CUTOFF`), or ``None``."""
        if len(self.names) <= SMALL:
            close = difflib.get_close_matches(name, self.names, n=1, cutoff=CUTOFF)
            return close[0] if close else None
        import numpy as np

        self._counts()
        # a name's ratio is at most 2 m / (len + len(name)) with m the characters it
        # shares with the query, and m is at most what the query shares with the
        # most of each character any name holds: when even that bound fails the
        # cutoff, no name can pass (one look per character of the query, no postings)
        b = len(name)
        other = len(_ALPHABET)
        codes = [_CODE.get(ch, other) for ch in name]
        want = np.bincount(np.array(codes, dtype=np.int64), minlength=other + 1)
        env = int(np.minimum(self._most, want).sum())
        if 2 * env < CUTOFF * (env + b):
            return None
        postings = self._index()
        sizes = self._sizes
        chosen = []
        budget = MAX_POSTINGS
        # the query's bigrams that some name holds, rarest first (absent ones read nothing)
        for g in sorted([g for g in _grams(name) if g in sizes], key=sizes.__getitem__):
            plist = postings[g]
            if sizes[g] > budget:
                plist = plist[:budget]
            budget -= len(plist)
            chosen.append(plist)
            if budget <= 0:
                break
        if not chosen:
            return None
        # the 4 * MAX_SCORED names sharing most bigrams with the query (ties: the
        # earlier name): one sort of at most MAX_POSTINGS indices
        if len(chosen) == 1:  # every name shares one bigram: the first ones
            top = chosen[0][: 4 * MAX_SCORED]
        else:
            ids, shared = np.unique(np.concatenate(chosen), return_counts=True)
            top = ids[np.lexsort((ids, -shared))[: 4 * MAX_SCORED]]
        # upper bounds of the ratio, for all of them at once: real_quick_ratio() from
        # the lengths, quick_ratio() from the character counts (exact for names of
        # _ALPHABET; other characters share a column, so it stays an upper bound)
        a = self._lens[top]
        matches = np.minimum(self._chars[top], want).sum(axis=1)
        bound = 2.0 * np.minimum(matches, np.minimum(a, b)) / (a + b)
        passing = top[bound >= CUTOFF][:MAX_SCORED].tolist()
        if not passing:
            return None
        best: tuple[float, str] | None = None
        matcher = difflib.SequenceMatcher()
        matcher.set_seq2(name)
        names = self.names
        for i in passing:
            cand = names[i]
            matcher.set_seq1(cand)
            if matcher.quick_ratio() >= CUTOFF:
                r = matcher.ratio()
                if r >= CUTOFF and (best is None or (r, cand) > best):
                    best = (r, cand)
        return best[1] if best else None


def did_you_mean(close: str | None) -> str:
    """`` (did you mean 'x'?)`` or nothing."""
    return f" (did you mean '{close}'?)" if close else ""

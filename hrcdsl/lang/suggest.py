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
"""

from __future__ import annotations

import difflib
import heapq
from collections import Counter
from collections.abc import Iterable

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


class NameIndex:
    """The names of one kind (tasks, targets, ...) for :meth:`closest`."""

    def __init__(self, names: Iterable[str]) -> None:
        self.names = sorted(set(names))
        self._postings: dict[str, list[int]] | None = None

    def _index(self) -> dict[str, list[int]]:
        if self._postings is None:
            postings: dict[str, list[int]] = {}
            for i, n in enumerate(self.names):
                for g in _grams(n):
                    postings.setdefault(g, []).append(i)
            self._postings = postings
        return self._postings

    def closest(self, name: str) -> str | None:
        """The most similar name (ratio >= :data:`CUTOFF`), or ``None``."""
        if len(self.names) <= SMALL:
            close = difflib.get_close_matches(name, self.names, n=1, cutoff=CUTOFF)
            return close[0] if close else None
        postings = self._index()
        # ratio >= c needs min(len)/max(len) >= c / (2 - c)
        lo_ratio = CUTOFF / (2 - CUTOFF)
        shared: Counter[int] = Counter()
        budget = MAX_POSTINGS
        for g in sorted(_grams(name), key=lambda g: len(postings.get(g, ()))):
            plist = postings.get(g, [])
            if not plist:
                continue
            if len(plist) > budget:
                plist = plist[:budget]
            budget -= len(plist)
            shared.update(plist)
            if budget <= 0:
                break
        best: tuple[float, str] | None = None
        matcher = difflib.SequenceMatcher()
        matcher.set_seq2(name)
        scored = 0
        for i, _n in heapq.nlargest(4 * MAX_SCORED, shared.items(), key=lambda kv: (kv[1], -kv[0])):
            cand = self.names[i]
            a, b = len(cand), len(name)
            if min(a, b) < lo_ratio * max(a, b):
                continue
            matcher.set_seq1(cand)
            if matcher.real_quick_ratio() >= CUTOFF and matcher.quick_ratio() >= CUTOFF:
                r = matcher.ratio()
                if r >= CUTOFF and (best is None or (r, cand) > best):
                    best = (r, cand)
            scored += 1
            if scored >= MAX_SCORED:
                break
        return best[1] if best else None


def did_you_mean(close: str | None) -> str:
    """`` (did you mean 'x'?)`` or nothing."""
    return f" (did you mean '{close}'?)" if close else ""

"""The intention interface (``s_h`` of Eq. 5) and a scripted source for tests and Fig. 4.

The executive knows nothing about how intention is estimated: it asks an
:class:`IntentionSource` for one score ``s_h ∈ [0, 1]`` per candidate target.
The LSTM-based source lives in :mod:`hrcdsl.intention`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

import numpy as np

from hrcdsl.executive.types import ExecutiveError, Observation

ScoreFn = Callable[[float], float]
"""``s_h`` as a function of time in seconds."""


class IntentionSource(Protocol):
    """Scores how likely the operator drives the robot to each candidate target."""

    def scores(self, obs: Observation, candidates: Sequence[str]) -> Mapping[str, float]:
        """``s_h`` in [0, 1] per candidate target key (a missing key means 0)."""
        ...

    def reset(self) -> None:
        """Forget any internal state (a new run starts)."""
        ...


class ScriptedIntention:
    """``s_h`` from a table of time functions or of ``(time, score)`` breakpoints.

    Breakpoints are interpolated linearly in time (seconds) and held constant
    outside their range. Targets not in the table score 0.

    >>> src = ScriptedIntention({"wp(4)": [(0.0, 0.0), (0.5, 0.9)]})
    >>> round(src.at("wp(4)", 0.25), 3)
    0.45
    """

    def __init__(self, table: Mapping[str, ScoreFn | Sequence[tuple[float, float]]]) -> None:
        self._fns: dict[str, ScoreFn] = {}
        for key, spec in table.items():
            if callable(spec):
                self._fns[key] = spec
                continue
            pts = sorted((float(t), float(s)) for t, s in spec)
            if not pts:
                raise ExecutiveError(f"scripted intention for {key!r} has no breakpoints")
            ts = np.array([p[0] for p in pts])
            ss = np.array([p[1] for p in pts])
            self._fns[key] = _interp(ts, ss)

    def at(self, key: str, time: float) -> float:
        """The scripted ``s_h`` of target ``key`` at ``time`` (s)."""
        fn = self._fns.get(key)
        return 0.0 if fn is None else float(fn(time))

    def scores(self, obs: Observation, candidates: Sequence[str]) -> Mapping[str, float]:
        """The scripted score of each candidate at ``obs.time``."""
        return {k: float(self._fns[k](obs.time)) for k in candidates if k in self._fns}

    def reset(self) -> None:
        """Stateless: nothing to forget."""


def _interp(ts: np.ndarray, ss: np.ndarray) -> ScoreFn:
    def fn(t: float) -> float:
        return float(np.interp(t, ts, ss))

    return fn

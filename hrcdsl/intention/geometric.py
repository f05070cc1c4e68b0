"""A transparent, torch-free intention source: :class:`GeometricIntention`.

It scores each candidate target by how well the human force points along the
way to it, with no learning at all. It is the baseline and the fallback when
no trained model is wanted (``import torch`` never happens here).

For candidate ``i`` with planned path ``P_i`` (m), end-effector position ``x``
(m) and human force ``F`` (N):

1. the *heading* ``u_i`` is the unit vector from ``x`` to the look-ahead point
   ``lookahead`` metres (default 0.05 m) further along ``P_i`` than the point
   of ``P_i`` closest to ``x`` (the path's end if it is nearer);
2. the alignment ``a_i = max(0, cos∠(F, u_i))`` is 1 when the operator pushes
   straight towards the target along its path and 0 at 90° or more;
3. the force gate ``g = smoothstep(f_min, f_full, ‖F‖)`` (defaults 2 N and 6 N)
   ignores sensor noise and light touches;
4. the raw score ``r_i = g · a_i`` is low-pass filtered with time constant
   ``tau`` (default 0.15 s, using ``obs.time``): ``s_i ← s_i + α (r_i − s_i)``,
   ``α = 1 − exp(−Δt / tau)`` (the first call after :meth:`reset` starts
   the filter at ``r_i``).

``scores`` returns ``s_h(i) = s_i ∈ [0, 1]``. A candidate without a planned
path in ``obs.paths`` scores 0. NaN forces count as zero force (score decays).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from hrcdsl.intention.features import _clean


class ObservationLike(Protocol):
    """The part of the executive's ``Observation`` an intention source reads."""

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        ...

    @property
    def ee_position(self) -> npt.NDArray[np.float64]:
        """End-effector position (3,) [m]."""
        ...

    @property
    def human_force(self) -> npt.NDArray[np.float64]:
        """Measured human force (3,) [N]."""
        ...

    @property
    def paths(self) -> Mapping[str, npt.NDArray[np.float64]]:
        """Planned polyline (N, 3) [m] per candidate target key."""
        ...


def smoothstep(lo: float, hi: float, x: float) -> float:
    """0 below ``lo``, 1 above ``hi``, C¹ cubic in between."""
    if hi <= lo:
        return 1.0 if x >= hi else 0.0
    t = min(1.0, max(0.0, (x - lo) / (hi - lo)))
    return t * t * (3.0 - 2.0 * t)


def lookahead_point(
    path: npt.ArrayLike, x: npt.ArrayLike, distance: float
) -> npt.NDArray[np.float64]:
    """The point ``distance`` [m] along ``path`` beyond the point closest to ``x`` [m]."""
    p = _clean(path)
    xx = np.asarray(x, dtype=np.float64)
    if len(p) == 1:
        return p[0].copy()
    a, b = p[:-1], p[1:]
    ab = b - a
    len2 = np.einsum("sk,sk->s", ab, ab)
    t = np.clip(np.einsum("sk,sk->s", xx - a, ab) / len2, 0.0, 1.0)
    q = a + t[:, None] * ab
    seg = int(np.argmin(np.einsum("sk,sk->s", xx - q, xx - q)))
    seg_len = np.sqrt(len2)
    remaining = distance + float(t[seg]) * float(seg_len[seg])
    for s in range(seg, len(a)):
        if remaining <= seg_len[s]:
            return np.asarray(a[s] + ab[s] * (remaining / seg_len[s]), dtype=np.float64)
        remaining -= float(seg_len[s])
    return p[-1].copy()


class GeometricIntention:
    """``s_h`` from force direction vs. each candidate's path heading (see module docstring).

    Implements the executive's ``IntentionSource`` protocol structurally.
    """

    def __init__(
        self,
        *,
        f_min: float = 2.0,
        f_full: float = 6.0,
        tau: float = 0.15,
        lookahead: float = 0.05,
    ) -> None:
        if not (0.0 <= f_min <= f_full):
            raise ValueError("need 0 <= f_min <= f_full (N)")
        if tau <= 0.0 or lookahead < 0.0:
            raise ValueError("tau must be > 0 s and lookahead >= 0 m")
        self.f_min = f_min
        self.f_full = f_full
        self.tau = tau
        self.lookahead = lookahead
        self._score: dict[str, float] = {}
        self._time: float | None = None

    def reset(self) -> None:
        """Forget all filtered scores."""
        self._score.clear()
        self._time = None

    def raw_scores(self, obs: ObservationLike, candidates: Sequence[str]) -> dict[str, float]:
        """Unfiltered ``r_i = g · max(0, cos∠(F, u_i))`` per candidate."""
        f = np.asarray(obs.human_force, dtype=np.float64)
        x = np.asarray(obs.ee_position, dtype=np.float64)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(x))):
            return {c: 0.0 for c in candidates}
        fn = float(np.linalg.norm(f))
        gate = smoothstep(self.f_min, self.f_full, fn)
        out: dict[str, float] = {}
        for c in candidates:
            path = obs.paths.get(c)
            if path is None or gate == 0.0:
                out[c] = 0.0
                continue
            try:
                u = lookahead_point(path, x, self.lookahead) - x
            except ValueError:  # malformed path: no evidence for this target
                out[c] = 0.0
                continue
            un = float(np.linalg.norm(u))
            if un < 1e-6:
                out[c] = 0.0
                continue
            cos = float(np.dot(f, u)) / (fn * un)
            out[c] = gate * max(0.0, min(1.0, cos))
        return out

    def scores(self, obs: ObservationLike, candidates: Sequence[str]) -> dict[str, float]:
        """Filtered ``s_h(i) ∈ [0, 1]`` per candidate target key."""
        raw = self.raw_scores(obs, candidates)
        t = float(obs.time)
        if self._time is None or not math.isfinite(t):
            alpha = 1.0
        else:
            alpha = 1.0 - math.exp(-max(0.0, t - self._time) / self.tau)
        self._time = t if math.isfinite(t) else self._time
        out: dict[str, float] = {}
        for c in candidates:
            prev = self._score.get(c, 0.0)
            out[c] = prev + alpha * (raw[c] - prev)
        self._score = dict(out)
        return out

"""Online intention scoring: :class:`LstmIntention`, the executive's ``IntentionSource``.

One LSTM *state* per candidate target (the paper allocates one network per
target; all of ours share the trained weights, so a "network instance" is its
``(h, c)`` state). Each tick:

1. **Contact gate.** ``‖F‖`` (N) is low-pass filtered (time constant
   ``force_tau``, default 0.05 s). Contact starts when the filtered force
   exceeds ``contact_on`` (default 2 N) and ends when it falls below
   ``contact_off`` (default 1 N). Without contact every state is reset (the
   networks were trained on interactions that begin at first touch), and the
   scores are the *verdict of the last contact* (``hold``, default on): the
   ``s_h`` of the last step in contact with the measured ``‖F‖`` still at
   least ``contact_off`` (the filtered gate closes a few steps after the hand
   has let go, and those steps see no force), held while the hand is off,
   because "no hand on the robot" is no new evidence — a person who lets go
   of a robot heading where they pushed it still wants that target. The
   verdict ends at the next contact (fresh evidence) or as soon as one of its
   targets leaves the candidates (reached, accomplished or disabled: it was
   about the previous subtask). Before any contact, and with ``hold=False``,
   the scores are 0. (Dropping the scores at release let the accessibility
   winner take the robot back the moment the operator let go —
   docs/intention.md, "In the closed loop".)
2. **Snapshots.** For every candidate with a planned path in ``obs.paths``,
   ``h_i = (d_p, d_h, ‖F‖)``, normalised (:mod:`hrcdsl.intention.features`),
   against the *reference trajectory* of that target (``reference``):

   * ``"from_here"`` (default): the straight path from the current
     end-effector position to the target (the path's last point) — the
     trajectory the robot would plan to that target now. So ``d_h = 0`` and
     ``d_p`` is the angle between ``F`` and the direction to the target
     (π/2 within 1 mm of it, or without force).
   * ``"planned"``: the path as given in ``obs.paths`` (kept since it was
     planned), as in the training recordings.

   In the closed loop the runner's kept paths go stale as soon as the robot
   drives somewhere else: a push towards the operator's target then moves the
   end effector off *every* kept path, and the shipped network reads it as DC
   ("same target, modified path") for the neighbouring targets as well as for
   the right one, so both score ≈ 1 and the nearer one wins (the robot and
   the operator deadlock). Judged from here, the neighbour 40–50° off reads
   as DO and the right target as C/DC (docs/intention.md, "In the closed
   loop").

   **Restart on a new reference.** A candidate's sequence is anchored at
   the direction to its target when its state started; once that direction
   has turned by more than ``restart_angle`` (default π/4 — the end effector
   went past the target, or round it), the straight path "from here" is a
   different reference trajectory from the one the state has been reading,
   and that candidate's state and Δ/λ rule restart from zero. The networks
   were trained on single-class sequences against one fixed path; without
   the restart a hard push past a target kept reading C/DC for it for
   seconds (the state latched on the first class it saw).
3. **One batched step.** A single :class:`torch.nn.LSTMCell` call on the
   ``(n_targets, 3)`` batch advances all states; a linear layer and a softmax
   give ``y_i = (P(C), P(DC), P(O), P(DO))``.
4. **Score.** ``s_h(i) = P_i(C) + w_DC · P_i(DC)`` with ``w_DC = dc_weight``
   (default 1) — the probability that the operator is driving the robot *to
   this target* (along its path, or with a deviation that keeps the target);
   O (against the motion) and DO (another target) say it is not.
   ``s_h ∈ [0, 1]``; it goes into Eq. 5. (``w_DC = 0.5`` puts a DC-only
   score at λ = 0.5, i.e. no human influence; measured in the loop it fails:
   a firm push towards the right target against a robot heading elsewhere
   reads as DC, so the right target loses its influence too.)
5. **Δ/λ rule.** One row of a :class:`~hrcdsl.intention.rule.RuleBatch` per
   target (each row exactly a :class:`~hrcdsl.intention.rule.RuleState`) is
   updated with ``y_i``; :meth:`LstmIntention.classes` gives the current class.

States are created (zero) when a candidate appears and dropped when it
disappears (a path array is assumed not to be modified in place once passed;
pass a new array when a path is re-planned). The networks were trained at
100 Hz: if :meth:`scores` is called faster (``obs.time`` advanced by less than
half a period), the previous scores
are returned without stepping; if it goes backwards, everything is reset (a
new run). A NaN/inf force counts as zero force; a
malformed path gives that candidate a score of 0; no NaN ever leaves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import torch

from hrcdsl.intention.errors import ModelFileError
from hrcdsl.intention.features import (
    DIST_CLIP,
    FEATURE_CLIP,
    FEATURE_SCALES,
    PackedPaths,
    pack_paths,
    snapshots,
)
from hrcdsl.intention.geometric import ObservationLike
from hrcdsl.intention.models import LstmNet, load_model
from hrcdsl.intention.rule import CLASSES, DEFAULT_DELTA, DEFAULT_LAMBDA, RuleBatch

_INV_SCALES = 1.0 / np.asarray(FEATURE_SCALES)
SCORE_CLASSES: tuple[int, ...] = (CLASSES.index("C"), CLASSES.index("DC"))
"""Classes whose probabilities sum to ``s_h``: C and DC (the operator keeps this target)."""


REFERENCES: tuple[str, ...] = ("from_here", "planned")
"""Reference trajectories a candidate's snapshot is computed against (module docstring, 2)."""

_PackCache = tuple[
    list[str], list[object], list[npt.NDArray[np.float64]], list[str], PackedPaths,
    npt.NDArray[np.float64],
]
"""(candidate keys, the path objects seen, their copies, valid keys, packed paths, path ends)."""


class LstmIntention:
    """Batched per-target LSTM scoring (see the module docstring); an ``IntentionSource``."""

    def __init__(
        self,
        model: LstmNet,
        *,
        delta: int = DEFAULT_DELTA,
        lam: float = DEFAULT_LAMBDA,
        rate_hz: float = 100.0,
        contact_on: float = 2.0,
        contact_off: float = 1.0,
        force_tau: float = 0.05,
        dc_weight: float = 1.0,
        reference: str = "from_here",
        restart_angle: float = math.pi / 4,
        hold: bool = True,
    ) -> None:
        if not isinstance(model, LstmNet):
            raise TypeError("LstmIntention needs an LstmNet")
        if not (0.0 <= contact_off <= contact_on) or rate_hz <= 0 or force_tau <= 0:
            raise ValueError(
                "need 0 <= contact_off <= contact_on (N), rate_hz > 0, force_tau > 0 s"
            )
        self.model = model.eval()
        cell, head = model.cell().eval(), model.head
        with torch.inference_mode():  # the cell's and head's parameters, for direct calls
            self._cell_w = tuple(t.detach().clone() for t in (
                cell.weight_ih, cell.weight_hh, cell.bias_ih, cell.bias_hh))
            self._head_w = (head.weight.detach().clone(), head.bias.detach().clone())
        self.hidden = model.hidden
        self.delta = delta
        self.lam = lam
        self.period = 1.0 / rate_hz
        self.contact_on = contact_on
        self.contact_off = contact_off
        self.force_tau = force_tau
        if not (math.isfinite(dc_weight) and 0.0 <= dc_weight <= 1.0):
            raise ValueError(f"dc_weight must lie in [0, 1], got {dc_weight}")
        self.dc_weight = float(dc_weight)
        if reference not in REFERENCES:
            raise ValueError(f"reference must be one of {', '.join(REFERENCES)}, got {reference!r}")
        self.reference = reference
        if not (math.isfinite(restart_angle) and 0.0 < restart_angle <= math.pi):
            raise ValueError(f"restart_angle must lie in (0, π] rad, got {restart_angle}")
        self.restart_angle = float(restart_angle)
        self._restart_cos = math.cos(restart_angle)
        self.hold = bool(hold)
        RuleBatch(delta, lam)  # validates Δ and λ
        self.reset()

    @classmethod
    def from_file(cls, path: str | Path, **kwargs: float) -> LstmIntention:
        """Load a saved LSTM (:func:`hrcdsl.intention.models.load_model`); FF files are refused."""
        loaded = load_model(path)
        if not isinstance(loaded.model, LstmNet):
            raise ModelFileError(path, "holds an FF network; online scoring needs an LSTM")
        return cls(loaded.model, **kwargs)  # type: ignore[arg-type]

    def reset(self) -> None:
        """Drop every per-target state and the contact filter."""
        self._keys: list[str] = []
        self._h = torch.zeros(0, self.hidden)
        self._c = torch.zeros(0, self.hidden)
        self._rules = RuleBatch(self.delta, self.lam)
        self._p = np.zeros((0, len(CLASSES)))
        self._anchor = np.zeros((0, 3))
        self._scores: dict[str, float] = {}
        self._time: float | None = None
        self._force = 0.0
        self._contact = False
        self._held: dict[str, float] = {}
        self._firm: dict[str, float] = {}  # the scores of the last step with the hand on
        self._pack_cache: _PackCache | None = None

    # --- queries -------------------------------------------------------------------

    @property
    def in_contact(self) -> bool:
        """Whether the contact gate is open (module docstring, step 1)."""
        return self._contact

    def classes(self) -> dict[str, str | None]:
        """Current Δ/λ class name (or ``None``) per tracked candidate."""
        return dict(zip(self._keys, self._rules.current_names(), strict=True))

    def probabilities(self) -> dict[str, npt.NDArray[np.float64]]:
        """Last class probabilities ``(4,)`` (order C, DC, O, DO) per tracked candidate."""
        if len(self._p) != len(self._keys):  # tracked, not stepped yet
            return {}
        return {k: self._p[i].copy() for i, k in enumerate(self._keys)}

    def steps(self) -> dict[str, int]:
        """Network steps per tracked candidate since its sequence (re)started."""
        return dict(zip(self._keys, self._rules.steps.tolist(), strict=True))

    # --- IntentionSource -------------------------------------------------------------

    def scores(self, obs: ObservationLike, candidates: Sequence[str]) -> dict[str, float]:
        """``s_h(i) = P_i(C) + w_DC · P_i(DC)`` in [0, 1] per candidate target key."""
        t = float(obs.time)
        if self._time is not None and math.isfinite(t) and t < self._time - 0.5 * self.period:
            self.reset()  # time went backwards: a new run started without reset()
        if (
            self._time is not None
            and math.isfinite(t)
            and t - self._time < 0.5 * self.period
            and all(c in self._scores for c in candidates)
        ):
            return {c: self._scores[c] for c in candidates}
        dt = self.period if self._time is None or not math.isfinite(t) else max(0.0, t - self._time)
        if math.isfinite(t):
            self._time = t
        force = np.asarray(obs.human_force, dtype=np.float64).reshape(-1)
        fn = _norm3(force)
        alpha = 1.0 - math.exp(-dt / self.force_tau)
        self._force += alpha * (fn - self._force)
        if self._contact and self._force < self.contact_off:
            self._contact = False
            if self.hold:
                self._held = {k: v for k, v in self._firm.items() if v > 0.0}
        elif not self._contact and self._force > self.contact_on:
            self._contact = True
            self._held = {}
            self._firm = {}
        if not self._contact:
            if self._keys:
                self.reset_states()
            held = self._held
            if held and any(k not in candidates for k in held):
                held = self._held = {}  # a target of the verdict was reached or dropped
            self._scores = {c: held.get(c, 0.0) for c in candidates}
            return dict(self._scores)

        keys, packed, ends = self._packed(obs, candidates)
        self._sync(keys)
        out = dict.fromkeys(candidates, 0.0)
        if keys:
            if self.reference == "from_here":
                raw, u = _from_here(obs.ee_position, force, ends)
                self._restart_turned(u)
            else:
                raw = snapshots(obs.ee_position, force, packed)
            h = np.minimum(raw * _INV_SCALES, FEATURE_CLIP)
            probs = self._step(h)
            self._p = probs
            self._rules.update(probs)
            c0, c1 = SCORE_CLASSES
            s = probs[:, c0] + self.dc_weight * probs[:, c1]
            s = np.where(np.isfinite(s), np.minimum(1.0, np.maximum(0.0, s)), 0.0)
            out.update(zip(keys, s.tolist(), strict=True))
        self._scores = out
        if fn >= self.contact_off:  # the hand still on (the filter lags its release)
            self._firm = out
        return dict(out)

    def reset_states(self) -> None:
        """Reset every per-target network state and rule (keeps the contact filter)."""
        self._keys = []
        self._h = torch.zeros(0, self.hidden)
        self._c = torch.zeros(0, self.hidden)
        self._rules = RuleBatch(self.delta, self.lam)
        self._p = np.zeros((0, len(CLASSES)))
        self._anchor = np.zeros((0, 3))

    # --- internals -------------------------------------------------------------------

    def _packed(
        self, obs: ObservationLike, candidates: Sequence[str]
    ) -> tuple[list[str], PackedPaths, npt.NDArray[np.float64]]:
        """Candidates with a valid path, their packed paths and path ends ``(K, 3)`` (m).

        Cached while the candidates and their paths are unchanged.
        """
        keys = [c for c in candidates if obs.paths.get(c) is not None]
        paths = [obs.paths[c] for c in keys]
        cache = self._pack_cache
        if (
            cache is not None
            and cache[0] == keys
            and all(
                a is b or (np.shape(c) == np.shape(b) and np.array_equal(c, b))
                for a, c, b in zip(cache[1], cache[2], paths, strict=True)
            )
        ):
            return cache[3], cache[4], cache[5]
        try:
            packed = pack_paths(paths)
            valid = list(keys)
        except (ValueError, TypeError):  # drop the malformed ones, keep the rest
            ok = [i for i, p in enumerate(paths) if _valid_path(p)]
            valid = [keys[i] for i in ok]
            packed = pack_paths([paths[i] for i in ok])
        copies = [np.array(p, dtype=np.float64) for p in paths]
        ends = path_ends(packed)
        self._pack_cache = (keys, list(paths), copies, valid, packed, ends)
        return valid, packed, ends

    def _sync(self, keys: list[str]) -> None:
        """Create zero states for new candidates, drop those that disappeared."""
        if keys == self._keys:
            return
        old = {k: i for i, k in enumerate(self._keys)}
        rows = [old.get(k) for k in keys]
        h = torch.zeros(len(keys), self.hidden)
        c = torch.zeros(len(keys), self.hidden)
        anchor = np.zeros((len(keys), 3))  # zero rows: no anchor yet
        for i, j in enumerate(rows):
            if j is not None:
                h[i] = self._h[j]
                c[i] = self._c[j]
                anchor[i] = self._anchor[j]
        self._keys, self._h, self._c, self._anchor = list(keys), h, c, anchor
        self._rules.select(rows)
        self._p = np.zeros((0, len(CLASSES)))  # no probabilities for this set yet

    def _restart_turned(self, u: npt.NDArray[np.float64]) -> None:
        """Restart the sequence of every candidate whose reference direction turned.

        ``u`` (K, 3) are the unit directions from the end effector to each
        candidate (zero rows where undefined). A candidate's sequence is
        anchored at the direction it had when its state started; once the
        direction has turned by more than :attr:`restart_angle` (the end
        effector went past the target, or round it), the straight reference
        "from here" is a different trajectory from the one the state has been
        reading, so the state and its rule restart from zero (module
        docstring, step 2).
        """
        a = self._anchor
        defined = np.einsum("kj,kj->k", u, u) > 0.5
        anchored = np.einsum("kj,kj->k", a, a) > 0.5  # unit rows; zero rows: not yet
        fresh = defined & ~anchored
        turned = defined & anchored & (np.einsum("kj,kj->k", a, u) < self._restart_cos)
        if turned.any():
            keep = torch.from_numpy(~turned).unsqueeze(1)
            with torch.inference_mode():
                self._h = self._h * keep
                self._c = self._c * keep
            self._rules.reset_rows(turned)
        renew = fresh | turned
        if renew.any():
            a[renew] = u[renew]

    def _step(self, h_norm: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Advance all states with normalised snapshots ``(n, 3)``; probabilities ``(n, 4)``."""
        with torch.inference_mode():  # the LSTMCell and Linear kernels, minus the Module calls
            x = torch.from_numpy(h_norm.astype(np.float32))
            self._h, self._c = torch.lstm_cell(x, (self._h, self._c), *self._cell_w)
            p = torch.softmax(torch.nn.functional.linear(self._h, *self._head_w), dim=-1)
        return np.asarray(p.numpy(), dtype=np.float64)


def path_ends(packed: PackedPaths) -> npt.NDArray[np.float64]:
    """The last point (m) of every packed path, ``(K, 3)``."""
    k = len(packed.single)
    return np.asarray(packed.b[np.arange(k), packed.valid.sum(axis=1) - 1], dtype=np.float64)


def _from_here(
    ee_position: npt.ArrayLike, force: npt.NDArray[np.float64], ends: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Snapshots ``(K, 3)`` against the straight paths from ``x`` (m) to each end (m, ``(K, 3)``).

    ``d_p`` = angle (rad) between ``F`` (N) and ``end − x``: π/2 without force
    (``‖F‖ ≤ 1e-6 N``, or non-finite) or within 1 mm of the end; ``d_h = 0`` m
    (``x`` is the path's start; a non-finite ``x`` gives ``d_p = π/2`` and the
    "far" ``d_h`` of :mod:`~hrcdsl.intention.features`). Also returns the unit
    directions ``(K, 3)`` to each end (zero rows within 1 mm or for a
    non-finite ``x``).
    """
    k = len(ends)
    out = np.zeros((k, 3))
    x = np.asarray(ee_position, dtype=np.float64).reshape(-1)
    fn = _norm3(force)
    out[:, 2] = fn
    if x.shape != (3,) or not math.isfinite(float(x.dot(x))):
        out[:, 0] = math.pi / 2
        out[:, 1] = DIST_CLIP * FEATURE_SCALES[1]
        return out, np.zeros((k, 3))
    u = ends - x  # (K, 3): towards each path's end
    un = np.sqrt(np.einsum("kj,kj->k", u, u))
    far = un >= 1e-3
    all_far = bool(far.all())  # the usual case: the same numbers with fewer calls
    unit = u / un[:, None] if all_far else u / np.where(far, un, 1.0)[:, None] * far[:, None]
    if fn > 1e-6:
        ang = np.arccos(np.minimum(np.maximum((unit @ force) / fn, -1.0), 1.0))
        out[:, 0] = ang if all_far else np.where(far, ang, math.pi / 2)
    else:
        out[:, 0] = math.pi / 2
    return out, unit


def _norm3(v: npt.NDArray[np.float64]) -> float:
    """``‖v‖`` of a 3-vector as ``np.linalg.norm`` computes it (√(v·v)); 0 if not finite."""
    if v.shape != (3,):
        return 0.0
    sq = float(v.dot(v))
    return math.sqrt(sq) if math.isfinite(sq) else 0.0


def _valid_path(p: object) -> bool:
    try:
        pack_paths([np.asarray(p, dtype=np.float64)])
    except (ValueError, TypeError):
        return False
    return True


def batched_vs_single(
    model: LstmNet, x_seq: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Probabilities from the batched cell and from one ``nn.LSTM`` per target (for tests).

    ``x_seq`` is ``(T, n, 3)`` normalised; returns two ``(T, n, 4)`` arrays.
    """
    src = LstmIntention(model)
    t_len, n, _ = x_seq.shape
    src._sync([f"t{i}" for i in range(n)])
    batched = np.stack([src._step(x_seq[t]) for t in range(t_len)])
    with torch.inference_mode():
        single = np.stack(
            [
                model.probabilities(
                    torch.from_numpy(x_seq[:, i : i + 1].transpose(1, 0, 2).astype(np.float32))
                )[0].numpy()
                for i in range(n)
            ],
            axis=1,
        )
    return batched, single.astype(np.float64)


def scores_mapping(probs: Mapping[str, npt.NDArray[np.float64]]) -> dict[str, float]:
    """``s_h = P(C) + P(DC)`` for given class-probability vectors (documentation helper)."""
    return {k: float(v[SCORE_CLASSES[0]] + v[SCORE_CLASSES[1]]) for k, v in probs.items()}

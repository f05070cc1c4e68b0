"""The interaction snapshot ``h = (d_p, d_h, ‖F‖)`` (paper, "Operator intention estimation").

For one candidate target with planned path ``P`` (a polyline of points in
metres, world frame), an end-effector position ``x`` (m) and a measured human
force ``F`` (N):

* ``d_p`` — the angle (rad, in ``[0, π]``) between the human force and the
  planned motion direction at the point of ``P`` closest to ``x``. The motion
  direction is the unit tangent of the closest segment (the incoming segment at
  a vertex). Pushing straight along the plan gives 0, straight against it π.
* ``d_h`` — the distance (m) from ``x`` to the closest point of ``P``
  (``‖X_p − X_c‖`` in the paper).
* ``‖F‖`` — the force magnitude (N).

Conventions (documented, tested):

* **Zero force.** When ``‖F‖ <= force_eps`` (default 1e-6 N) the angle is
  undefined; we set ``d_p = π/2`` ("neither along nor against").
* **Degenerate path.** Consecutive duplicate points are dropped (and interior
  points of straight stretches merged, which changes no result). A path that
  collapses to one point (the end effector already sits on a target, or the
  planner returned a single waypoint) has no tangent: the motion direction is
  then the direction from ``x`` to that point; if ``x`` is within 1 mm of it
  the direction is undefined and ``d_p = π/2`` as for zero force.
* **Non-finite input.** A NaN/inf force is treated as zero force (``‖F‖ = 0``,
  ``d_p = π/2``); a non-finite end-effector position gives
  ``d_h = DIST_CLIP·DIST_SCALE`` (the clip value, "far"). Snapshots are always
  finite, so no NaN can reach a network.

Normalisation for the networks (:func:`normalise`):
``(d_p / π, d_h / 0.1 m, ‖F‖ / 30 N)``, each clipped to ``[0, 3]`` (the angle
term is in ``[0, 1]`` by construction). The same scales are stored in every
saved model file and checked on load.

Everything is vectorised: :func:`snapshots` computes the snapshots of one end
effector against many candidate paths at once (the online case), and
:func:`sequence_snapshots` one path against a whole recorded trajectory (the
dataset case). This module is numpy only (no torch).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

ANGLE_SCALE = float(np.pi)
"""Normalisation of ``d_p`` [rad]."""
DIST_SCALE = 0.1
"""Normalisation of ``d_h`` [m]."""
FORCE_SCALE = 30.0
"""Normalisation of ``‖F‖`` [N]."""
FEATURE_CLIP = 3.0
"""Upper clip of every normalised feature (dimensionless)."""
DIST_CLIP = FEATURE_CLIP
"""A non-finite end-effector position maps to ``d_h = DIST_CLIP * DIST_SCALE`` [m]."""
FEATURE_SCALES: tuple[float, float, float] = (ANGLE_SCALE, DIST_SCALE, FORCE_SCALE)
"""``(π rad, 0.1 m, 30 N)``: the divisors applied by :func:`normalise`."""
FEATURE_NAMES: tuple[str, str, str] = ("d_p", "d_h", "force")

_DEGENERATE = 1e-9  # m: segments shorter than this are dropped
_POINT_DIR_MIN = 1e-3  # m: below this the direction to a one-point path is undefined


@dataclass(frozen=True, slots=True)
class PackedPaths:
    """Several polylines packed as padded segment arrays for vectorised queries.

    ``a[k, s]`` and ``b[k, s]`` are the start and end (m) of segment ``s`` of path
    ``k``; ``valid[k, s]`` says whether it exists (paths have different lengths).
    A path that collapsed to a single point has one zero-length segment
    ``a == b`` flagged in ``single``.
    """

    a: FloatArray  # (K, S, 3)
    b: FloatArray  # (K, S, 3)
    valid: npt.NDArray[np.bool_]  # (K, S)
    single: npt.NDArray[np.bool_]  # (K,)
    ab: FloatArray  # (K, S, 3): b - a
    inv_len2: FloatArray  # (K, S): 1/|ab|², 0 for zero-length segments
    unit: FloatArray  # (K, S, 3): unit tangent, 0 for zero-length segments
    pad: FloatArray  # (K, S): 0 for real segments, inf for padding


def _clean(path: npt.ArrayLike) -> FloatArray:
    p = np.asarray(path, dtype=np.float64)
    if p.ndim == 1 and p.shape == (3,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
        raise ValueError(f"a planned path must be an (N, 3) array with N >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("a planned path contains NaN or inf")
    if p.shape[0] > 1:
        step = np.linalg.norm(np.diff(p, axis=0), axis=1)
        keep = np.concatenate(([True], step > _DEGENERATE))
        p = p[keep]
    if p.shape[0] > 2:
        # Merge collinear, same-direction segments (a straight planned path sampled at
        # many points is one segment): closest points and tangents are unchanged.
        d1 = p[1:-1] - p[:-2]
        d2 = p[2:] - p[1:-1]
        cross = np.linalg.norm(np.cross(d1, d2), axis=1)
        scale = np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)
        bend = (cross > 1e-9 * scale) | (np.einsum("sk,sk->s", d1, d2) <= 0)
        p = p[np.concatenate(([True], bend, [True]))]
    return p


def pack_paths(paths: Sequence[npt.ArrayLike]) -> PackedPaths:
    """Pack polylines ``(N_k, 3)`` [m] into padded segment arrays.

    Raises :class:`ValueError` for a malformed or non-finite path (the caller,
    which knows where the path came from, turns it into a user-facing error).
    """
    cleaned = [_clean(p) for p in paths]
    k = len(cleaned)
    s = max([max(len(p) - 1, 1) for p in cleaned], default=1)
    a = np.zeros((k, s, 3))
    b = np.zeros((k, s, 3))
    valid = np.zeros((k, s), dtype=bool)
    single = np.zeros(k, dtype=bool)
    for i, p in enumerate(cleaned):
        if len(p) == 1:
            a[i, 0] = b[i, 0] = p[0]
            valid[i, 0] = True
            single[i] = True
        else:
            n = len(p) - 1
            a[i, :n] = p[:-1]
            b[i, :n] = p[1:]
            valid[i, :n] = True
    ab = b - a
    len2 = np.einsum("ksj,ksj->ks", ab, ab)
    inv_len2 = np.divide(1.0, len2, out=np.zeros_like(len2), where=len2 > 0)
    unit = ab * np.sqrt(inv_len2)[..., None]
    pad = np.where(valid, 0.0, np.inf)
    return PackedPaths(a, b, valid, single, ab, inv_len2, unit, pad)


def _first_min(d2: FloatArray) -> npt.NDArray[np.intp]:
    """Per row, the first segment within 1e-12 m² of the minimum (ties: the earlier one)."""
    return np.argmax(d2 <= d2.min(axis=1, keepdims=True) + 1e-12, axis=1)


def _closest(
    points: FloatArray, packed: PackedPaths, index: npt.NDArray[np.intp]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest point, unit motion direction and distance for ``points[m]`` on path ``index[m]``.

    ``points`` is ``(M, 3)`` [m]; returns ``closest (M, 3)`` [m], ``direction (M, 3)``
    (unit, or zero where undefined) and ``distance (M,)`` [m].
    """
    a = packed.a[index]  # (M, S, 3)
    b = packed.b[index]
    valid = packed.valid[index]
    ab = b - a
    len2 = np.einsum("msk,msk->ms", ab, ab)
    ap = points[:, None, :] - a
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(len2 > 0.0, np.einsum("msk,msk->ms", ap, ab) / np.where(len2 > 0, len2, 1), 0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[..., None] * ab
    d2 = np.einsum("msk,msk->ms", points[:, None, :] - q, points[:, None, :] - q)
    d2 = np.where(valid, d2, np.inf)
    seg = _first_min(d2)
    rows = np.arange(len(points))
    closest = q[rows, seg]
    dist = np.sqrt(d2[rows, seg])
    tangent = ab[rows, seg]
    norm = np.linalg.norm(tangent, axis=1)
    single = packed.single[index]
    to_point = closest - points
    to_norm = np.linalg.norm(to_point, axis=1)
    direction = np.zeros_like(points)
    seg_ok = (~single) & (norm > 0)
    direction[seg_ok] = tangent[seg_ok] / norm[seg_ok, None]
    pt_ok = single & (to_norm > _POINT_DIR_MIN)
    direction[pt_ok] = to_point[pt_ok] / to_norm[pt_ok, None]
    return closest, direction, dist


def _angle(
    force: FloatArray, direction: FloatArray, force_eps: float
) -> tuple[FloatArray, FloatArray]:
    fnorm = np.linalg.norm(force, axis=1)
    dnorm = np.linalg.norm(direction, axis=1)
    ok = (fnorm > force_eps) & (dnorm > 0)
    cos = np.einsum("mk,mk->m", force, direction) / np.where(ok, fnorm * dnorm, 1.0)
    angle = np.where(ok, np.arccos(np.clip(cos, -1.0, 1.0)), np.pi / 2)
    return angle, fnorm


def _sanitize(
    ee_position: npt.ArrayLike, human_force: npt.ArrayLike
) -> tuple[FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    x = np.atleast_2d(np.asarray(ee_position, dtype=np.float64))
    f = np.atleast_2d(np.asarray(human_force, dtype=np.float64))
    if x.shape[-1] != 3 or f.shape[-1] != 3:
        raise ValueError(f"position and force must have 3 components, got {x.shape} and {f.shape}")
    f = np.where(np.all(np.isfinite(f), axis=1, keepdims=True), f, 0.0)
    x_ok = np.all(np.isfinite(x), axis=1)
    x = np.where(x_ok[:, None], x, 0.0)
    return x, f, x_ok


def snapshots(
    ee_position: npt.ArrayLike,
    human_force: npt.ArrayLike,
    paths: Sequence[npt.ArrayLike] | PackedPaths,
    *,
    force_eps: float = 1e-6,
) -> FloatArray:
    """Raw snapshots ``(K, 3)`` = ``(d_p [rad], d_h [m], ‖F‖ [N])`` of one state vs ``K`` paths.

    ``ee_position`` (3,) [m] and ``human_force`` (3,) [N] are the current end-effector
    position and measured human force; ``paths`` the ``K`` candidate planned
    polylines ``(N_k, 3)`` [m] (or a :class:`PackedPaths`). See the module
    docstring for the zero-force, degenerate-path and NaN conventions.
    """
    packed = paths if isinstance(paths, PackedPaths) else pack_paths(paths)
    k = len(packed.single)
    if k == 0:
        return np.zeros((0, 3))
    x = np.asarray(ee_position, dtype=np.float64).reshape(-1)
    f = np.asarray(human_force, dtype=np.float64).reshape(-1)
    if x.shape != (3,) or f.shape != (3,):
        raise ValueError(f"position and force must have 3 components, got {x.shape} and {f.shape}")
    x_ok = math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])
    if not x_ok:
        x = np.zeros(3)
    fn = math.sqrt(float(f @ f))
    if not math.isfinite(fn):
        fn = 0.0
    # Closest point of every segment (lean version of _closest for one point).
    ap = x - packed.a  # (K, S, 3)
    t = np.clip(np.einsum("ksj,ksj->ks", ap, packed.ab) * packed.inv_len2, 0.0, 1.0)
    diff = ap - t[..., None] * packed.ab  # x - q
    d2 = np.einsum("ksj,ksj->ks", diff, diff) + packed.pad
    seg = _first_min(d2)
    rows = np.arange(k)
    dist = np.sqrt(d2[rows, seg])
    direction = packed.unit[rows, seg]
    if packed.single.any():
        to_point = -diff[rows, seg]
        to_norm = np.sqrt(np.einsum("kj,kj->k", to_point, to_point))
        ok = packed.single & (to_norm > _POINT_DIR_MIN)
        direction = np.where(packed.single[:, None], 0.0, direction)
        direction[ok] = to_point[ok] / to_norm[ok, None]
    if fn > force_eps:
        cos = (direction @ f) / fn
        has_dir = np.einsum("kj,kj->k", direction, direction) > 0.0
        angle = np.where(has_dir, np.arccos(np.clip(cos, -1.0, 1.0)), np.pi / 2)
    else:
        angle = np.full(k, np.pi / 2)
    if not x_ok:
        dist = np.full(k, DIST_CLIP * DIST_SCALE)
    out = np.empty((k, 3))
    out[:, 0] = angle
    out[:, 1] = dist
    out[:, 2] = fn
    return out


def sequence_snapshots(
    ee_positions: npt.ArrayLike,
    human_forces: npt.ArrayLike,
    path: npt.ArrayLike,
    *,
    force_eps: float = 1e-6,
) -> FloatArray:
    """Raw snapshots ``(T, 3)`` of a recorded trajectory against one planned path.

    ``ee_positions`` and ``human_forces`` are ``(T, 3)`` [m], [N]; ``path`` is the
    planned polyline ``(N, 3)`` [m]. Same conventions as :func:`snapshots`.
    """
    packed = pack_paths([path])
    x, f, x_ok = _sanitize(ee_positions, human_forces)
    if x.shape != f.shape:
        raise ValueError(f"positions {x.shape} and forces {f.shape} differ in length")
    _, direction, dist = _closest(x, packed, np.zeros(len(x), dtype=np.intp))
    angle, fnorm = _angle(f, direction, force_eps)
    dist = np.where(x_ok, dist, DIST_CLIP * DIST_SCALE)
    return np.stack([angle, dist, fnorm], axis=1)


def normalise(h: npt.ArrayLike) -> FloatArray:
    """Network input from raw snapshots ``(..., 3)``: ``(d_p/π, d_h/0.1 m, ‖F‖/30 N)`` in [0, 3].

    Non-finite entries become 0 (defensive; :func:`snapshots` never returns them).
    """
    arr = np.asarray(h, dtype=np.float64) / np.asarray(FEATURE_SCALES)
    return np.clip(np.nan_to_num(arr, nan=0.0, posinf=FEATURE_CLIP, neginf=0.0), 0.0, FEATURE_CLIP)

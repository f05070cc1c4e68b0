"""The scene around the robot, built from a program's targets.

A thin table top just under the lowest target (the surface the holes are
in), and at each target a dark disc of the target's ``radius`` (the hole)
with a translucent sphere of its ``area`` (its area of interest). Everything
is *visual only* (no collision shapes): the robot's tool enters the holes
and the operator's hand is a force, so nothing in the scene may push the
robot. In ``DIRECT`` mode the shapes cost nothing per step; in the GUI they
show what the task file declares.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrcdsl.ltm import TargetDef

TABLE_THICKNESS = 0.02
"""Table-top thickness in m."""
TABLE_MARGIN = 0.10
"""How far the table extends beyond the outermost target, in m."""


@dataclass(frozen=True, slots=True)
class Scene:
    """The pybullet body ids of a built scene: ``table`` and one marker per target key."""

    table: int | None
    markers: Mapping[str, int]


def build_scene(client_id: int, targets: Mapping[str, TargetDef]) -> Scene:
    """Add the table and target markers to pybullet client ``client_id``; returns their ids."""
    import pybullet as pb

    if not targets:
        return Scene(None, {})
    pos = np.array([t.position for t in targets.values()], dtype=float)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    half = np.maximum((hi - lo) / 2 + TABLE_MARGIN, 0.05)
    centre = (hi + lo) / 2
    z_top = float(lo[2])
    table_vis = pb.createVisualShape(
        pb.GEOM_BOX, halfExtents=[float(half[0]), float(half[1]), TABLE_THICKNESS / 2],
        rgbaColor=[0.76, 0.64, 0.45, 1.0], physicsClientId=client_id,
    )
    table = pb.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=table_vis,
        basePosition=[float(centre[0]), float(centre[1]), z_top - TABLE_THICKNESS / 2 - 1e-3],
        physicsClientId=client_id,
    )
    markers: dict[str, int] = {}
    for key, t in targets.items():
        markers[key] = _marker(pb, client_id, t)
    return Scene(table, markers)


def _marker(pb: Any, cid: int, t: TargetDef) -> int:
    p = [float(v) for v in t.position]
    hole = pb.createVisualShape(
        pb.GEOM_CYLINDER, radius=max(t.radius, 1e-3), length=2e-3,
        rgbaColor=[0.1, 0.1, 0.1, 1.0], physicsClientId=cid,
    )
    body: int = pb.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=hole,
        basePosition=p, physicsClientId=cid,
    )
    if t.area > t.radius:
        area = pb.createVisualShape(
            pb.GEOM_SPHERE, radius=t.area, rgbaColor=[0.2, 0.6, 1.0, 0.15], physicsClientId=cid,
        )
        pb.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=area,
            basePosition=p, physicsClientId=cid,
        )
    return body

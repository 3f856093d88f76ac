"""The room outlines the robot knows (its metric map) as a constraint on CT-Map's particles.

Beyond the seed (4.3.1 predicts, 4.3.3 scores, neither knows the building): a particle behind a
wall or outside the building is one no ray can refute (the wall hides it: the miss term of
4.3.2 counts occluded hypotheses as unobserved), so an undetected object's particles used to
diffuse there and its estimate to end 0.3-0.5 m behind the lounge's west wall. With the room
outlines known (seed 4.3 assumes localisation in a metric map), a prediction that leaves every
room keeps the previous pose, and a particle outside every room weighs ``exp(-penalty)``.

Point in polygon by the crossing number, vectorised over points, rooms and edges.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor


def room_edges(polygons: Sequence[Sequence[tuple[float, float]]]) -> Tensor:
    """Edges (x1, y1, x2, y2) of each room polygon, [R, E, 4], padded with zero-length edges
    (which no horizontal ray crosses). A polygon needs at least three vertices."""
    if not polygons:
        raise ValueError("no room outlines")
    rows = []
    for poly in polygons:
        pts = [(float(x), float(y)) for x, y in poly]
        if len(pts) >= 2 and pts[0] == pts[-1]:
            pts = pts[:-1]
        if len(pts) < 3:
            raise ValueError(f"a room outline needs three vertices, got {len(pts)}")
        rows.append([(*pts[k], *pts[(k + 1) % len(pts)]) for k in range(len(pts))])
    E = max(len(r) for r in rows)
    out = torch.zeros(len(rows), E, 4)
    for i, r in enumerate(rows):
        out[i, : len(r)] = torch.tensor(r)
        out[i, len(r):] = torch.tensor(r[-1][:2] * 2)
    return out


def inside_rooms(xy: Tensor, edges: Tensor) -> Tensor:
    """Whether each point ``xy`` [..., 2] lies inside at least one room (``edges`` [R, E, 4]).

    Even-odd rule along +x: a point on an edge may fall either way (measure zero)."""
    shape = xy.shape[:-1]
    p = xy.reshape(-1, 1, 1, 2)
    x1, y1, x2, y2 = (edges[None, ..., k] for k in range(4))
    px, py = p[..., 0], p[..., 1]
    straddle = (y1 > py) != (y2 > py)
    dy = torch.where(straddle, y2 - y1, torch.ones_like(y2))
    x_cross = x1 + (py - y1) * (x2 - x1) / dy
    crossings = (straddle & (px < x_cross)).sum(-1)  # [P, R]
    return (crossings % 2 == 1).any(-1).reshape(shape)

"""Relational placement (``on:`` / ``in:`` / ``at:``) resolved to world poses; contact checks.

``on: X`` puts the object's bottom on X's top (a tray: its inner floor), ``in: X`` on the
container's inner floor (:func:`srp_kb.scene.shapes.support_area`). The object takes X's
yaw; ``at: [u, v]`` offsets it in X's frame. Objects without ``at`` get the free spot
nearest the centre of X's area (a 1 cm grid, 1 cm clearance from everything already
placed that overlaps its height), so several of them sit side by side, deterministically;
with a random generator (``resolve_placements``) a free spot is drawn uniformly instead.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence

import numpy as np

from srp_kb.scene.catalog import Catalog
from srp_kb.scene.geometry import obb_corners, part_boxes, penetration_depth, rotation
from srp_kb.scene.model import Pose6, SceneObject
from srp_kb.scene.shapes import SupportArea

GRID = 0.01
CLEARANCE = 0.01
WALL_CLEARANCE = 0.002
MAX_PENETRATION = 0.01


class PlacementError(Exception):
    """A placement that cannot be resolved; ``object_id`` names the object."""

    def __init__(self, object_id: str, message: str) -> None:
        super().__init__(message)
        self.object_id = object_id
        self.message = message


def _depths(objects: Sequence[SceneObject]) -> dict[str, int]:
    by_id = {o.id: o for o in objects}
    depth: dict[str, int] = {}

    def walk(oid: str, seen: tuple[str, ...]) -> int:
        if oid in depth:
            return depth[oid]
        spec = by_id[oid].supporter_spec
        if spec is None or spec[1] not in by_id or spec[1] in seen:
            depth[oid] = 0
        else:
            depth[oid] = walk(spec[1], (*seen, oid)) + 1
        return depth[oid]

    for o in objects:
        walk(o.id, ())
    return depth


def _to_frame(pose: Pose6, points: np.ndarray) -> np.ndarray:
    """World points [N, 3] into the frame of ``pose``."""
    return (points - np.asarray(pose[:3])) @ rotation(pose)


def _region(frame: Pose6, area: SupportArea, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned bounds of the space above a support area (up to ``z1``)."""
    (cu, cv), (hu, hv) = area.centre, area.half
    local = np.array([[cu + a * hu, cv + b * hv, z] for a in (-1, 1) for b in (-1, 1)
                      for z in (area.height, z1)])
    world = local @ rotation(frame).T + np.asarray(frame[:3])
    return world.min(axis=0) - 0.05, world.max(axis=0) + 0.05


def _check_at(obj: SceneObject, support: SceneObject, relation: str, area: SupportArea,
              uv: tuple[float, float], half: tuple[float, float], round_: bool) -> None:
    """An explicit ``at`` must keep the object's centre on a top, and all of it in a cavity."""
    du, dv = uv[0] - area.centre[0], uv[1] - area.centre[1]
    tol = 1e-6
    if relation == "on":
        if abs(du) > area.half[0] + tol or abs(dv) > area.half[1] + tol:
            raise PlacementError(obj.id, f"'at' [{uv[0]:g}, {uv[1]:g}] is off '{support.id}' "
                                 f"(its top spans +-{area.half[0]:.3g} x +-{area.half[1]:.3g} m)")
        return
    if area.radius is not None:
        reach = (math.hypot(du, dv) + min(half) if round_
                 else math.hypot(abs(du) + half[0], abs(dv) + half[1]))
        inside = reach <= area.radius + tol
    else:
        inside = abs(du) + half[0] <= area.half[0] + tol and abs(dv) + half[1] <= area.half[1] + tol
    if not inside:
        raise PlacementError(obj.id, f"does not fit in '{support.id}' at [{uv[0]:g}, {uv[1]:g}]")


def _upright(pose: Pose6) -> bool:
    return abs(pose[3]) < 1e-6 and abs(pose[4]) < 1e-6


def _candidates(area_half: float, half: float, centre: float, clearance: float) -> np.ndarray:
    room = area_half - half - clearance
    if room < -1e-9:
        return np.zeros(0)
    room = max(room, 0.0)
    steps = np.arange(0.0, room + 1e-9, GRID)
    return centre + np.unique(np.concatenate([-steps, steps]))


def _obstacle_bounds(placed: Iterable[SceneObject], skip: tuple[str, ...], frame: Pose6,
                     region: tuple[np.ndarray, np.ndarray],
                     catalog: Catalog) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Axis-aligned bounds, in ``frame``, of every part of the placed objects (hollow shapes)."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    for other in placed:
        if other.id in skip:
            continue
        corners = obb_corners(other.pose, other.size)
        if (np.any(corners.min(axis=0) > region[1]) or np.any(corners.max(axis=0) < region[0])):
            continue  # nowhere near the support area
        for centre, axes, half in part_boxes(other.pose, catalog.shape_parts(other.cls, other.size)):
            corners = centre + (signs * half) @ axes.T  # [8, 3]
            local = _to_frame(frame, corners)
            yield local.min(axis=0), local.max(axis=0)


def place_on(obj: SceneObject, size: Sequence[float], support: SceneObject, relation: str,
             at: tuple[float, float] | None, placed: Iterable[SceneObject], catalog: Catalog,
             rng: np.random.Generator | None = None) -> Pose6:
    """The world pose of ``obj`` put ``relation`` ("on" | "in") ``support``.

    :raises PlacementError: when no free spot of the support's area fits the object.
    """
    area = catalog.support_area(support.cls, support.size, relation)
    sp = support.pose
    hx, hy, sz = size[0] / 2, size[1] / 2, size[2]
    if at is not None:
        u, v = float(at[0]), float(at[1])
        _check_at(obj, support, relation, area, (u, v), (hx, hy),
                  catalog.get(obj.cls).shape in ("cylinder", "bowl"))
    else:
        clear = WALL_CLEARANCE if relation == "in" else 0.0
        us = _candidates(area.half[0], hx, area.centre[0], clear)
        vs = _candidates(area.half[1], hy, area.centre[1], clear)
        if us.size == 0 or vs.size == 0:
            raise PlacementError(obj.id, f"does not fit {relation} '{support.id}' "
                                 f"({size[0]:.3g} x {size[1]:.3g} m on {2 * area.half[0]:.3g} x "
                                 f"{2 * area.half[1]:.3g} m)")
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        cand = np.stack([uu.ravel(), vv.ravel()], axis=1)  # [C, 2]
        ok = np.ones(len(cand), dtype=bool)
        if area.radius is not None:
            cu, cv = area.centre
            if catalog.get(obj.cls).shape in ("cylinder", "bowl"):  # round in a round cavity
                reach = np.hypot(cand[:, 0] - cu, cand[:, 1] - cv) + min(hx, hy)
            else:
                reach = np.hypot(np.abs(cand[:, 0] - cu) + hx, np.abs(cand[:, 1] - cv) + hy)
            ok &= reach <= area.radius - WALL_CLEARANCE
            if not ok.any():
                raise PlacementError(obj.id, f"does not fit {relation} '{support.id}' "
                                     f"(inner radius {area.radius:.3g} m)")
        z0, z1 = area.height, area.height + sz
        region = _region(sp, area, z1)
        for lo, hi in _obstacle_bounds(placed, (obj.id, support.id), sp, region, catalog):
            if hi[2] <= z0 + 1e-3 or lo[2] >= z1 - 1e-3:
                continue
            sep_u = (cand[:, 0] + hx + CLEARANCE <= lo[0]) | (cand[:, 0] - hx - CLEARANCE >= hi[0])
            sep_v = (cand[:, 1] + hy + CLEARANCE <= lo[1]) | (cand[:, 1] - hy - CLEARANCE >= hi[1])
            ok &= sep_u | sep_v
        free = cand[ok]
        if len(free) == 0:
            raise PlacementError(obj.id, f"no free spot {relation} '{support.id}'")
        if rng is not None:
            u, v = free[int(rng.integers(len(free)))]
        else:
            d = np.hypot(free[:, 0] - area.centre[0], free[:, 1] - area.centre[1])
            order = np.lexsort((free[:, 1], free[:, 0], np.round(d, 9)))
            u, v = free[order[0]]
    if _upright(sp):
        x, y, z = (rotation(sp) @ np.array([u, v, area.height]) + np.asarray(sp[:3])).tolist()
    else:
        top = float(obb_corners(sp, support.size)[:, 2].max())
        c, s = np.cos(sp[5]), np.sin(sp[5])
        x, y, z = sp[0] + c * u - s * v, sp[1] + s * u + c * v, top
    return (float(x), float(y), float(z), 0.0, 0.0, float(sp[5]))


def resolve_poses(objects: Sequence[SceneObject], catalog: Catalog,
                  rng: np.random.Generator | None = None,
                  randomise: frozenset[str] = frozenset()) -> list[SceneObject]:
    """Every object with a world pose: relational ones placed after their supporters.

    Objects given by ``pose`` keep it; objects in ``randomise`` (and without ``at``) draw
    their spot with ``rng``. Requires supporters to exist and no cycles (checked by the
    loader). :raises PlacementError: for an object that does not fit.
    """
    depth = _depths(objects)
    order = sorted(range(len(objects)), key=lambda i: (
        depth[objects[i].id], objects[i].supporter_spec is not None and objects[i].at is None, i))
    resolved: dict[str, SceneObject] = {}
    for i in order:
        o = objects[i]
        spec = o.supporter_spec
        if spec is None:
            resolved[o.id] = o
            continue
        support = resolved[spec[1]]
        pose = place_on(o, o.size, support, spec[0], o.at, resolved.values(), catalog,
                        rng if o.id in randomise else None)
        resolved[o.id] = o.model_copy(update={"pose": pose})
    return [resolved[o.id] for o in objects]


def interpenetrations(objects: Sequence[SceneObject], catalog: Catalog,
                      limit: float = MAX_PENETRATION) -> list[tuple[str, str, float]]:
    """Pairs whose part geometry overlaps by more than ``limit`` metres: (a, b, depth).

    Parts come from each class's shape, so containers are hollow (an object in a bowl's
    cavity only meets its walls) and resting on a top has zero depth.
    """
    boxes = {o.id: part_boxes(o.pose, catalog.shape_parts(o.cls, o.size)) for o in objects}
    bounds = {}
    for o in objects:
        corners = obb_corners(o.pose, o.size)
        bounds[o.id] = (corners.min(axis=0), corners.max(axis=0))
    found = []
    for i, a in enumerate(objects):
        for b in objects[i + 1:]:
            (la, ha), (lb, hb) = bounds[a.id], bounds[b.id]
            if float((np.minimum(ha, hb) - np.maximum(la, lb)).min()) <= limit:
                continue  # the boxes' world bounds overlap by at most ``limit`` on some axis
            depth = max((penetration_depth(pa, pb) for pa in boxes[a.id] for pb in boxes[b.id]),
                        default=0.0)
            if depth > limit:
                found.append((a.id, b.id, depth))
    return found

"""Where the Fetch stands in a tabletop scene (CONTRACT section 1, ``robot:``).

A given pose is checked: the base (a disc of ``BASE_RADIUS`` about the pose) must not
overlap any body standing within the robot's height by more than the 1 cm a scene file may
hold (:func:`robot_clashes`). Without ``robot:`` the Fetch stands facing the main support
surface (the landmark surface carrying the most objects, then the largest): candidates lie
along each edge of its footprint at standoffs from the edge, facing it squarely; the one
that reaches the most movable objects (horizontal distance from the base within
``reach``), clear of every body by ``clearance``, wins; ties go to the standoff nearest
``preferred_standoff``, then the smaller mean distance to the objects reached, then the
first edge (the table's -x edge in its frame).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from srp_kb.scene.catalog import Catalog, get_catalog
from srp_kb.scene.geometry import footprint, z_range
from srp_kb.scene.model import SceneObject

#: the Fetch base cylinder (fetch.urdf base_link: radius 0.28 m)
BASE_RADIUS = 0.28
#: bodies whose bottom lies below this height can hit the robot (torso and head)
ROBOT_HEIGHT = 1.2
#: what a given pose may overlap a body by (the interpenetration a scene file may hold)
OVERLAP_TOL = 0.01


@dataclass(frozen=True)
class RobotPoseConfig:
    """Settings of the default stand (m)."""

    standoffs: tuple[float, ...] = (0.36, 0.40, 0.45, 0.50, 0.55, 0.60)
    preferred_standoff: float = 0.45
    reach: float = 0.85
    clearance: float = 0.05
    along_step: float = 0.05


def _blocking(objects: Sequence[SceneObject]) -> list[tuple[str, shapely.Polygon]]:
    """(id, footprint) of every body low enough to meet the robot."""
    out = []
    for o in objects:
        if z_range(o.pose, o.size)[0] < ROBOT_HEIGHT:
            out.append((o.id, footprint(o.pose, o.size)))
    return out


def robot_clashes(robot: Sequence[float], objects: Sequence[SceneObject]) -> list[tuple[str, float]]:
    """(id, overlap in m) of every body the base at ``robot`` (x, y, yaw) overlaps by more
    than ``OVERLAP_TOL``."""
    base = shapely.Point(float(robot[0]), float(robot[1]))
    out = []
    for oid, fp in _blocking(objects):
        if fp.contains(base):
            depth = BASE_RADIUS + fp.exterior.distance(base)
        else:
            depth = BASE_RADIUS - fp.distance(base)
        if depth > OVERLAP_TOL:
            out.append((oid, depth))
    return out


def main_surface(objects: Sequence[SceneObject], catalog: Catalog | None = None) -> SceneObject | None:
    """The landmark surface carrying the most objects (transitively), then the largest."""
    catalog = catalog or get_catalog()
    by_id = {o.id: o for o in objects}
    surfaces = [o for o in objects if o.cls in catalog and catalog.get(o.cls).is_landmark
                and catalog.get(o.cls).role == "surface"]
    if not surfaces:
        return None

    def root(o: SceneObject) -> str:
        seen, cur = set(), o
        while cur.supporter_spec is not None and cur.supporter_spec[1] in by_id and cur.id not in seen:
            seen.add(cur.id)
            cur = by_id[cur.supporter_spec[1]]
        return cur.id

    counts = {s.id: 0 for s in surfaces}
    prints = {s.id: footprint(s.pose, s.size) for s in surfaces}
    for o in objects:
        if o.id in counts:
            continue
        r = root(o)
        if r in counts and r != o.id:
            counts[r] += 1
            continue
        centre = shapely.Point(o.pose[0], o.pose[1])
        for sid, fp in prints.items():   # placed by pose: the surface under its centre
            if fp.contains(centre) and o.pose[2] >= z_range(by_id[sid].pose, by_id[sid].size)[1] - 0.05:
                counts[sid] += 1
                break
    return max(surfaces, key=lambda s: (counts[s.id], s.size[0] * s.size[1], s.id))


def default_robot_pose(objects: Sequence[SceneObject], config: RobotPoseConfig = RobotPoseConfig(),
                       catalog: Catalog | None = None) -> tuple[float, float, float] | None:
    """The stand of the module docstring; None when the scene has no landmark surface or
    no candidate is clear."""
    catalog = catalog or get_catalog()
    surface = main_surface(objects, catalog)
    if surface is None:
        return None
    cx, cy, yaw = surface.pose[0], surface.pose[1], surface.pose[5]
    hx, hy = surface.size[0] / 2, surface.size[1] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    cands = []   # x, y, yaw, standoff, edge index
    for edge, (nx, ny, half_along) in enumerate(((-1, 0, hy), (1, 0, hy), (0, -1, hx), (0, 1, hx))):
        extent = hx if nx else hy
        along = np.arange(-half_along, half_along + 1e-9, config.along_step)
        for d in config.standoffs:
            for t in along:
                lx = nx * (extent + d) + (0 if nx else t)
                ly = ny * (extent + d) + (t if nx else 0)
                wx, wy = cx + c * lx - s * ly, cy + s * lx + c * ly
                facing = math.atan2(-(s * nx + c * ny), -(c * nx - s * ny))
                cands.append((wx, wy, facing, d, edge))
    arr = np.array(cands)                                            # [C, 5]
    pts = shapely.points(arr[:, :2])
    free = np.ones(len(arr), dtype=bool)
    for _, fp in _blocking(objects):
        free &= shapely.distance(pts, fp) >= BASE_RADIUS + config.clearance
    if not free.any():
        return None
    movable = [o for o in objects if not (o.cls in catalog and catalog.get(o.cls).is_landmark)]
    if movable:
        xy = np.array([[o.pose[0], o.pose[1]] for o in movable])  # [M, 2]
        dist = np.linalg.norm(arr[:, None, :2] - xy[None, :, :], axis=2)  # [C, M]
        within = dist <= config.reach
        count = within.sum(axis=1)
        mean = np.where(count > 0, (dist * within).sum(axis=1) / np.maximum(count, 1), np.inf)
    else:
        count = np.zeros(len(arr))
        mean = np.zeros(len(arr))
    order = np.lexsort((arr[:, 4], np.round(mean, 4), np.abs(arr[:, 3] - config.preferred_standoff),
                        -count))
    best = next(i for i in order if free[i])
    return float(arr[best, 0]), float(arr[best, 1]), float(math.remainder(arr[best, 2], 2 * math.pi))

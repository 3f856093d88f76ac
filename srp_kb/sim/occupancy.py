"""A 2-D occupancy grid of a world, inflated by the robot radius, and A* over it.

Obstacles are the scene's walls (segments thickened to ``wall_thickness``) and the
footprints of everything standing on the floor (the bottom within ``floor_tolerance`` of
z = 0: furniture, boxes on the floor), from the world's ground-truth object states. The
grid is 0.05 m by default; a cell is free for the robot when every point in it is at least
``robot_radius`` (0.30 m, the Fetch costmap's) from every obstacle (a Euclidean distance
transform to the occupied cells, less a cell diagonal for the discretisation). A* is 8-connected with the octile heuristic and no corner cutting;
a connectivity check first makes an unreachable goal a quick ``None``.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from scipy import ndimage
from scipy.spatial.transform import Rotation
from shapely.geometry import LineString, MultiPoint, Polygon

Point = tuple[float, float]

_SQRT2 = math.sqrt(2.0)
_MOVES = ((0, 1, 1.0), (1, 0, 1.0), (0, -1, 1.0), (-1, 0, 1.0),
          (1, 1, _SQRT2), (1, -1, _SQRT2), (-1, 1, _SQRT2), (-1, -1, _SQRT2))


def footprint_polygon(pose: Sequence[float], size: Sequence[float]) -> Polygon:
    """The xy convex hull of an oriented box (frame at the bottom-face centre)."""
    sx, sy, sz = (float(s) for s in size)
    corners = np.array([[x * sx, y * sy, z * sz] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 1.0)])
    R = Rotation.from_euler("xyz", pose[3:6]).as_matrix()
    xy = (corners @ R.T + np.asarray(pose[:3], dtype=float))[:, :2]
    return MultiPoint([tuple(q) for q in xy]).convex_hull


def bottom_z(pose: Sequence[float], size: Sequence[float]) -> float:
    sx, sy, sz = (float(s) for s in size)
    corners = np.array([[x * sx, y * sy, z * sz] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 1.0)])
    R = Rotation.from_euler("xyz", pose[3:6]).as_matrix()
    return float((corners @ R.T)[:, 2].min() + pose[2])


@dataclass(frozen=True)
class GridConfig:
    resolution: float = 0.05
    robot_radius: float = 0.30
    wall_thickness: float = 0.10
    floor_tolerance: float = 0.05
    #: free space kept around the obstacles' extent
    margin: float = 3.0


class OccupancyGrid:
    """``occupied`` [H, W] bool (raw obstacles), ``free_mask`` [H, W] bool (the robot centre
    may be there); cell (row i, col j) has its centre at ``(x0 + (j + 0.5) r, y0 + (i + 0.5) r)``."""

    def __init__(self, occupied: np.ndarray, origin: Point, resolution: float, robot_radius: float,
                 obstacles: Sequence[Polygon] = ()) -> None:
        self.occupied = np.asarray(occupied, dtype=bool)
        self.origin = (float(origin[0]), float(origin[1]))
        self.resolution = float(resolution)
        self.robot_radius = float(robot_radius)
        self.obstacles = list(obstacles)
        clearance = ndimage.distance_transform_edt(~self.occupied) * self.resolution
        self.clearance: np.ndarray = clearance
        # a point of a free cell is then at least robot_radius from every obstacle point: a
        # point is within half a cell diagonal h of its cell centre, an obstacle point within h
        # of an occupied cell centre, so the true gap is at least clearance - 2 h
        self.free_mask: np.ndarray = clearance > self.robot_radius + _SQRT2 * self.resolution
        # 4-connected regions: A* takes no diagonal past a blocked corner, so what it reaches is
        # exactly the 4-connected region of the start
        self._labels, _ = ndimage.label(self.free_mask)

    # -- construction ------------------------------------------------------------------
    @classmethod
    def from_obstacles(cls, obstacles: Iterable[Polygon], config: GridConfig = GridConfig(),
                       extra_points: Iterable[Point] = ()) -> OccupancyGrid:
        """Rasterise polygons (a cell is occupied when any part of it may touch one)."""
        polys = [p for p in obstacles if not p.is_empty]
        pts = [q for p in polys for q in p.exterior.coords] + [tuple(q) for q in extra_points]
        if not pts:
            pts = [(0.0, 0.0)]
        arr = np.asarray(pts, dtype=float)
        r = config.resolution
        lo = np.floor((arr.min(axis=0) - config.margin) / r) * r
        hi = np.ceil((arr.max(axis=0) + config.margin) / r) * r
        W, H = int(round((hi[0] - lo[0]) / r)), int(round((hi[1] - lo[1]) / r))
        xs = lo[0] + (np.arange(W) + 0.5) * r
        ys = lo[1] + (np.arange(H) + 0.5) * r
        gx, gy = np.meshgrid(xs, ys)
        occ = np.zeros((H, W), dtype=bool)
        half_diag = 0.5 * r * _SQRT2
        for poly in polys:
            occ |= shapely.contains_xy(poly.buffer(half_diag), gx, gy)
        return cls(occ, (float(lo[0]), float(lo[1])), r, config.robot_radius, polys)

    @classmethod
    def from_world(cls, world: Any, resolution: float = 0.05, robot_radius: float = 0.30,
                   config: GridConfig | None = None) -> OccupancyGrid:
        """Walls of ``world.scene`` and footprints of the floor-standing ground-truth objects."""
        cfg = config or GridConfig(resolution=resolution, robot_radius=robot_radius)
        x, y, _ = world.robot.base_pose()
        boxes = [(st.pose, st.size) for st in world.object_states()]
        return cls.from_boxes(world.scene, boxes, cfg, [(float(x), float(y))])

    @classmethod
    def from_boxes(cls, scene: Any, boxes: Iterable[tuple[Sequence[float], Sequence[float]]],
                   config: GridConfig = GridConfig(), extra_points: Iterable[Point] = ()) -> OccupancyGrid:
        """Walls of ``scene`` and the footprints of the floor-standing (pose, size) ``boxes``
        (the map a search and its navigator share: :func:`srp_kb.tasks.search_setup.free_space_grid`)."""
        cfg = config
        obstacles: list[Polygon] = [
            LineString([tuple(w.start), tuple(w.end)]).buffer(cfg.wall_thickness / 2.0, cap_style="square")
            for w in scene.walls
        ]
        for pose, size in boxes:
            if bottom_z(pose, size) <= cfg.floor_tolerance:
                obstacles.append(footprint_polygon(pose, size))
        extra: list[Point] = [tuple(q) for room in scene.rooms for q in room.polygon]
        extra += [tuple(q) for q in extra_points]
        return cls.from_obstacles(obstacles, cfg, extra)

    @property
    def labels(self) -> np.ndarray:
        """Connected free regions ``[H, W]`` int (0: not free; 4-connected = what A* reaches)."""
        return self._labels

    # -- queries ---------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) of the grid, for drawing."""
        H, W = self.shape
        x0, y0 = self.origin
        return (x0, x0 + W * self.resolution, y0, y0 + H * self.resolution)

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of a point; may lie outside the grid."""
        return (int(math.floor((y - self.origin[1]) / self.resolution)),
                int(math.floor((x - self.origin[0]) / self.resolution)))

    def centre(self, i: int, j: int) -> Point:
        return (self.origin[0] + (j + 0.5) * self.resolution, self.origin[1] + (i + 0.5) * self.resolution)

    def inside(self, i: int, j: int) -> bool:
        H, W = self.shape
        return 0 <= i < H and 0 <= j < W

    def free_xy(self, xy: np.ndarray) -> np.ndarray:
        """Free flags [N] for points [N, 2] (outside the grid is not free)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        j = np.floor((xy[:, 0] - self.origin[0]) / self.resolution).astype(int)
        i = np.floor((xy[:, 1] - self.origin[1]) / self.resolution).astype(int)
        H, W = self.shape
        ok = (i >= 0) & (i < H) & (j >= 0) & (j < W)
        out = np.zeros(len(xy), dtype=bool)
        out[ok] = self.free_mask[i[ok], j[ok]]
        return out

    def free(self, x: float, y: float) -> bool:
        """Whether the robot centre may stand at (x, y)."""
        return bool(self.free_xy(np.array([[x, y]]))[0])

    def line_free(self, a: Point, b: Point) -> bool:
        """Whether every point of the segment a-b is free (sampled at a quarter cell)."""
        n = max(2, int(math.ceil(math.dist(a, b) / (0.25 * self.resolution))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts = np.asarray(a, dtype=float) * (1 - t) + np.asarray(b, dtype=float) * t
        return bool(self.free_xy(pts).all())

    def nearest_free(self, x: float, y: float, max_dist: float = 1.0) -> Point | None:
        """The centre of the free cell nearest (x, y) within ``max_dist``, or None."""
        i, j = self.cell(x, y)
        k = int(math.ceil(max_dist / self.resolution))
        H, W = self.shape
        i0, i1, j0, j1 = max(0, i - k), min(H, i + k + 1), max(0, j - k), min(W, j + k + 1)
        if i0 >= i1 or j0 >= j1:
            return None
        sub = self.free_mask[i0:i1, j0:j1]
        ii, jj = np.nonzero(sub)
        if len(ii) == 0:
            return None
        cx = self.origin[0] + (jj + j0 + 0.5) * self.resolution
        cy = self.origin[1] + (ii + i0 + 0.5) * self.resolution
        d = np.hypot(cx - x, cy - y)
        best = int(np.argmin(d))
        return None if d[best] > max_dist else (float(cx[best]), float(cy[best]))

    def reachable(self, a: Point, b: Point) -> bool:
        """Whether free cells a and b lie in one connected free region."""
        ia, ib = self.cell(*a), self.cell(*b)
        if not (self.inside(*ia) and self.inside(*ib)):
            return False
        la, lb = self._labels[ia], self._labels[ib]
        return bool(la and la == lb)

    # -- A* ----------------------------------------------------------------------------------
    def astar(self, start_xy: Point, goal_xy: Point, max_expansions: int | None = None) -> list[Point] | None:
        """Cell-centre waypoints from start to goal (start and goal themselves at the ends),
        or None when the goal is not free, not connected, or the search budget runs out."""
        si, gi = self.cell(*start_xy), self.cell(*goal_xy)
        if not (self.inside(*si) and self.inside(*gi)) or not self.free_mask[si] or not self.free_mask[gi]:
            return None
        if not self.reachable(start_xy, goal_xy):
            return None
        H, W = self.shape
        free = self.free_mask
        budget = max_expansions if max_expansions is not None else int(free.sum()) + 1
        g = np.full(H * W, np.inf)
        parent = np.full(H * W, -1, dtype=np.int64)
        closed = np.zeros(H * W, dtype=bool)
        s, t = si[0] * W + si[1], gi[0] * W + gi[1]
        ti, tj = gi
        g[s] = 0.0
        heap: list[tuple[float, float, int]] = [(0.0, 0.0, s)]
        expanded = 0
        while heap:
            _, gc, c = heapq.heappop(heap)
            if closed[c]:
                continue
            closed[c] = True
            if c == t:
                break
            expanded += 1
            if expanded > budget:
                return None
            ci, cj = divmod(c, W)
            for di, dj, cost in _MOVES:
                ni, nj = ci + di, cj + dj
                if not (0 <= ni < H and 0 <= nj < W) or not free[ni, nj]:
                    continue
                if di and dj and not (free[ci + di, cj] and free[ci, cj + dj]):
                    continue  # no corner cutting
                n = ni * W + nj
                ng = gc + cost
                if ng < g[n]:
                    g[n] = ng
                    parent[n] = c
                    dx, dy = abs(ni - ti), abs(nj - tj)
                    h = (dx + dy) + (_SQRT2 - 2.0) * min(dx, dy)
                    heapq.heappush(heap, (ng + h, ng, n))
        if not closed[t]:
            return None
        cells = [t]
        while cells[-1] != s:
            cells.append(int(parent[cells[-1]]))
        cells.reverse()
        path = [self.centre(*divmod(c, W)) for c in cells]
        path[0] = (float(start_xy[0]), float(start_xy[1]))
        path[-1] = (float(goal_xy[0]), float(goal_xy[1]))
        return path

    def smooth(self, path: Sequence[Point]) -> list[Point]:
        """Fewer waypoints: from each, go straight as far along the path as stays in free sight."""
        if len(path) <= 2:
            return list(path)
        out = [path[0]]
        k = 0
        while k < len(path) - 1:
            m = k + 1
            while m + 1 < len(path) and self.line_free(path[k], path[m + 1]):
                m += 1
            out.append(path[m])
            k = m
        return out


def path_length(path: Sequence[Point] | None) -> float:
    """Sum of the segment lengths of a waypoint list (0 for None or a single point)."""
    if not path or len(path) < 2:
        return 0.0
    a = np.asarray(path, dtype=float)
    return float(np.hypot(*np.diff(a, axis=0).T).sum())

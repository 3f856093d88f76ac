"""The metric map object search runs on: occupancy, walls, rooms, visibility, travel distances.

The seed (5.6.1) assumes an occupancy-grid map of the environment and recognised room types.
:class:`SearchMap` holds them as torch tensors: ``occupied`` (walls and furniture inflated by
the robot radius: where the base may not stand), ``walls`` (what blocks the camera's view) and
``room`` (the room index of each cell, -1 outside). :meth:`SearchMap.visible` is the effective
observation region E of eq. 5.2 for many points at once (frustum, range, a ray march through
the wall grid); :meth:`SearchMap.distance_field` gives d_nav to every cell from one start
(8-connected Dijkstra on the free cells: the same distances A* finds goal by goal).

Free space: a search shares one free-space model with the navigator (:class:`FreeSpace`, the
navigator's occupancy grid: its cells, resolution and robot-radius inflation, and its connected
regions). Once attached (:meth:`SearchMap.with_free_space`), :meth:`free`,
:meth:`nearest_free`, :meth:`distance_field` and :meth:`lookup` all answer on that grid, so a
view pose the search may choose is exactly a pose the navigator can reach.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra


def grid_cells(xy: torch.Tensor, origin: tuple[float, float], resolution: float,
               shape: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Row, column (clamped) and an in-bounds mask of points ``xy`` ``[..., 2]`` on a grid whose
    cell (0, 0) has its lower-left corner at ``origin``."""
    h, w = shape
    c = torch.floor((xy[..., 0] - origin[0]) / resolution).long()
    r = torch.floor((xy[..., 1] - origin[1]) / resolution).long()
    ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
    return r.clamp(0, h - 1), c.clamp(0, w - 1), ok


@dataclass(frozen=True)
class MapRoom:
    id: str
    cls: str
    polygon: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class MapObstacle:
    """A footprint the base cannot enter: centre xy, size xy, yaw."""

    xy: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0


def _points_in_polygon(px: np.ndarray, py: np.ndarray, poly: Sequence[tuple[float, float]]) -> np.ndarray:
    """Even-odd rule, vectorised over points."""
    inside = np.zeros(px.shape, dtype=bool)
    n = len(poly)
    for a in range(n):
        x1, y1 = poly[a]
        x2, y2 = poly[(a + 1) % n]
        cond = (y1 > py) != (y2 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xin = (x2 - x1) * (py - y1) / (y2 - y1 + 1e-12) + x1
        inside ^= cond & (px < xin)
    return inside


def _segment_distance(px: np.ndarray, py: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> np.ndarray:
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / max(length2, 1e-12), 0.0, 1.0)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


@dataclass(frozen=True)
class FreeSpace:
    """The navigator's free space: ``free`` bool ``[H', W']`` (the robot centre may stand in the
    cell), connected-region ``labels`` ``[H', W']`` (0 = not free), cell (r, c) centred at
    origin + res * (c + .5, r + .5)."""

    origin: tuple[float, float]
    resolution: float
    free: np.ndarray
    labels: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.free.shape)  # type: ignore[return-value]

    def cells(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Row, column and an in-bounds mask of points ``xy`` ``[..., 2]``."""
        return grid_cells(xy, self.origin, self.resolution, self.shape)

    def centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return np.stack([self.origin[0] + self.resolution * (cols + 0.5),
                         self.origin[1] + self.resolution * (rows + 0.5)], axis=-1)


#: d_nav is exact up to this many metres (a bounded Dijkstra); beyond, the straight-line
#: distance (at least this) stands in: U_DS's arctan(sigma d) has plateaued there (5.5.2)
NAV_EXACT_M = 6.0


@dataclass
class SearchMap:
    """Grids over the world's bounding box; cell (r, c) has centre origin + res * (c + .5, r + .5)."""

    origin: tuple[float, float]
    resolution: float
    occupied: torch.Tensor  # bool [H, W]
    walls: torch.Tensor  # bool [H, W]
    room: torch.Tensor  # long [H, W]
    rooms: tuple[MapRoom, ...]
    _graph: object | None = field(default=None, repr=False)
    #: the wall segments ``[W, 4]`` (ax, ay, bx, by), extended by the wall cells' reach, and the
    #: cells' half width: the depth profiles of :class:`models.slim_views.ViewBank`
    segments: torch.Tensor | None = field(default=None, repr=False)
    wall_half: float = 0.075
    #: the navigator's free space, once attached (see :meth:`with_free_space`)
    nav: FreeSpace | None = field(default=None, repr=False)
    _nav_graph: object | None = field(default=None, repr=False)
    _nav_room_ok: torch.Tensor | None = field(default=None, repr=False)

    def with_free_space(self, nav: FreeSpace) -> SearchMap:
        """This map with the navigator's free space attached (a copy; grids shared)."""
        out = SearchMap(self.origin, self.resolution, self.occupied, self.walls, self.room, self.rooms,
                        segments=self.segments, wall_half=self.wall_half, nav=nav)
        # free for a view pose: free for the base and inside a room
        rr, cc = np.nonzero(nav.free)
        ok = np.zeros(nav.shape, dtype=bool)
        inside = self.room_of(torch.from_numpy(nav.centres(rr, cc)).float()).numpy() >= 0
        ok[rr[inside], cc[inside]] = True
        out._nav_room_ok = torch.from_numpy(ok)
        return out

    @classmethod
    def build(
        cls,
        rooms: Sequence[MapRoom],
        walls: Sequence[tuple[tuple[float, float], tuple[float, float]]],
        obstacles: Sequence[MapObstacle] = (),
        resolution: float = 0.1,
        robot_radius: float = 0.3,
        wall_thickness: float = 0.1,
    ) -> SearchMap:
        pts = [p for r in rooms for p in r.polygon] + [p for w in walls for p in w]
        if not pts:
            raise ValueError("a search map needs rooms or walls")
        arr = np.asarray(pts, dtype=float)
        lo = arr.min(0) - 0.5
        hi = arr.max(0) + 0.5
        w = int(math.ceil((hi[0] - lo[0]) / resolution))
        h = int(math.ceil((hi[1] - lo[1]) / resolution))
        cx = lo[0] + resolution * (np.arange(w) + 0.5)
        cy = lo[1] + resolution * (np.arange(h) + 0.5)
        px, py = np.meshgrid(cx, cy)
        room = np.full((h, w), -1, dtype=np.int64)
        for k, r in enumerate(rooms):
            room[_points_in_polygon(px, py, r.polygon) & (room < 0)] = k
        wall_d = np.full((h, w), np.inf)
        for a, b in walls:
            wall_d = np.minimum(wall_d, _segment_distance(px, py, tuple(a), tuple(b)))
        wall = wall_d <= max(wall_thickness / 2, resolution * 0.75)
        occ = (wall_d <= wall_thickness / 2 + robot_radius) | (room < 0)
        for ob in obstacles:
            c, s = math.cos(ob.yaw), math.sin(ob.yaw)
            lx = (px - ob.xy[0]) * c + (py - ob.xy[1]) * s
            ly = -(px - ob.xy[0]) * s + (py - ob.xy[1]) * c
            ex = np.maximum(np.abs(lx) - ob.size[0] / 2, 0.0)
            ey = np.maximum(np.abs(ly) - ob.size[1] / 2, 0.0)
            occ |= np.hypot(ex, ey) <= robot_radius
        segs = torch.tensor([[a[0], a[1], b[0], b[1]] for a, b in walls], dtype=torch.float32).reshape(-1, 4)
        reach = max(wall_thickness / 2, resolution * 0.75) + resolution / 4
        along = segs[:, 2:] - segs[:, :2]
        along = along / torch.linalg.vector_norm(along, dim=1, keepdim=True).clamp_min(1e-9) * reach
        segs = torch.cat([segs[:, :2] - along, segs[:, 2:] + along], dim=1)
        return cls(
            (float(lo[0]), float(lo[1])), resolution, torch.from_numpy(occ), torch.from_numpy(wall),
            torch.from_numpy(room), tuple(rooms), segments=segs,
            wall_half=max(wall_thickness / 2, resolution * 0.75),
        )

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.occupied.shape)  # type: ignore[return-value]

    def cells(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Row, column and an in-bounds mask of points ``xy`` ``[..., 2]``."""
        return grid_cells(xy, self.origin, self.resolution, self.shape)

    def cell_centres(self, rows: torch.Tensor, cols: torch.Tensor) -> torch.Tensor:
        x = self.origin[0] + self.resolution * (cols.to(torch.float32) + 0.5)
        y = self.origin[1] + self.resolution * (rows.to(torch.float32) + 0.5)
        return torch.stack([x, y], dim=-1)

    def free(self, xy: torch.Tensor) -> torch.Tensor:
        """Whether the base may stand at ``xy`` ``[..., 2]`` -> bool ``[...]`` (on the navigator's
        grid once attached: free there and inside a room)."""
        if self.nav is not None:
            r, c, ok = self.nav.cells(xy)
            return ok & self._nav_room_ok[r, c]
        r, c, ok = self.cells(xy)
        return ok & ~self.occupied[r, c]

    def room_of(self, xy: torch.Tensor) -> torch.Tensor:
        """Room index of points ``[..., 2]`` (-1 outside every room)."""
        r, c, ok = self.cells(xy)
        return torch.where(ok, self.room[r, c], torch.full_like(r, -1))

    def visible(
        self, cam_xy: torch.Tensor, cam_yaw: float, hfov: float, points: torch.Tensor, max_range: torch.Tensor
    ) -> torch.Tensor:
        """The effective observation region E of eq. 5.2, for ``points`` ``[K, 2]`` -> bool ``[K]``.

        A point is in E when it lies within ``max_range`` ``[K]`` (or a scalar) of the camera,
        inside the horizontal field of view ``hfov`` (radians) around ``cam_yaw``, and no wall
        cell lies on the ray between (a ray march at half a cell).
        """
        d = points - cam_xy.reshape(1, 2)
        dist = d.norm(dim=-1)
        bearing = torch.atan2(d[:, 1], d[:, 0])
        off = torch.remainder(bearing - cam_yaw + math.pi, 2 * math.pi) - math.pi
        inside = (dist <= max_range) & (off.abs() <= hfov / 2)
        sel = torch.nonzero(inside, as_tuple=True)[0]
        if sel.numel() == 0:
            return inside
        ds, dist_s = d[sel], dist[sel]
        steps = int(math.ceil(float(dist_s.max()) / (self.resolution * 0.5))) + 1
        t = torch.linspace(0.0, 1.0, steps).reshape(1, steps, 1)
        # stop short of the point itself (an object stands against a wall)
        t = t * (1.0 - (0.2 / dist_s.clamp_min(0.2))).reshape(-1, 1, 1)
        ray = cam_xy.reshape(1, 1, 2) + t * ds.reshape(-1, 1, 2)
        r, c, ok = self.cells(ray)
        blocked = (self.walls[r, c] & ok).any(dim=1)
        out = inside.clone()
        out[sel] = ~blocked
        return out

    def _grid_graph(self) -> object:
        if self.nav is not None:
            if self._nav_graph is None:
                self._nav_graph = _graph_of(self.nav.free, self.nav.resolution, no_corner_cutting=True)
            return self._nav_graph
        if self._graph is None:
            self._graph = _graph_of(~self.occupied.numpy(), self.resolution)
        return self._graph

    def nearest_free(self, xy: tuple[float, float]) -> tuple[float, float]:
        """The free cell centre nearest ``xy`` (the robot may start inside the inflation)."""
        p = torch.tensor(xy, dtype=torch.float32)
        if bool(self.free(p.reshape(1, 2))[0]):
            return float(p[0]), float(p[1])
        if self.nav is not None:
            rr, cc = np.nonzero(self.nav.free)
            cen = self.nav.centres(rr, cc)
            k = int(np.argmin(np.hypot(cen[:, 0] - xy[0], cen[:, 1] - xy[1])))
            return float(cen[k, 0]), float(cen[k, 1])
        rows, cols = torch.nonzero(~self.occupied, as_tuple=True)
        centres = self.cell_centres(rows, cols)
        k = int((centres - p).norm(dim=-1).argmin())
        return float(centres[k, 0]), float(centres[k, 1])

    def distance_field(self, start_xy: tuple[float, float], exact: bool = False) -> torch.Tensor:
        """Shortest 8-connected travel distance from ``start_xy`` to every cell (inf: unreachable).

        On the navigator's grid once attached (``[H', W']``): exact within :data:`NAV_EXACT_M`
        (all of it with ``exact``), beyond that the straight-line distance (at least
        NAV_EXACT_M) for the cells of the start's connected region, inf for the others.
        """
        sx, sy = self.nearest_free(start_xy)
        if self.nav is None:
            h, w = self.shape
            r, c, _ = self.cells(torch.tensor([[sx, sy]]))
            start = int(r[0]) * w + int(c[0])
            dist = dijkstra(self._grid_graph(), indices=start, directed=True)
            return torch.from_numpy(dist.reshape(h, w)).to(torch.float32)
        nav = self.nav
        h, w = nav.shape
        r, c, _ = nav.cells(torch.tensor([[sx, sy]]))
        limit = np.inf if exact else NAV_EXACT_M
        # the navigator's graph (no corner cutting) searched by one compiled kernel: scipy's
        # dijkstra on the same graph gives the same field in ~10x the time
        from models.search_kernels import grid_dijkstra

        dist = grid_dijkstra(np.ascontiguousarray(nav.free, dtype=np.bool_), float(nav.resolution),
                             int(r[0]), int(c[0]), float(limit), False)
        if not exact:
            from models.search_kernels import far_fill

            far_fill(dist, np.ascontiguousarray(nav.labels), int(nav.labels[int(r[0]), int(c[0])]),
                     float(nav.origin[0]), float(nav.origin[1]), float(nav.resolution), float(sx), float(sy),
                     float(NAV_EXACT_M))
        return torch.from_numpy(dist.astype(np.float32))

    def lookup(self, field_: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
        """Values of a grid at points ``[..., 2]`` (inf outside the map): this map's ``[H, W]``
        grids, or the attached free space's ``[H', W']`` (a distance field)."""
        if self.nav is not None and tuple(field_.shape) == self.nav.shape:
            r, c, ok = self.nav.cells(xy)
        else:
            r, c, ok = self.cells(xy)
        return torch.where(ok, field_[r, c], torch.full(r.shape, float("inf")))

    def reachable_cells(self, start_xy: tuple[float, float]) -> np.ndarray:
        """Cell centres ``[K, 2]`` of the free space a base at ``start_xy`` can reach (inside rooms)."""
        assert self.nav is not None, "attach the navigator's free space first"
        sx, sy = self.nearest_free(start_xy)
        r, c, _ = self.nav.cells(torch.tensor([[sx, sy]]))
        label = self.nav.labels[int(r[0]), int(c[0])]
        rr, cc = np.nonzero((self.nav.labels == label) & self._nav_room_ok.numpy() & (label > 0))
        return self.nav.centres(rr, cc)

    def lattice_cells(self, spacing_m: float) -> np.ndarray:
        """Centres ``[K, 2]`` of the navigator's free cells inside rooms on a lattice of ``spacing_m``."""
        assert self.nav is not None, "attach the navigator's free space first"
        step = max(1, int(round(spacing_m / self.nav.resolution)))
        ok = (self.nav.labels > 0) & self._nav_room_ok.numpy()
        ok[np.arange(ok.shape[0]) % step != 0, :] = False
        ok[:, np.arange(ok.shape[1]) % step != 0] = False
        rr, cc = np.nonzero(ok)
        return self.nav.centres(rr, cc)

    def sample_in_rooms(self, n: int, room_weights: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """``n`` points ``[n, 2]`` uniform within rooms, room k chosen with weight ``room_weights[k]``.

        Points may fall on furniture (objects sit on it); wall cells are excluded.
        """
        flat_room = self.room.reshape(-1)
        ok = (flat_room >= 0) & ~self.walls.reshape(-1)
        area = torch.bincount(flat_room[ok], minlength=len(self.rooms)).to(torch.float32)
        per_cell = torch.zeros(flat_room.shape[0])
        wr = room_weights.to(torch.float32) / area.clamp_min(1.0)
        per_cell[ok] = wr[flat_room[ok]]
        if float(per_cell.sum()) <= 0:
            per_cell[ok] = 1.0
        idx = torch.multinomial(per_cell, n, replacement=True, generator=gen)
        w = self.shape[1]
        centres = self.cell_centres(idx // w, idx % w)
        jitter = (torch.rand(n, 2, generator=gen) - 0.5) * self.resolution
        return centres + jitter


def _graph_of(free: np.ndarray, resolution: float, no_corner_cutting: bool = False) -> object:
    """The 8-connected graph of the free cells of a grid (CSR, edge = step length); with
    ``no_corner_cutting`` a diagonal edge only where both side cells are free (the navigator's A*)."""
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = free[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)]
        b = free[max(0, dr) : h + min(0, dr) or None, max(0, dc) : w + min(0, dc) or None]
        both = a & b
        if dr and dc and no_corner_cutting:  # a diagonal step needs both side cells free (as A*)
            r0, c0 = max(0, -dr), max(0, -dc)
            rows_a = np.arange(r0, h - max(0, dr))[:, None]
            cols_a = np.arange(c0, w - max(0, dc))[None, :]
            both &= free[rows_a + dr, cols_a] & free[rows_a, cols_a + dc]
        ia = idx[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)][both]
        ib = idx[max(0, dr) : h + min(0, dr) or None, max(0, dc) : w + min(0, dc) or None][both]
        cost = resolution * math.hypot(dr, dc)
        rows += [ia, ib]
        cols += [ib, ia]
        vals += [np.full(ia.shape, cost), np.full(ib.shape, cost)]
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)).tocsr()

"""Goals of the search loop (seed 5.5.1): failed goals, snapping a goal to a reachable pose.

The view pose optimisation of 5.5.1 asks for a collision-free camera pose (c(tau) > 0) from
which the component mean lies in E. The search loop keeps that on the navigator's own free
space (:class:`models.search_map.FreeSpace`); when a goal still cannot be reached (the base
fails on the way), :func:`snap_goal` moves it to the nearest pose of the robot's connected
free region from which the aim point is still in E (in range, in view, no wall between), and
:class:`FailedGoals` remembers every goal that failed so that no view near it is proposed
again.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from models.search_map import SearchMap
from models.search_views import visible_pairs
from models.slim_types import SeenDetection, SlimObservation


class FailedGoals:
    """Goals the base failed to reach; a pose within ``radius`` of one is never proposed again."""

    def __init__(self, radius: float = 0.15) -> None:
        self.radius = radius
        self._xy = torch.zeros(0, 2)

    def __len__(self) -> int:
        return int(self._xy.shape[0])

    def add(self, xy: torch.Tensor | tuple[float, float]) -> None:
        p = torch.as_tensor(xy, dtype=torch.float32).reshape(1, 2)
        self._xy = torch.cat([self._xy, p])

    def near(self, xy: torch.Tensor) -> torch.Tensor:
        """bool ``[C]``: which poses ``xy`` ``[C, 2]`` lie within ``radius`` of a failed goal."""
        if self._xy.shape[0] == 0 or xy.shape[0] == 0:
            return torch.zeros(xy.shape[0], dtype=torch.bool)
        # a hair beyond the radius: float32 distances must not let a goal at the edge back in
        return (torch.cdist(xy.to(torch.float32), self._xy) <= self.radius + 1e-3).any(1)

    @property
    def goals(self) -> torch.Tensor:
        return self._xy.clone()


def snap_goal(
    smap: SearchMap,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    aim_xy: tuple[float, float],
    range_m: float,
    hfov: float = math.radians(60.0),
    failed: FailedGoals | None = None,
    max_dist: float = 2.0,
) -> tuple[tuple[float, float], float] | None:
    """The reachable pose nearest ``goal_xy`` (within ``max_dist``) that still sees ``aim_xy``.

    Candidates: the free cells of the navigator's grid in the start's connected region, inside
    a room, not near a failed goal; each looks straight at the aim point, which must lie in E
    (0.3 m .. ``range_m`` away, no wall cell between). Returns ((x, y), yaw) or None.
    """
    cells = torch.from_numpy(smap.reachable_cells(start_xy)).to(torch.float32)  # [K, 2]
    if cells.shape[0] == 0:
        return None
    goal = torch.tensor(goal_xy, dtype=torch.float32)
    aim = torch.tensor(aim_xy, dtype=torch.float32)
    d_goal = torch.linalg.vector_norm(cells - goal, dim=1)
    d_aim = torch.linalg.vector_norm(cells - aim, dim=1)
    keep = (d_goal <= max_dist) & (d_aim >= 0.3) & (d_aim <= range_m)
    if failed is not None:
        keep &= ~failed.near(cells)
    idx = torch.nonzero(keep).squeeze(1)
    if idx.numel() == 0:
        return None
    idx = idx[torch.argsort(d_goal[idx])][:2000]  # the nearest first; enough to find a visible one
    c = cells[idx]
    d = aim - c
    yaw = torch.atan2(d[:, 1], d[:, 0])
    seen = visible_pairs(smap, c, yaw, hfov, aim.expand_as(c), torch.full((c.shape[0],), float(range_m)),
                         diagonal=True)
    if not bool(seen.any()):
        return None
    k = int(torch.nonzero(seen)[0, 0])  # sorted by distance to the goal: the first visible one
    return (float(c[k, 0]), float(c[k, 1])), float(yaw[k])


def reachable_now(smap: SearchMap, start_xy: tuple[float, float], xy: torch.Tensor) -> np.ndarray:
    """bool ``[C]``: which poses ``xy`` ``[C, 2]`` the navigator can reach from ``start_xy``
    (free on its grid, in the start's connected region, inside a room)."""
    assert smap.nav is not None, "attach the navigator's free space first"
    nav = smap.nav
    sx, sy = smap.nearest_free(start_xy)
    r0, c0, _ = nav.cells(torch.tensor([[sx, sy]]))
    label = int(nav.labels[int(r0[0]), int(c0[0])])
    r, c, ok = nav.cells(xy)
    lab = torch.from_numpy(nav.labels)[r, c]
    return (ok & smap.free(xy) & (lab == label) & (label > 0)).numpy()


class LookAlikes:
    """Explains away target-class detections a look-alike produced (the detector's confusion table).

    The detector labels a look-alike (a sprite for a coke) as the target at a known rate. A
    target-class detection within ``radius`` of where a look-alike has been detected (this frame
    or earlier) is taken as that confusion and not given to the filter (eq. 5.2's z_t^i keeps
    only detections that may come from o^i); target sightings are confirmed by :class:`models.search_confirm.Sightings`.
    """

    def __init__(self, target_cls: str, confusions: tuple[tuple[str, str, float], ...], radius: float = 0.4) -> None:
        self.target = target_cls
        self.classes = {b for a, b, _ in confusions if a == target_cls} | {a for a, b, _ in confusions if b == target_cls}
        self.radius = radius
        self._seen: list[tuple[float, float]] = []
        #: look-alike sightings still to be checked from another viewpoint: (x, y, bearing from
        #: the sighting to the camera, range). A detector is wrong about the same object from the
        #: same viewpoint again and again (persistent confusions), so a sprite seen where the coke
        #: may stand is looked at once more from elsewhere before that place counts as searched.
        self._pending: list[tuple[float, float, float, float]] = []

    @staticmethod
    def _xy(obs: SlimObservation, det: SeenDetection) -> tuple[float, float] | None:
        if det.range_m is None:
            return None
        span = (det.bearing_hi - det.bearing_lo + math.pi) % (2 * math.pi) - math.pi
        mid = det.bearing_lo + span / 2
        return obs.cam_xy[0] + det.range_m * math.cos(mid), obs.cam_xy[1] + det.range_m * math.sin(mid)

    def filter(self, obs: SlimObservation) -> SlimObservation:
        """``obs`` without the target-class detections explained by a look-alike."""
        for d in obs.detections:
            if d.cls in self.classes and (p := self._xy(obs, d)) is not None:
                if not any(math.hypot(p[0] - q[0], p[1] - q[1]) <= self.radius for q in self._seen):
                    bearing = math.atan2(obs.cam_xy[1] - p[1], obs.cam_xy[0] - p[0])
                    self._pending.append((p[0], p[1], bearing, float(d.range_m or 0.0)))
                self._seen.append(p)
        keep = []
        for d in obs.detections:
            p = self._xy(obs, d) if d.cls == self.target else None
            if p is not None and any(math.hypot(p[0] - q[0], p[1] - q[1]) <= self.radius for q in self._seen):
                continue
            keep.append(d)
        return SlimObservation(obs.cam_xy, obs.cam_yaw, obs.hfov, tuple(keep))

    def next_check(self) -> tuple[float, float, float, float] | None:
        """The oldest look-alike sighting not yet checked from a second viewpoint (then dropped)."""
        return self._pending.pop(0) if self._pending else None


#: bearings (relative to the first view's) tried for a second look at a look-alike sighting:
#: at least 60 degrees away, so the detector's viewpoint bin changes
CHECK_OFFSETS = (math.pi / 2, -math.pi / 2, math.pi, 3 * math.pi / 4, -3 * math.pi / 4)


def check_pose(smap: SearchMap, start_xy: tuple[float, float],
               sighting: tuple[float, float, float | tuple[float, ...], float],
               range_m: float, hfov: float, failed: FailedGoals | None = None,
               min_separation_fallback_deg: float = 30.0) -> tuple[tuple[float, float], float] | None:
    """A reachable pose that sees a sighting ``(x, y, bearing(s), range)`` from a bearing at
    least 60 degrees off every bearing it was already seen from (surely another azimuth
    sector of the detector's viewpoint bins), else at least ``min_separation_fallback_deg``
    off (furniture against a wall leaves only its front: likely another sector), or None.
    Candidates: the first bearing plus CHECK_OFFSETS, then every 15 degrees, the nearest
    reachable pose on each (:func:`snap_goal`)."""
    x, y, bearings, dist = sighting
    seen = (bearings,) if isinstance(bearings, (int, float)) else tuple(bearings)
    if not seen:
        seen = (0.0,)
    r = min(max(dist, 1.0), 0.8 * range_m)
    offs = list(CHECK_OFFSETS) + [math.radians(15.0 * k) for k in range(24)]
    for sep in (math.radians(60.0), math.radians(min_separation_fallback_deg)):
        for off in offs:
            b = seen[0] + off
            if any(abs(_wrap(b - s)) < sep for s in seen):
                continue
            goal = (x + r * math.cos(b), y + r * math.sin(b))
            snapped = snap_goal(smap, start_xy, goal, (x, y), range_m, hfov, failed, max_dist=0.8)
            if snapped is None:
                continue
            (sx, sy), _ = snapped
            got = math.atan2(sy - y, sx - x)
            if all(abs(_wrap(got - s)) >= sep for s in seen):
                return snapped
    return None


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


#: m, how far in front of the base the Fetch's head camera stands when it looks at a point
#: (measured on the pybullet Fetch in the search posture: 0.17 m at 1.0-1.7 m from the aim)
CAMERA_AHEAD = 0.17


def fresh_view_pose(smap: SearchMap, start_xy: tuple[float, float], aim_xy: tuple[float, float],
                    looked: set[tuple[int, int]], range_m: float, hfov: float, failed: FailedGoals | None = None,
                    near_m: float = 1.5) -> tuple[tuple[float, float], float] | None:
    """The reachable pose nearest the robot that sees ``aim_xy`` (0.4 m .. ``range_m``, in
    view, no wall between) from a detector viewpoint bin (:func:`models.search_confirm.viewpoint_bin`)
    not in ``looked``; poses farther than ``near_m`` from the aim point (a lower detection
    rate) count 1 m of extra travel. One vectorised pass over the navigator's reachable
    cells. Returns ((x, y), yaw) or None."""
    from models.search_confirm import CHECK_MARGIN, bin_codes, code_of

    cells = torch.from_numpy(smap.reachable_cells(start_xy)).to(torch.float32)
    if cells.shape[0] == 0:
        return None
    aim = torch.tensor(aim_xy, dtype=torch.float32)
    d = cells - aim
    dist = torch.linalg.vector_norm(d, dim=1)
    keep = (dist >= 0.4) & (dist <= range_m)
    if failed is not None:
        keep &= ~failed.near(cells)
    idx = torch.nonzero(keep).squeeze(1)
    if idx.numel() == 0:
        return None
    bearing = torch.atan2(d[idx, 1], d[idx, 0])
    # the head camera looking at the aim stands CAMERA_AHEAD in front of the base, on the line
    # to the aim: the bin the detector (and the vote) sees is the camera's
    codes = bin_codes(bearing, (dist[idx] - CAMERA_AHEAD).clamp_min(0.0), *CHECK_MARGIN)
    old = torch.tensor([code_of(b) for b in looked] + [-1], dtype=torch.long)
    idx = idx[~torch.isin(codes, old)]
    if idx.numel() == 0:
        return None
    start = torch.tensor(start_xy, dtype=torch.float32)
    cost = torch.linalg.vector_norm(cells[idx] - start, dim=1) + (dist[idx] > near_m).float()
    idx = idx[torch.argsort(cost)][:600]
    c = cells[idx]
    yaw = torch.atan2(aim[1] - c[:, 1], aim[0] - c[:, 0])
    seen = visible_pairs(smap, c, yaw, hfov, aim.expand_as(c), torch.full((c.shape[0],), float(range_m)),
                         diagonal=True)
    if not bool(seen.any()):
        return None
    k = int(torch.nonzero(seen)[0, 0])
    return (float(c[k, 0]), float(c[k, 1])), float(yaw[k])

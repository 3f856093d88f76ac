"""Camera frames of SLiM: the effective observation region E of eq. 5.2 as a table look-up.

Each camera pose gets one depth profile: the free distance along ``B`` rays spread uniformly
in the image plane (tan of the bearing, as the image columns are) across the field of view,
from the ray-wall-segment intersections of the map (the wall cells' reach included, as the
grid's ray march in :meth:`SearchMap.visible` sees them). A point is in E when it lies in front
of the camera, within range, and closer than the wall along its column (less 0.2 m: the ray stops short of an object
against a wall). :class:`ViewBank` keeps the view memory as a per-cell raster: for each
detection range in use, how many past views had each map cell (its centre) in E, updated once
per view; the view memory of a point is then one gather (no list of past views, no atan2, no
ray march), exact at cell centres and off by at most the views whose E boundary crosses the cell.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from models.search_map import SearchMap


class ViewBank:
    """Past camera poses: positions ``[V, 2]``, rotations ``[V, 2, 2]``, padded profiles ``[V, B + 2]``."""

    def __init__(self, smap: SearchMap, bins: int = 128, ranges: torch.Tensor | None = None) -> None:
        """``ranges`` ``[U]``: the distinct detection ranges the raster counts E for (none: no raster)."""
        self.map = smap
        self.bins = bins
        seg = smap.segments if smap.segments is not None else torch.zeros(0, 4)
        self._a = seg[:, :2].contiguous()  # [W, 2] segment starts
        e = seg[:, 2:] - seg[:, :2]
        self._eperp = torch.stack([e[:, 1], -e[:, 0]])  # [2, W]: U @ eperp = ux ey - uy ex
        elen = torch.linalg.vector_norm(e, dim=1).clamp_min(1e-9)  # [W]
        # the wall cells reach wall_half + a quarter cell either side of the line: along a ray
        # that is reach / |sin(ray, wall)| = reach |e| / |denom| (|sin| at least 0.05)
        self._reach_e = (smap.wall_half + smap.resolution / 4) * elen
        self._floor_e = 0.05 * elen
        self._fov: dict[float, tuple[torch.Tensor, float]] = {}
        # the same constants as numpy float64 arrays: a frame's profile is a few dozen tiny array
        # ops, cheaper in numpy than as torch ops (their dispatch dominates at this size)
        self._a_np = self._a.double().numpy()
        self._eperp_np = self._eperp.double().numpy()
        self._reach_np = self._reach_e.double().numpy()
        self._floor_np = self._floor_e.double().numpy()
        self._pad = torch.tensor([-1.0])
        self.count = 0  # views added
        # the raster covers the grid padded by one cell (the layout of SlimFilter's room look-up)
        h, w = smap.shape
        rows = torch.arange(-1, h + 1).unsqueeze(1).expand(h + 2, w + 2)
        cols = torch.arange(-1, w + 1).unsqueeze(0).expand(h + 2, w + 2)
        self._centres = smap.cell_centres(rows, cols)  # [H + 2, W + 2, 2]
        self.ranges = torch.zeros(0) if ranges is None else ranges.to(torch.float32)
        # [U, H + 2, W + 2] views with the cell in E: a numpy array, and a torch view of the same memory
        self._raster_np = np.zeros((self.ranges.shape[0], h + 2, w + 2), dtype=np.float32)
        self.raster = torch.from_numpy(self._raster_np)
        self._cut = (self.ranges.numpy() - np.float32(0.2)).reshape(-1, 1, 1)  # [U, 1, 1]
        # a view touches only the cells within its longest range (+ a cell) of the camera
        self._reach = int(math.ceil(float(self.ranges.max()) / smap.resolution)) + 2 if self.ranges.numel() else 0

    def _angles(self, hfov: float) -> tuple[torch.Tensor, float]:
        """Bearings of the bin centres relative to the optical axis ``[B]`` and tan(hfov / 2)."""
        if hfov not in self._fov:
            tan_h = math.tan(hfov / 2)
            centres = ((torch.arange(self.bins, dtype=torch.float32) + 0.5) / self.bins * 2 - 1) * tan_h
            self._fov[hfov] = (torch.atan(centres), tan_h)
        return self._fov[hfov]

    def frame(self, cam_xy: tuple[float, float], yaw: float, hfov: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(position ``[2]``, rotation ``[2, 2]`` world -> camera, padded profile ``[B + 2]``) of one pose.

        The padding bins (outside the field of view) hold -1: nothing there is seen. The
        ray-segment intersections run in numpy (float64), the result is float32 torch.
        """
        c, s = math.cos(yaw), math.sin(yaw)
        pose = torch.tensor([[cam_xy[0], cam_xy[1]], [c, -s], [s, c]], dtype=torch.float32)
        cam, rot = pose[0], pose[1:]  # (d @ rot) = (along the axis, to the left)
        ang = self._angles(hfov)[0].double().numpy() + yaw
        u = np.stack([np.cos(ang), np.sin(ang)], axis=1)  # [B, 2]
        if self._a_np.shape[0] == 0:
            free = np.full(self.bins, np.inf)
        else:
            a = self._a_np - np.array([float(cam[0]), float(cam[1])])  # [W, 2]
            denom = u @ self._eperp_np  # [B, W]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (a * self._eperp_np.T).sum(1) / denom  # along the ray: (ax ey - ay ex) / denom
                s_ = (u @ np.stack([-a[:, 1], a[:, 0]])) / denom  # along the segment
            hit = (t >= 0) & (np.abs(s_ - 0.5) <= 0.5)
            t = t - self._reach_np / np.maximum(np.abs(denom), self._floor_np)
            free = np.where(hit, t, np.inf).min(axis=1).clip(0.0)
        prof = np.concatenate([[-1.0], free, [-1.0]]).astype(np.float32)
        return cam, rot, torch.from_numpy(prof)

    def add(self, cam: torch.Tensor, rot: torch.Tensor, profile: torch.Tensor, hfov: float) -> None:
        """Count one view into the raster: +1 at every cell whose centre is in its E, per range."""
        self.count += 1
        if self.raster.shape[0]:
            # the cells of the field-of-view wedge's bounding box (its arc sampled every <= 12 deg,
            # so the arc bulges less than 0.03 range past the box; one cell of margin more)
            res, org = self.map.resolution, self.map.origin
            cx, cy, rmax = float(cam[0]), float(cam[1]), self._reach * res
            yaw, half = math.atan2(float(rot[1, 0]), float(rot[0, 0])), hfov / 2
            steps = max(2, int(math.ceil(hfov / math.radians(12))))
            xs, ys = [cx], [cy]
            for q in range(steps + 1):
                a = yaw - half + hfov * q / steps
                xs.append(cx + rmax * math.cos(a))
                ys.append(cy + rmax * math.sin(a))
            c_lo, c_hi = (int((v - org[0]) / res) + 1 for v in (min(xs), max(xs)))
            r_lo, r_hi = (int((v - org[1]) / res) + 1 for v in (min(ys), max(ys)))
            rs = slice(max(r_lo - 1, 0), max(r_hi + 2, 0))
            cs = slice(max(c_lo - 1, 0), max(c_hi + 2, 0))
            free, dist = self._free_dist(torch.matmul(self._centres[rs, cs] - cam, rot).numpy(), profile.numpy(), hfov)
            self._raster_np[:, rs, cs] += np.minimum(free, self._cut) > dist - np.float32(0.2)

    def views_at(self, cells: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        """Past views that covered padded cells ``cells`` ``[K]`` at ranges ``rows`` ``[K]`` (indices into
        ``ranges``) -> ``[K]`` float, one gather."""
        return self.raster.reshape(-1).index_select(0, rows * self._centres[..., 0].numel() + cells)

    def local(self, cams: torch.Tensor, rots: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """Points ``[P, 2]`` in each camera's frame ``[V, P, 2]`` (x along the optical axis)."""
        return torch.matmul(points.unsqueeze(0) - cams.unsqueeze(1), rots)

    def seen(self, loc: torch.Tensor, profiles: torch.Tensor, hfov: float, ranges: torch.Tensor) -> torch.Tensor:
        """E for points in camera frames ``loc`` ``[V, P, 2]``, ``profiles`` ``[V, B + 2]``,
        ``ranges`` ``[P]`` -> bool ``[V, P]`` (the raster's own test, so both agree exactly)."""
        free, dist = self._free_dist(loc.numpy(), profiles.numpy(), hfov)
        return torch.from_numpy(np.minimum(free, ranges.numpy() - np.float32(0.2)) > dist - np.float32(0.2))

    def _free_dist(self, loc: np.ndarray, profiles: np.ndarray, hfov: float) -> tuple[np.ndarray, np.ndarray]:
        """The profile's free distance along each point's column and the point's distance, ``[..., P]``
        each (``profiles`` ``[B + 2]`` for any ``loc`` ``[..., 2]``, or ``[V, B + 2]`` for ``loc`` ``[V, P, 2]``);
        float32 numpy (small arrays: numpy's per-op cost is a fraction of torch's)."""
        x, y = loc[..., 0], loc[..., 1]
        _, tan_h = self._angles(hfov)
        col = (y / np.maximum(x, np.float32(1e-6))) * np.float32(self.bins / (2 * tan_h)) + np.float32(self.bins / 2 + 1)
        col = np.clip(col, 0, self.bins + 1).astype(np.int64) * (x > 0)  # behind the camera: the padding bin
        free = profiles[col] if profiles.ndim == 1 else np.take_along_axis(profiles, col, axis=-1)
        return free, np.sqrt(x * x + y * y)

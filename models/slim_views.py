"""Camera frames of SLiM: the effective observation region E of eq. 5.2 as a table look-up.

Each camera pose gets one depth profile: the free distance along ``B`` rays spread uniformly
in the image plane (tan of the bearing, as the image columns are) across the field of view,
from the ray-wall-segment intersections of the map (the wall cells' reach included, as the
grid's ray march in :meth:`SearchMap.visible` sees them). A point is in E when it lies in front
of the camera, within range, and closer than the wall along its column (less 0.2 m: the ray stops short of an object
against a wall). :class:`ViewBank` keeps the profiles of every past view, so that E of all of
them for many points is a handful of batched tensor operations, no atan2 and no ray march.
"""

from __future__ import annotations

import math

import torch

from models.search_map import SearchMap


class ViewBank:
    """Past camera poses: positions ``[V, 2]``, rotations ``[V, 2, 2]``, padded profiles ``[V, B + 2]``."""

    def __init__(self, smap: SearchMap, bins: int = 128) -> None:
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
        self._pad = torch.tensor([-1.0])
        self.cams = torch.zeros(0, 2)
        self.rots = torch.zeros(0, 2, 2)
        self.profiles = torch.zeros(0, bins + 2)
        self.hfov = 0.0

    def _angles(self, hfov: float) -> tuple[torch.Tensor, float]:
        """Bearings of the bin centres relative to the optical axis ``[B]`` and tan(hfov / 2)."""
        if hfov not in self._fov:
            tan_h = math.tan(hfov / 2)
            centres = ((torch.arange(self.bins, dtype=torch.float32) + 0.5) / self.bins * 2 - 1) * tan_h
            self._fov[hfov] = (torch.atan(centres), tan_h)
        return self._fov[hfov]

    def frame(self, cam_xy: tuple[float, float], yaw: float, hfov: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(position ``[2]``, rotation ``[2, 2]`` world -> camera, padded profile ``[B + 2]``) of one pose.

        The padding bins (outside the field of view) hold -1: nothing there is seen.
        """
        c, s = math.cos(yaw), math.sin(yaw)
        pose = torch.tensor([[cam_xy[0], cam_xy[1]], [c, -s], [s, c]], dtype=torch.float32)
        cam, rot = pose[0], pose[1:]  # (d @ rot) = (along the axis, to the left)
        ang, _ = self._angles(hfov)
        ang = ang + yaw
        u = torch.stack([torch.cos(ang), torch.sin(ang)], dim=1)  # [B, 2]
        pad = self._pad
        if self._a.shape[0] == 0:
            free = torch.full((self.bins,), float("inf"))
        else:
            a = self._a - cam  # [W, 2]
            denom = u @ self._eperp  # [B, W]
            t = (a * self._eperp.T).sum(1) / denom  # along the ray: (ax ey - ay ex) / denom
            s_ = (u @ torch.stack([-a[:, 1], a[:, 0]])) / denom  # along the segment
            hit = (t >= 0) & ((s_ - 0.5).abs() <= 0.5)
            t = t - self._reach_e / torch.maximum(denom.abs(), self._floor_e)
            free = torch.where(hit, t, float("inf")).min(dim=1).values.clamp_min_(0.0)
        return cam, rot, torch.cat([pad, free, pad])

    def add(self, cam: torch.Tensor, rot: torch.Tensor, profile: torch.Tensor, hfov: float) -> None:
        self.cams = torch.cat([self.cams, cam.unsqueeze(0)])
        self.rots = torch.cat([self.rots, rot.unsqueeze(0)])
        self.profiles = torch.cat([self.profiles, profile.unsqueeze(0)])
        self.hfov = hfov

    def local(self, cams: torch.Tensor, rots: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """Points ``[P, 2]`` in each camera's frame ``[V, P, 2]`` (x along the optical axis)."""
        return torch.matmul(points.unsqueeze(0) - cams.unsqueeze(1), rots)

    def seen(self, loc: torch.Tensor, profiles: torch.Tensor, hfov: float, ranges: torch.Tensor) -> torch.Tensor:
        """E for points in camera frames ``loc`` ``[V, P, 2]``, ``profiles`` ``[V, B + 2]``,
        ``ranges`` ``[P]`` -> bool ``[V, P]``."""
        x, y = loc[..., 0], loc[..., 1]
        _, tan_h = self._angles(hfov)
        col = (y / x.clamp_min(1e-6)).mul_(self.bins / (2 * tan_h)).add_(self.bins / 2 + 1).clamp_(0, self.bins + 1)
        col = col.long().mul_(x > 0)  # behind the camera: the padding bin
        free = torch.gather(profiles, 1, col)
        return torch.minimum(free, ranges - 0.2) > torch.linalg.vector_norm(loc, dim=-1) - 0.2

    def seen_by_all(self, points: torch.Tensor, ranges: torch.Tensor) -> torch.Tensor:
        """E of every stored view for points ``[P, 2]`` -> bool ``[V, P]``."""
        return self.seen(self.local(self.cams, self.rots, points), self.profiles, self.hfov, ranges)

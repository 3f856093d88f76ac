"""Batched depth rendering of primitive shapes by ray casting in torch (DIGEST, seed 3.5.2).

The renderer answers one question fast: for P hypothesised poses of one object, what depth
does the camera see along R rays of a region of interest (ROI)?  Every shape of the catalog
is a union of primitive parts (boxes, z-axis cylinders, spheres) given in the object frame
(``srp_kb.scene.catalog.shape_parts``), so a depth image is the minimum, over parts, of
analytic ray-part intersections:

- box (slab test): t = max_i min(t1_i, t2_i) with t1,2 = (+-h_i - o_i) / d_i, hit if that is
  <= min_i max(t1_i, t2_i);
- cylinder about the part's z axis: the side from |o_xy + t d_xy|^2 = r^2 with |z| <= h/2,
  and the two caps z = +-h/2 with |xy| <= r;
- sphere: |o + t d|^2 = r^2.

All particles, rays and parts are one broadcast tensor expression of shape [P, K, R]; the
already estimated (fixed) objects and the support surface are rendered once per stage into
a background depth [R] and combined by a minimum.  Ray directions are scaled so that their
camera-frame z component is 1: the ray parameter t is then the depth along the optical axis,
the convention of ``srp_kb.sim.camera.Frame.depth``.  The same code runs on CUDA when
``device="cuda"`` (seed 3.5.2 rendered with a GPU).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

Pose6 = tuple[float, float, float, float, float, float]
_EPS = 1e-9


@dataclass(frozen=True)
class Primitives:
    """One object's parts as tensors in the object frame (frame at the bottom-face centre).

    :param Tensor box_c: shape [Kb, 3] box centres; ``box_h`` [Kb, 3] half extents;
        ``box_cos``, ``box_sin`` [Kb] of each box's yaw about the object's z axis.
    :param Tensor cyl_c: shape [Kc, 3] cylinder centres; ``cyl_r`` [Kc] radii; ``cyl_hh`` [Kc]
        half heights (axis = the object's z axis).
    :param Tensor sph_c: shape [Ks, 3] sphere centres; ``sph_r`` [Ks] radii.
    """

    box_c: torch.Tensor
    box_h: torch.Tensor
    box_cos: torch.Tensor
    box_sin: torch.Tensor
    cyl_c: torch.Tensor
    cyl_r: torch.Tensor
    cyl_hh: torch.Tensor
    sph_c: torch.Tensor
    sph_r: torch.Tensor

    @property
    def count(self) -> int:
        return int(self.box_c.shape[0] + self.cyl_c.shape[0] + self.sph_c.shape[0])

    def to(self, device: torch.device | str, dtype: torch.dtype = torch.float32) -> Primitives:
        return Primitives(*(getattr(self, f).to(device=device, dtype=dtype) for f in _FIELDS))


_FIELDS = ("box_c", "box_h", "box_cos", "box_sin", "cyl_c", "cyl_r", "cyl_hh", "sph_c", "sph_r")


def _vec(part: Any, *names: str) -> np.ndarray | None:
    for name in names:
        value = getattr(part, name, None)
        if value is not None:
            return np.asarray(value, dtype=np.float64).reshape(-1)
    return None


def primitives_from_parts(parts: Sequence[Any]) -> Primitives:
    """Tensors from catalog parts (``kind`` "box" | "cylinder" | "sphere", ``centre`` xyz in
    the object frame, ``half_extents`` (and ``yaw`` about the object's z) for boxes, ``radius`` and ``height`` for cylinders,
    ``radius`` for spheres)."""
    boxes_yaw: list[float] = []
    boxes_c, boxes_h, cyl_c, cyl_r, cyl_hh, sph_c, sph_r = [], [], [], [], [], [], []
    for part in parts:
        kind = str(part.kind)
        centre = _vec(part, "centre", "center", "position")
        if centre is None:
            raise ValueError(f"part {part!r} has no centre")
        if kind == "box":
            half = _vec(part, "half_extents", "half_extent", "halfExtents")
            if half is None:
                full = _vec(part, "size", "extents")
                if full is None:
                    raise ValueError(f"box part {part!r} has no extents")
                half = full / 2.0
            boxes_c.append(centre)
            boxes_h.append(half)
            boxes_yaw.append(float(getattr(part, "yaw", 0.0) or 0.0))
        elif kind == "cylinder":
            radius = float(_vec(part, "radius")[0])
            height = _vec(part, "height", "length")
            half_h = float(height[0]) / 2.0 if height is not None else float(_vec(part, "half_height")[0])
            cyl_c.append(centre)
            cyl_r.append(radius)
            cyl_hh.append(half_h)
        elif kind == "sphere":
            sph_c.append(centre)
            sph_r.append(float(_vec(part, "radius")[0]))
        else:
            raise ValueError(f"unknown part kind {kind!r}")

    def t(rows: list, width: int) -> torch.Tensor:
        return torch.tensor(np.asarray(rows, dtype=np.float64).reshape(-1, width), dtype=torch.float32)

    yaw = t(boxes_yaw, 1).reshape(-1)
    return Primitives(
        t(boxes_c, 3), t(boxes_h, 3), yaw.cos(), yaw.sin(), t(cyl_c, 3), t(cyl_r, 1).reshape(-1),
        t(cyl_hh, 1).reshape(-1), t(sph_c, 3), t(sph_r, 1).reshape(-1),
    )


def euler_to_matrix(angles: torch.Tensor) -> torch.Tensor:
    """Extrinsic XYZ Euler angles (roll, pitch, yaw) to rotations, R = Rz(yaw) Ry(pitch) Rx(roll)
    (scipy ``Rotation.from_euler("xyz")``).

    :param Tensor angles: shape [..., 3]
    :returns: shape [..., 3, 3]
    """
    r, p, y = angles.unbind(-1)
    cr, sr, cp, sp, cy, sy = r.cos(), r.sin(), p.cos(), p.sin(), y.cos(), y.sin()
    row0 = torch.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1)
    row1 = torch.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1)
    row2 = torch.stack([-sp, cp * sr, cp * cr], -1)
    return torch.stack([row0, row1, row2], -2)


@dataclass(frozen=True)
class RaySet:
    """Rays of one ROI in the world frame.

    :param Tensor origin: shape [3], the camera centre.
    :param Tensor dirs: shape [R, 3], directions whose camera-frame z is 1 (t = depth).
    :param Tensor uv: shape [R, 2], the pixel each ray goes through.
    :param tuple shape: (h, w) with h * w = R.
    """

    origin: torch.Tensor
    dirs: torch.Tensor
    uv: torch.Tensor
    shape: tuple[int, int]

    @property
    def count(self) -> int:
        return int(self.dirs.shape[0])

    def point_scale(self) -> torch.Tensor:
        """|d| per ray, shape [R]: a depth difference times this is the 3-D distance (eq. 3.5)."""
        return self.dirs.norm(dim=-1)


def _hit_boxes(o: torch.Tensor, d: torch.Tensor, c: torch.Tensor, h: torch.Tensor, cos: torch.Tensor,
               sin: torch.Tensor) -> torch.Tensor:
    """Slab test against boxes turned by ``yaw`` about the object's z axis.

    o [P, 3] and d [P, R, 3] in the object frame; c, h [K, 3]; cos, sin [K] of the yaws
    -> t [P, K, R] (inf = miss).  In the part frame t1,2 = (-+h - o') / d'."""
    ox = o[:, None, None, 0] - c[None, :, None, 0]             # [P, K, 1]
    oy = o[:, None, None, 1] - c[None, :, None, 1]
    oz = o[:, None, None, 2] - c[None, :, None, 2]
    dx, dy, dz = d[:, None, :, 0], d[:, None, :, 1], d[:, None, :, 2]   # [P, 1, R]
    cs, sn = cos[None, :, None], sin[None, :, None]
    o_part = (cs * ox + sn * oy, cs * oy - sn * ox, oz)
    d_part = (cs * dx + sn * dy, cs * dy - sn * dx, dz.expand(-1, c.shape[0], -1))
    tnear = tfar = None
    for i in range(3):
        di = d_part[i]
        inv = 1.0 / torch.where(di.abs() < _EPS, torch.full_like(di, _EPS), di)
        t_mid = -o_part[i] * inv
        t_half = h[None, :, None, i] * inv.abs()
        lo, hi = t_mid - t_half, t_mid + t_half
        tnear = lo if tnear is None else torch.maximum(tnear, lo)
        tfar = hi if tfar is None else torch.minimum(tfar, hi)
    hit = (tnear <= tfar) & (tnear > 0)
    return torch.where(hit, tnear, torch.full_like(tnear, math.inf))


def _hit_cylinders(o: torch.Tensor, d: torch.Tensor, c: torch.Tensor, r: torch.Tensor,
                   hh: torch.Tensor) -> torch.Tensor:
    """o, d: [P, 1, R, 3]; c [K, 3], r [K], hh [K] -> t [P, K, R]."""
    oc = o - c[None, :, None, :]
    ox, oy, oz = oc.unbind(-1)
    dx, dy, dz = d.unbind(-1)
    r_ = r[None, :, None]
    hh_ = hh[None, :, None]
    inf = torch.tensor(math.inf, dtype=o.dtype, device=o.device)
    a = (dx * dx + dy * dy).clamp_min(_EPS)
    b = 2.0 * (ox * dx + oy * dy)
    cc = ox * ox + oy * oy - r_ * r_
    disc = b * b - 4.0 * a * cc
    t_side = (-b - disc.clamp_min(0.0).sqrt()) / (2.0 * a)
    z_side = oz + t_side * dz
    side_ok = (disc >= 0) & (t_side > 0) & (z_side.abs() <= hh_)
    best = torch.where(side_ok, t_side, inf)
    dz_safe = torch.where(dz.abs() < _EPS, torch.full_like(dz, _EPS), dz)
    for sign in (1.0, -1.0):
        t_cap = (sign * hh_ - oz) / dz_safe
        x = ox + t_cap * dx
        y = oy + t_cap * dy
        cap_ok = (t_cap > 0) & (x * x + y * y <= r_ * r_)
        best = torch.minimum(best, torch.where(cap_ok, t_cap, inf))
    return best


def _hit_spheres(o: torch.Tensor, d: torch.Tensor, c: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
    """o, d: [P, 1, R, 3]; c [K, 3], r [K] -> t [P, K, R]."""
    oc = o - c[None, :, None, :]
    a = (d * d).sum(-1)
    b = 2.0 * (oc * d).sum(-1)
    cc = (oc * oc).sum(-1) - r[None, :, None] ** 2
    disc = b * b - 4.0 * a * cc
    t = (-b - disc.clamp_min(0.0).sqrt()) / (2.0 * a)
    return torch.where((disc >= 0) & (t > 0), t, torch.full_like(t, math.inf))


_COMPILED: Any = None


def _render_core(poses: torch.Tensor, origin: torch.Tensor, dirs: torch.Tensor, background: torch.Tensor,
                 box_c: torch.Tensor, box_h: torch.Tensor, box_cos: torch.Tensor, box_sin: torch.Tensor, cyl_c: torch.Tensor, cyl_r: torch.Tensor,
                 cyl_hh: torch.Tensor, sph_c: torch.Tensor, sph_r: torch.Tensor) -> torch.Tensor:
    """poses [P, 6], origin [3], dirs [R, 3], background [R], parts -> depth [P, R].

    One tensor expression (fused by ``torch.compile`` where a compiler exists): rays into
    each particle's object frame, o' = R^T (o - t), d' = R^T d, then the minimum hit over parts.
    """
    R = euler_to_matrix(poses[:, 3:])                          # [P, 3, 3] object -> world
    o_obj = torch.einsum("pji,pj->pi", R, origin[None, :] - poses[:, :3])   # [P, 3]
    d_obj = torch.einsum("pji,rj->pri", R, dirs)               # [P, R, 3]
    o4 = o_obj[:, None, None, :]                               # [P, 1, 1, 3]
    d4 = d_obj[:, None, :, :]                                  # [P, 1, R, 3]
    depth = background[None, :].expand(poses.shape[0], -1)
    if box_c.shape[0]:
        depth = torch.minimum(depth, _hit_boxes(o_obj, d_obj, box_c, box_h, box_cos, box_sin).amin(1))
    if cyl_c.shape[0]:
        depth = torch.minimum(depth, _hit_cylinders(o4, d4, cyl_c, cyl_r, cyl_hh).amin(1))
    if sph_c.shape[0]:
        depth = torch.minimum(depth, _hit_spheres(o4, d4, sph_c, sph_r).amin(1))
    return depth


class DepthRenderer:
    """Batched ray caster for one camera view (seed 3.5.2, the likelihood's renderer).

    :param intrinsics: an object with ``fx, fy, cx, cy, width, height`` (``srp_kb.sim.camera.Intrinsics``).
    :param T_world_cam: 4x4 camera-to-world transform of the optical frame (z forward, x right, y down).
    :param compiled: fuse the ray-part kernels with ``torch.compile`` (about 10x faster on CPU;
        the first call compiles for ~15 s, later processes reuse the inductor cache).
    """

    def __init__(self, intrinsics: Any, T_world_cam: np.ndarray, *, device: str | torch.device = "cpu",
                 dtype: torch.dtype = torch.float32, compiled: bool = False) -> None:
        self.compiled = compiled
        self.intrinsics = intrinsics
        self.device = torch.device(device)
        self.dtype = dtype
        T = torch.as_tensor(np.asarray(T_world_cam, dtype=np.float64), dtype=dtype, device=self.device)
        assert T.shape == (4, 4)
        self.R_wc = T[:3, :3]
        self.t_wc = T[:3, 3]

    def rays(self, roi: tuple[float, float, float, float] | None = None, grid: tuple[int, int] = (32, 32)) -> RaySet:
        """Rays through a regular ``grid = (h, w)`` of pixels inside ``roi = (u0, v0, u1, v1)``
        (pixel bounds, default the whole image); ``uv`` holds integer pixel indices, so the
        observed depth is read exactly there (pixel centres at integer coordinates, as
        ``srp_kb.sim.camera.Intrinsics`` and pybullet's getCameraImage have them)."""
        K = self.intrinsics
        if roi is None:
            roi = (0.0, 0.0, float(K.width), float(K.height))
        u0, v0, u1, v1 = (float(x) for x in roi)
        h, w = int(grid[0]), int(grid[1])
        us = (u0 + (torch.arange(w, dtype=torch.float64) + 0.5) * (u1 - u0) / w).floor().clamp(0, K.width - 1)
        vs = (v0 + (torch.arange(h, dtype=torch.float64) + 0.5) * (v1 - v0) / h).floor().clamp(0, K.height - 1)
        vv, uu = torch.meshgrid(vs, us, indexing="ij")
        uv = torch.stack([uu.reshape(-1), vv.reshape(-1)], -1).to(device=self.device, dtype=self.dtype)
        d_cam = torch.stack([(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy,
                             torch.ones_like(uv[:, 0])], -1)
        dirs = d_cam @ self.R_wc.T
        return RaySet(self.t_wc.clone(), dirs, uv, (h, w))

    def primitives(self, parts: Sequence[Any] | Primitives) -> Primitives:
        prim = parts if isinstance(parts, Primitives) else primitives_from_parts(parts)
        return prim.to(self.device, self.dtype)

    def render(self, poses: torch.Tensor, parts: Sequence[Any] | Primitives, rays: RaySet,
               background: torch.Tensor | None = None) -> torch.Tensor:
        """Depth of one object at P poses along the ROI rays (eq. 3.5's rendered r).

        :param Tensor poses: shape [P, 6] (x y z roll pitch yaw, world frame).
        :param Tensor background: shape [R], depth of the fixed scene (inf where empty).
        :returns: shape [P, R] depth along the optical axis, inf where nothing is hit.
        """
        poses = poses.to(device=self.device, dtype=self.dtype)
        assert poses.ndim == 2 and poses.shape[1] == 6, poses.shape
        prim = self.primitives(parts)
        if background is None:
            background = torch.full((rays.count,), math.inf, dtype=self.dtype, device=self.device)
        args = (poses, rays.origin, rays.dirs, background.to(poses), *(getattr(prim, f) for f in _FIELDS))
        if self.compiled:
            global _COMPILED
            if _COMPILED is None:
                _COMPILED = torch.compile(_render_core, dynamic=True)
            try:
                return _COMPILED(*args)
            except Exception:  # no compiler toolchain here: stay eager from now on
                self.compiled = False
        return _render_core(*args)

    def render_scene(self, objects: Sequence[tuple[Sequence[Any] | Primitives, Pose6]], rays: RaySet) -> torch.Tensor:
        """Depth [R] of a fixed set of objects (the background of a filter stage)."""
        depth = torch.full((rays.count,), math.inf, dtype=self.dtype, device=self.device)
        for parts, pose in objects:
            pose_t = torch.tensor([list(pose)], dtype=self.dtype, device=self.device)
            depth = torch.minimum(depth, self.render(pose_t, parts, rays)[0])
        return depth

    def observed(self, depth_image: np.ndarray, rays: RaySet) -> torch.Tensor:
        """The observed depth image sampled at the rays' pixels (nearest pixel), shape [R]."""
        img = torch.as_tensor(np.asarray(depth_image, dtype=np.float32), device=self.device)
        H, W = img.shape
        u = rays.uv[:, 0].long().clamp(0, W - 1)
        v = rays.uv[:, 1].long().clamp(0, H - 1)
        return img[v, u].to(self.dtype)

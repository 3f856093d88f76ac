"""Ray casting for CT-Map's depth potential (eq. 4.6), batched over particles of mixed classes.

Two renderers on a ``grid x grid`` ray lattice over each particle's own image box: a slab
test against the class's bounding box (:func:`render_box_depth`), and the catalog's
primitive parts (boxes turned about z, z-axis cylinders; the kernels of ``models.render``)
padded to a common part count per class (:func:`render_parts_depth`); :func:`render_shape`
picks per particle (the parts where a class has more than one), and :func:`visible_share` is
the one notion of "visible" that CT-Map's miss term (4.3.2) and its existence's in-view count
share: the share of a hypothesis's rays that no nearer observed depth hides.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from models.ctmap_potentials import CameraView, rotation_matrices

#: a ray of a hypothesis is hidden where the observed depth is this much (m) nearer than its rendered depth
OCCLUSION_MARGIN = 0.05


def render_box_depth(pose: Tensor, size: Tensor, boxes: Tensor, view: CameraView, grid: int) -> tuple[Tensor, Tensor, Tensor]:
    """Ray-cast each particle's box on a ``grid x grid`` pixel lattice over its image box.

    Slab intersection of camera rays with the oriented box; the ray direction has unit
    optical-axis component, so the entry parameter is the rendered depth.

    :param Tensor pose: shape [P, 6]
    :param Tensor size: shape [P, 3]
    :param Tensor boxes: shape [P, 4] image boxes of the particles
    :returns: rendered depth [P, G*G] (``inf`` where the ray misses), observed depth
        [P, G*G] at the same pixels, and hit mask [P, G*G]
    """
    P = pose.shape[0]
    steps = (torch.arange(grid, dtype=pose.dtype) + 0.5) / grid
    su, sv = torch.meshgrid(steps, steps, indexing="xy")
    su, sv = su.reshape(-1), sv.reshape(-1)
    u = boxes[:, 0:1] + su[None] * (boxes[:, 2:3] - boxes[:, 0:1])
    v = boxes[:, 1:2] + sv[None] * (boxes[:, 3:4] - boxes[:, 1:2])
    H, W = view.height, view.width
    ui = u.long().clamp(0, W - 1)
    vi = v.long().clamp(0, H - 1)
    observed = view.depth.to(pose)[vi, ui]
    K = view.K.to(pose)
    d_cam = torch.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], torch.ones_like(u)], -1)
    T = view.T_world_cam.to(pose)
    d_world = d_cam @ T[:3, :3].T  # [P, R, 3]
    R_b = rotation_matrices(pose[:, 3:])  # [P, 3, 3]
    origin = torch.einsum("pji,pj->pi", R_b, T[:3, 3][None] - pose[:, :3])  # [P, 3]
    d_local = torch.einsum("pji,prj->pri", R_b, d_world)
    d_local = torch.where(d_local.abs() < 1e-9, torch.full_like(d_local, 1e-9), d_local)
    lo = torch.stack([-size[:, 0] / 2, -size[:, 1] / 2, torch.zeros(P, dtype=pose.dtype)], -1)
    hi = torch.stack([size[:, 0] / 2, size[:, 1] / 2, size[:, 2]], -1)
    t1 = (lo[:, None] - origin[:, None]) / d_local
    t2 = (hi[:, None] - origin[:, None]) / d_local
    tmin = torch.minimum(t1, t2).amax(-1)
    tmax = torch.maximum(t1, t2).amin(-1)
    hit = (tmax >= tmin) & (tmax > 0.05)
    rendered = torch.where(hit, tmin.clamp(min=0.05), torch.full_like(tmin, float("inf")))
    return rendered, observed, hit


def floor_at(boxes: Tensor, view: CameraView, grid: int) -> Tensor:
    """The view's floor mask at the ray lattice of :func:`render_box_depth`. [P, G*G] bool."""
    if view.floor is None:
        return torch.zeros(boxes.shape[0], grid * grid, dtype=torch.bool)
    steps = (torch.arange(grid, dtype=boxes.dtype) + 0.5) / grid
    su, sv = torch.meshgrid(steps, steps, indexing="xy")
    u = boxes[:, 0:1] + su.reshape(1, -1) * (boxes[:, 2:3] - boxes[:, 0:1])
    v = boxes[:, 1:2] + sv.reshape(1, -1) * (boxes[:, 3:4] - boxes[:, 1:2])
    return view.floor[v.long().clamp(0, view.height - 1), u.long().clamp(0, view.width - 1)]


@dataclass(frozen=True)
class ClassParts:
    """Every class's primitive parts (``models.render.Primitives``), padded to a common count
    so that particles of different classes are rendered in one tensor expression.

    :param Tensor box_c: shape [C, Kb, 3] centres; ``box_h`` [C, Kb, 3] half extents;
        ``box_cos``/``box_sin`` [C, Kb] part yaw; ``box_ok`` [C, Kb] bool (padding False)
    :param Tensor cyl_c: shape [C, Kc, 3]; ``cyl_r``, ``cyl_hh``, ``cyl_ok`` [C, Kc]
    """

    box_c: Tensor
    box_h: Tensor
    box_cos: Tensor
    box_sin: Tensor
    box_ok: Tensor
    cyl_c: Tensor
    cyl_r: Tensor
    cyl_hh: Tensor
    cyl_ok: Tensor

    @property
    def complex(self) -> Tensor:
        """[C] bool: classes with more than one part (a box caster would misrender them)."""
        return (self.box_ok.sum(-1) + self.cyl_ok.sum(-1)) > 1

    @classmethod
    def from_primitives(cls, prims: list) -> ClassParts:
        """From one ``models.render.Primitives`` per class (spheres become cylinders)."""
        C = len(prims)
        kb = max(1, max(int(p.box_c.shape[0]) for p in prims))
        kc = max(1, max(int(p.cyl_c.shape[0]) + int(p.sph_c.shape[0]) for p in prims))
        box_c, box_h = torch.zeros(C, kb, 3), torch.zeros(C, kb, 3)
        box_cos, box_sin, box_ok = torch.ones(C, kb), torch.zeros(C, kb), torch.zeros(C, kb, dtype=torch.bool)
        cyl_c, cyl_r, cyl_hh = torch.zeros(C, kc, 3), torch.zeros(C, kc), torch.zeros(C, kc)
        cyl_ok = torch.zeros(C, kc, dtype=torch.bool)
        for i, p in enumerate(prims):
            nb = int(p.box_c.shape[0])
            box_c[i, :nb], box_h[i, :nb] = p.box_c, p.box_h
            box_cos[i, :nb], box_sin[i, :nb], box_ok[i, :nb] = p.box_cos, p.box_sin, True
            nc, ns = int(p.cyl_c.shape[0]), int(p.sph_c.shape[0])
            cyl_c[i, :nc], cyl_r[i, :nc], cyl_hh[i, :nc], cyl_ok[i, :nc] = p.cyl_c, p.cyl_r, p.cyl_hh, True
            cyl_c[i, nc:nc + ns], cyl_r[i, nc:nc + ns], cyl_hh[i, nc:nc + ns] = p.sph_c, p.sph_r, p.sph_r
            cyl_ok[i, nc:nc + ns] = True
        return cls(box_c, box_h, box_cos, box_sin, box_ok, cyl_c, cyl_r, cyl_hh, cyl_ok)


def _rays(pose: Tensor, boxes: Tensor, view: CameraView, grid: int) -> tuple[Tensor, Tensor, Tensor]:
    """Rays on a ``grid x grid`` lattice over each particle's image box, in its object frame.

    :returns: origin [P, 3] and directions [P, R, 3] in the object frame, observed depth [P, R]
    """
    steps = (torch.arange(grid, dtype=pose.dtype) + 0.5) / grid
    su, sv = torch.meshgrid(steps, steps, indexing="xy")
    su, sv = su.reshape(-1), sv.reshape(-1)
    u = boxes[:, 0:1] + su[None] * (boxes[:, 2:3] - boxes[:, 0:1])
    v = boxes[:, 1:2] + sv[None] * (boxes[:, 3:4] - boxes[:, 1:2])
    ui = u.long().clamp(0, view.width - 1)
    vi = v.long().clamp(0, view.height - 1)
    observed = view.depth.to(pose)[vi, ui]
    K = view.K.to(pose)
    d_cam = torch.stack([(ui - K[0, 2]) / K[0, 0], (vi - K[1, 2]) / K[1, 1], torch.ones_like(u)], -1)
    T = view.T_world_cam.to(pose)
    d_world = d_cam @ T[:3, :3].T
    R_b = rotation_matrices(pose[:, 3:])
    origin = torch.einsum("pji,pj->pi", R_b, T[:3, 3][None] - pose[:, :3])
    d_local = torch.einsum("pji,prj->pri", R_b, d_world)
    return origin, d_local, observed


def render_parts_depth(pose: Tensor, cls: Tensor, boxes: Tensor, view: CameraView, grid: int,
                       parts: ClassParts) -> tuple[Tensor, Tensor, Tensor]:
    """Ray-cast each particle's own class shape (the catalog's primitive parts: boxes turned
    about z and z-axis cylinders, the kernels of ``models.render``) on its image box.

    :param Tensor pose: shape [P, 6]
    :param Tensor cls: shape [P] long
    :param Tensor boxes: shape [P, 4]
    :returns: rendered [P, R] (inf = miss), observed [P, R], hit [P, R]
    """
    o, d, observed = _rays(pose, boxes, view, grid)
    inf = torch.tensor(float("inf"), dtype=pose.dtype)
    kb = max(1, int(parts.box_ok[cls].sum(-1).max()))
    kc = max(1, int(parts.cyl_ok[cls].sum(-1).max()))
    parts = ClassParts(parts.box_c[:, :kb], parts.box_h[:, :kb], parts.box_cos[:, :kb], parts.box_sin[:, :kb],
                       parts.box_ok[:, :kb], parts.cyl_c[:, :kc], parts.cyl_r[:, :kc], parts.cyl_hh[:, :kc],
                       parts.cyl_ok[:, :kc])
    # boxes: part frame = object frame shifted by c and turned by the part yaw
    c, h = parts.box_c[cls], parts.box_h[cls]  # [P, Kb, 3]
    cs, sn = parts.box_cos[cls][..., None], parts.box_sin[cls][..., None]  # [P, Kb, 1]
    ox = (o[:, None, 0] - c[..., 0])[..., None]
    oy = (o[:, None, 1] - c[..., 1])[..., None]
    oz = (o[:, None, 2] - c[..., 2])[..., None]  # [P, Kb, 1]
    dx, dy, dz = d[:, None, :, 0], d[:, None, :, 1], d[:, None, :, 2]  # [P, 1, R]
    o_p = (cs * ox + sn * oy, cs * oy - sn * ox, oz)
    d_p = (cs * dx + sn * dy, cs * dy - sn * dx, dz.expand(-1, c.shape[1], -1))
    tnear = tfar = None
    for i in range(3):
        di = torch.where(d_p[i].abs() < 1e-9, torch.full_like(d_p[i], 1e-9), d_p[i])
        inv = 1.0 / di
        mid, half = -o_p[i] * inv, h[..., i:i + 1] * inv.abs()
        tnear = mid - half if tnear is None else torch.maximum(tnear, mid - half)
        tfar = mid + half if tfar is None else torch.minimum(tfar, mid + half)
    ok = (tnear <= tfar) & (tnear > 0.05) & parts.box_ok[cls][..., None]
    depth = torch.where(ok, tnear, inf).amin(1)
    # cylinders about the object's z axis
    cc = parts.cyl_c[cls]  # [P, Kc, 3]
    r, hh = parts.cyl_r[cls][..., None], parts.cyl_hh[cls][..., None]
    ox = (o[:, None, 0] - cc[..., 0])[..., None]
    oy = (o[:, None, 1] - cc[..., 1])[..., None]
    oz = (o[:, None, 2] - cc[..., 2])[..., None]
    a = (dx * dx + dy * dy).clamp(min=1e-9)
    b = 2.0 * (ox * dx + oy * dy)
    q = ox * ox + oy * oy - r * r
    disc = b * b - 4.0 * a * q
    t_side = (-b - disc.clamp(min=0).sqrt()) / (2.0 * a)
    side_ok = (disc >= 0) & (t_side > 0.05) & ((oz + t_side * dz).abs() <= hh)
    best = torch.where(side_ok, t_side, inf)
    dz_safe = torch.where(dz.abs() < 1e-9, torch.full_like(dz, 1e-9), dz)
    for sign in (1.0, -1.0):
        t_cap = (sign * hh - oz) / dz_safe
        x, y = ox + t_cap * dx, oy + t_cap * dy
        best = torch.minimum(best, torch.where((t_cap > 0.05) & (x * x + y * y <= r * r), t_cap, inf))
    best = torch.where(parts.cyl_ok[cls][..., None], best, inf)
    depth = torch.minimum(depth, best.amin(1))
    return depth, observed, torch.isfinite(depth)


def render_shape(pose: Tensor, cls: Tensor, boxes: Tensor, view: CameraView, grid: int, classes: object) -> tuple[Tensor, Tensor, Tensor]:
    """Ray-cast each particle's class shape on a ``grid x grid`` lattice over ``boxes``: its
    bounding box (:func:`render_box_depth`), or its primitive parts where the class has more
    than one (:func:`render_parts_depth`; ``classes.parts`` None: boxes only).

    :param Tensor pose: shape [P, 6]; ``cls`` [P] long; ``boxes`` [P, 4] where the rays go
    :returns: rendered [P, R] (inf = miss), observed [P, R], hit [P, R]
    """
    ct = classes
    rendered, observed, hit = render_box_depth(pose, ct.size[cls], boxes, view, grid)  # type: ignore[attr-defined]
    parts = ct.parts  # type: ignore[attr-defined]
    if parts is not None:
        sub = torch.nonzero(parts.complex[cls]).flatten()
        if sub.numel():
            r_sub, _, h_sub = render_parts_depth(pose[sub], cls[sub], boxes[sub], view, grid, parts)
            rendered, hit = rendered.clone(), hit.clone()
            rendered[sub], hit[sub] = r_sub, h_sub
    return rendered, observed, hit


def visible_rays(rendered: Tensor, observed: Tensor, hit: Tensor, margin: float = OCCLUSION_MARGIN) -> Tensor:
    """The rays of a hypothesis that hit its shape and that no observed depth more than ``margin``
    nearer hides. [P, R] bool"""
    return hit & (observed > rendered - margin)


def visible_share(rendered: Tensor, observed: Tensor, hit: Tensor, margin: float = OCCLUSION_MARGIN) -> Tensor:
    """The share of a hypothesis's rays that hit its shape and that no observed depth more
    than ``margin`` nearer hides (4.3.2's "unoccluded": a frame says nothing against an object
    where something nearer covers it). 0 where no ray hits the shape.

    :param Tensor rendered: shape [P, R]; ``observed`` [P, R]; ``hit`` [P, R] bool
    :returns: shape [P]
    """
    return visible_rays(rendered, observed, hit, margin).float().sum(-1) / hit.float().sum(-1).clamp(min=1)


def visible_boxes(pose: Tensor, cls: Tensor, boxes: Tensor, view: CameraView, grid: int, classes: object,
                  margin: float = OCCLUSION_MARGIN) -> Tensor:
    """The image box of the part of each hypothesis the observed depth leaves visible: the hull
    of its :func:`visible_share` rays (each a ``1/grid`` cell of its projected box), what a
    detector that boxes the pixels it sees (seed 5.6.1) would report of it. Zeros where no ray
    is visible.

    :param Tensor pose: shape [P, 6]; ``cls`` [P]; ``boxes`` [P, 4] the projected boxes
    :returns: shape [P, 4]
    """
    rendered, observed, hit = render_shape(pose, cls, boxes, view, grid, classes)
    seen = visible_rays(rendered, observed, hit, margin).reshape(-1, grid, grid)  # [P, v, u]
    idx = torch.arange(grid, dtype=boxes.dtype)
    cols, rows = seen.any(1), seen.any(2)  # [P, u], [P, v]
    big = torch.tensor(float(grid))
    u0 = torch.where(cols, idx, big).amin(-1)
    u1 = torch.where(cols, idx + 1, -big).amax(-1)
    v0 = torch.where(rows, idx, big).amin(-1)
    v1 = torch.where(rows, idx + 1, -big).amax(-1)
    w, h = (boxes[:, 2] - boxes[:, 0]) / grid, (boxes[:, 3] - boxes[:, 1]) / grid
    out = torch.stack([boxes[:, 0] + u0 * w, boxes[:, 1] + v0 * h, boxes[:, 0] + u1 * w, boxes[:, 1] + v1 * h], -1)
    return torch.where(seen.flatten(1).any(-1)[:, None], out, torch.zeros_like(out))

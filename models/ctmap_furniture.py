"""Large furniture's pose from its own evidence (CT-Map on the product path, beyond seed 4.4).

A counter seen from the front, a sofa against a wall or a table seen from one side fills its
detection box with points of its near faces only; the particle filter's initial particles
(behind the box's centre point, yaw uniform, 4.4) then have to find a yaw and a depth that
the depth term of a few dozen rays hardly tells apart. Here the pose of a large object comes
from the points themselves, gathered over every frame in which the object was detected:

- :func:`box_points`: the world points of a detection box (a grid of its pixels
  back-projected), without the floor (z < ``floor_z``) and without what is above the
  class's height (objects standing on it, the wall behind);
- :func:`fit_footprint`: on the points near the class's top height, the yaw whose bounding rectangle of the points (robust
  percentiles) is smallest in area (rotating calipers on the near faces), the class's
  length put along the longer side; along each axis the class's extent is placed so that
  the observed span lies inside it, its near edge on the near edge of the points when the
  span is shorter than the object (the unseen part lies away from the camera). Objects
  standing on it (``support_xy``) must lie inside the footprint too: their positions join
  the points before the placement.

Everything is vectorised over the yaw candidates and the points. :func:`update_furniture`
is the filter's step for it (``CTMap._furniture``).
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import Tensor

from models.ctmap_potentials import CameraView


def box_points(view: CameraView, box: Tensor, height: float, grid: int = 20, floor_z: float = 0.03) -> Tensor:
    """World points [K, 3] of a ``grid`` x ``grid`` sample of a box's pixels with a depth
    reading, above the floor and at most ``height + 5 cm`` high."""
    u0, v0, u1, v1 = (float(b) for b in box)
    steps = (torch.arange(grid, dtype=torch.float32) + 0.5) / grid
    uu = (u0 + steps * (u1 - u0)).clamp(0, view.width - 1)
    vv = (v0 + steps * (v1 - v0)).clamp(0, view.height - 1)
    V, U = torch.meshgrid(vv, uu, indexing="ij")
    z = view.depth[V.long(), U.long()].float()
    ok = torch.isfinite(z) & (z > 0)
    K = view.K.float()
    x = (U - K[0, 2]) / K[0, 0] * z
    y = (V - K[1, 2]) / K[1, 1] * z
    cam = torch.stack([x[ok], y[ok], z[ok]], -1)
    T = view.T_world_cam.float()
    world = cam @ T[:3, :3].T + T[:3, 3]
    keep = (world[:, 2] > floor_z) & (world[:, 2] < height + 0.05)
    return world[keep]


def fit_footprint(points: Tensor, size: Tensor, camera_xy: Tensor, support_xy: Tensor | None = None,
                  yaw_steps: int = 36, lo_q: float = 0.03, hi_q: float = 0.97,
                  band: tuple[float, float] = (0.04, 0.03)) -> tuple[float, float, float, float] | None:
    """``(x, y, yaw, score)`` of a box of ``size`` [3] that explains ``points`` [K, 3] seen
    from ``camera_xy`` [2] (the mean camera position), or None with under 30 points.
    Only the points in a ``band`` (below, above) around the class's top height count: the
    top surface and the upper edge of the front faces, not what stands behind or below.
    ``score`` is the share of points inside the fitted footprint (+ 3 cm)."""
    h = float(size[2])
    top = (points[:, 2] >= h - band[0]) & (points[:, 2] <= h + band[1])
    points = points[top]
    if points.shape[0] < 30:
        return None
    xy = points[:, :2].double()
    if support_xy is not None and support_xy.numel():
        xy_all = torch.cat([xy, support_xy.double().reshape(-1, 2).repeat(8, 1)])
    else:
        xy_all = xy
    sx, sy = float(size[0]), float(size[1])
    yaws = torch.arange(yaw_steps, dtype=torch.float64) * (math.pi / yaw_steps)  # [Y] in [0, pi)
    c, s = yaws.cos(), yaws.sin()
    # coordinates along (cos, sin) and its normal, for every yaw: [Y, K]
    a = c[:, None] * xy[None, :, 0] + s[:, None] * xy[None, :, 1]
    b = -s[:, None] * xy[None, :, 0] + c[:, None] * xy[None, :, 1]
    qa = torch.quantile(a, torch.tensor([lo_q, hi_q], dtype=torch.float64), dim=1)  # [2, Y]
    qb = torch.quantile(b, torch.tensor([lo_q, hi_q], dtype=torch.float64), dim=1)
    ea, eb = qa[1] - qa[0], qb[1] - qb[0]
    area = ea * eb
    best = int(area.argmin())
    cam = camera_xy.double().reshape(2)
    candidates = []
    for yaw in (float(yaws[best]), float(yaws[best]) + math.pi / 2):
        u = torch.tensor([math.cos(yaw), math.sin(yaw)], dtype=torch.float64)
        n = torch.tensor([-math.sin(yaw), math.cos(yaw)], dtype=torch.float64)
        centre = []
        for axis, length in ((u, sx), (n, sy)):
            p = xy_all @ axis
            lo, hi = float(torch.quantile(p, lo_q)), float(torch.quantile(p, hi_q))
            cp = float(cam @ axis)
            if hi - lo >= length:
                centre.append(0.5 * (lo + hi))
            elif cp < lo:
                centre.append(lo + 0.5 * length)
            elif cp > hi:
                centre.append(hi - 0.5 * length)
            else:
                centre.append(0.5 * (lo + hi))
        cxy = centre[0] * u + centre[1] * n
        rel = xy - cxy
        inside = ((rel @ u).abs() <= 0.5 * sx + 0.03) & ((rel @ n).abs() <= 0.5 * sy + 0.03)
        # the observed spans should fit in the object's extents: excess is penalised
        pa, pb = xy @ u, xy @ n
        excess = max(0.0, float(torch.quantile(pa, hi_q) - torch.quantile(pa, lo_q)) - sx) + \
            max(0.0, float(torch.quantile(pb, hi_q) - torch.quantile(pb, lo_q)) - sy)
        score = float(inside.double().mean())
        candidates.append((score - excess, float(cxy[0]), float(cxy[1]), yaw, score))
    _, x, y, yaw, score = max(candidates)
    yaw = math.remainder(yaw, 2 * math.pi)
    return x, y, yaw, score


def fit_furniture(points: Tensor, camera_xy: Tensor, sizes: Tensor, probs: Tensor, support_xy: Tensor | None = None,
                  band: tuple[float, float] = (0.04, 0.03), prior_weight: float = 0.3) -> tuple[int, float, float, float, float] | None:
    """The candidate class and footprint the points support best: ``(k, x, y, yaw, score)``.

    Candidates are classes of ``sizes`` [K, 3] with belief ``probs`` [K]. A class is judged
    by its extent: the share of the points at its top height (a coffee table's 45 cm band is
    empty under a 74 cm table top) times the share of those inside its fitted footprint,
    plus ``prior_weight`` times its belief."""
    best: tuple[float, int, float, float, float, float] | None = None
    for k in range(sizes.shape[0]):
        h = float(sizes[k, 2])
        in_band = ((points[:, 2] >= h - band[0]) & (points[:, 2] <= h + band[1])).double().mean()
        fit = fit_footprint(points, sizes[k], camera_xy, support_xy, band=band)
        if fit is None:
            continue
        value = float(in_band) ** 0.5 * fit[3] + prior_weight * float(probs[k])
        if best is None or value > best[0]:
            best = (value, k, *fit)
    if best is None:
        return None
    return best[1], best[2], best[3], best[4], best[5]


def update_furniture(m: Any, view: CameraView, det_boxes: Tensor, det_scores: Tensor, assigned: Tensor) -> None:
    """Large furniture of the filter ``m`` (a :class:`models.ctmap.CTMap`) detected in this
    frame: gather its box's points (``m.evidence``), fit its class and footprint, keep the
    fit (``m.fitted``) and re-draw ``furniture_share`` of its particles there."""
    cfg, ct = m.config, m.classes
    best_pose, best_cls = m._best()
    large_cls = ct.size[:, :2].amax(-1) >= cfg.furniture_extent
    # furniture by its MAP class, or by the share its detections give large classes (a sofa
    # track that started from a false "cereal" box still gets its extent judged)
    share = (m.score_sum * large_cls).sum(-1) / m.score_sum.sum(-1).clamp(min=1e-9)
    big = large_cls[best_cls] | (share >= 0.2)
    detected = assigned.any(-1) & big
    if not bool(detected.any()):
        return
    # the associated detection that scores the object's class highest (its own box, not
    # that of an object on it or of a neighbour)
    own = det_scores.T[best_cls] * assigned  # [N, D]
    roi = det_boxes[own.argmax(-1)]
    cam = view.T_world_cam[:2, 3].float()
    M = m.config.num_particles
    large = torch.nonzero(ct.size[:, :2].amax(-1) >= cfg.furniture_extent).flatten()
    height = float(ct.size[large, 2].max()) if large.numel() else 2.0
    for i in torch.nonzero(detected).flatten().tolist():
        pts = box_points(view, roi[i], height)
        # candidate classes: the large ones the detections offer
        probs = m.score_sum[i, large] / m.score_sum[i].sum().clamp(min=1e-9)
        keep = (probs >= 0.05) | (large == best_cls[i])
        cands, probs = large[keep], probs[keep]
        if cands.numel() == 0:
            continue
        # within reach of the current estimate: not the wall or the sofa behind
        reach = 0.5 * float(ct.size[cands, :2].norm(dim=-1).max()) + 0.3
        pts = pts[(pts[:, :2] - best_pose[i, :2]).norm(dim=-1) < reach]
        if pts.shape[0]:
            rows = torch.cat([pts, cam.expand(pts.shape[0], 2)], -1)
            ev = torch.cat([m.evidence[i], rows])
            if ev.shape[0] > cfg.furniture_points:
                ev = ev[torch.randperm(ev.shape[0])[: cfg.furniture_points]]
            m.evidence[i] = ev
        ev = m.evidence[i]
        # objects standing on it (their best positions over its footprint at its height)
        # join the points
        near = (best_pose[:, :2] - best_pose[i, :2]).norm(dim=-1) < 0.6 * float(ct.size[best_cls[i], :2].norm())
        on = ((best_pose[:, 2] - float(ct.size[best_cls[i], 2])).abs() < 0.06) & near
        on[i] = False
        res = fit_furniture(ev[:, :3], ev[:, 3:5].mean(0), ct.size[cands], probs, best_pose[on, :2])
        if res is None or res[4] < cfg.furniture_min_score:
            continue
        c = int(cands[res[0]])
        fit = res[1:]
        x, y, yaw, _ = fit
        m.fitted[i] = (c, x, y, yaw)
        k = int(round(cfg.furniture_share * M))
        idx = torch.randperm(M)[:k]
        flip = (torch.rand(k) < 0.5).float() * math.pi  # a box's yaw is ambiguous by pi
        new = torch.stack([
            x + 0.02 * torch.randn(k), y + 0.02 * torch.randn(k), torch.zeros(k), torch.zeros(k), torch.zeros(k),
            torch.remainder(yaw + flip + 0.03 * torch.randn(k) + math.pi, 2 * math.pi) - math.pi,
        ], -1)
        m.pose[i, idx] = new
        m.cls[i, idx] = c
        m.logw[i] = torch.zeros(M)
        m.smc.fitness[:, i] = 0.0

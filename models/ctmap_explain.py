"""CT-Map's explained rays: the depth a mapped container already accounts for (seed 4.3.2, eq. 4.6).

Eq. 4.6's per-ray offset (:func:`models.ctmap_potentials.depth_log_similarity`) makes every ray
a likelihood ratio of "the object is there" against a background explanation of the pixel.
For an object standing in a mapped container, part of that background is known: the
container's own walls. A ray whose observed surface the container's most likely shape meets
(within ``2 sigma``, where the container itself gains from it) is explained by the map already,
so a hypothesis of the contained object that coincides with the wall explains nothing new: the
ratio of the ray is 1, not a gain; costs stay (a hypothesis the depth sees through still pays).
A ray on which the hypothesis lies behind the explained wall is hidden by it and scores as any
occluded ray of the frame (``occluded_score``: nothing in a frame without a detection), also
where the wall stands within ``4 sigma`` in front, which the plain ray cost counts as a wrong
depth (a can 4-6 cm behind its box's near wall paid the full cost on every hidden ray). Hidden
rays are never cheaper than an occlusion the depth shows, so no place behind a wall becomes a
refuge.

Without this, a can in a box seen over the rim from a second viewpoint and not detected there
gains most by sitting in the box's front wall: fully "visible" (the miss term's
``1 - p_d v`` at ``v = 1``, -0.92) and matching every wall pixel (+3.6), against +1.2 - 0.24 at
its place, a third visible (the unseen house's coke, round 11).
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from models.ctmap_potentials import CameraView
from models.ctmap_render import render_shape

__all__ = ["explained_rays", "holders"]


def holders(best_pose: Tensor, best_cls: Tensor, hits: Tensor, classes: Any, min_hits: float,
            tolerance: float = 0.02) -> Tensor:
    """Each object's holding container: the confirmed (``hits >= min_hits``) container whose
    footprint (its most likely particle's, turned by its yaw) holds the object's most likely
    particle's centre and whose height span holds its bottom (within ``tolerance``); the
    smallest such container where several do. Objects that are supports themselves (a box in a
    cabinet, a table) have none.

    :param Tensor best_pose: shape [N, 6]; ``best_cls`` [N] long; ``hits`` [N]
    :returns: shape [N] long, the holder's index or -1
    """
    ct = classes
    N = best_pose.shape[0]
    if N == 0:
        return torch.zeros(0, dtype=torch.long)
    size = ct.size[best_cls]  # [N, 3]
    cy, sy = best_pose[:, 5].cos(), best_pose[:, 5].sin()
    dx = best_pose[:, None, 0] - best_pose[None, :, 0]  # [i, j]
    dy = best_pose[:, None, 1] - best_pose[None, :, 1]
    lx, ly = cy[None] * dx + sy[None] * dy, -sy[None] * dx + cy[None] * dy
    inside = (lx.abs() <= size[None, :, 0] / 2) & (ly.abs() <= size[None, :, 1] / 2)
    z = best_pose[:, None, 2]
    span = (z >= best_pose[None, :, 2] - tolerance) & (z <= best_pose[None, :, 2] + size[None, :, 2])
    ok = (inside & span & ct.container[best_cls][None, :] & (hits >= min_hits)[None, :]
          & ~ct.support[best_cls][:, None] & ~torch.eye(N, dtype=torch.bool))
    area = (size[:, 0] * size[:, 1])[None, :].expand(N, N)
    pick = torch.where(ok, area, torch.full_like(area, float("inf"))).argmin(-1)
    return torch.where(ok.any(-1), pick, torch.full_like(pick, -1))


def explained_rays(rows: Tensor, boxes: Tensor, holder_pose: Tensor, holder_cls: Tensor, view: CameraView,
                   grid: int, classes: Any, sigma: float, rendered: Tensor) -> tuple[Tensor, Tensor]:
    """Which rays of each hypothesis a mapped holder explains: the holder's most likely shape
    (parts for complex classes, :func:`models.ctmap_render.render_shape`) cast on the same
    ``grid x grid`` lattice over ``boxes`` meets the observed surface within ``2 sigma`` (its own
    ray cost of eq. 4.6 is a gain there). One batched render of the selected rows' shapes.

    :param Tensor rows: shape [P] bool, the hypotheses that have a holder
    :param Tensor boxes: shape [P, 4] the hypotheses' ray boxes
    :param Tensor holder_pose: shape [P, 6] each hypothesis's holder (any value where ``rows`` is False);
        ``holder_cls`` [P] long
    :param Tensor rendered: shape [P, grid * grid] the hypotheses' own rendered depth on those rays
    :returns: explained [P, grid * grid] bool, and hidden (explained, the hypothesis more than
        ``2 sigma`` behind the holder's surface) [P, grid * grid] bool
    """
    P, R = boxes.shape[0], grid * grid
    out = torch.zeros(P, R, dtype=torch.bool)
    hidden = torch.zeros(P, R, dtype=torch.bool)
    sel = torch.nonzero(rows).flatten()
    if sel.numel() == 0:
        return out, hidden
    known, observed, hit = render_shape(holder_pose[sel], holder_cls[sel], boxes[sel], view, grid, classes)
    ex = hit & torch.isfinite(observed) & ((observed - known).abs() < 2.0 * sigma)
    out[sel] = ex
    hidden[sel] = ex & (rendered[sel] > known + 2.0 * sigma)
    return out, hidden

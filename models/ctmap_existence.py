"""Whether a mapped object exists: its detection rate, and under CT-Map its context (seed 4.3.3, eq. 4.1, 4.5).

The filter of Algorithm 1 keeps one particle set per track; a track started from a confused
view (a "Spoon" box on a fork), from a duplicate detection or from a false positive stays in
the map. Eq. 4.1 scores a map by the product of its potentials, so whether object ``i`` is
part of the map is a binary question with log-odds

    L_i = logit(r_i) + sum_{j stronger} e_j log phi_pen(i, j) + w1 B_cat(i) + w2 B_ins(i),

- ``r_i = (hits + 1) / (in-view frames + 2)``: the smoothed detection rate (the measurement's
  part; all T-Map has, ``CTMapConfig(use_context=False)``). A frame is evidence against an
  object only where the object would have been visible (4.3.2): :func:`in_view_weight` counts
  a frame in which the object was not detected by how much of its estimate's shape the frame's
  observed depth leaves unhidden (:func:`models.ctmap_render.visible_share`, the miss term's
  notion), from nothing below ``visible_min`` to a whole frame at ``visible_full`` (a pringles
  can under a cabinet's top, a coke below a box's rim: not a miss); a detected frame counts 1;
- ``phi_pen = exp(-kappa share_ij)``: the physical part of ``phi_cat`` ("no object intersection
  is allowed", 4.3.3) between the object and every *stronger* object (more detections: it
  explains more of what was seen there; then the higher ``r``; ``ExistenceConfig.strength_by_hits``)
  that it interpenetrates, ``share_ij`` the share of the smaller one's volume inside the
  other (oriented boxes, sampled; nothing counts inside a container it fits in); ``e_j`` the stronger
  one's own existence from its rate. Two tracks of one physical object cannot both exist:
  the weaker one (a duplicate, a confused view's track) loses, whatever its class;
- ``B_cat(i) = mean_j log((A[c_i, c_j] + f) / (mean_c A[c, c_j] + f))`` over the neighbours
  ``j`` (``Gamma(i)``, confirmed objects), weighted by their existence: the Bayes factor of the
  neighbours' classes under "a c_i is here" against "some object is here" with the category
  affinity ``A`` of ``phi_cat``;
- ``B_ins(i)``: the instance-level term ``phi_ins`` (learnt by ``end_visit``): for the
  neighbours whose offset to ``i`` was learnt in past visits, the mean log Bayes factor of
  the current offset under the learnt Gaussian against a uniform place within ``radius`` of the
  neighbour, ``log N(d; mu, Sigma) + log(pi R^2)``; only for objects detected in this visit
  (a track the past visit left behind and this visit never saw is not confirmed by it).

Every term is clipped to ``[-clip, clip]``; ``e_i = sigmoid(L_i)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from models.ctmap_potentials import CameraView, project_boxes
from models.ctmap_render import render_shape, visible_share

__all__ = ["ExistenceConfig", "existence", "in_view_weight"]


@dataclass(frozen=True)
class ExistenceConfig:
    """Settings of the existence posterior (module docstring)."""

    kappa: float = 6.0            # log phi_pen per unit of interpenetrated share
    tolerance: float = 0.015      # touching within this (m) is not interpenetrating
    affinity_floor: float = 0.05  # f of B_cat
    radius: float = 1.0           # R of B_ins (m)
    clip: float = 3.0
    grid: int = 4                 # sample points per box axis for the interpenetrated share
    #: the stronger of two interpenetrating tracks has more detections (then the higher rate); False: the
    #: higher rate first (round 10), which let a two-frame track of a confused view outrank its object's
    strength_by_hits: bool = True
    #: an object may be inside a container (no interpenetration) only if its footprint's sides are at most this
    #: share of the container's (a loofah's 9 cm in a 9.5 cm bowl, a cup in a mug: a confused view's track, not
    #: an object held); None: anything inside a container (round 10)
    fit_share: float | None = 0.8


def in_view_weight(pose: Tensor, cls: Tensor, in_view: Tensor, detected: Tensor, view: CameraView, classes: object,
                   grid: int, visible_min: float, visible_full: float) -> Tensor:
    """How much this frame counts among each object's in-view frames (the ``in view`` of ``r_i``).

    1 for a detected object; for one in the frustum (``in_view``) but not detected, the ramp
    ``clip((v - visible_min) / (visible_full - visible_min), 0, 1)`` of ``v``, the share of its
    estimate's shape (``pose`` [N, 6], ``cls`` [N]) rendered on its projected box that the
    observed depth does not hide (:func:`models.ctmap_render.visible_share`); 0 out of view.
    Batched over the objects. [N]
    """
    N = pose.shape[0]
    if N == 0:
        return torch.zeros(0)
    ct = classes
    boxes, _ = project_boxes(pose, ct.size[cls], view)  # type: ignore[attr-defined]
    rendered, observed, hit = render_shape(pose, cls, boxes, view, grid, ct)
    v = visible_share(rendered, observed, hit)
    ramp = ((v - visible_min) / max(visible_full - visible_min, 1e-6)).clamp(0.0, 1.0)
    return torch.where(detected, torch.ones_like(ramp), ramp) * in_view.float()


def _share_inside(pose: Tensor, size: Tensor, grid: int, tolerance: float) -> Tensor:
    """``S[i, j]``: the share of box i's volume inside box j (oriented boxes, ``grid^3`` points). [N, N]"""
    N = pose.shape[0]
    t = (torch.arange(grid, dtype=torch.float32) + 0.5) / grid - 0.5
    g = torch.stack(torch.meshgrid(t, t, t + 0.5, indexing="ij"), -1).reshape(-1, 3)  # [P, 3], z in [0, 1]
    tol = torch.minimum(torch.full_like(size, tolerance), 0.25 * size)  # a thin box keeps half its height
    local = g[None] * (size - 2 * tol)[:, None]  # [N, P, 3]
    local = local + torch.stack([torch.zeros_like(tol[:, 2]), torch.zeros_like(tol[:, 2]), tol[:, 2]], -1)[:, None]
    c, s = pose[:, 5].cos(), pose[:, 5].sin()
    world = torch.stack([pose[:, None, 0] + c[:, None] * local[..., 0] - s[:, None] * local[..., 1],
                         pose[:, None, 1] + s[:, None] * local[..., 0] + c[:, None] * local[..., 1],
                         pose[:, None, 2] + local[..., 2]], -1)  # [N, P, 3]
    rel = world[:, None] - pose[None, :, None, :3]  # [N(i), N(j), P, 3]
    cj, sj = c[None, :, None], s[None, :, None]
    lx = cj * rel[..., 0] + sj * rel[..., 1]
    ly = -sj * rel[..., 0] + cj * rel[..., 1]
    half = 0.5 * size[None, :, None, :]
    inside = (lx.abs() <= half[..., 0]) & (ly.abs() <= half[..., 1]) & (rel[..., 2] >= 0) & (rel[..., 2] <= 2 * half[..., 2])
    share = inside.float().mean(-1)
    return share * ~torch.eye(N, dtype=torch.bool)


def existence(pose: Tensor, cls: Tensor, hits: Tensor, in_view: Tensor, classes: object, use_context: bool,
              neighbour: Tensor | None = None, ins_mean: Tensor | None = None, ins_var: Tensor | None = None,
              ins_known: Tensor | None = None, seen_now: Tensor | None = None, w_cat: float = 0.5, w_ins: float = 0.5,
              cfg: ExistenceConfig | None = None) -> Tensor:
    """``e_i`` [N] (module docstring).

    :param Tensor pose: shape [N, 6] the estimates; ``cls`` [N] long their classes
    :param Tensor hits: shape [N] detected frames; ``in_view`` [N] frames in view
    :param Tensor neighbour: shape [N, N] bool ``Gamma(i)`` (confirmed neighbours)
    :param Tensor ins_mean: shape [N, N, 3] learnt offsets; ``ins_var`` [N, N]; ``ins_known`` [N, N] bool
    :param Tensor seen_now: shape [N] bool, detected in the current visit
    """
    cfg = cfg or ExistenceConfig()
    rate = (hits + 1) / (in_view + 2)
    base = torch.log(rate) - torch.log1p(-rate.clamp(max=1 - 1e-6))
    if not use_context or pose.shape[0] < 2:
        return torch.sigmoid(base)
    size = classes.size[cls]  # type: ignore[attr-defined]
    container = classes.container[cls]  # type: ignore[attr-defined]
    share = _share_inside(pose, size, cfg.grid, cfg.tolerance)
    vol = size.prod(-1)
    # the smaller one's share inside the larger one, in both orders; nothing inside a container
    smaller_i = vol[:, None] <= vol[None, :]
    pen = torch.where(smaller_i, share, share.T)
    if cfg.fit_share is None:
        held = container[None, :] | container[:, None]
    else:  # only what fits in the container's footprint may be inside it (a cup does not fit in a mug)
        foot = size[:, :2].sort(-1, descending=True).values  # [N, 2] long side, short side
        fits = (foot[:, None] <= cfg.fit_share * foot[None, :]).all(-1)  # [i, j]: i fits inside j
        held = (container[None, :] & fits) | (container[:, None] & fits.T)
    pen = torch.where(held, torch.zeros_like(pen), pen)
    # which of two tracks in one volume is the object: the one that explains more of the detections there (a
    # confused view's track of 2 detections in 2 frames has the higher rate, 0.75, than the object's own track
    # of 17 in 24, 0.69, but explains 2 detections, not 17); the rate breaks ties
    strength = hits + rate if cfg.strength_by_hits else rate + 1e-3 * hits / (1 + hits.max())
    stronger = strength[None, :] > strength[:, None]  # [i, j]: j stronger than i
    e0 = torch.sigmoid(base)
    log_pen = (-cfg.kappa * pen * stronger * e0[None, :]).sum(-1).clamp(min=-cfg.clip)
    L = base + log_pen
    if neighbour is None:
        return torch.sigmoid(L)
    nb = neighbour.float() * e0[None, :]
    n = nb.sum(-1).clamp(min=1e-6)
    A = classes.affinity  # type: ignore[attr-defined]
    f = cfg.affinity_floor
    b_cat = torch.log((A[cls[:, None], cls[None, :]] + f) / (A[:, cls].mean(0)[None, :] + f))
    B_cat = ((b_cat.clamp(-cfg.clip, cfg.clip) * nb).sum(-1) / n) * (neighbour.any(-1))
    L = L + w_cat * B_cat
    if ins_known is not None and ins_mean is not None and ins_var is not None:
        known = ins_known & neighbour
        offset = pose[:, None, :3] - pose[None, :, :3]
        d2 = ((offset - ins_mean) ** 2)[..., :2].sum(-1)
        var = ins_var.clamp(min=1e-4)
        bf = -0.5 * d2 / var - torch.log(2 * math.pi * var) + math.log(math.pi * cfg.radius**2)
        kn = known.float()
        B_ins = (bf.clamp(-cfg.clip, cfg.clip) * kn).sum(-1) / kn.sum(-1).clamp(min=1)
        if seen_now is not None:
            B_ins = B_ins * seen_now
        L = L + w_ins * B_ins
    return torch.sigmoid(L)

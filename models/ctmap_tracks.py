"""CT-Map's data association and track management (seed 4.4), batched where it counts.

- :func:`associate`: the frame's detections to the mapped objects (each detection to at
  most one object), by box overlap among objects whose class belief is compatible.
- :func:`detection_roi`: per object the box of its associated detections, where the depth
  term casts its rays.
- :func:`update_tentative`: detections no mapped object explains are chained across frames
  into :class:`Tentative` tracks by their 3-D near-surface points (the camera moves too fast
  for small boxes to overlap) or by IoU where depth is missing.
- :func:`initial_particles`: a confirmed track's particles, classes from its summed score
  vector and poses behind the 3-D point of its box, yaw uniform (4.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
from torch import Tensor

from models.ctmap_io import centre_point
from models.ctmap_potentials import CameraView, box_area, io_min, iou, project_boxes
from models.ctmap_render import visible_boxes
from models.ctmap_types import ClassTable, CTMapConfig

__all__ = ["Tentative", "associate", "detection_roi", "initial_particles", "update_tentative"]


@dataclass
class Tentative:
    """A chain of unexplained detections that is not a mapped object yet."""

    box: Tensor           # [4] its last box
    scores: Tensor        # [C] summed score vectors
    frames: int           # detections chained
    last: int             # frame index of the last one
    points: list[Tensor] = field(default_factory=list)  # [3] near-surface points, world


def associate(pose: Tensor, cls: Tensor, logw: Tensor, classes: ClassTable, view: CameraView, det_boxes: Tensor,
              det_scores: Tensor, cfg: CTMapConfig, best: tuple[Tensor, Tensor] | None = None) -> tuple[Tensor, Tensor, Tensor]:
    """Detections to objects, each detection to at most one object: by the IoU of the boxes
    (of the weighted mean particle box, or the weighted mean over the particles' boxes),
    among the objects whose class belief is compatible with the detection's scores. With
    ``assoc_visible_grid`` the box of each object's most likely particle is also compared by
    the part of it the observed depth leaves visible (:func:`models.ctmap_render.visible_boxes`):
    a detector boxes what it sees, so a can standing in a box is reported by its top above the
    rim, a box its full projection would overlap by far less than ``assoc_iou``.

    :param Tensor pose: shape [N, M, 6]; ``cls`` [N, M] long; ``logw`` [N, M]
    :param Tensor det_boxes: shape [D, 4]; ``det_scores`` [D, C]
    :param best: each object's most likely particle (pose [N, 6], class [N]; the filter's
        fitness, which survives a resampling); None: the highest ``logw``
    :returns: assigned [N, D] bool, explained [D] bool (a detection some object accounts
        for, so that it starts no track), in_view [N] bool
    """
    ct = classes
    N, M = cls.shape
    D = det_boxes.shape[0]
    boxes, vis = project_boxes(pose.reshape(N * M, 6), ct.size[cls].reshape(N * M, 3), view,
                               ct.view_range(cls.reshape(-1), cfg.max_range))
    boxes, vis = boxes.reshape(N, M, 4), vis.reshape(N, M)
    w = torch.softmax(logw, -1) * vis
    in_view = w.sum(-1) > 0.5 * torch.softmax(logw, -1).sum(-1)
    mean_box = (w[..., None] * boxes).sum(1) / w.sum(-1, keepdim=True).clamp(min=1e-9)
    if D == 0 or N == 0:
        return torch.zeros(N, D, dtype=torch.bool), torch.zeros(D, dtype=torch.bool), in_view
    part_iou = iou(boxes.reshape(N * M, 4), det_boxes).reshape(N, M, D)
    geo = torch.maximum(iou(mean_box, det_boxes), (w[..., None] * part_iou).sum(1) / w.sum(-1)[:, None].clamp(min=1e-9))
    if cfg.assoc_visible_grid > 0:
        if best is None:
            k, ar = logw.argmax(-1), torch.arange(N)
            best = (pose[ar, k], cls[ar, k])
        b_box, b_vis = project_boxes(best[0], ct.size[best[1]], view, ct.view_range(best[1], cfg.max_range))
        seen = visible_boxes(best[0], best[1], b_box, view, cfg.assoc_visible_grid, ct)
        geo = torch.maximum(geo, iou(seen, det_boxes) * b_vis[:, None])
    belief = torch.zeros(N, len(ct.names)).scatter_add_(1, cls, torch.softmax(logw, -1))
    compat = belief @ (det_scores / det_scores.sum(-1, keepdim=True).clamp(min=1e-9)).T  # [N, D]
    ov = geo * (compat > cfg.assoc_compat) * in_view[:, None]
    best = (ov * compat).argmax(0)
    assigned = torch.zeros(N, D, dtype=torch.bool)
    ok = ov[best, torch.arange(D)] > cfg.assoc_iou
    assigned[best[ok], torch.arange(D)[ok]] = True
    part = part_iou.amax(1)
    ratio = box_area(mean_box)[:, None] / box_area(det_boxes)[None, :].clamp(min=1e-6)
    nested = (io_min(mean_box, det_boxes) > 0.7) & (ratio > 0.5) & (ratio < 2.0) & in_view[:, None]
    # explained only by an object that could have fired it: a track believed to be cereal
    # does not swallow the sofa's detections without taking them (nor stop a sofa track)
    fits = compat > cfg.assoc_compat
    explained = ok | ((part > cfg.explained_iou) & fits).any(0) | (nested & fits).any(0)
    return assigned, explained, in_view


def detection_roi(det_boxes: Tensor, assigned: Tensor) -> Tensor:
    """Per object the union of the boxes of its associated detections.

    :param Tensor det_boxes: shape [D, 4]
    :param Tensor assigned: shape [N, D] bool
    :returns: shape [N, 4] (zeros for an object without a detection)
    """
    N, D = assigned.shape
    if D == 0:
        return torch.zeros(N, 4)
    big = torch.tensor(1e9)
    lo = torch.where(assigned[..., None], det_boxes[None, :, :2], big).amin(1)
    hi = torch.where(assigned[..., None], det_boxes[None, :, 2:], -big).amax(1)
    return torch.where(assigned.any(-1)[:, None], torch.cat([lo, hi], -1), torch.zeros(N, 4))


def update_tentative(tentative: list[Tentative], view: CameraView, det_boxes: Tensor, det_scores: Tensor,
                     fresh: list[int], frame: int, classes: ClassTable, cfg: CTMapConfig) -> list[Tentative]:
    """Chain this frame's unexplained detections (indices ``fresh`` into ``det_boxes`` [D, 4],
    ``det_scores`` [D, C]) onto the tentative tracks still alive, or start new ones.

    :returns: the tentative tracks after this frame (confirmed ones included: the caller
        starts a track from every one with ``frames >= track_min_frames`` seen in ``frame``)
    """
    keep = [t for t in tentative if frame - t.last <= cfg.track_max_gap + 1]
    if not fresh:
        return keep
    boxes = det_boxes[fresh]
    used: set[int] = set()
    points = torch.stack([centre_point(view, det_boxes[d]) for d in fresh])  # [F, 3]
    unit = det_scores[fresh] / det_scores[fresh].sum(-1, keepdim=True).clamp(min=1e-9)
    extent = classes.size[:, :2].amax(-1)  # [C]
    for tent in keep:
        # the same thing seen again: its 3-D point within assoc_dist or a third of the
        # expected size of the object (a table's near surface point moves by decimetres as the
        # camera goes round it), or its box overlapping where depth is missing; and a
        # compatible score vector
        probs = tent.scores / tent.scores.sum().clamp(min=1e-9)
        reach = max(cfg.assoc_dist, float(probs @ extent) / 3)
        dist3 = (points - tent.points[-1]).norm(dim=-1)
        close = (torch.isfinite(dist3) & (dist3 < reach)) | (iou(tent.box[None], boxes)[0] > cfg.assoc_iou)
        compat = unit @ probs
        score = torch.where(close & (compat > 0.05), compat, torch.zeros_like(compat))
        if used:
            score[list(used)] = 0
        j = int(score.argmax())
        if float(score[j]) > 0:
            used.add(j)
            d = fresh[j]
            tent.box, tent.frames, tent.last = det_boxes[d], tent.frames + 1, frame
            tent.scores = tent.scores + det_scores[d]
            tent.points.append(points[j])
    for j, d in enumerate(fresh):
        if j not in used:
            keep.append(Tentative(det_boxes[d], det_scores[d].clone(), 1, frame, [points[j]]))
    return keep


def initial_particles(view: CameraView, tent: Tentative, classes: ClassTable, M: int) -> tuple[Tensor, Tensor] | None:
    """Initial particles (4.4): class from the summed score vector, pose behind the box's
    last 3-D point along the horizontal viewing ray, yaw uniform.

    :returns: cls [M] long and pose [M, 6], or None when no point of the track has depth
    """
    points = [p for p in tent.points if torch.isfinite(p).all()]
    if not points:
        return None
    C = len(classes.names)
    probs = tent.scores / tent.scores.sum().clamp(min=1e-9)
    probs = 0.98 * probs + 0.02 / C
    cls = torch.multinomial(probs, M, replacement=True)
    centre = points[-1]
    cam = view.T_world_cam[:3, 3].float()
    ray = centre - cam
    ray_h = torch.stack([ray[0], ray[1]]) / ray[:2].norm().clamp(min=1e-6)
    size = classes.size[cls]
    depth = torch.rand(M) * 0.5 * size[:, :2].amax(-1)
    x = centre[0] + ray_h[0] * depth + 0.02 * torch.randn(M)
    y = centre[1] + ray_h[1] * depth + 0.02 * torch.randn(M)
    z = (centre[2] - torch.rand(M) * size[:, 2]).clamp(min=0.0)
    yaw = (torch.rand(M) * 2 - 1) * math.pi
    return cls, torch.stack([x, y, z, torch.zeros(M), torch.zeros(M), yaw], -1)

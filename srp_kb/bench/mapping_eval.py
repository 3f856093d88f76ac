"""Scoring for ``srp bench mapping`` (seed 4.6.1): map boxes, VOC AP per class, error kinds.

- :func:`map_boxes`: every map object visible in a frame as (label, score, box) (fig. 4.4 b,
  c): its shape ray-cast on its projected box, the box of the rays that hit it unoccluded.
- :class:`APAccumulator`: VOC average precision (all-point interpolation) at IoU >= 0.5 per
  class; :meth:`APAccumulator.per_class` the AP of each class (mAP is their mean).
- :func:`error_kinds`: per ground-truth instance whether the map has it right (a box of its
  class at IoU >= 0.5), with the wrong class (only another class's box overlaps that well),
  mislocated (a box of its class at 0.1 <= IoU < 0.5) or missed; and per predicted box
  whether it is a true positive, a wrong class, mislocated or a phantom (nothing under it).
  These say where a method's AP goes, and where one method's lift over another comes from.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
import torch

from models.ctmap import ClassTable, MapObject
from models.ctmap_potentials import project_boxes
from models.ctmap_render import render_parts_depth
from srp_kb.sim.detector import box_iou

Pred = tuple[str, float, tuple]
Truth = tuple[str, tuple]


def map_boxes(estimates: list[MapObject], classes: ClassTable, view: Any, grid: int = 24) -> list[Pred]:
    """(label, score, box) of every map object visible in ``view`` (a CameraView); the score
    is the class belief times the track's detection rate."""
    if not estimates:
        return []
    pose = torch.tensor([e.pose for e in estimates])
    cls = torch.tensor([classes.index(e.cls) for e in estimates])
    boxes, in_view = project_boxes(pose, classes.size[cls], view)
    assert classes.parts is not None
    rendered, observed, hit = render_parts_depth(pose, cls, boxes, view, grid, classes.parts)
    seen = hit & (observed > rendered - 0.05)
    steps = (torch.arange(grid) + 0.5) / grid
    su, sv = torch.meshgrid(steps, steps, indexing="xy")
    out = []
    for i, e in enumerate(estimates):
        if not bool(in_view[i]) or int(seen[i].sum()) < 3 or float(seen[i].sum()) < 0.2 * float(hit[i].sum()):
            continue
        b = boxes[i]
        cw, ch = float(b[2] - b[0]) / grid, float(b[3] - b[1]) / grid
        u = b[0] + su.reshape(-1)[seen[i]] * (b[2] - b[0])
        v = b[1] + sv.reshape(-1)[seen[i]] * (b[3] - b[1])
        box = (float(u.min()) - cw / 2, float(v.min()) - ch / 2, float(u.max()) + cw / 2, float(v.max()) + ch / 2)
        out.append((e.cls, float(e.class_belief.get(e.cls, 0.0)) * e.existence, box))
    return out


class APAccumulator:
    """VOC average precision per class (all-point interpolation), IoU >= 0.5."""

    def __init__(self) -> None:
        self.scored: dict[str, list[tuple[float, bool]]] = {}
        self.positives: dict[str, int] = {}

    def add_frame(self, preds: list[Pred], truth: list[Truth]) -> None:
        for cls, _ in truth:
            self.positives[cls] = self.positives.get(cls, 0) + 1
        used = [False] * len(truth)
        for cls, score, box in sorted(preds, key=lambda p: -p[1]):
            best, j = 0.0, -1
            for k, (tc, tb) in enumerate(truth):
                if tc == cls and not used[k]:
                    o = box_iou(box, tb)
                    if o > best:
                        best, j = o, k
            hit = best >= 0.5
            if hit:
                used[j] = True
            self.scored.setdefault(cls, []).append((score, hit))

    def per_class(self) -> dict[str, float]:
        """AP of every class with ground truth."""
        aps = {}
        for cls, n in self.positives.items():
            pts = sorted(self.scored.get(cls, []), key=lambda p: -p[0])
            tp = np.cumsum([h for _, h in pts]) if pts else np.zeros(0)
            fp = np.cumsum([not h for _, h in pts]) if pts else np.zeros(0)
            rec = tp / n if len(pts) else np.zeros(0)
            prec = tp / np.maximum(tp + fp, 1e-9) if len(pts) else np.zeros(0)
            mrec = np.concatenate([[0.0], rec, [1.0]])
            mpre = np.concatenate([[0.0], prec, [0.0]])
            for i in range(len(mpre) - 2, -1, -1):
                mpre[i] = max(mpre[i], mpre[i + 1])
            idx = np.nonzero(mrec[1:] != mrec[:-1])[0]
            aps[cls] = float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1]))
        return aps

    def mean_ap(self) -> float:
        aps = self.per_class()
        return float(np.mean(list(aps.values()))) if aps else 0.0


def error_kinds(preds: list[Pred], truth: list[Truth]) -> Counter:
    """Counts of one frame's truth kinds (``right``, ``wrong class``, ``mislocated``,
    ``missed``) and prediction kinds (``FP wrong class``, ``FP mislocated``, ``FP phantom``)."""
    out: Counter = Counter()
    for tc, tb in truth:
        same = max((box_iou(b, tb) for c, _, b in preds if c == tc), default=0.0)
        other = max((box_iou(b, tb) for c, _, b in preds if c != tc), default=0.0)
        out["right" if same >= 0.5 else "wrong class" if other >= 0.5 else "mislocated" if same > 0.1 else "missed"] += 1
    for c, _, b in preds:
        if any(tc == c and box_iou(b, tb) >= 0.5 for tc, tb in truth):
            continue
        o = max((box_iou(b, tb) for _, tb in truth), default=0.0)
        out["FP wrong class" if o >= 0.5 else "FP mislocated" if o > 0.1 else "FP phantom"] += 1
    return out

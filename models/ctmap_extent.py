"""Class evidence from a detection's metric extent (CT-Map on the product path, beyond seed 4.3.2).

The detector's score vector says what a box looks like, not how large the thing in it is: a
sofa track that a few frames scored as a cereal box, or whose particles drifted to a small
class that explains a patch of its cushions well, is not refuted by the score vector of a
frame in which it is missed. The box and the depth inside it say more: the thing spans about
``max(u1 - u0, v1 - v0) * z_near / f`` metres (the box's angular extent at the depth of its
near surface, ``z_near`` a low quantile of the box's depth readings). Nothing larger than its
class can fill a box, a partial view or an occluder only makes the span smaller, so the
evidence is one-sided: a class whose bounding-box diagonal ``diag_c`` is smaller than the
apparent span is penalised,

    log e(s | c) = -(max(0, s - slack * diag_c - margin) / (tol_rel * diag_c + tol_abs))^2,

clipped at ``floor`` per detection (a wrong association costs a bounded amount), and every
class that is large enough scores 0. CT-Map sums it per object over its associated detections
(``CTMap.extent_ll``), like the score vectors, and weighs particles and class redraws with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from models.ctmap_potentials import CameraView

__all__ = ["ExtentConfig", "apparent_extent", "extent_log_likelihood"]


@dataclass(frozen=True)
class ExtentConfig:
    """Settings of the extent evidence (module docstring)."""

    grid: int = 8            # depth samples per box side
    near_quantile: float = 0.25
    slack: float = 1.3       # box jitter and perspective: a span up to 1.3 diag is explained
    margin: float = 0.05     # metres
    tol_rel: float = 0.15
    tol_abs: float = 0.05
    floor: float = -12.0     # per detection


def apparent_extent(view: CameraView, boxes: Tensor, grid: int = 8, quantile: float = 0.25) -> Tensor:
    """Metres each box spans at the depth of its near surface; NaN where it has no depth.

    :param Tensor boxes: shape [D, 4] (u0, v0, u1, v1) pixels
    :returns: shape [D]
    """
    D = boxes.shape[0]
    if D == 0:
        return torch.zeros(0)
    steps = (torch.arange(grid, dtype=torch.float32) + 0.5) / grid
    u = boxes[:, 0:1] + steps[None] * (boxes[:, 2:3] - boxes[:, 0:1])  # [D, G]
    v = boxes[:, 1:2] + steps[None] * (boxes[:, 3:4] - boxes[:, 1:2])
    uu = u[:, None, :].expand(D, grid, grid).clamp(0, view.width - 1).long()
    vv = v[:, :, None].expand(D, grid, grid).clamp(0, view.height - 1).long()
    z = view.depth.float()[vv, uu].reshape(D, -1)
    z = torch.where(torch.isfinite(z) & (z > 0), z, torch.full_like(z, float("nan")))
    near = torch.nanquantile(z, quantile, dim=-1)  # [D]
    K = view.K.float()
    span = torch.maximum((boxes[:, 2] - boxes[:, 0]) / K[0, 0], (boxes[:, 3] - boxes[:, 1]) / K[1, 1])
    return span * near


def extent_log_likelihood(span: Tensor, size: Tensor, config: ExtentConfig | None = None) -> Tensor:
    """``log e(s | c)`` of the module docstring for every box and class.

    :param Tensor span: shape [D] metres (NaN: no evidence, 0 for every class)
    :param Tensor size: shape [C, 3] class sizes
    :returns: shape [D, C], <= 0
    """
    cfg = config or ExtentConfig()
    diag = size.float().norm(dim=-1)  # [C]
    excess = (span[:, None] - cfg.slack * diag[None] - cfg.margin).clamp(min=0)
    ll = -(excess / (cfg.tol_rel * diag[None] + cfg.tol_abs)) ** 2
    ll = ll.clamp(min=cfg.floor)
    return torch.where(torch.isfinite(span)[:, None], ll, torch.zeros_like(ll))

"""CT-Map's inputs from the simulator, and the 3-D point of a detection (seed 4.4).

``camera_view`` and ``detections_tensors`` turn sim-sense ``Frame`` / ``Detection`` objects
into the tensors :class:`models.ctmap.CTMap` reads; ``centre_point`` is the 3-D point at
the centre region of a box that initialises a track and associates boxes across frames.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from models.ctmap_potentials import CameraView


def centre_point(view: CameraView, box: Tensor, quantile: float = 0.3) -> Tensor:
    """3-D point (world) of the object's near surface in the middle third of a box. [3].

    The median of the points whose depth lies within 0.1 of ``quantile`` in the depth
    distribution of that region: the object is the nearest surface in its own box, and what
    is seen behind or through it (the floor under a table) lies deeper, so that a plain median
    can jump from the table top to the floor from one frame to the next."""
    u0, v0, u1, v1 = (float(b) for b in box)
    du, dv = (u1 - u0) / 3, (v1 - v0) / 3
    ua, ub = int(max(0, u0 + du)), int(min(view.width, max(u0 + du + 1, u1 - du)))
    va, vb = int(max(0, v0 + dv)), int(min(view.height, max(v0 + dv + 1, v1 - dv)))
    patch = view.depth[va:vb, ua:ub].float()
    if patch.numel() == 0:
        return torch.full((3,), float("nan"))
    vv, uu = torch.meshgrid(torch.arange(va, vb), torch.arange(ua, ub), indexing="ij")
    ok = torch.isfinite(patch) & (patch > 0)
    if not ok.any():
        return torch.full((3,), float("nan"))
    z = patch[ok]
    lo = torch.quantile(z, max(0.0, quantile - 0.1), interpolation="lower")
    hi = torch.quantile(z, min(1.0, quantile + 0.1), interpolation="higher")
    near = (z >= lo) & (z <= hi)
    K = view.K.float()
    x = (uu[ok].float() + 0.5 - K[0, 2]) / K[0, 0] * z
    y = (vv[ok].float() + 0.5 - K[1, 2]) / K[1, 1] * z
    cam = torch.stack([x, y, z], -1)[near].median(0).values
    T = view.T_world_cam.float()
    return T[:3, :3] @ cam + T[:3, 3]


def camera_view(frame: object) -> CameraView:
    """A :class:`CameraView` from a sim-sense ``Frame`` (depth, intrinsics, T_world_cam, time)."""
    intr = frame.intrinsics  # type: ignore[attr-defined]
    K = torch.tensor(np.asarray(intr.K(), dtype=np.float32))
    return CameraView(
        depth=torch.as_tensor(np.asarray(frame.depth, dtype=np.float32)),  # type: ignore[attr-defined]
        K=K,
        T_world_cam=torch.as_tensor(np.asarray(frame.T_world_cam, dtype=np.float32)),  # type: ignore[attr-defined]
        time=float(frame.time),  # type: ignore[attr-defined]
    ).with_floor()


def detections_tensors(detections: Sequence[object], num_classes: int) -> tuple[Tensor, Tensor]:
    """Boxes [D, 4] and score vectors [D, C] from sim-sense ``Detection`` objects."""
    if not detections:
        return torch.zeros(0, 4), torch.zeros(0, num_classes)
    boxes = torch.tensor([list(d.box) for d in detections], dtype=torch.float32)  # type: ignore[attr-defined]
    scores = torch.tensor(np.stack([np.asarray(d.scores, dtype=np.float32) for d in detections]))  # type: ignore[attr-defined]
    return boxes, scores

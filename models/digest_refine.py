"""DIGEST seeded at a believed pose: re-estimate one object cheaply (seed 3.4.1.2, 3.5.2).

In the closed loop of ``do`` the robot already believes where an object is (its earlier
estimate, or where it put it).  ``refine_object`` runs the same bootstrap particle filter
as ``models.digest`` (diffusion of eq. 3.4, weight exp(-lambda_r d) of eq. 3.5, rendered by
``models.render`` for all particles at once) with the particles started about the believed
pose instead of about a detection box, and the region of interest the believed pose's
projected bounding box (or a given detection box) grown by a margin, every other believed
object fixed in the rendered scene.  For objects without a symmetry axis a share of the
particles start at the believed yaw plus a quarter / half turn, so that a yaw confusion of
a flat box (a tray, a plate) can be undone.  ``box_of_pose`` projects a pose's bounding box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pyro
import torch
from pyro.infer.smcfilter import SMCFailed
from scipy.spatial.transform import Rotation

from models.digest import DigestConfig, EstimatedObject, _grid, _top
from models.digest_filter import (
    PoseFilterGuide,
    PoseFilterModel,
    PoseSMC,
    _Best,
    _centred,
    _schedule,
    centre_to_scene_pose,
    depth_log_likelihood,
    log_weight,
)
from models.pose_metrics import object_model
from models.render import _FIELDS, DepthRenderer

Pose6 = tuple[float, float, float, float, float, float]


def centre_pose(pose: Sequence[float], size: Sequence[float]) -> np.ndarray:
    """Scene pose (bottom-face centre) -> [6] (bounding-box centre xyz, roll pitch yaw)."""
    rot = Rotation.from_euler("xyz", pose[3:6])
    c = np.asarray(pose[:3], dtype=float) + rot.apply([0.0, 0.0, float(size[2]) / 2.0])
    return np.concatenate([c, np.asarray(pose[3:6], dtype=float)])


def box_of_pose(pose: Sequence[float], size: Sequence[float], intrinsics: Any, T_world_cam: np.ndarray,
                margin: float = 0.0) -> tuple[float, float, float, float] | None:
    """Pixel box (u0, v0, u1, v1) of a pose's bounding box grown by ``margin`` (m) on every
    side, clipped to the image; None when it is behind the camera or outside the image."""
    rot = Rotation.from_euler("xyz", pose[3:6]).as_matrix()
    half = np.asarray(size, dtype=float) / 2.0 + margin
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    centre = centre_pose(pose, size)[:3]
    corners = centre + (signs * half) @ rot.T                      # [8, 3]
    T = np.asarray(T_world_cam, dtype=float)
    pc = (corners - T[:3, 3]) @ T[:3, :3]
    if np.any(pc[:, 2] <= 1e-3):
        return None
    u = intrinsics.fx * pc[:, 0] / pc[:, 2] + intrinsics.cx
    v = intrinsics.fy * pc[:, 1] / pc[:, 2] + intrinsics.cy
    u0, u1 = max(float(u.min()), 0.0), min(float(u.max()), float(intrinsics.width - 1))
    v0, v1 = max(float(v.min()), 0.0), min(float(v.max()), float(intrinsics.height - 1))
    if u1 - u0 < 2 or v1 - v0 < 2:
        return None
    return (u0, v0, u1, v1)


def refine_object(frames: Any, cls: str, size: Sequence[float] | None, pose: Sequence[float],
                  fixed: Sequence[Any], config: DigestConfig, seed: int = 0, *,
                  box: tuple[float, float, float, float] | None = None, spread: float = 0.02,
                  turn_fraction: float = 0.3, class_belief: dict[str, float] | None = None,
                  window: float | None = None) -> EstimatedObject | None:
    """One object's DIGEST filter started about ``pose`` (eqs. 3.3-3.5); None when the
    object's region is not in the frame.

    :param frames: one ``Frame`` or several (views of the same scene): the log weight is
        the mean over the frames that see the region of eq. 3.5's log weight.
    :param fixed: the other believed objects and the furniture (``cls``, ``pose``, ``size``),
        rendered as the background of every particle; the highest top is the support surface.
    :param box: the region of interest (a detection box, single frame); default the projected bounding
        box of ``pose`` grown by ``spread`` + 3 cm.
    :param spread: initial standard deviation of the particles' positions (m).
    :param turn_fraction: share of particles started a quarter or half turn away in yaw
        (objects without a symmetry axis).
    :param window: when given, a planar search instead: the particles start uniformly
        within +-``window`` (m) of the believed x, y and with uniform yaw, at the believed
        height, roll and pitch, which it keeps (an object resting on a known surface), the
        region of interest growing by the window.
    """
    model = object_model(cls, tuple(size) if size is not None else None)
    frame_list = list(frames) if isinstance(frames, (list, tuple)) else [frames]
    grow = (window if window is not None else spread) + 0.03
    pyro.set_rng_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    support_z = max((_top(o) for o in fixed), default=-1e6)
    views = []
    for frame in frame_list:
        roi = box if box is not None and len(frame_list) == 1 else box_of_pose(
            pose, model.size, frame.intrinsics, frame.T_world_cam, margin=grow)
        if roi is None:
            continue
        r = DepthRenderer(frame.intrinsics, frame.T_world_cam, device=config.device, compiled=config.compiled)
        rays = r.rays(roi, _grid(roi, config))
        obs, scale = r.observed(frame.depth, rays), rays.point_scale()
        fixed_scene = [(r.primitives(object_model(o.cls, tuple(o.size)).parts), tuple(o.pose)) for o in fixed]
        background = r.render_scene(fixed_scene, rays)
        prim = r.primitives(_centred(model))
        params = torch.tensor([config.lambda_r, config.truncation, config.far, config.support_penalty,
                               support_z if config.support_penalty > 0 else -1e6], dtype=r.dtype)
        const = (rays.origin, rays.dirs, background, *(getattr(prim, f) for f in _FIELDS), obs, scale,
                 torch.tensor(model.size, dtype=r.dtype) / 2.0, params)
        views.append((r, rays, obs, scale, fixed_scene, const, roi))
    if not views:
        return None
    r = views[0][0]
    n = config.num_particles
    c0 = torch.tensor(centre_pose(pose, model.size), dtype=r.dtype)
    init = c0[None, :].repeat(n, 1)
    init[:, :3] += spread * torch.randn(n, 3, generator=gen).to(r.dtype)
    init[:, 3:] += 0.05 * torch.randn(n, 3, generator=gen).to(r.dtype)
    if window is not None:
        init[:, :2] = c0[:2] + (torch.rand(n, 2, generator=gen).to(r.dtype) * 2 - 1) * window
        init[:, 2:5] = c0[2:5]
        init[:, 5] = (torch.rand(n, generator=gen).to(r.dtype) * 2 - 1) * math.pi
    elif model.symmetry is None and turn_fraction > 0:
        k = torch.randint(1, 4, (n,), generator=gen)
        turned = torch.rand(n, generator=gen) < turn_fraction
        init[turned, 5] += k[turned].to(r.dtype) * (math.pi / 2)

    def log_lik(p: torch.Tensor) -> torch.Tensor:
        """log w [P] of particles [P, 6]: eq. 3.5 plus the support penalty, mean over the views;
        in the planar search at the believed height, roll and pitch (the diffusion's drift in
        them is not weighed: the object rests on its surface)."""
        if window is not None:
            p = torch.cat([p[:, :2], c0[2:5].to(p).expand(p.shape[0], 3), p[:, 5:]], dim=1)
        return torch.stack([log_weight(p, v[5], config.compiled) for v in views]).mean(0)

    best = _Best()
    fmodel = PoseFilterModel(log_lik, init.to(r.device), _schedule(config.iterations, config).to(init), best)
    with pyro.validation_enabled(False):           # as in models.digest: no per-step NaN scans
        smc = PoseSMC(fmodel, PoseFilterGuide(fmodel), num_particles=n, max_plate_nesting=0,
                        ess_threshold=config.ess_threshold)
        try:
            smc.init()
            for k in range(config.iterations - 1):
                smc.step(k)
        except SMCFailed:
            pass    # every weight -inf / NaN (as in models.digest): keep the best weighed so far
    if best.pose is None or not bool(torch.isfinite(best.pose).all()):
        best.pose = torch.tensor(centre_pose(pose, model.size), dtype=r.dtype)   # nothing better: the believed pose
        best.log_w = -math.inf
    found = best.pose.cpu().numpy().astype(float)
    if window is not None:
        found[2:5] = c0[2:5].cpu().numpy()
    est = centre_to_scene_pose(found, model.size)
    # the believed pose itself competes: refinement never makes the estimate less likely
    start = torch.tensor(centre_pose(pose, model.size), dtype=r.dtype)[None, :]
    start_log_w = float(log_lik(start)[0])
    if start_log_w >= best.log_w:
        est = tuple(float(v) for v in pose)
    total = 0.0
    for rv, rays, obs, scale, fixed_scene, _, _ in views:
        depth = rv.render_scene([*fixed_scene, (rv.primitives(model.parts), est)], rays)
        total += float(depth_log_likelihood(depth[None, :], obs, scale, config)[0]) / len(views)
    return EstimatedObject(id=cls.lower(), cls=cls, pose=est, size=model.size,
                           class_belief=dict(class_belief or {cls: 1.0}), likelihood=total, candidate=-1,
                           box=tuple(views[0][6]), detection=-1)

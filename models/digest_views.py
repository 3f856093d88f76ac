"""An elongated object's pose from every view: eq. 3.5 averaged over the views that see it.

DIGEST estimates each object from one RGB-D frame (seed 3.4.1), and merging the views keeps
the most likely view's pose.  A thin, long object (a knife, a fork, a spoon: a few mm to
2 cm high on the table) is weak evidence in one frame: the detection box of a diagonal
object is the same for yaw +a and -a about the viewing direction, and the depth under the box
differs from the table's by the object's height only, so one view's yaw may be tens of
degrees off -- and its footprint, the ``near`` relations and the grasp with it.  Every other
view sees the object from another direction, whether or not the detector boxed it there.
``refine_over_views`` scores the object's model (its class model's parts) at a grid of poses
about the estimate by the mean over the frames whose image holds the pose's projected box
of eq. 3.5's log weight (``models.digest_filter.log_weight``: the rendered depth against
the observed one over the box's rays, the other believed objects and the furniture rendered
behind; truncated per ray, so an occluder or a miss costs at most the truncation) -- the same
likelihood as the filter, with the views' product of likelihoods (a sum of log weights)
standing in for one view's: a coarse grid (yaw over a full turn in ``yaw_step`` steps,
+-``step`` in x and y) and a fine one about its best.  Height, roll and pitch stay the
estimate's (the object rests where DIGEST put it).  The estimate's own pose is in the grid,
so the refined pose is never less likely over the views than the estimate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from models.digest_filter import _centred, log_weight
from models.pose_metrics import object_model
from models.render import _FIELDS, DepthRenderer

Pose6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class ViewRefineConfig:
    """Which objects are refined over the views, and the pose grid."""

    #: refine objects whose footprint's long side is at least this many times its short side
    min_aspect: float = 2.5
    #: and only where at least this many frames see the object's box
    min_views: int = 2
    #: coarse grid: yaw steps over a full turn (rad) and the plane offsets (m, -1, 0, +1 steps)
    yaw_step: float = math.radians(15.0)
    step: float = 0.01
    #: fine grid about the coarse best
    fine_yaw_step: float = math.radians(5.0)
    fine_step: float = 0.004
    #: rays per side of each view's box (the box grown by ``margin`` m)
    rays: int = 16
    margin: float = 0.03


def footprint_aspect(pose: Sequence[float], size: Sequence[float]) -> float:
    """Long over short side of the footprint (the two object axes nearest horizontal)."""
    rot = Rotation.from_euler("xyz", pose[3:6]).as_matrix()
    up = int(np.argmax(np.abs(rot[2, :])))        # the object axis closest to world z
    sides = sorted(float(size[k]) for k in range(3) if k != up)
    return sides[1] / max(sides[0], 1e-6)


def elongated(pose: Sequence[float], size: Sequence[float], config: ViewRefineConfig = ViewRefineConfig()) -> bool:
    return footprint_aspect(pose, size) >= config.min_aspect


def _box(pose: Sequence[float], size: Sequence[float], frame: Any, margin: float) -> Any:
    from models.digest_refine import box_of_pose

    return box_of_pose(pose, size, frame.intrinsics, frame.T_world_cam, margin=margin)


def _view_consts(frames: Sequence[Any], cls: str, pose: Sequence[float], size: Sequence[float],
                 fixed: Sequence[Any], digest: Any, config: ViewRefineConfig) -> list[tuple]:
    """``log_weight``'s constants for each frame whose image holds the pose's grown box."""
    model = object_model(cls, tuple(size))
    out = []
    for frame in frames:
        roi = _box(pose, model.size, frame, config.margin + config.step)
        if roi is None:
            continue
        r = DepthRenderer(frame.intrinsics, frame.T_world_cam, device=digest.device)
        rays = r.rays(roi, (config.rays, config.rays))
        obs, scale = r.observed(frame.depth, rays), rays.point_scale()
        scene = [(r.primitives(object_model(o.cls, tuple(o.size)).parts), tuple(o.pose)) for o in fixed]
        background = r.render_scene(scene, rays)
        prim = r.primitives(_centred(model))
        # height, roll and pitch are the estimate's: no support penalty (it would be one constant)
        params = torch.tensor([digest.lambda_r, digest.truncation, digest.far, 0.0, -1e6], dtype=r.dtype)
        out.append((rays.origin, rays.dirs, background, *(getattr(prim, f) for f in _FIELDS), obs, scale,
                    torch.tensor(model.size, dtype=r.dtype) / 2.0, params))
    return out


def _grid(pose: Sequence[float], height: float, step: float, yaws: np.ndarray) -> np.ndarray:
    """Particle poses [N, 6] (box centre, Euler angles): the estimate's bottom height, roll
    and pitch, x and y offset by -step, 0, +step, yaw offset by ``yaws``."""
    offs = np.array([-step, 0.0, step])
    dx, dy, dyaw = (a.ravel() for a in np.meshgrid(offs, offs, yaws, indexing="ij"))
    euler = np.stack([np.full_like(dx, pose[3]), np.full_like(dx, pose[4]), pose[5] + dyaw], axis=1)
    bottoms = np.stack([pose[0] + dx, pose[1] + dy, np.full_like(dx, pose[2])], axis=1)
    up = Rotation.from_euler("xyz", euler).apply(np.array([0.0, 0.0, height / 2.0]))
    return np.concatenate([bottoms + up, euler], axis=1)


def views_log_weight(consts: Sequence[tuple], poses: np.ndarray, compiled: bool = False) -> np.ndarray:
    """Mean over the views of eq. 3.5's log weight of the box-centre poses [N, 6] -> [N]
    (``compiled``: the filter's fused kernel)."""
    p = torch.as_tensor(poses, dtype=torch.float32)
    with torch.no_grad():
        return torch.stack([log_weight(p, c, compiled) for c in consts]).mean(0).numpy().astype(float)


def refine_over_views(frames: Sequence[Any], cls: str, pose: Sequence[float], size: Sequence[float],
                      fixed: Sequence[Any], digest: Any,
                      config: ViewRefineConfig = ViewRefineConfig()) -> tuple[Pose6, int, float]:
    """The pose of most mean log weight over the frames (module docstring), the number of
    frames that scored it and the gain in mean log weight over ``pose`` (0: kept).

    :param fixed: the other believed objects and the furniture (``cls``, ``pose``, ``size``).
    :param digest: the ``DigestConfig`` whose eq.-3.5 settings score the poses."""
    pose = tuple(float(v) for v in pose)
    consts = _view_consts(frames, cls, pose, size, fixed, digest, config)
    if len(consts) < config.min_views:
        return pose, len(consts), 0.0
    h = float(object_model(cls, tuple(size)).size[2])
    n = max(int(round(2 * math.pi / config.yaw_step)), 1)
    coarse = _grid(pose, h, config.step, np.arange(n) * (2 * math.pi / n))
    lw = views_log_weight(consts, coarse, digest.compiled)
    own = float(lw[4 * n])          # offsets (0, 0), yaw offset 0: the estimate itself
    k = int(lw.argmax())
    best_centre, best = coarse[k], float(lw[k])
    fine_yaws = np.array([-config.fine_yaw_step, 0.0, config.fine_yaw_step])
    start = _scene_pose(best_centre, h)
    fine = _grid(start, h, config.fine_step, fine_yaws)
    lw2 = views_log_weight(consts, fine, digest.compiled)
    k2 = int(lw2.argmax())
    if float(lw2[k2]) > best:
        best_centre, best = fine[k2], float(lw2[k2])
    if best <= own:
        return pose, len(consts), 0.0
    return _scene_pose(best_centre, h), len(consts), best - own


def _scene_pose(centre: np.ndarray, height: float) -> Pose6:
    rot = Rotation.from_euler("xyz", centre[3:6])
    bottom = np.asarray(centre[:3], dtype=float) - rot.apply([0.0, 0.0, height / 2.0])
    yaw = math.remainder(float(centre[5]), 2 * math.pi)
    return (float(bottom[0]), float(bottom[1]), float(bottom[2]), float(centre[3]), float(centre[4]), yaw)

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
    # a few poses are cheap eager; compiling their shapes and model variants would only add
    # torch.compile specialisations to the filter's kernel (its recompile limit is shared)
    compiled = compiled and len(p) >= 16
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
    lw = _allowed(views_log_weight(consts, coarse, digest.compiled), coarse, h, cls, size, fixed, 4 * n)
    own = float(lw[4 * n])          # offsets (0, 0), yaw offset 0: the estimate itself
    k = int(lw.argmax())
    best_centre, best = coarse[k], float(lw[k])
    fine_yaws = np.array([-config.fine_yaw_step, 0.0, config.fine_yaw_step])
    start = _scene_pose(best_centre, h)
    fine = _grid(start, h, config.fine_step, fine_yaws)
    lw2 = _allowed(views_log_weight(consts, fine, digest.compiled), np.concatenate([coarse[4 * n:4 * n + 1], fine]),
                   h, cls, size, fixed, 0, skip=1)
    k2 = int(lw2.argmax())
    if float(lw2[k2]) > best:
        best_centre, best = fine[k2], float(lw2[k2])
    if best <= own:
        return pose, len(consts), 0.0
    return _scene_pose(best_centre, h), len(consts), best - own


def _allowed(lw: np.ndarray, centres: np.ndarray, height: float, cls: str, size: Sequence[float],
             others: Sequence[Any], own: int, skip: int = 0) -> np.ndarray:
    """``lw`` with -inf where a pose cuts into more of the other objects than pose ``own`` of
    ``centres`` does (two bodies do not share a volume: what hides an object does not let it
    into the hider); ``skip`` leading ``centres`` are that reference only, not scored."""
    movable = [o for o in others if getattr(o, "cls", "Floor") not in ("Floor",)]
    scene = np.array([_scene_pose(c, height) for c in centres])
    pen = penetrations(scene, cls, size, movable)
    out = lw.copy()
    out[pen[skip:] > pen[own]] = -np.inf
    return out


def _scene_pose(centre: np.ndarray, height: float) -> Pose6:
    rot = Rotation.from_euler("xyz", centre[3:6])
    bottom = np.asarray(centre[:3], dtype=float) - rot.apply([0.0, 0.0, height / 2.0])
    yaw = math.remainder(float(centre[5]), 2 * math.pi)
    return (float(bottom[0]), float(bottom[1]), float(bottom[2]), float(centre[3]), float(centre[4]), yaw)


def choose_over_views(frames: Sequence[Any], cls: str, size: Sequence[float], poses: Sequence[Sequence[float]],
                      fixed: Sequence[Any], digest: Any, config: ViewRefineConfig = ViewRefineConfig(),
                      ) -> tuple[int, np.ndarray]:
    """Which of an object's per-view estimates (``poses``, scene convention, each fitted to
    one frame) explains every frame best: the index of most mean eq.-3.5 log weight, with
    class ``cls``'s model at each pose, over the frames whose image holds the poses' boxes
    (per frame the rays of one box around all of them, so the poses are scored alike), and the
    scores (-inf where no frame sees them).  One view's likelihood is not comparable with
    another's (other rays, another box); the same rays of every view are."""
    model = object_model(cls, tuple(size))
    h = float(model.size[2])
    poses = [tuple(float(v) for v in p) for p in poses]
    consts = []
    for frame in frames:
        boxes = [b for b in (_box(p, model.size, frame, config.margin) for p in poses) if b is not None]
        if not boxes:
            continue
        roi = (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes), max(b[3] for b in boxes))
        r = DepthRenderer(frame.intrinsics, frame.T_world_cam, device=digest.device)
        rays = r.rays(roi, (config.rays, config.rays))
        scene = [(r.primitives(object_model(o.cls, tuple(o.size)).parts), tuple(o.pose)) for o in fixed]
        prim = r.primitives(_centred(model))
        params = torch.tensor([digest.lambda_r, digest.truncation, digest.far, 0.0, -1e6], dtype=r.dtype)
        consts.append((rays.origin, rays.dirs, r.render_scene(scene, rays), *(getattr(prim, f) for f in _FIELDS),
                       r.observed(frame.depth, rays), rays.point_scale(),
                       torch.tensor(model.size, dtype=r.dtype) / 2.0, params))
    if not consts or not poses:
        return 0, np.full(len(poses), -np.inf)
    centres = np.stack([_grid(p, h, 0.0, np.zeros(1))[0] for p in poses])
    lw = views_log_weight(consts, centres, digest.compiled)
    pen = np.array([penetrations(np.array([p]), cls, size, [o for o in fixed if getattr(o, "cls", "") != "Floor"])[0]
                    for p in poses])
    lw = np.where(pen > pen[0], -np.inf, lw)      # no worse than the first (the merged estimate) at sharing volumes
    return int(lw.argmax()), lw


def _part_rects(pose: Sequence[float], cls: str, size: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """World footprints [M, 4, 2] and z ranges [M, 2] of an object's model parts (a cylinder
    as its square; roll and pitch taken for the part centres only)."""
    model = object_model(cls, tuple(size))
    rot = Rotation.from_euler("xyz", pose[3:6])
    rects, zs = [], []
    for part in model.parts:
        c = np.asarray(pose[:3], dtype=float) + rot.apply(np.asarray(part.centre, dtype=float))
        hx, hy, hz = (float(v) for v in part.half_extents)
        a = float(pose[5]) + float(part.yaw)
        ca, sa = math.cos(a), math.sin(a)
        corners = np.array([[sx * hx, sy * hy] for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        rects.append(c[:2] + corners @ np.array([[ca, sa], [-sa, ca]]))
        zs.append((c[2] - hz, c[2] + hz))
    return np.asarray(rects), np.asarray(zs)


def _rects_of(poses: np.ndarray, rects0: np.ndarray, yaw0: float, xy0: np.ndarray) -> np.ndarray:
    """The part footprints ``rects0`` [M, 4, 2] of a pose with yaw ``yaw0`` at ``xy0``, moved to
    each of ``poses`` (scene convention, [N, 6]: x, y and yaw differ) -> [N, M, 4, 2]."""
    d = poses[:, 5] - yaw0
    c, s = np.cos(d), np.sin(d)
    rot = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)          # [N, 2, 2] (row vectors)
    local = rects0 - xy0                                                       # [M, 4, 2]
    return np.einsum("mkj,nji->nmki", local, rot) + poses[:, None, None, :2]


def penetrations(poses: np.ndarray, cls: str, size: Sequence[float], others: Sequence[Any],
                 tol: float = 0.004) -> np.ndarray:
    """For each scene pose [N, 6] (x, y, yaw varying; height, roll, pitch those of ``poses[0]``)
    how many of the other objects' parts the object's parts cut into by more than ``tol``
    (separating-axis test of the footprints, z ranges overlapping by more than ``tol``) -> [N]."""
    rects0, z0 = _part_rects(poses[0], cls, size)
    cand = _rects_of(poses, rects0, float(poses[0][5]), np.asarray(poses[0][:2], dtype=float))    # [N, P, 4, 2]
    parts = [_part_rects(o.pose, o.cls, o.size) for o in others]
    if not parts:
        return np.zeros(len(poses), dtype=int)
    orects = np.concatenate([r for r, _ in parts])                               # [M, 4, 2]
    oz = np.concatenate([z for _, z in parts])                                   # [M, 2]
    zcut = (np.minimum(z0[:, None, 1], oz[None, :, 1]) - np.maximum(z0[:, None, 0], oz[None, :, 0])) > tol  # [P, M]
    a = cand[:, :, None]                                                         # [N, P, 1, 4, 2]
    b = np.broadcast_to(orects[None, None], (len(poses), cand.shape[1], *orects.shape))  # [N, P, M, 4, 2]
    a = np.broadcast_to(a, b.shape)
    axes = np.concatenate([a[..., 1, :] - a[..., 0, :], a[..., 3, :] - a[..., 0, :],
                           b[..., 1, :] - b[..., 0, :], b[..., 3, :] - b[..., 0, :]], -1).reshape(*b.shape[:3], 4, 2)
    axes = axes / np.maximum(np.linalg.norm(axes, axis=-1, keepdims=True), 1e-9)
    pa = np.einsum("npmkj,npmaj->npmak", a, axes)                                # [N, P, M, 4 axes, 4 corners]
    pb = np.einsum("npmkj,npmaj->npmak", b, axes)
    gap = np.minimum(pa.max(-1), pb.max(-1)) - np.maximum(pa.min(-1), pb.min(-1))  # overlap per axis
    cut = (gap > tol).all(-1) & zcut[None]                                       # [N, P, M]
    return cut.any(1).sum(-1)

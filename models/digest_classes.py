"""Which look-alike model explains the depth: eq. 3.5 for each class a detection may be.

The detector's score vector (eq. 3.1) gives a box's look-alike classes some mass, and a
label that persists for one viewpoint (a cup called a mug) is no evidence of the object's
size and shape; the depth is.  For an estimated object whose class belief gives another
modelled class at least ``min_belief``, each such class's model (its own size and parts,
:func:`models.pose_metrics.object_model`) is scored at the estimate by the log weight of
eq. 3.5 over the detection's rays, with the other estimated objects and the fixed scene
rendered behind it, over at most 144 of the box's rays: the best of a coarse pose grid about
the estimate (yaw in eighth turns, +-1 cm in the plane, the model's bottom at the estimate's bottom, its top at the
estimate's top, or its bottom on the support surface), then a fine grid about the coarse
best.  Every class, the label's included, gets the same search (the filter's own optimum
is not used), so that no model is favoured by having been fitted.  The result fills
``EstimatedObject.class_loglik``; :mod:`srp_kb.tasks.perception_naming` weighs it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from models.digest_filter import _centred, log_weight
from models.pose_metrics import object_model


def _shape_key(cls: str) -> tuple:
    m = object_model(cls)
    return tuple(round(float(v), 4) for v in m.size), tuple(sorted(str(p) for p in m.parts))


def lookalikes(est: Any, min_belief: float) -> list[str]:
    """The label and the modelled classes of at least ``min_belief`` whose model differs
    from the label's (empty when there is none: nothing to compare)."""
    try:
        own = _shape_key(est.cls)
    except (KeyError, LookupError, ValueError):
        return []
    out = [est.cls]
    for c, p in sorted(est.class_belief.items()):
        if c == est.cls or p < min_belief:
            continue
        try:
            if _shape_key(c) != own:
                out.append(c)
        except (KeyError, LookupError, ValueError):
            continue
    return out if len(out) > 1 else []


def _centres(bottoms: np.ndarray, euler: np.ndarray, height: float) -> np.ndarray:
    """Particle poses [N, 6] (bounding-box centre, extrinsic xyz Euler) of models whose
    bottom-face centres are ``bottoms`` [N, 3] with angles ``euler`` [N, 3]."""
    up = Rotation.from_euler("xyz", euler).apply(np.array([0.0, 0.0, height / 2.0]))
    return np.concatenate([bottoms + up, euler], axis=1)


def _grid(est_pose: Sequence[float], zs: Sequence[float], step: float, span: int, yaws: np.ndarray,
          upright: bool) -> tuple[np.ndarray, np.ndarray]:
    """Bottom-face centres [N, 3] and angles [N, 3] of the search grid about ``est_pose``:
    the plane offsets, bottom heights ``zs``, yaw offsets ``yaws``, the estimate's roll and
    pitch and (``upright``) none: objects at rest mostly stand."""
    x, y = float(est_pose[0]), float(est_pose[1])
    offs = np.arange(-span, span + 1) * step
    tilts = np.array([est_pose[3:5], [0.0, 0.0]] if upright else [est_pose[3:5]], dtype=float)
    dx, dy, dz, dyaw, k = np.meshgrid(offs, offs, np.asarray(sorted(set(zs))), yaws, np.arange(len(tilts)),
                                      indexing="ij")
    bottoms = np.stack([x + dx.ravel(), y + dy.ravel(), dz.ravel()], axis=1)
    euler = np.concatenate([tilts[k.ravel()], (est_pose[5] + dyaw.ravel())[:, None]], axis=1)
    return bottoms, euler


def _bottoms(z: float, est_height: float, height: float, support_z: float, ladder: float = 0.01,
             rungs: int = 12) -> list[float]:
    """Coarse bottom heights: the estimate's bottom, the model's top at the estimate's top,
    and a ladder from the support surface up to the estimate's bottom (the label's model may
    rest on the object's top: a bowl's floor on a loofah)."""
    zs = [z, z + est_height - height]
    if math.isfinite(support_z) and support_z < z:
        zs += list(np.linspace(support_z, z, min(rungs, int((z - support_z) / ladder) + 2)))
    return zs


def class_log_likelihood(renderer: Any, rays: Any, observed: torch.Tensor, scale: torch.Tensor,
                         background: torch.Tensor, cls: str, est_pose: Sequence[float], est_height: float,
                         support_z: float, config: Any) -> float:
    """Best eq.-3.5 log weight of class ``cls``'s model near ``est_pose`` (module docstring)."""
    model = object_model(cls)
    prim = renderer.primitives(_centred(model))
    r = renderer
    params = torch.tensor([config.lambda_r, config.truncation, config.far, config.support_penalty,
                           support_z if math.isfinite(support_z) else -1e6], dtype=r.dtype, device=r.device)
    const = (rays.origin, rays.dirs, background, prim.box_c, prim.box_h, prim.box_cos, prim.box_sin, prim.cyl_c,
             prim.cyl_r, prim.cyl_hh, prim.sph_c, prim.sph_r, observed, scale,
             torch.tensor(model.size, dtype=r.dtype, device=r.device) / 2.0, params)
    h = float(model.size[2])
    best_pose, best = list(est_pose), -math.inf
    stages = ((0.01, 1, np.arange(8) * math.pi / 4, None), (0.004, 1, np.radians([-10.0, 0.0, 10.0]), 0.004))
    for step, span, yaws, dz in stages:
        z = float(best_pose[2])
        zs = _bottoms(z, est_height, h, support_z) if dz is None else [z - dz, z, z + dz]
        bottoms, euler = _grid(best_pose, zs, step, span, yaws, upright=dz is None)
        poses = torch.as_tensor(_centres(bottoms, euler, h), dtype=r.dtype, device=r.device)
        with torch.no_grad():
            lw = log_weight(poses, const, False)
        k = int(lw.argmax())
        if float(lw[k]) > best:
            best = float(lw[k])
            best_pose = [*bottoms[k], *euler[k]]
    return best


def _subsample(rays: Any, observed: torch.Tensor, scale: torch.Tensor, max_rays: int) -> tuple[Any, ...]:
    """At most ``max_rays`` of the box's rays, evenly spread (the comparison needs fewer than
    the filter)."""
    from models.render import RaySet

    n = rays.count
    if n <= max_rays:
        return rays, observed, scale
    idx = torch.linspace(0, n - 1, max_rays).round().long()
    return RaySet(rays.origin, rays.dirs[idx], rays.uv[idx], (max_rays, 1)), observed[idx], scale[idx]


def score_lookalikes(view: Any, objects: Sequence[Any], config: Any, min_belief: float = 0.02,
                     max_rays: int = 144) -> None:
    """Fill ``class_loglik`` of each of ``objects`` (one hypothesis's estimates, their
    candidates' rays in ``view``: ``models.digest._View``) that has look-alike classes."""
    r = view.renderer
    placed = [(r.primitives(object_model(o.cls).parts), o.pose) for o in objects]
    for k, o in enumerate(objects):
        classes = lookalikes(o, min_belief)
        if not classes or o.candidate < 0:
            continue
        rays, obs, scale = _subsample(view.rays[o.candidate], view.observed[o.candidate], view.scale[o.candidate],
                                      max_rays)
        background = r.render_scene(view.fixed + placed[:k] + placed[k + 1:], rays)
        height = float(o.size[2])
        o.class_loglik = {c: class_log_likelihood(r, rays, obs, scale, background, c, o.pose, height,
                                                  view.support_z, config) for c in classes}

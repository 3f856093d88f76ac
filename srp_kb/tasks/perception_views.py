"""A perceived object's pose from every view of a DIGEST perception (seed 3.4.1, eq. 3.5).

``perceive_digest`` estimates each object in each frame and merges the views; the merged
estimate takes the most likely view's pose, but one frame's likelihood is not comparable
with another's (other rays, another detection box, other occluders), so a bad fit that
explains its own box well (a plate fitted on the tray beside the cup standing on it) may
win over the right one.  ``choose_views`` keeps, of each named object's view estimates, the
pose of most mean eq.-3.5 log weight over all frames (the same rays of every frame for
every candidate, :func:`models.digest_views.choose_over_views`); ``refine_elongated``
then refines each thin, long object's pose over all frames
(:func:`models.digest_views.refine_over_views`).  Both render the other perceived objects
and the furniture behind the object; the furniture itself is known and stays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from models.digest_views import ViewRefineConfig, choose_over_views, elongated, refine_over_views
from srp_kb.scene.graph import ObjectState


def _distinct(poses: list[tuple[float, ...]], tol: float = 0.01, yaw_tol: float = math.radians(5.0)) -> list:
    """``poses`` without near-duplicates (within ``tol`` m and ``yaw_tol``), first kept."""
    out: list[tuple[float, ...]] = []
    for p in poses:
        if not any(math.dist(p[:3], q[:3]) < tol and abs(math.remainder(p[5] - q[5], math.pi)) < yaw_tol
                   and abs(p[3] - q[3]) < yaw_tol and abs(p[4] - q[4]) < yaw_tol for q in out):
            out.append(p)
    return out


def _others(out: Sequence[ObjectState], k: int, known: Sequence[Any], fixed_ids: set) -> list[Any]:
    return [*known, *(q for j, q in enumerate(out) if j != k and q.id not in fixed_ids)]


def choose_views(perceived: list[ObjectState], views_of: dict[str, Sequence[Any]], frames: Sequence[Any],
                 known: Sequence[Any], config: Any, refine: ViewRefineConfig | None) -> list[ObjectState]:
    """Each named object (``views_of``: id -> its merged views' estimates) at the pose, of its
    own and its views', that explains all ``frames`` best (module docstring)."""
    if refine is None or len(frames) < refine.min_views:
        return perceived
    fixed_ids = {getattr(k, "id", None) for k in known}
    out = list(perceived)
    for k, o in enumerate(out):
        if o.id in fixed_ids or o.id not in views_of:
            continue
        poses = _distinct([tuple(o.pose), *(tuple(v.pose) for v in views_of[o.id])])
        if len(poses) < 2:
            continue
        best, _ = choose_over_views(frames, o.cls, o.size, poses, _others(out, k, known, fixed_ids), config, refine)
        if best != 0:
            out[k] = ObjectState(id=o.id, cls=o.cls, pose=tuple(poses[best]), size=tuple(o.size))
    return out


def refine_elongated(perceived: list[ObjectState], frames: Sequence[Any], known: Sequence[Any], config: Any,
                     refine: ViewRefineConfig | None) -> list[ObjectState]:
    """Each elongated estimate (``models.digest_views.elongated``) at its pose of most mean
    eq.-3.5 log weight over all ``frames``, every other perceived object and the furniture
    rendered behind it; ``known`` (the furniture, the floor) are not estimates and stay."""
    if refine is None or len(frames) < refine.min_views:
        return perceived
    fixed_ids = {getattr(k, "id", None) for k in known}
    out = list(perceived)
    for k, o in enumerate(out):
        if o.id in fixed_ids or not elongated(o.pose, o.size, refine):
            continue
        pose, _, gain = refine_over_views(frames, o.cls, o.pose, o.size, _others(out, k, known, fixed_ids), config,
                                          refine)
        if gain > 0.0:
            out[k] = ObjectState(id=o.id, cls=o.cls, pose=tuple(pose), size=tuple(o.size))
    return out

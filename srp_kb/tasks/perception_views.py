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

``named_poses`` names the merged estimates and gives them these final poses: the ones the
relations are decided by, so ``boundary_guesses`` (one more stand for a thin object's
relation within its error of a threshold, :mod:`srp_kb.tasks.perception_boundary`) reads
them, not the merged views' (round 8's gen_7 and gen_25: the merged remote and knife were
clear of the near threshold, their chosen and refined poses within 1.2 cm of it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from models.digest import EstimatedObject, floor_object
from models.digest_views import ViewRefineConfig, choose_over_views, elongated, refine_over_views
from srp_kb.scene.graph import ObjectState
from srp_kb.tasks.perception_boundary import borderline
from srp_kb.tasks.perception_naming import as_class, name_estimates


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


def _model_size(cls: str, default: tuple[float, ...]) -> tuple[float, float, float]:
    """The size of class ``cls``'s model (what DIGEST would have estimated with that label)."""
    from models.pose_metrics import object_model

    try:
        return tuple(float(v) for v in object_model(cls).size)
    except (KeyError, LookupError, ValueError):
        return tuple(default)


Named = tuple[list[ObjectState], dict[str, dict[str, float]]]


def _as_named(groups: Sequence[Sequence[EstimatedObject]], merged: Sequence[EstimatedObject],
              manifest: Sequence[tuple[str, str]], memory: dict[str, ObjectState], known: Sequence[ObjectState],
              ) -> tuple[Named, dict[str, Sequence[EstimatedObject]]]:
    """``known`` and the named merged estimates at the merged views' poses, the class beliefs,
    and each id's views."""
    names = name_estimates(groups, merged, manifest, memory)
    cls_of = dict(manifest)
    perceived = list(known)
    beliefs: dict[str, dict[str, float]] = {s.id: {s.cls: 1.0} for s in known}
    for i, sid in sorted(names.items(), key=lambda kv: kv[1]):
        est = as_class(merged[i], groups[i], cls_of[sid], _model_size)
        perceived.append(ObjectState(id=sid, cls=est.cls, pose=tuple(est.pose), size=tuple(est.size)))
        beliefs[sid] = dict(est.class_belief)
    return (perceived, beliefs), {sid: groups[i] for i, sid in names.items()}


def _final(first: Named, views_of: dict[str, Sequence[EstimatedObject]], known: Sequence[ObjectState],
           frames: Sequence[Any], config: Any, refine: ViewRefineConfig | None) -> Named:
    fixed = [*known, floor_object()]
    perceived = choose_views(list(first[0]), views_of, frames, fixed, config, refine)
    return refine_elongated(perceived, frames, fixed, config, refine), first[1]


def named_poses(groups: Sequence[Sequence[EstimatedObject]], merged: Sequence[EstimatedObject],
                manifest: Sequence[tuple[str, str]], memory: dict[str, ObjectState], known: Sequence[ObjectState],
                frames: Sequence[Any], config: Any, refine: ViewRefineConfig | None) -> Named:
    """The furniture ``known`` and the named estimates (the manifest's ids,
    :func:`srp_kb.tasks.perception_naming.name_estimates`) at their final poses
    (:func:`choose_views`, then :func:`refine_elongated` over ``frames``), and the class beliefs."""
    first, views_of = _as_named(groups, merged, manifest, memory, known)
    return _final(first, views_of, known, frames, config, refine)


def boundary_guesses(groups: Sequence[Sequence[EstimatedObject]], merged: Sequence[EstimatedObject],
                     manifest: Sequence[tuple[str, str]], memory: dict[str, ObjectState],
                     known: Sequence[ObjectState], frames: Sequence[Any], config: Any,
                     refine: ViewRefineConfig | None) -> tuple[list[str], Named]:
    """The thin objects whose relations are guesses
    (:func:`srp_kb.tasks.perception_boundary.borderline`) at their final poses
    (:func:`named_poses`) or at the merged views' (where the two disagree by more than the
    margin, either may be the right one: round 9's gen_20, a knife (a fork's look-alike fitted
    57 cm from it) borderline by the fork as merged, clear of it when refined; round 8 looked
    once more and found it), and the final naming."""
    first, views_of = _as_named(groups, merged, manifest, memory, known)
    named = _final(first, views_of, known, frames, config, refine)
    ids = dict(manifest)
    out: set[str] = set()
    for objs in (first[0], named[0]):
        out.update(borderline([o for o in objs if o.id in ids], [o for o in objs if o.id not in ids]))
    return sorted(out), named

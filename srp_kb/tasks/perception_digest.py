"""The camera path of teach/do perception: head camera, detector, DIGEST (seed 3.4.1, 3.5).

``perceive_digest(world, seed, config)`` points the Fetch head at the table (a few views
along its long side, so that the whole top is seen), captures RGB-D, runs the simulated
detector and DIGEST on each view, merges the views' estimates (one object seen twice: the
same class within ``merge_distance``, or look-alike classes whose volumes overlap; the more
likely estimate is kept, the class beliefs averaged -- per stand, then over the stands
(:func:`stand_belief`) -- and the label the class of most averaged belief).  While some slot
of the manifest is unfilled (the manifest: the ids and classes of the scene's objects,
:func:`manifest_of`; N_c, the number of objects of each class, is known, seed 3.4.1, their
poses are not), or some slot is filled by a guess between
look-alikes (a coke and a sprite that every view so far labelled sprite,
:func:`srp_kb.tasks.perception_naming.unconfirmed`), the base drives along the table to
further stands (``ViewPlan.stands``) and looks again from there -- so too, for one stand
(``ViewPlan.boundary_stands``), where a thin object's relation lies within its estimate's
error of a rule's threshold (:mod:`srp_kb.tasks.perception_boundary`) --: another viewpoint sees what
occluders hid from the first and gets another label where a look-alike label persists for
one viewpoint (the ``kinect`` detector's confusions do); the robot drives back to where it
stood at the end.  Each named object's pose is then the one of its views' estimates that
explains every frame best, and a thin, long object's is refined over every frame
(:mod:`srp_kb.tasks.perception_views`): one view's likelihood or yaw is weak evidence.

Naming (:mod:`srp_kb.tasks.perception_naming`) reads no true pose: the merged estimates are
assigned to the manifest's class slots by class belief and the look-alike models' depth
evidence (a "none" slot per estimate takes false positives), so that a cup most views call
a mug is still a cup; same-class objects are interchangeable to the robot and take their
class's ids by this run's earlier perceptions (memory), then in a fixed geometric order.
Furniture (landmark classes: the table) is mapped and the floor known; the object in the
gripper is known to the robot (``held``: its id for it).  Manifest ids no estimate fills are
listed in ``missed`` and are absent from ``objects`` -- perception is not ground truth --
unless an earlier perception of the same world saw them: then they keep that pose
(``remembered``; the robot does not forget an object it cannot see now).  Which simulator
body the gripper acts on is the world's business (:mod:`srp_kb.sim.binding`).

The result is a ``srp_kb.tasks.perception.Perception`` (``source == "digest"``, the
likelihood being the mean of the views' best-hypothesis log-likelihoods) with the
perceived class beliefs and, for evaluation only (computed after the estimate, never read by
it), the ground-truth states and a comparison of the perceived scene graph with the true one
up to a same-class permutation of ids (:func:`srp_kb.tasks.identity.compare_graphs`).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from models.digest import DigestConfig, EstimatedObject, estimate_scene, floor_object
from models.digest_views import ViewRefineConfig, elongated
from srp_kb.scene.geometry import footprint, z_range
from srp_kb.scene.graph import ObjectState, compute_scene_graph
from srp_kb.tasks.identity import compare_graphs
from srp_kb.tasks.perception import Perception
from srp_kb.tasks.perception_naming import (
    as_class,
    assign_classes,
    class_evidence,
    unconfirmed,
)
from srp_kb.tasks.perception_views import _model_size, boundary_guesses, named_poses

#: what each world's earlier perceptions saw: world -> {id: ObjectState}
_MEMORY: weakref.WeakKeyDictionary[Any, dict[str, ObjectState]] = weakref.WeakKeyDictionary()

#: the filter budget teach/do use per view (the paper's 625 x 400 is `srp bench digest`'s)
PERCEPTION_CONFIG = DigestConfig(num_particles=200, iterations=200, roi_grid=(12, 12), ray_spacing=8.0,
                                 max_roi_grid=(28, 28), max_hypotheses=1, compiled=True,
                                 score_lookalikes=True)


@dataclass(frozen=True)
class ViewPlan:
    """Where to look: points on the table top spaced along its long axis."""

    views: int = 3
    #: keep the view points this far inside the table's ends (m)
    margin: float = 0.2
    #: further stands (m along the robot's left, facing as it stands) the base drives to, in
    #: order, while fewer than N_c objects are named: other viewpoints see what the first
    #: one's occluders hide and get other labels where a look-alike label persists
    stands: tuple[float, ...] = (0.45, -0.45)
    #: then further rounds over the view points at the first stand while objects are missing
    extra_rounds: int = 1
    merge_distance: float = 0.06
    width: int = 640
    height: int = 480
    #: raise the torso to its top to look down into containers (restored afterwards)
    raise_torso: bool = True
    torso_speed: float = 0.1
    #: further stands while a thin object's relation lies within its error of a rule's
    #: threshold (:mod:`srp_kb.tasks.perception_boundary`), every slot filled
    boundary_stands: int = 1
    #: a thin, long object's pose is refined over every view (one view's yaw is weak evidence)
    views_refine: ViewRefineConfig | None = ViewRefineConfig()


@dataclass
class DigestPerception(Perception):
    """Perception plus what an evaluation needs: truth, beliefs, misses, graph comparison."""

    ground_truth: list[ObjectState] = field(default_factory=list)
    class_belief: dict[str, dict[str, float]] = field(default_factory=dict)
    missed: list[str] = field(default_factory=list)
    #: missed now, but kept at the pose this world's earlier perception gave them
    remembered: list[str] = field(default_factory=list)
    comparison: dict[str, Any] = field(default_factory=dict)
    views: int = 0


def _view_points(table: ObjectState, plan: ViewPlan) -> list[np.ndarray]:
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("xyz", table.pose[3:6]).as_matrix()
    sx, sy, sz = table.size
    long_axis = rot[:, 0] if sx >= sy else rot[:, 1]
    half = max(sx, sy) / 2 - plan.margin
    centre = np.asarray(table.pose[:3]) + rot[:, 2] * sz
    if plan.views <= 1 or half <= 0:
        return [centre]
    return [centre + long_axis * s for s in np.linspace(-half, half, plan.views)]


def _overlap3d(a: EstimatedObject, b: EstimatedObject) -> float:
    """Intersection of two estimates' volumes (footprint overlap times height overlap) over
    the smaller volume: one object seen twice (even with look-alike models of different
    sizes) overlaps itself, two objects side by side or stacked do not."""
    fa, fb = footprint(a.pose, a.size), footprint(b.pose, b.size)
    za, zb = z_range(a.pose, a.size), z_range(b.pose, b.size)
    dz = min(za[1], zb[1]) - max(za[0], zb[0])
    if dz <= 0 or not fa.intersects(fb):
        return 0.0
    inter = fa.intersection(fb).area * dz
    smaller = min(fa.area * (za[1] - za[0]), fb.area * (zb[1] - zb[0]))
    return float(inter / smaller) if smaller > 0 else 0.0


#: look-alike models of one object have volumes within this ratio of each other (a fork's and
#: a spoon's 0.27, a cup's and a mug's 0.66); a fork lying on a tray (0.02) is another object
MIN_VOLUME_RATIO = 0.2


#: two views' estimates of one thin, long object (a fork) may lie apart along its length (one
#: view's depth differs from the table's by the object's height only, ``models.digest_views``):
#: they are one object where their volumes overlap this much; two such objects side by side
#: or end to end do not overlap at all (they cannot share a volume)
ELONGATED_OVERLAP = 0.3


def _volume_ratio(a: EstimatedObject, b: EstimatedObject) -> float:
    va, vb = float(np.prod(a.size)), float(np.prod(b.size))
    return min(va, vb) / max(va, vb) if max(va, vb) > 0 else 1.0


def _same_object(a: EstimatedObject, b: EstimatedObject, distance: float, min_overlap: float) -> bool:
    """Whether two views' estimates show one object: of one class with centres within
    ``distance`` or volumes overlapping by ``min_overlap`` (:func:`_overlap3d`), or of
    look-alike classes (one's belief gives the other's class some mass, and their model
    volumes are within ``MIN_VOLUME_RATIO``: a score vector's background mass gives any
    class a few per cent, and what lies on a tray lies within its volume) overlapping so;
    thin, long ones by ``ELONGATED_OVERLAP``."""
    if a.cls == b.cls and np.linalg.norm(np.asarray(a.pose[:3]) - np.asarray(b.pose[:3])) < distance:
        return True
    lookalike = a.cls == b.cls or ((a.class_belief.get(b.cls, 0.0) >= 0.02 or b.class_belief.get(a.cls, 0.0) >= 0.02)
                                   and _volume_ratio(a, b) >= MIN_VOLUME_RATIO)
    if lookalike and elongated(a.pose, a.size) and elongated(b.pose, b.size):
        min_overlap = min(min_overlap, ELONGATED_OVERLAP)
    return lookalike and _overlap3d(a, b) >= min_overlap


def _merge(estimates: list[EstimatedObject], distance: float, min_overlap: float = 0.5) -> list[EstimatedObject]:
    """One estimate per object seen in several views (:func:`merge_groups`)."""
    return merge_groups(estimates, distance, min_overlap)[0]


def merge_groups(estimates: list[EstimatedObject], distance: float, min_overlap: float = 0.5,
                 ) -> tuple[list[EstimatedObject], list[list[EstimatedObject]]]:
    """One estimate per object seen in several views (:func:`_same_object`, most likely
    first: a view joins the group whose first view it matches, or else one holding a view of its
    own class that it matches, so that a look-alike first view offset from the rest does not split
    the object) and each one's views; the class beliefs of the merged views are averaged
    (:func:`stand_belief`), their look-alike evidence summed (:func:`class_evidence`) and the
    label is the class of most averaged belief (a persistent look-alike label of one viewpoint is outvoted by the
    others' views)."""
    kept: list[EstimatedObject] = []
    seen: list[list[EstimatedObject]] = []
    for est in sorted(estimates, key=lambda e: -e.likelihood):
        j = next((j for j, k in enumerate(kept) if _same_object(k, est, distance, min_overlap)), None)
        if j is None:  # a view of one class as a member already there (not only the group's first view)
            j = next((j for j, group in enumerate(seen)
                      if any(m.cls == est.cls and _same_object(m, est, distance, min_overlap) for m in group[1:])), None)
        if j is None:
            kept.append(est)
            seen.append([est])
        else:
            seen[j].append(est)
    out = []
    for views in seen:
        belief = stand_belief(views)
        classes = sorted(belief)
        label = max(classes, key=lambda c: belief[c], default=views[0].cls)
        if label not in _model_classes():
            label = views[0].cls
        merged = as_class(views[0], views, label, _model_size)
        merged.class_belief = belief
        merged.class_loglik = class_evidence(views)
        out.append(merged)
    return out, seen


def stand_belief(views: list[EstimatedObject]) -> dict[str, float]:
    """The class belief of one object's views: the mean over the stands it was seen from of
    the mean over that stand's views (``EstimatedObject.stand``).  Views from one stand share
    a viewpoint, and the detector's look-alike confusions persist per viewpoint (``kinect``),
    so three frames from one stand are one vote, not three."""
    stands = sorted({e.stand for e in views})
    classes = sorted({c for e in views for c in e.class_belief})
    per = [[e for e in views if e.stand == k] for k in stands]
    return {c: sum(sum(e.class_belief.get(c, 0.0) for e in vs) / len(vs) for vs in per) / len(per) for c in classes}


def _model_classes() -> set[str]:
    from srp_kb.scene.catalog import get_catalog

    return set(get_catalog().object_classes)


def _drive(world: Any, goal: tuple[float, float, float]) -> bool:
    """Drive the base to ``goal`` (the navigation primitive on the grid the base drives on at
    a table); False when there is no free path (the robot stays where it is)."""
    from srp_kb.sim.navigation import navigate_to
    from srp_kb.sim.occupancy import OccupancyGrid
    from srp_kb.sim.reach import BASE_RADIUS, DRIVE_RESOLUTION

    x, y, yaw = (float(v) for v in world.robot.base_pose())
    if math.hypot(goal[0] - x, goal[1] - y) < 0.01 and abs(math.remainder(goal[2] - yaw, 2 * math.pi)) < 0.01:
        return True
    grid = OccupancyGrid.from_world(world, resolution=DRIVE_RESOLUTION, robot_radius=BASE_RADIUS)
    return bool(navigate_to(world, goal, grid).ok)


def manifest_of(world: Any, held: str | None = None) -> list[tuple[str, str]]:
    """The task's manifest: (id, class) of every movable object of the scene (its object
    list, not its poses; seed 3.4.1's N_c), the one in the gripper (``held``) left out."""
    cat = world.catalog
    return [(o.id, o.cls) for o in world.scene.objects if not cat.get(o.cls).is_landmark and o.id != held]


def mapped_objects(world: Any, held: str | None = None) -> list[ObjectState]:
    """What the robot knows without looking: the furniture (mapped, landmark classes) and
    the object in its gripper, under the robot's id ``held`` (the hand holds ``world.held``)."""
    cat = world.catalog
    out = [s for s in world.object_states() if cat.get(s.cls).is_landmark]
    if held is not None and world.held is not None:
        s = next(s for s in world.object_states() if s.id == world.held)
        out.append(ObjectState(held, s.cls, s.pose, s.size))
    return out


def remember(world: Any, objects: list[ObjectState]) -> None:
    """Add ``objects`` (robot ids) to what this world's perceptions remember."""
    memory = _MEMORY.setdefault(world, {})
    memory.update({o.id: o for o in objects})


def perceive_digest(world: Any, seed: int = 0, config: DigestConfig | None = None,
                    plan: ViewPlan = ViewPlan(), held: str | None = None) -> DigestPerception:
    """Look at the table, detect, estimate with DIGEST; see the module docstring.

    The manifest (:func:`manifest_of`, the scene's object list) gives how many objects of
    each class the robot expects.

    :param held: the robot's id of the object in its gripper (``world.held``'s body)."""
    from srp_kb.sim.camera import Camera
    from srp_kb.sim.detector import Detector, DetectorConfig
    from srp_kb.sim.navigation import look_at

    cfg = config or PERCEPTION_CONFIG
    cat = world.catalog
    # furniture is mapped, and the robot knows what is in its own gripper; of the rest it
    # knows the manifest (ids and classes), not where they are
    known = mapped_objects(world, held)
    manifest = manifest_of(world, held)
    memory = _MEMORY.setdefault(world, {})
    tables = [s for s in known if cat.is_surface(s.cls)]
    fixed = [*known, floor_object()]
    camera = Camera(world, plan.width, plan.height)
    detector = Detector(DetectorConfig(), cat, seed=seed)
    estimates: list[EstimatedObject] = []
    log_liks: list[float] = []
    points = _view_points(tables[0], plan) if tables else [np.array([1.0, 0.0, 0.75])]
    robot = world.robot
    torso0 = float(robot.joint_positions(["torso_lift_joint"])[0])
    if plan.raise_torso:
        top = robot.clamp("torso_lift_joint", 10.0)
        robot.reset_joints({"torso_lift_joint": top})
        world.clock.advance(abs(top - torso0) / plan.torso_speed, "torso")
    merged: list[EstimatedObject] = []
    groups: list[list[EstimatedObject]] = []
    looks = 0
    frames: list[Any] = []
    start = tuple(float(v) for v in robot.base_pose())
    moved = False
    stand_index: dict[float, int] = {}
    boundary_stands = 0
    final: tuple[int, tuple[list[ObjectState], dict[str, dict[str, float]]]] | None = None
    for rnd, offset in enumerate((0.0, *plan.stands, *([0.0] * plan.extra_rounds))):
        if rnd > 0:
            # N_c is known: stop once every manifest slot is filled, none of them by a guess
            # between look-alikes that every view so far labelled alike, and no thin object's
            # relation decided by less than its estimate's error (one more stand for that)
            if (len(assign_classes(groups, merged, manifest)) >= len(manifest)
                    and not unconfirmed(groups, merged, manifest)):
                if offset == 0.0 or boundary_stands >= plan.boundary_stands:
                    break
                # the poses that decide the relations: chosen and refined over every frame so far
                guesses, named = boundary_guesses(groups, merged, manifest, memory, known, frames, cfg,
                                                  plan.views_refine)
                final = (len(frames), named)
                if not guesses:
                    break
                boundary_stands += 1
            goal = (start[0] - math.sin(start[2]) * offset, start[1] + math.cos(start[2]) * offset, start[2])
            if not _drive(world, goal):
                continue                              # no free stand there: the next one
            moved = moved or offset != 0.0
        for point in points:
            look_at(world, point)
            frame = camera.capture()
            frames.append(frame)
            looks += 1
            dets = detector.detect(frame, world)
            n = sum(1 for d in dets if not cat.get(d.label).is_landmark)
            if n == 0:
                continue
            res = estimate_scene(frame, dets, n, cfg, seed=seed * 101 + looks, classes=cat.object_classes,
                                 fixed=fixed)
            for est in res.objects:
                est.stand = stand_index.setdefault(offset, len(stand_index))
            estimates.extend(res.objects)
            if math.isfinite(res.likelihood):
                log_liks.append(res.likelihood)
        merged, groups = merge_groups(estimates, plan.merge_distance)
    if moved:
        _drive(world, start)
    if plan.raise_torso:
        top = float(robot.joint_positions(["torso_lift_joint"])[0])
        robot.reset_joints({"torso_lift_joint": torso0})
        world.clock.advance(abs(top - torso0) / plan.torso_speed, "torso")
    if final is None or final[0] != len(frames):     # else: no frame since the boundary check
        final = (len(frames), named_poses(groups, merged, manifest, memory, known, frames, cfg, plan.views_refine))
    perceived, beliefs = list(final[1][0]), dict(final[1][1])
    cls_of = dict(manifest)
    seen_ids = {o.id for o in perceived}
    remembered = [memory[k] for k, _ in manifest if k not in seen_ids and k in memory]
    perceived.extend(remembered)
    remember(world, [o for o in perceived if o.id in cls_of])
    order = {k: j for j, k in enumerate([*(s.id for s in known), *(k for k, _ in manifest)])}
    perceived.sort(key=lambda s: (order.get(s.id, len(order)), s.id))
    missed = sorted(set(cls_of) - seen_ids)
    beliefs.update({o.id: {o.cls: 1.0} for o in remembered if o.id not in beliefs})
    # evaluation only: the ground truth and the perceived graph compared with it (up to a
    # same-class permutation of ids); nothing above reads it
    states = world.object_states()
    kind, rooms = world.scene.kind, list(world.scene.rooms or [])
    comparison = compare_graphs(compute_scene_graph(perceived, kind, rooms), compute_scene_graph(states, kind, rooms))
    comparison["missed"] = missed
    likelihood = float(np.mean(log_liks)) if log_liks else None
    return DigestPerception(perceived, "digest", likelihood, {}, ground_truth=states, class_belief=beliefs,
                            missed=missed, remembered=sorted(o.id for o in remembered), comparison=comparison,
                            views=looks)

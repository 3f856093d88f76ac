"""Belief tracking for the closed loop of ``do`` with DIGEST perception (seed 3.4.1, 3.5.3).

A robot that re-ran DIGEST on the whole table after every action would take minutes per
action and see flat objects jitter across relation thresholds.  The tracker keeps a belief
instead -- the pose, size and class belief of every object -- and spends perception where
the observation disagrees with it:

- start (and after any failed action): full perception with DIGEST (``perceive_digest``:
  every view, every object), the resting-pose projection (``belief_graph.settle``), then
  each object refined by DIGEST seeded at its estimate (``models.digest_refine``) with the
  others fixed in the rendered scene (surfaces by a planar search, the largest first: a
  supporter before what may rest on it), and so a thin, long object DIGEST fitted off its rest
  (``belief_support.off_rest``: on its edge, leaning on a rim);
- after a successful pick: the object is in the gripper (the robot knows it); the rest is
  unchanged;
- after a successful place: the robot knows what it put where.  It looks (the same views),
  takes the detector's box of the placed object's class nearest the target, not explained by
  another believed object of that class, and estimates that object alone with DIGEST, every
  other believed object rendered as known;
- after every action: a surprise check.  Per object, in the view that sees most of it, the
  fraction of the rays where the belief shows it whose observed depth differs from the
  belief's rendered depth by more than ``disagree_depth`` (rays on the robot's own body and
  the object in its hand are left out: the robot knows where they are); an object whose fraction rises
  above the one it had when it was last estimated by ``disagree_margin`` (and above
  ``disagree_min``) has moved: it is re-estimated from its class's detection nearest to
  it, and if that does not explain the observation, the whole table is perceived again;
- relations with hysteresis (``belief_graph.hysteresis_graph``): the prior is the last
  graph with the effect of the robot's own action; moved objects lose their prior.

``TrackedPerception`` is the ``DigestPerception`` of the current belief (ground truth
attached for the comparison only, never read by the estimate), with ``event`` saying what
the update did.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch

from models.digest import DigestConfig, estimate_scene, floor_object
from models.digest_refine import box_of_pose, refine_object
from models.pose_metrics import object_model
from models.render import DepthRenderer
from srp_kb.scene.geometry import footprint
from srp_kb.scene.graph import ObjectState, SceneGraph, compute_scene_graph
from srp_kb.sim.detector import box_iou
from srp_kb.tasks.belief_graph import (
    BeliefGraphConfig,
    Relation,
    apply_action,
    hysteresis_graph,
    settle,
)
from srp_kb.tasks.belief_support import off_rest
from srp_kb.tasks.identity import compare_graphs
from srp_kb.tasks.perception_digest import (
    DigestPerception,
    ViewPlan,
    _view_points,
    mapped_objects,
    perceive_digest,
    remember,
)

_TRACK_DIGEST = dict(roi_grid=(12, 12), ray_spacing=8.0, max_roi_grid=(28, 28), max_hypotheses=1,
                     support_penalty=0.0, compiled=True)


@dataclass(frozen=True)
class TrackConfig:
    """Budgets of the tracker's DIGEST runs and the thresholds of its surprise check."""

    placed: DigestConfig = DigestConfig(num_particles=200, iterations=120, **_TRACK_DIGEST)
    refine: DigestConfig = DigestConfig(num_particles=120, iterations=50, sigma_pos=(0.006, 0.001),
                                        sigma_rot=(0.10, 0.01), roi_grid=(10, 10), ray_spacing=10.0,
                                        max_roi_grid=(18, 18), max_hypotheses=1, support_penalty=0.0,
                                        compiled=True)
    #: the planar search of surfaces after a full perception (+-window m, any yaw)
    surface: DigestConfig = DigestConfig(num_particles=800, iterations=80, sigma_pos=(0.01, 0.001),
                                         sigma_rot=(0.08, 0.005), roi_grid=(10, 10), ray_spacing=10.0,
                                         max_roi_grid=(24, 24), max_hypotheses=1, support_penalty=0.0,
                                         compiled=True)
    surface_window: float = 0.12
    #: further full perceptions while an expected object is missing
    full_retries: int = 2
    #: refine every other object seeded at its full-perception estimate
    refine_after_full: bool = False
    #: refine a placed / moved object after its estimate from the detection box
    refine_moved: bool = True
    check_grid: tuple[int, int] = (12, 12)
    disagree_depth: float = 0.01
    disagree_margin: float = 0.3
    disagree_min: float = 0.4
    min_rays: int = 8
    #: a detection of another class counts for an object when its score for the class is this high
    min_class_score: float = 0.15
    graph: BeliefGraphConfig = BeliefGraphConfig()


@dataclass
class TrackedPerception(DigestPerception):
    """The belief as a perception, and what its last update did."""

    event: str = ""
    reestimated: list[str] = field(default_factory=list)


class BeliefTracker:
    """The belief of one ``do`` run (see the module docstring)."""

    def __init__(self, world: Any, seed: int = 0, config: TrackConfig = TrackConfig(),
                 plan: ViewPlan = ViewPlan()) -> None:
        from srp_kb.sim.camera import Camera
        from srp_kb.sim.detector import Detector, DetectorConfig

        self.world, self.seed, self.cfg, self.plan = world, seed, config, plan
        self.cat = world.catalog
        self.camera = Camera(world, plan.width, plan.height)
        self.detector = Detector(DetectorConfig(), self.cat, seed=seed * 7919 + 17)
        self.classes = list(self.cat.object_classes)
        self.belief: dict[str, ObjectState] = {}
        self.class_belief: dict[str, dict[str, float]] = {}
        self.base: dict[str, float] = {}
        self.relations: list[Relation] | None = None
        #: what the gripper took: id -> its belief when it was picked
        self.carried: dict[str, ObjectState] = {}
        #: the robot's id of the object in its gripper (the one it picked last, while it holds one)
        self.held: str | None = None
        self.likelihood: float | None = None
        self.updates = 0
        self.full_perceptions = 0
        self.looks = 0

    # -- what the robot knows without looking -------------------------------------------
    def _known(self) -> list[ObjectState]:
        """The furniture (mapped) and the object in the gripper under the robot's id."""
        if self.world.held is None:
            self.held = None
        return mapped_objects(self.world, self.held)

    def _scene(self, without: str | None = None) -> list[Any]:
        fixed = [s for s in self._known() if s.id != self.held]
        return [*fixed, *(o for k, o in self.belief.items() if k != without), floor_object()]

    # -- looking -------------------------------------------------------------------------
    def _look(self) -> list[tuple[Any, list[Any]]]:
        """Frames and detections from every view point (torso up, as perceive_digest)."""
        from srp_kb.sim.navigation import look_at

        world, robot = self.world, self.world.robot
        tables = [s for s in self._known() if self.cat.is_surface(s.cls)]
        points = _view_points(tables[0], self.plan) if tables else [np.array([1.0, 0.0, 0.75])]
        torso0 = float(robot.joint_positions(["torso_lift_joint"])[0])
        if self.plan.raise_torso:
            top = robot.clamp("torso_lift_joint", 10.0)
            robot.reset_joints({"torso_lift_joint": top})
            world.clock.advance(abs(top - torso0) / self.plan.torso_speed, "torso")
        out = []
        for point in points:
            look_at(world, point)
            frame = self.camera.capture()
            self.looks += 1
            out.append((frame, self.detector.detect(frame, world)))
        if self.plan.raise_torso:
            top = float(robot.joint_positions(["torso_lift_joint"])[0])
            robot.reset_joints({"torso_lift_joint": torso0})
            world.clock.advance(abs(top - torso0) / self.plan.torso_speed, "torso")
        return out

    def _disagreement(self, looks: list[tuple[Any, list[Any]]], ids: list[str] | None = None,
                      ) -> dict[str, tuple[float, int]]:
        """id -> (fraction of its believed-visible rays the observation disagrees with,
        index of the view that sees most of it); objects seen nowhere are absent."""
        cfg = self.cfg
        out: dict[str, tuple[float, int, int]] = {}
        ids = list(self.belief) if ids is None else ids
        for k, (frame, _) in enumerate(looks):
            r = DepthRenderer(frame.intrinsics, frame.T_world_cam)
            parts = {id(o): (r.primitives(object_model(o.cls, tuple(o.size)).parts), tuple(o.pose))
                     for o in self._scene()}
            for oid in ids:
                o = self.belief[oid]
                box = box_of_pose(o.pose, o.size, frame.intrinsics, frame.T_world_cam)
                if box is None:
                    continue
                rays = r.rays(box, cfg.check_grid)
                others = [v for key, v in parts.items() if key != id(o)]
                d_wo = r.render_scene(others, rays)
                d_all = torch.minimum(d_wo, r.render_scene([parts[id(o)]], rays))
                mine = torch.isfinite(d_all) & (d_all < d_wo - 0.004) & ~self._own(frame, rays)
                n = int(mine.sum())
                if n < cfg.min_rays or (oid in out and out[oid][2] >= n):
                    continue
                obs = torch.nan_to_num(r.observed(frame.depth, rays), posinf=1e3)
                bad = ((obs - d_all).abs() * rays.point_scale() > cfg.disagree_depth)[mine]
                out[oid] = (float(bad.float().mean()), k, n)
        return {k: (v[0], v[1]) for k, v in out.items()}

    def _own(self, frame: Any, rays: Any) -> torch.Tensor:
        """[R] rays that see the robot itself or what it holds (the self-filter: the robot
        knows its own body and the object in its hand, so it does not read them as a change)."""
        uv = rays.uv.long()
        seg = torch.as_tensor(np.asarray(frame.seg))[uv[:, 1], uv[:, 0]]
        own = [self.world.robot.body]
        if self.world.held is not None and self.world.held in self.world.bodies:
            own.append(self.world.bodies[self.world.held])
        return torch.isin(seg, torch.tensor(own, dtype=seg.dtype))

    # -- estimating ----------------------------------------------------------------------
    def _candidates(self, looks: list[tuple[Any, list[Any]]], oid: str, cls: str) -> list[tuple[Any, Any]]:
        """(frame, detection) pairs that may show ``oid``: its class (or a score for it),
        not explained by another believed object of that class."""
        ci = self.classes.index(cls)
        out = []
        for frame, dets in looks:
            boxes = [box_of_pose(o.pose, o.size, frame.intrinsics, frame.T_world_cam)
                     for k, o in self.belief.items() if k != oid and o.cls == cls]
            for det in dets:
                if det.label != cls and float(det.scores[ci]) < self.cfg.min_class_score:
                    continue
                if any(b is not None and box_iou(b, det.box) > 0.5 for b in boxes):
                    continue
                out.append((frame, det))
        return out

    def _point(self, frame: Any, det: Any) -> np.ndarray | None:
        """The world point at the middle of a detection box (observed depth)."""
        u0, v0, u1, v1 = det.box
        H, W = frame.depth.shape
        u = int(np.clip((u0 + u1) / 2, 0, W - 1))
        v = int(np.clip((v0 + v1) / 2, 0, H - 1))
        z = float(frame.depth[v, u])
        if not np.isfinite(z):
            return None
        K = frame.intrinsics
        p_cam = np.array([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z])
        T = np.asarray(frame.T_world_cam)
        return T[:3, :3] @ p_cam + T[:3, 3]

    def _estimate_from(self, looks: list[tuple[Any, list[Any]]], oid: str, cls: str,
                       near_xy: np.ndarray) -> ObjectState | None:
        """DIGEST on the detection of ``cls`` nearest ``near_xy`` (the others rendered)."""
        best, best_d = None, np.inf
        for frame, det in self._candidates(looks, oid, cls):
            p = self._point(frame, det)
            if p is None:
                continue
            d = float(np.linalg.norm(p[:2] - near_xy))
            if d < best_d:
                best, best_d = (frame, det), d
        if best is None:
            return None
        frame, det = best
        one = SimpleNamespace(box=det.box, scores=None, label=cls, score=float(det.score))
        self.updates += 1
        res = estimate_scene(frame, [one], 1, self.cfg.placed, seed=self.seed * 131 + self.updates,
                             fixed=self._scene(without=oid))
        if not res.objects:
            return None
        est = res.objects[0]
        scores = {c: float(v) for c, v in zip(self.classes, det.scores, strict=False) if v > 0.01}
        self._update_class_belief(oid, scores)
        return ObjectState(oid, cls, tuple(est.pose), tuple(est.size))

    def _update_class_belief(self, oid: str, scores: dict[str, float]) -> None:
        """Product of the matched detections' score vectors (floored), renormalised."""
        prior = self.class_belief.get(oid, {})
        keys = set(prior) | set(scores)
        post = {c: max(prior.get(c, 0.02), 0.02) * max(scores.get(c, 0.02), 0.02) for c in keys}
        total = sum(post.values()) or 1.0
        self.class_belief[oid] = {c: p / total for c, p in sorted(post.items(), key=lambda kv: -kv[1]) if p / total > 0.005}

    def _settle(self, ids: set[str]) -> None:
        known = self._known()
        objs = settle([*known, *self.belief.values()], ids, self.cfg.graph)
        self.belief = {o.id: o for o in objs if o.id in self.belief}

    def _refine(self, looks: list[tuple[Any, list[Any]]], ids: list[str], planar: bool = False) -> None:
        """DIGEST seeded at the belief of each of ``ids``, over every view that sees it;
        ``planar``: the search over x, y and yaw of an object resting on the table."""
        frames = [f for f, _ in looks]
        for oid in ids:
            o = self.belief[oid]
            self.updates += 1
            cfg = self.cfg.surface if planar else self.cfg.refine
            est = refine_object(frames, o.cls, o.size, o.pose, self._scene(without=oid), cfg,
                                seed=self.seed * 137 + self.updates,
                                window=self.cfg.surface_window if planar else None)
            if est is not None:
                self.belief[oid] = ObjectState(oid, o.cls, tuple(est.pose), tuple(est.size))
                self._settle({oid})

    # -- the loop's entry points -----------------------------------------------------------
    def full(self) -> TrackedPerception:
        """Perceive the whole table with DIGEST and start the belief from it (names kept
        where the belief had the objects: the belief is what perception remembers)."""
        self._known()
        remember(self.world, [o for k, o in self.belief.items() if k != self.held])
        p = perceive_digest(self.world, self.seed + 1000 * self.full_perceptions, plan=self.plan,
                            held=self.held)
        self.full_perceptions += 1
        for _ in range(self.cfg.full_retries):
            if not p.missed:
                break
            # fewer objects than the task has (a miss, or look-alikes labelled alike): look
            # again with fresh detections; what was seen before is remembered
            p = perceive_digest(self.world, self.seed + 1000 * self.full_perceptions, plan=self.plan,
                                held=self.held)
            self.full_perceptions += 1
        known = {s.id for s in self._known()}
        self.belief = {o.id: o for o in p.objects if o.id not in known}
        self.class_belief = {k: dict(v) for k, v in p.class_belief.items() if k in self.belief}
        self._settle(set(self.belief))
        looks = self._look()
        # surfaces (a tray, a plate) are flat and mostly hidden under what they hold: the
        # planar search over every view, then what rests on them settles again
        # largest first: a supporter (a tray) is searched before what may rest on it (a plate),
        # so that the smaller one's search is not pulled to explain a supporter drawn elsewhere
        surfaces = sorted((k for k, o in self.belief.items() if self.cat.is_surface(o.cls)),
                          key=lambda k: (-footprint(self.belief[k].pose, self.belief[k].size).area, k))
        self._refine(looks, surfaces, planar=True)
        self._settle(set(self.belief))
        # a thin, long object DIGEST fitted off its rest (on its edge, on a rim): the planar search too
        seen = {o.id: o for o in p.objects}
        self._refine(looks, [k for k in sorted(self.belief) if k in seen and off_rest(
            seen[k], self.belief, k, self.cfg.graph.rest_lift, self.cfg.graph.rest_tilt)], planar=True)
        if self.cfg.refine_after_full:
            self._refine(looks, sorted(set(self.belief) - set(surfaces)))
        self.base = {k: v[0] for k, v in self._disagreement(looks).items()}
        self.relations = None
        self.likelihood = p.likelihood
        return self._perception("full perception", sorted(self.belief), p.missed)

    def update(self, name: str, args: tuple[str, ...] | list[str], ok: bool) -> TrackedPerception:
        """The belief after the robot's action ``name(args)`` that succeeded or not."""
        obj = args[0]
        if name == "pick":    # the hand feels whether it holds something, and it took obj
            self.held = obj if self.world.held is not None else None
        elif self.world.held is None:
            self.held = None
        if not ok:
            return self.full()
        prior = apply_action(self.relations or [], name, args)
        moved: list[str] = []
        if name == "pick" and obj in self.belief:
            self.carried[obj] = self.belief.pop(obj)
        looks = self._look()
        if name.startswith("place_"):
            before = self.carried.pop(obj, None) or self.belief.get(obj)
            if before is None:
                return self.full()
            cls = max(self.class_belief.get(obj, {before.cls: 1.0}).items(), key=lambda kv: kv[1])[0]
            target = self.belief.get(args[1]) or next((s for s in self._known() if s.id == args[1]), None)
            near = np.asarray(target.pose[:2]) if target is not None else np.zeros(2)
            self.belief.pop(obj, None)
            if not self._reestimate(looks, obj, cls, near):
                return self.full()
            moved.append(obj)
        dis = self._disagreement(looks)
        for oid, (frac, _) in sorted(dis.items()):
            if oid in moved or not self._surprising(oid, frac):
                continue
            # first the belief refined where it is (a shift, or a new view of a thin object) ...
            kept = self.belief[oid]
            self._refine(looks, [oid])
            if not self._surprising(oid, self._disagreement(looks, [oid]).get(oid, (0.0, 0))[0]):
                if self.belief[oid].pose != kept.pose:
                    moved.append(oid)
                continue
            # ... then from its class's detection nearest to it (it was moved)
            o = self.belief.pop(oid)
            if not self._reestimate(looks, oid, o.cls, np.asarray(kept.pose[:2])):
                return self.full()
            if self._surprising(oid, self._disagreement(looks, [oid]).get(oid, (0.0, 0))[0]):
                return self.full()
            moved.append(oid)
        new = self._disagreement(looks, moved)
        self.base.update({k: v[0] for k, v in new.items()})
        self.relations = [r for r in prior if not (set(r[1:]) & (set(moved) - {obj}))]
        return self._perception(f"{name} ok" + (f"; re-estimated {', '.join(moved)}" if moved else ""), moved, [])

    def _reestimate(self, looks: list[tuple[Any, list[Any]]], oid: str, cls: str, near: np.ndarray) -> bool:
        """Estimate ``oid`` afresh from its class's detection nearest ``near`` (xy), settle it
        and refine it; False when no detection explains it (the caller perceives in full)."""
        est = self._estimate_from(looks, oid, cls, near)
        if est is None:
            return False
        self.belief[oid] = est
        self._settle({oid})
        if self.cfg.refine_moved:
            self._refine(looks, [oid])
        return True

    def _surprising(self, oid: str, frac: float) -> bool:
        """Whether the observation disagrees with the belief of ``oid`` beyond its baseline."""
        return frac > max(self.base.get(oid, 0.0) + self.cfg.disagree_margin, self.cfg.disagree_min)

    def graph(self, p: TrackedPerception) -> SceneGraph:
        """The belief's scene graph with hysteresis against the last one (module docstring)."""
        scene = self.world.scene
        g = hysteresis_graph(p.objects, scene.kind, list(scene.rooms or []), self.relations, self.cfg.graph)
        self.relations = list(g.relations)
        truth = compute_scene_graph(p.ground_truth, scene.kind, list(scene.rooms or []))
        p.comparison = {**compare_graphs(g, truth), "missed": list(p.missed)}
        return g

    def _perception(self, event: str, reestimated: list[str], missed: list[str]) -> TrackedPerception:
        known = self._known()
        objs = [*known, *self.belief.values()]
        order = {o.id: j for j, o in enumerate(self.world.scene.objects)}   # the manifest's order
        objs.sort(key=lambda s: (order.get(s.id, len(order)), s.id))
        states = self.world.object_states()     # evaluation only (the comparison), never read above
        beliefs = {s.id: {s.cls: 1.0} for s in known}
        beliefs.update({k: self.class_belief.get(k, {o.cls: 1.0}) for k, o in self.belief.items()})
        return TrackedPerception(objs, "digest", self.likelihood, {}, ground_truth=states, class_belief=beliefs,
                                 missed=list(missed), views=self.looks, event=event,
                                 reestimated=list(reestimated))

"""CT-Map: contextual temporal semantic mapping from streaming RGB-D (seed chapter 4).

A Pyro program over per-object particle sets ``o_t^{i(k)} = (class, 6-DoF pose)``:
``cls`` is a long tensor [N, M], ``pose`` a tensor [N, M, 6] (x y z roll pitch yaw, frame at
the bottom centre of the class's bounding box) and ``logw`` [N, M] the importance weights,
all views of the state of one ``pyro.infer.SMCFilter`` (``models.ctmap_filter``). Each filter
iteration is Algorithm 1, one ``SMCFilter.step``: sample ``o_t ~ phi_p`` (the guide's
``pyro.sample`` sites, replayed in the model), weight by ``phi_m * e * prod_j phi_c`` (the
model's ``pyro.factor`` sites), resample per object.

- prediction (4.3.1): Gaussian jitter with covariance ``Sigma`` while in view (eq. 4.2);
  out of view stay or move with ``p_stay = r1 + r2 exp(-dt / mu)`` (eq. 4.3, 4.4), ``mu``
  per class from the ontology (seconds). The probability is applied once over the whole
  unobserved interval: at each step a particle moves with the conditional probability
  ``1 - p_stay(dt) / p_stay(dt_prev)``, so that after an interval ``dt`` the particles have
  moved with total probability ``1 - p_stay(dt)``, however many frames it spans. A move puts
  the particle on the support region of another mapped surface or container, picked uniformly.
- measurement (4.3.2): ``g = sum_k h(o, s_k) l(s_k^b, b(o)) f(o)``; ``h`` the class score,
  ``l`` the intersection over minimum area of the boxes (times ``min area / max area``,
  our addition: without it a tiny box inside a large detection scores as well as the right
  one, and the box's shape says little about the yaw of oblong objects), ``f = exp(-lambda d)``
  (eq. 4.6) from depth ray-cast from the class's primitive parts (the catalog shapes, with the
  kernels of ``models.render``, batched over particles of mixed classes) against the observed
  depth, on rays over the associated detection's box (the same rays for every particle of the
  object, so that a smaller class nested in the object explains fewer of them); ``delta`` out
  of view; ``f`` alone, on rays over the particle's own box, when the object is in view but no
  detection overlaps it (occluded or missed), times the miss probability ``1 - p_d * unoccluded``
  (beyond the seed; ``CTMapConfig.miss_p_detect``), and 1 out of view for such an object.
- context (4.3.3): ``w1 phi_cat + w2 phi_ins`` (eq. 4.5) against each neighbour's best
  particle (O(NM)); ``phi_cat`` from the ontology's categories plus no interpenetration and
  no floating; ``phi_ins`` a Gaussian over each instance pair's offset, learnt by Bayesian
  (Normal-Normal) updates at the end of each visit (:meth:`CTMap.end_visit`).
- tracks (4.4): detections not explained by a mapped object are associated across
  frames (by the distance of their 3-D near-surface points, within a third of the expected
  object size, as the camera moves too fast for small boxes to overlap, or by IoU where
  depth is missing); after ``track_min_frames`` frames a track starts, its classes
  drawn from the mean score vector and its poses around the 3-D points at the centre of the
  box, orientation (yaw) uniform.

The settings and the per-class table live in ``models.ctmap_types``, the Pyro model, guide
and SMCFilter in ``models.ctmap_filter``, the data association and the track management in
``models.ctmap_tracks``, the potentials in ``models.ctmap_potentials``, the extent evidence in
``models.ctmap_extent`` and the ray casting in ``models.ctmap_render``; this module is the
map: tracks, bookkeeping, visits and estimates.

The existence of each mapped object (:func:`models.ctmap_existence.existence`) is its detection
rate over the frames it was visible in, under CT-Map with eq. 4.5's context as well.

Beyond the seed: a small share of particles redraws its class from the object's accumulated
score vector at each step (``class_jitter``), so that a class the first frames underrated can
come back when the context or the geometry favour it.
"""

from __future__ import annotations

import math

import pyro
import torch
from torch import Tensor

from models.ctmap_existence import existence, in_view_weight
from models.ctmap_explain import holders
from models.ctmap_extent import ExtentConfig, apparent_extent, extent_log_likelihood
from models.ctmap_filter import (
    CTMapModel,
    FrameInputs,
    ObjectsSMC,
    PredictionGuide,
    Proposal,
    neighbours,
)
from models.ctmap_furniture import update_furniture
from models.ctmap_io import camera_view, detections_tensors
from models.ctmap_potentials import CameraView, project_boxes
from models.ctmap_rooms import room_edges
from models.ctmap_tracks import Tentative, associate, initial_particles, update_tentative
from models.ctmap_types import ClassTable, CTMapConfig, MapObject

__all__ = ["CTMap", "CTMapConfig", "ClassTable", "MapObject", "camera_view", "detections_tensors"]


class CTMap:
    """The CT-Map particle filter. ``init`` once, ``step`` per frame, ``estimates`` any time."""

    def __init__(self, classes: ClassTable, config: CTMapConfig | None = None, seed: int = 0) -> None:
        self.classes = classes
        self.config = config or CTMapConfig()
        self.seed = seed
        #: [R, E, 4] edges of the known room outlines (models.ctmap_rooms); None: unknown
        self.rooms: Tensor | None = None
        self.init()

    def set_rooms(self, polygons: list[list[tuple[float, float]]]) -> None:
        """The building's room outlines (the robot's metric map): predictions stay inside
        them and particles outside every room weigh ``exp(-outside_penalty)``."""
        self.rooms = room_edges(polygons)

    def init(self) -> None:
        """Empty map: no objects, no tentative tracks; seeds Pyro's generator (eq. none)."""
        M = self.config.num_particles
        C = len(self.classes.names)
        pyro.set_rng_seed(self.seed)
        self.smc = ObjectsSMC(CTMapModel(self), PredictionGuide(), M, self.config.ess_threshold)
        self.smc.state["pose"] = torch.zeros(M, 0, 6)
        self.smc.state["cls"] = torch.zeros(M, 0, dtype=torch.long)
        self.score_sum = torch.zeros(0, C)
        #: [N, C] summed log e(s | c) of the associated detections' extents (models.ctmap_extent)
        self.extent_ll = torch.zeros(0, C)
        self.last_seen = torch.zeros(0)
        self.hits = torch.zeros(0)
        #: [N] detected frames since the last ``end_visit`` (this visit's confirmation)
        self.visit_hits = torch.zeros(0)
        self.in_view_frames = torch.zeros(0)
        self.ins_mean = torch.zeros(0, 0, 3)
        self.ins_prec = torch.zeros(0, 0)
        self.tracks: list[str] = []
        #: per object: world points [K, 5] (x y z, camera x y) of its detection boxes (furniture)
        self.evidence: list[Tensor] = []
        #: per object: (class, x, y, yaw) of its last footprint fit, or None
        self.fitted: list[tuple[int, float, float, float] | None] = []
        #: [N, 3] where each object's belief peaked when it was last detected (NaN: never)
        self.anchor = torch.zeros(0, 3)
        self._tentative: list[Tentative] = []
        self._frame = 0
        self._t_prev: float | None = None

    @property
    def num_objects(self) -> int:
        return int(self.cls.shape[0])

    # ----------------------------------------------------------------- the particle state
    @property
    def pose(self) -> Tensor:
        """[N, M, 6] particle poses (a view of the SMC state, [M, N, 6])."""
        return self.smc.state["pose"].transpose(0, 1)

    @property
    def cls(self) -> Tensor:
        """[N, M] particle classes (a view of the SMC state)."""
        return self.smc.state["cls"].T

    @property
    def logw(self) -> Tensor:
        """[N, M] importance weights since the last resampling (a view of the SMC state)."""
        return self.smc.state._log_weights.T

    def _set_particles(self, pose: Tensor, cls: Tensor, logw: Tensor) -> None:
        self.smc.state["pose"] = pose.transpose(0, 1).contiguous()
        self.smc.state["cls"] = cls.T.contiguous()
        self.smc.state._log_weights = logw.T.contiguous()
        self.smc.fitness = logw.T.clone()

    # ----------------------------------------------------------------- Algorithm 1
    def step(self, view: CameraView, det_boxes: Tensor, det_scores: Tensor) -> None:
        """One frame: ``iterations_per_frame`` rounds of Algorithm 1 (``SMCFilter.step``), then
        track bookkeeping.

        :param Tensor det_boxes: shape [D, 4] (u0, v0, u1, v1) pixels
        :param Tensor det_scores: shape [D, C] class score vectors (detector class order)
        """
        det_boxes = det_boxes.reshape(-1, 4).float()
        det_scores = det_scores.reshape(-1, len(self.classes.names)).float()
        if self.num_objects:
            for k in range(self.config.iterations_per_frame):
                # u_move covers the interval since the last frame once, in the first iteration
                t_prev = self._t_prev if k == 0 else view.time
                prop = self._proposal(view, det_boxes, det_scores, t_prev)
                self.smc.step(FrameInputs(view, det_boxes, det_scores, prop))
        self._bookkeeping(view, det_boxes, det_scores)
        self._t_prev = view.time
        self._frame += 1

    def p_stay(self, dt: Tensor, mu: Tensor) -> Tensor:
        """``p(u_stay, dt) = r1 + r2 exp(-dt / mu)`` (eq. 4.3). Shapes broadcast."""
        return self.config.r1 + self.config.r2 * torch.exp(-dt / mu)

    def _proposal(self, view: CameraView, det_boxes: Tensor, det_scores: Tensor, t_prev: float | None) -> Proposal:
        """The parameters of ``phi_p`` from the particles before this iteration (4.3.1);
        ``t_prev`` the time up to which moves were applied (None: since each object was last seen)."""
        cfg, ct = self.config, self.classes
        N, M = self.cls.shape
        C = len(ct.names)
        prev_pose, prev_cls = self.pose, self.cls
        size_prev = ct.size[prev_cls].reshape(N * M, 3)
        _, was_in_view = project_boxes(prev_pose.reshape(N * M, 6), size_prev, view,
                                       ct.view_range(prev_cls.reshape(-1), cfg.max_range))
        was_in_view = was_in_view.reshape(N, M)
        best_pose, best_cls = self._best()
        supporters = ct.support[best_cls][None, :] & ~torch.eye(N, dtype=torch.bool)  # [N, N]
        has_support = supporters.any(-1)
        dt_now = torch.as_tensor(view.time) - self.last_seen
        dt_prev = (torch.as_tensor(t_prev) - self.last_seen).clamp(min=0) if t_prev is not None else torch.zeros_like(dt_now)
        mu = ct.mu[prev_cls]  # [N, M]
        p_move = (1 - self.p_stay(dt_now[:, None], mu) / self.p_stay(dt_prev[:, None], mu)).clamp(0, 1)
        # only "for a significant period of time" out of view (4.3.1): not between two glances
        brief = (dt_now < cfg.move_after_s)[:, None]
        p_move = torch.where(was_in_view | ~has_support[:, None] | brief, torch.zeros_like(p_move), p_move)
        support_probs = torch.where(supporters, 1.0, 0.0) + (~has_support)[:, None] * 1.0
        extent = self.extent_ll - self.extent_ll.amax(-1, keepdim=True)  # [N, C], best class 0
        class_probs = self.score_sum / self.score_sum.sum(-1, keepdim=True).clamp(min=1e-9) * extent.exp()
        class_probs = class_probs / class_probs.sum(-1, keepdim=True).clamp(min=1e-12)
        class_probs = 0.98 * class_probs + 0.02 / C
        sigma = torch.tensor([cfg.sigma_pos] * 3 + [cfg.sigma_rot * 0.1] * 2 + [cfg.sigma_rot])
        # Sigma of eq. 4.2 grows with the object: a table drifts in decimetres, a cup in cm
        grow = (ct.size[prev_cls][..., :2].amax(-1) / cfg.sigma_ref_size).clamp(1.0, cfg.sigma_max_growth)
        scale = sigma.expand(N, M, 6).clone()
        scale[..., :2] *= grow[..., None]
        assigned, _, _ = associate(prev_pose, prev_cls, self.logw, ct, view, det_boxes, det_scores, cfg, (best_pose, best_cls))
        holder = holders(best_pose, best_cls, self.hits, ct, cfg.explain_hits) if cfg.explain_hits > 0 else None
        return Proposal(p_move, support_probs, class_probs, scale, cfg.class_jitter, was_in_view, assigned.any(-1),
                        assigned, best_pose, best_cls, extent, self.rooms, holder)

    def _best(self) -> tuple[Tensor, Tensor]:
        """Each object's most likely particle: pose [N, 6], class [N]."""
        k = self.smc.fitness.argmax(0)
        ar = torch.arange(self.num_objects)
        return self.pose[ar, k], self.cls[ar, k]

    # ----------------------------------------------------------------- tracks (4.4)
    def _bookkeeping(self, view: CameraView, det_boxes: Tensor, det_scores: Tensor) -> None:
        """Per-object detection statistics; tentative tracks; new objects from old tracks."""
        cfg = self.config
        N = self.num_objects
        D = det_boxes.shape[0]
        explained = torch.zeros(D, dtype=torch.bool)
        if N:
            best = self._best()
            assigned, explained, in_view = associate(self.pose, self.cls, self.logw, self.classes, view, det_boxes,
                                                     det_scores, self.config, best)
            detected = assigned.any(-1)
            if D:
                owner = assigned.float().argmax(0)
                take = assigned.any(0)
                self.score_sum.index_add_(0, owner[take], det_scores[take])
                ll = extent_log_likelihood(apparent_extent(view, det_boxes[take]), self.classes.size, ExtentConfig())
                self.extent_ll.index_add_(0, owner[take], ll)
            self.in_view_frames += self._in_view_weight(view, best, in_view, detected)
            self.hits += (detected & in_view).float()
            self.visit_hits += (detected & in_view).float()
            seen = detected & in_view
            if bool(seen.any()):
                self.anchor[seen] = best[0][seen, :3]
            self.last_seen = torch.where(in_view, torch.as_tensor(view.time), self.last_seen)
            if cfg.furniture_extent > 0 and D:
                self._furniture(view, det_boxes, det_scores, assigned)
        # tentative tracks from unexplained detections (association by IoU across frames)
        fresh = [d for d in range(D) if not bool(explained[d])]
        keep = update_tentative(self._tentative, view, det_boxes, det_scores, fresh, self._frame, self.classes, cfg)
        self._tentative = []
        for tent in keep:
            if tent.frames >= cfg.track_min_frames and tent.last == self._frame:
                self._start_track(view, tent)
            else:
                self._tentative.append(tent)

    def _in_view_weight(self, view: CameraView, best: tuple[Tensor, Tensor], in_view: Tensor, detected: Tensor) -> Tensor:
        """This frame's part of each object's in-view count (models.ctmap_existence.in_view_weight) at each
        object's most likely particle ``best``. [N]"""
        c = self.config
        if not c.occlusion_aware_existence:
            return in_view.float()
        return in_view_weight(*best, in_view, detected, view, self.classes, c.ray_grid, c.visible_min, c.visible_full)

    def _furniture(self, view: CameraView, det_boxes: Tensor, det_scores: Tensor, assigned: Tensor) -> None:
        """Large furniture's pose from its own points (:func:`models.ctmap_furniture.update_furniture`)."""
        update_furniture(self, view, det_boxes, det_scores, assigned)

    def _start_track(self, view: CameraView, tent: Tentative) -> None:
        """A confirmed tentative track becomes a mapped object (initial particles of 4.4)."""
        init = initial_particles(view, tent, self.classes, self.config.num_particles)
        # (round 9 tried pulling the particles that start outside every room to the seen point: it moved a
        # generated building's sofa 0.39 m along its wall; predictions and weights keep to the rooms instead)
        if init is not None:
            self._append(init[0], init[1], tent.scores, view.time, float(tent.frames))

    def add_object(self, cls: int, pose: Tensor, time: float, spread: float = 0.01) -> str:
        """Start a track at a known pose and class (a prior map entry): every particle at
        ``pose`` [6] plus ``N(0, spread)`` in position. Returns the track name."""
        M = self.config.num_particles
        C = len(self.classes.names)
        scores = torch.zeros(C)
        scores[cls] = 1.0
        particles = pose.reshape(1, 6).repeat(M, 1)
        particles[:, :3] += spread * torch.randn(M, 3)
        self._append(torch.full((M,), cls, dtype=torch.long), particles, scores, time, 1.0)
        return self.tracks[-1]

    def _append(self, cls: Tensor, pose: Tensor, scores: Tensor, time: float, frames: float) -> None:
        n, M = self.num_objects, self.config.num_particles
        self._set_particles(torch.cat([self.pose, pose[None]]), torch.cat([self.cls, cls[None]]),
                            torch.cat([self.logw, torch.zeros(1, M)]))
        self.score_sum = torch.cat([self.score_sum, scores[None]])
        self.extent_ll = torch.cat([self.extent_ll, torch.zeros(1, self.extent_ll.shape[1])])
        self.last_seen = torch.cat([self.last_seen, torch.tensor([time])])
        self.hits = torch.cat([self.hits, torch.tensor([frames])])
        self.visit_hits = torch.cat([self.visit_hits, torch.tensor([frames])])
        self.in_view_frames = torch.cat([self.in_view_frames, torch.tensor([frames])])
        mean = torch.zeros(n + 1, n + 1, 3)
        prec = torch.zeros(n + 1, n + 1)
        mean[:n, :n], prec[:n, :n] = self.ins_mean, self.ins_prec
        self.ins_mean, self.ins_prec = mean, prec
        self.tracks.append(f"track_{n}")
        self.evidence.append(torch.zeros(0, 5))
        self.fitted.append(None)
        self.anchor = torch.cat([self.anchor, pose[:, :3].mean(0, keepdim=True)])

    # ----------------------------------------------------------------- across visits
    def end_visit(self) -> None:
        """Bayesian (Normal-Normal) update of ``phi_ins`` with the offsets between confirmed
        neighbours (both detected ``mature_hits`` times: a passing phantom learns no instance
        relation); the next visit's confirmations count from zero."""
        self.visit_hits = torch.zeros_like(self.visit_hits)
        if self.num_objects < 2:
            return
        best_pose, best_cls = self._best()
        mature = self.hits >= self.config.mature_hits
        mask = (neighbours(self.config, self.classes, best_pose, best_cls, self.hits) & mature[:, None]).float()
        offset = best_pose[:, None, :3] - best_pose[None, :, :3]
        obs_prec = 1.0 / self.config.ins_obs_sigma**2
        new_prec = self.ins_prec + mask * obs_prec
        upd = (self.ins_prec[..., None] * self.ins_mean + (mask * obs_prec)[..., None] * offset) / new_prec.clamp(min=1e-9)[..., None]
        self.ins_mean = torch.where(mask[..., None] > 0, upd, self.ins_mean)
        self.ins_prec = new_prec

    # ----------------------------------------------------------------- output
    def estimates(self) -> list[MapObject]:
        """The semantic map: per object the class belief (weight per class), the MAP class,
        the weighted mean position of that class's particles, its yaw (:meth:`_yaw`) and its
        existence (:func:`models.ctmap_existence.existence`: the detection rate, under CT-Map
        with the context of eq. 4.5 too)."""
        names = self.classes.names
        C = len(names)
        rows = []
        for i in range(self.num_objects):
            w = torch.softmax(self.logw[i], -1)
            belief = torch.zeros(C).index_add_(0, self.cls[i], w)
            c = int(belief.argmax())
            wc = w * (self.cls[i] == c)
            wc = wc / wc.sum().clamp(min=1e-12)
            # the mode of the position belief: the weighted mean of the particles near the
            # densest one (out of view, particles that "moved" (eq. 4.3) spread over other
            # supports; their mean would be a place the object never was)
            xyz = self.pose[i, :, :3]
            r = float(self.classes.size[c].max().clamp(0.1, 0.6)) * 0.5
            close = torch.cdist(xyz, xyz) < r
            dens = (close.float() * wc[None, :]).sum(-1) * (wc > 0)
            k = int(dens.argmax())
            wk = wc * close[k]
            # an object not seen since stays where it was seen, unless its particles mostly
            # left (p_stay >= r1 of eq. 4.3): the stay component, where it holds weight
            stay = wc * ((xyz - self.anchor[i]).norm(dim=-1) < r)
            if float(stay.sum()) >= 0.25 * float(wc.sum()):
                wk = stay
            wk = wk / wk.sum().clamp(min=1e-12)
            pos = (wk[:, None] * xyz).sum(0)
            ang = self.pose[i, int(wk.argmax()), 3:].clone()
            ang[2] = self._yaw(i, c, wk, float(ang[2]))
            pose = tuple(float(v) for v in torch.cat([pos, ang]))
            fit = self.fitted[i]
            seen_at = tuple(float(v) for v in self.anchor[i]) if bool(torch.isfinite(self.anchor[i]).all()) else None
            if fit is not None and fit[0] == c:  # large furniture: the pose its points give
                pose = (fit[1], fit[2], 0.0, 0.0, 0.0, fit[3])
                seen_at = pose[:3]              # ... fitted to what the camera saw of it
            rows.append((c, belief, pose, seen_at))
        if not rows:
            return []
        ex = self._existence(torch.tensor([r[2] for r in rows]), torch.tensor([r[0] for r in rows]))
        out: list[MapObject] = []
        for i, (c, belief, pose, seen_at) in enumerate(rows):
            top = torch.nonzero(belief > 0.01).flatten().tolist()
            out.append(
                MapObject(
                    track=self.tracks[i], cls=names[c],
                    class_belief={names[j]: round(float(belief[j]), 4) for j in sorted(top, key=lambda j: -float(belief[j]))},
                    pose=pose,  # type: ignore[arg-type]
                    size=tuple(float(v) for v in self.classes.size[c]),  # type: ignore[arg-type]
                    existence=float(ex[i]),
                    last_seen=float(self.last_seen[i]),
                    seen_at=seen_at,
                )
            )
        return out

    def _yaw(self, i: int, c: int, w: Tensor, best: float) -> float:
        """The yaw of object ``i`` (class ``c``): the weighted circular mean of its particles'
        yaws (weights ``w`` [M], the position mode's) within 30 deg of the best one (``best``),
        on the circle of ``2 yaw`` for a class that a half turn maps onto itself (a box: the
        filter's particles sit in both of its yaw modes, pi apart)."""
        k = 2.0 if self.classes.half_turn is not None and bool(self.classes.half_turn[c]) else 1.0
        yaw = self.pose[i, :, 5]
        d = torch.remainder(k * (yaw - best) + math.pi, 2 * math.pi) - math.pi
        near = w * (d.abs() < k * math.radians(30))
        if float(near.sum()) <= 0:
            return best
        mean = torch.atan2((near * d.sin()).sum(), (near * d.cos()).sum())
        return float(torch.remainder(best + mean / k + math.pi, 2 * math.pi) - math.pi)

    def _existence(self, pose: Tensor, cls: Tensor) -> Tensor:
        """``e_i`` [N] of the estimates ``pose`` [N, 6], ``cls`` [N] (models.ctmap_existence)."""
        cfg = self.config
        nb = neighbours(cfg, self.classes, pose, cls, self.hits)
        return existence(pose, cls, self.hits, self.in_view_frames, self.classes, cfg.use_context and cfg.existence_context,
                         nb if cfg.use_cooccurrence else None, self.ins_mean, cfg.ins_obs_sigma**2 + 1.0 / self.ins_prec.clamp(min=1e-6),
                         self.ins_prec > 0, self.visit_hits > 0, cfg.w_cat, cfg.w_ins)

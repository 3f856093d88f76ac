"""Semantic Linking Maps: a collaborative particle filter over object locations (seed 5.4, Algorithm 2).

Every tracked object (the search target and the landmarks) keeps ``M`` weighted particles over
its 2-D location (x, y); all objects are updated at once with tensors ``[N, M, ...]``:

1. resample each object's particles by weight (systematic);
2. predict with the prediction potential phi_p (Gaussian random walk; zero for landmarks a
   known-static prior pins), then reinvigorate a fraction from the room areas and around related
   objects o_j, the relation drawn from B(R_ij) (5.4.1);
3. weight by the measurement potential phi_m of eq. 5.2 (P_TP / P_FP inside a detection,
   P_FN / P_TN inside / outside the effective observation region E) times the context
   potentials of eq. 5.3, ``sum_r B(R_ij = r) sum_l alpha_j(l) phi_r(o_i, o_j(l))``, over the
   neighbours j with ``1 - B(R_ij = Disjoint) > 0.2``.

phi_r: In / On hold when o_i's point lies in o_j's footprint, Contain / Support the other way
round, Proximity is a Gaussian whose spread grows with both sizes, Disjoint = 1 - the others
(:mod:`models.slim_potentials`).

One step is a fixed sequence of batched tensor operations over all objects: no loop over
objects or particles (only over the few detections of a frame, for the greedy association).
The region E of eq. 5.2 comes from one depth profile per camera pose
(:class:`models.slim_views.ViewBank`); the view memory is a per-cell raster of how many past
views covered each cell, updated once per view, so the view memory of the reinvigorated
particles is one gather, whatever the number of past views.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch

from models.gop import R_CONTAIN, R_DISJOINT, R_IN, R_ON, R_PROX, R_SUPPORT
from models.search_map import SearchMap
from models.slim_potentials import EdgeConstants, context_edges, match_detections
from models.slim_sampling import Draws, SlimSampling
from models.slim_types import SeenDetection, SlimConfig, SlimObject, SlimObservation

__all__ = ["SeenDetection", "SlimConfig", "SlimFilter", "SlimObject", "SlimObservation"]


class SlimFilter(SlimSampling):
    """Particles ``[N, M, 2]`` and weights ``[N, M]`` of N objects; ``relations`` ``[N, N, 6]`` = B(R_ij)."""

    def __init__(
        self,
        objects: Sequence[SlimObject],
        smap: SearchMap,
        relations: torch.Tensor | None,
        room_weights: torch.Tensor,
        config: SlimConfig | None = None,
        seed: int = 0,
        cell_prior: torch.Tensor | None = None,  # [N, H, W] factor on each cell's share of the room mass
    ) -> None:
        self.objects = list(objects)
        self.map = smap
        self.config = cfg = config or SlimConfig()
        n, m = len(self.objects), cfg.num_particles
        self.gen = torch.Generator().manual_seed(seed)
        self.half = torch.tensor([[o.size[0] / 2, o.size[1] / 2] for o in self.objects])  # [N, 2]
        self.range = torch.tensor([o.range_m for o in self.objects])  # [N]
        self.pinned = torch.tensor([o.pinned for o in self.objects])  # [N]
        self.classes = sorted({o.cls for o in self.objects})
        self.cls_index = torch.tensor([self.classes.index(o.cls) for o in self.objects])
        if relations is None:
            relations = torch.zeros(n, n, 6)
            relations[..., R_DISJOINT] = 1.0
        assert relations.shape == (n, n, 6), relations.shape
        self.relations = relations.to(torch.float32)
        co = 1.0 - self.relations[..., R_DISJOINT]
        co.fill_diagonal_(0.0)
        self.cooccur = co  # [N, N]
        self.edges = (co > cfg.edge_threshold) & cfg.context  # [N, N]
        self._edge_i, self._edge_j = torch.nonzero(self.edges, as_tuple=True)
        e0 = self._edge_j.shape[0]
        # the edges twice: against the neighbours now (rows 0..N-1) and at the last context (N..2N-1)
        self._edge2 = torch.cat([torch.arange(e0), torch.arange(e0)])
        self._nbr2 = torch.cat([self._edge_j, self._edge_j + n])
        self._sign2 = torch.cat([torch.ones(e0), -torch.ones(e0)])
        self._any_pinned = bool(self.pinned.any())
        # the room grid padded by one cell of "outside" (-1), flattened: a room look-up is one gather
        h, w = smap.shape
        pad = torch.full((h + 2, w + 2), -1, dtype=torch.long)
        pad[1:-1, 1:-1] = smap.room
        self._room_pad = pad.reshape(-1)
        self._origin = torch.tensor(smap.origin, dtype=torch.float32)
        self._cell_lo = torch.tensor([-1.0, -1.0])
        self._cell_max = torch.tensor([w, h], dtype=torch.float32)
        self._stride = torch.tensor([1.0, float(w + 2)])
        self._stride0 = float(w + 2 + 1)
        self._origin_np = self._origin.numpy()
        self._cell_lo_np, self._cell_max_np = self._cell_lo.numpy(), self._cell_max.numpy()
        self._stride_np = np.float32(w + 2)
        # reinvigoration from rooms: a cumulative distribution over cells per object [N, C]
        assert room_weights.shape == (n, len(smap.rooms)), room_weights.shape
        flat_room = smap.room.reshape(-1)
        ok = (flat_room >= 0) & ~smap.walls.reshape(-1)
        area = torch.bincount(flat_room[ok], minlength=len(smap.rooms)).to(torch.float32).clamp_min(1.0)
        per_room = room_weights.to(torch.float32) / area  # [N, R]
        cell_p = torch.zeros(n, flat_room.shape[0])
        cell_p[:, ok] = per_room[:, flat_room[ok]]
        cell_p = cell_p if cell_prior is None else cell_p * cell_prior.reshape(n, -1).to(torch.float32)
        cell_p[cell_p.sum(1) <= 0] = ok.to(torch.float32)
        self._cell_cdf = torch.cumsum(cell_p / cell_p.sum(1, keepdim=True), dim=1)
        self._area = float(((smap.room >= 0) & ~smap.walls).sum()) * smap.resolution**2
        # constants of the context potential (eq. 5.3) and of the related reinvigoration
        self._consts = EdgeConstants.build(self._edge_i, self._edge_j, self.half, self.relations, self._area,
                                           cfg.footprint_margin, cfg.proximity_sigma)
        rel = self.relations.clone()
        rel[..., R_DISJOINT] = 0.0
        rel = torch.where(rel.sum(-1, keepdim=True) > 0, rel, torch.ones_like(rel))
        self._rel_norm = rel / rel.sum(-1, keepdim=True)  # [N, N, 6], B(R_ij = r | not Disjoint)
        mean_half = self.half.mean(1)
        prox_sig = cfg.proximity_sigma + 0.5 * (mean_half.unsqueeze(1) + mean_half.unsqueeze(0))  # [N, N]
        # per (i, j, r): the half box o_i is drawn in around o_j's point, and the Gaussian spread
        box = torch.zeros(n, n, 6, 2)
        box[:, :, R_IN] = box[:, :, R_ON] = self.half.unsqueeze(0).expand(n, n, 2)  # on o_j's footprint
        box[:, :, R_CONTAIN] = box[:, :, R_SUPPORT] = self.half.unsqueeze(1).expand(n, n, 2)  # o_j on o_i's
        gauss = torch.zeros(n, n, 6, 1)
        gauss[:, :, R_PROX, 0] = prox_sig
        self._box_half, self._gauss = box.reshape(-1, 2), gauss.reshape(-1, 1)
        self._obj_k: dict[int, torch.Tensor] = {}
        self._move = ((~self.pinned).float() * cfg.motion_sigma).reshape(n, 1, 1)
        self._log = {k: math.log(getattr(cfg, k)) for k in ("p_tp", "p_fp", "p_tn", "p_fn")}
        self._steps = torch.arange(m, dtype=torch.float32).unsqueeze(0)
        self.particles = self._sample_rooms(m)
        self.weights = torch.full((n, m), 1.0 / m)
        self.anchored = torch.zeros(n, dtype=torch.bool)  # [N] seen (a detection) or given a prior
        #: [N] log-odds that an anchor is real: + log(P_TP / P_FP) per associated detection,
        #: + (share of the belief in E) log(P_FN / P_TN) per view that covers it and sees nothing;
        #: at or below 0 the anchor is released (a false positive decays)
        self.evidence = torch.zeros(n)
        self._init_containers()  # the container depth's raster row, the drawn-prior mask
        self._range_m = self.range.repeat_interleave(m)  # [N M]
        self._range_k: dict[int, torch.Tensor] = {}
        self._ctx_on = self.localised()  # [N] which neighbours the current context used
        self._ctx_reps = self._representatives(self.particles, self.weights)
        self._prior_done = False

    def localised(self, parts: torch.Tensor | None = None, weights: torch.Tensor | None = None) -> torch.Tensor:
        """Which objects' beliefs are localised ``[N]`` bool: pinned, or one mode holds most mass.

        A mode: the weight within ``localised_spread`` of some particle; at least 0.6 of the
        total (robust to the few reinvigorated particles anywhere in the building). ``[N, M, M]``.
        Only objects ``anchored`` by evidence of their own (a detection associated with them, or
        a landmark prior) count: one localised by its neighbours' context alone would pass that
        context on, and the objects would pull each other into one clump.
        """
        parts = self.particles if parts is None else parts
        weights = self.weights if weights is None else weights
        sq = (parts * parts).sum(-1)  # squared distances by one batched product, [N, M, M]
        d2 = torch.baddbmm(sq.unsqueeze(2), parts, parts.transpose(1, 2), alpha=-2.0).add_(sq.unsqueeze(1))
        close = (d2 <= self.config.localised_spread**2).to(weights.dtype)
        mode = torch.bmm(close, weights.unsqueeze(-1)).max(1).values.squeeze(1)
        held = getattr(self, "_ctx_on", torch.zeros_like(self.pinned))  # hysteresis: 0.6 to enter, 0.3 to stay
        return self.pinned | (self.anchored & ((mode >= 0.6) | (held & (mode >= 0.3))))

    # ----------------------------------------------------------------- potentials
    def _match(self, obs: SlimObservation, pts: torch.Tensor, frame: tuple | None = None) -> torch.Tensor:
        """``pi(o) in z``: which points ``[K, 2]`` fall in which detection -> bool ``[D, K]``
        (in the camera's frame, one bearing per point, when ``frame`` is given)."""
        cfg = self.config
        if frame is not None:
            rows = []
            for z in obs.detections:
                span = (z.bearing_hi - z.bearing_lo + math.pi) % (2 * math.pi) - math.pi
                mid = (z.bearing_lo + span / 2 - obs.cam_yaw + math.pi) % (2 * math.pi) - math.pi
                rows.append((mid, abs(span) / 2 + cfg.bearing_margin, -1.0 if z.range_m is None else z.range_m))
            det = torch.tensor(rows, dtype=torch.float32)  # [D, 3]: mid bearing, half width, range
            loc = self._views.local(frame[0].unsqueeze(0), frame[1].unsqueeze(0), pts)[0]  # [K, 2]
            bearing = torch.atan2(loc[:, 1], loc[:, 0])
            off = torch.remainder(bearing - det[:, :1] + math.pi, 2 * math.pi).sub_(math.pi).abs_()
            rng = det[:, 2:]
            near = (torch.linalg.vector_norm(loc, dim=1) - rng).abs_() <= cfg.range_tolerance
            return (off <= det[:, 1:2]) & (near | (rng < 0))
        det = torch.tensor([[z.bearing_lo, z.bearing_hi, -1.0 if z.range_m is None else z.range_m]
                            for z in obs.detections], dtype=torch.float32)
        cam = torch.tensor(obs.cam_xy, dtype=torch.float32)
        return match_detections(cam, det, pts, self.config.bearing_margin, self.config.range_tolerance)

    def associate(
        self, obs: SlimObservation, parts: torch.Tensor, weights: torch.Tensor | None, on: torch.Tensor | None = None,
        frame: tuple | None = None,
    ) -> tuple[list[tuple[int, int]], torch.Tensor | None]:
        """Greedy data association: (object, detection) pairs by the object mass inside each box
        (``weights`` None: equal weights), and the match table ``[D, N, M]`` (None without
        detections of tracked classes).

        Gating: an object whose belief is localised (``on`` ``[N]``) elsewhere, with less than
        ``association_gate`` of its mass inside the box, is not a candidate.
        """
        cls = [self.classes.index(z.cls) if z.cls in self.classes else -1 for z in obs.detections]
        if not obs.detections or max(cls) < 0:
            return [], None
        n, m, _ = parts.shape
        match = self._match(obs, parts.reshape(-1, 2), frame).reshape(len(cls), n, m)
        same = torch.tensor(cls).unsqueeze(1) == self.cls_index.unsqueeze(0)  # [D, N]
        mass = match.float().mean(-1) if weights is None else (match.float() * weights.unsqueeze(0)).sum(-1)
        if on is not None and self.config.association_gate > 0:
            same &= ~(on.unsqueeze(0) & (mass < self.config.association_gate))
        score = ((mass + 1e-3) * same).tolist()
        ok = same.tolist()
        pairs: list[tuple[int, int]] = []
        taken: set[int] = set()
        for d in sorted(range(len(cls)), key=lambda d: -max(score[d])):
            cand = [i for i in range(n) if ok[d][i] and i not in taken]
            if cand:
                i = max(cand, key=lambda i: score[d][i])
                taken.add(i)
                pairs.append((i, d))
        return pairs, match

    def _log_measurement(self, obs: SlimObservation, parts: torch.Tensor, pairs: Sequence[tuple[int, int]],
                         match: torch.Tensor | None, frame: tuple | None) -> torch.Tensor:
        """log phi_m of eq. 5.2 ``[N, M]``; ``frame`` the camera's (position, rotation, profile)."""
        n, m, _ = parts.shape
        lg = self._log
        if frame is None:
            logw = torch.full((n, m), lg["p_tn"])
        else:
            cam, rot, prof = frame
            loc = self._views.local(cam.unsqueeze(0), rot.unsqueeze(0), parts.reshape(-1, 2))
            vis = self._views.seen(loc, prof.unsqueeze(0), obs.hfov, self._boxed_ranges(parts))
            logw = torch.where(vis.reshape(n, m), lg["p_fn"], lg["p_tn"])
            self._in_view = vis.reshape(n, m).float().mean(1)  # [N] share of each belief in E
        if pairs:
            if match is None:
                match = self._match(obs, parts.reshape(-1, 2), frame).reshape(len(obs.detections), n, m)
            ii = torch.tensor([i for i, _ in pairs])
            dd = torch.tensor([d for _, d in pairs])
            logw[ii] = torch.where(match[dd, ii], lg["p_tp"], lg["p_fp"])
        return logw

    def _frame(self, obs: SlimObservation) -> tuple | None:
        return self._views.frame(obs.cam_xy, obs.cam_yaw, obs.hfov) if obs.hfov > 0 else None

    def measurement(
        self, obs: SlimObservation, parts: torch.Tensor, pairs: Sequence[tuple[int, int]],
        match: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """phi_m of eq. 5.2 for every particle ``parts`` ``[N, M, 2]`` -> ``[N, M]``."""
        return self._log_measurement(obs, parts, pairs, match, self._frame(obs)).exp()

    def representatives(self, c: int) -> torch.Tensor:
        """``c`` equally weighted points ``[N, c, 2]`` summarising each object's belief."""
        return self._representatives(self.particles, self.weights, c)[0]

    def _representatives(
        self, parts: torch.Tensor, weights: torch.Tensor, c: int | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """C equally weighted representatives ``[N, C, 2]`` of each neighbour (systematic, deterministic
        offsets), so the context costs O(N K M C) instead of O(N K M^2) (5.4.1)."""
        n, m, _ = parts.shape
        c = c or self.config.context_points
        if c >= m:
            return parts, weights
        cdf = torch.cumsum(weights, dim=1)
        u = ((torch.arange(c) + 0.5) / c).unsqueeze(0) * cdf[:, -1:]
        idx = torch.searchsorted(cdf, u).clamp_max_(m - 1)
        return torch.gather(parts, 1, idx.unsqueeze(-1).expand(n, c, 2)), torch.full((n, c), 1.0 / c)

    def context(
        self, particles: torch.Tensor, prev: torch.Tensor, prev_w: torch.Tensor, on: torch.Tensor | None = None
    ) -> torch.Tensor:
        """log prod_j phi_c,B(R_ij) of eq. 5.3 (Algorithm 2, step 6) -> ``[N, M]``, over the edges
        (i, j) with 1 - B(R_ij = Disjoint) > threshold and j in ``on`` ``[N]`` (default: all).

        :param particles: shape ``[N, M, 2]``, o_t^i(k)
        :param prev: shape ``[N, M, 2]``, o_{t-1}^j(l); ``prev_w`` ``[N, M]`` their weights
        """
        reps, rep_w = self._representatives(prev, prev_w)
        keep = torch.ones_like(self._edge_j, dtype=torch.bool) if on is None else on[self._edge_j]
        edges = torch.nonzero(keep).squeeze(1)
        return context_edges(particles, self._consts, reps, rep_w, edges, self._edge_j[edges],
                             torch.ones(edges.shape[0]))

    def context_change(self, parts: torch.Tensor, reps: tuple[torch.Tensor, torch.Tensor], on: torch.Tensor) -> torch.Tensor:
        """``context(parts, now) - context(parts, last)`` ``[N, M]`` in one batched pass (the
        neighbours' representatives now, ``reps``, and when the context was last applied, stacked
        as 2N neighbours; only the edges whose neighbour lends context)."""
        keep = torch.nonzero(torch.cat([on, self._ctx_on])[self._nbr2]).squeeze(1)
        both = torch.cat([reps[0], self._ctx_reps[0]]), torch.cat([reps[1], self._ctx_reps[1]])
        return context_edges(parts, self._consts, *both, self._edge2[keep], self._nbr2[keep], self._sign2[keep])

    # ----------------------------------------------------------------- Algorithm 2
    def step(self, obs: SlimObservation) -> None:
        """One belief update (Algorithm 2) given observation z_t at camera pose x_t.

        Runs in inference mode (no autograd bookkeeping): the particles and weights it leaves
        are read-only outside it. ``SlimConfig.fused`` (default): one compiled kernel
        (:mod:`models.slim_step`), else the torch reference below.
        """
        with torch.inference_mode():
            if self.config.fused:
                from models import slim_step

                slim_step.step(self, obs)
                return
            self._step_reference(obs)

    def _step_reference(self, obs: SlimObservation) -> None:
        """The step as batched torch operations: the reference the compiled step
        (:mod:`models.slim_fused`, ``SlimConfig.fused``) equals, draw for draw."""
        cfg = self.config
        n, m = self.weights.shape
        if not self._prior_done:
            self.apply_prior()
        prev, prev_w = self.particles, self.weights
        self._inbox = self.container_cells(prev, prev_w)  # before the step's anchors change
        on = self.localised(prev, prev_w)  # the neighbours that lend context this step
        # all the randomness of the step in one draw
        k = int(round(cfg.reinvigorate * m))
        n_rel = int(round(cfg.reinvigorate_related * k))
        k_det = max(1, int(round(cfg.detection_proposals * m)))
        n_det = len(obs.detections)
        rnd = Draws(self.gen, n + n * k * 3 + n * n_rel * 4 + m + n_det * (m + 2 * k_det), n * m * 2 + n * n_rel * 2)
        # 1. systematic resampling, all objects at once
        cdf = torch.cumsum(prev_w, dim=1)
        u = (self._steps + rnd.u(n, 1)) * (cdf[:, -1:] / m)
        idx = torch.searchsorted(cdf, u).clamp_max_(m - 1)
        parts = torch.gather(prev, 1, idx.unsqueeze(-1).expand(n, m, 2))
        # 4. phi_p: random walk; pinned landmarks do not move
        walked = parts + rnd.z(n, m, 2) * self._move
        parts = torch.where((self._room_at(walked) >= 0).unsqueeze(-1), walked, parts)
        # reinvigoration (5.4.1): from rooms and around related objects, the same slots for all
        fresh_log = None
        if k > 0:
            rooms = self._sample_rooms(k, rnd.u(n, k, 3))
            related = self._sample_related(n_rel, on, rooms[:, :n_rel], rnd.u(n * n_rel, 4), rnd.z(n * n_rel, 2))
            fresh = torch.cat([related, rooms[:, n_rel:]], dim=1)
            slot = torch.argsort(rnd.u(m))[:k]  # k distinct slots, uniformly
            if self._any_pinned:
                fresh = torch.where(self.pinned.reshape(n, 1, 1), parts[:, slot], fresh)
            parts[:, slot] = fresh
            fresh_log = self._fresh_log(fresh, slot, on)
        else:
            rnd.u(m)
        u_det = rnd.u(n_det, m + 2 * k_det)
        # a detection with no particle near it also proposes particles inside it
        frame = self._frame(obs)
        pairs, match = self.associate(obs, parts, None, on, frame)
        if pairs:
            hit = torch.tensor([i for i, _ in pairs])
            self.anchored[hit] = True
            gain = self._log["p_tp"] - self._log["p_fp"]
            self.evidence[hit] = (self.evidence[hit] + gain).clamp_max(cfg.evidence_cap * gain)
            frac = match.float().mean(-1).tolist()  # [D][N]
            props = [(i, d) for i, d in pairs if not bool(self.pinned[i]) and frac[d][i] < cfg.detection_proposals]
            if props:  # all proposals at once: distinct objects, k_det distinct slots each
                pi = torch.tensor([i for i, _ in props])
                pd = torch.tensor([d for _, d in props])
                ud = u_det.index_select(0, pd)
                slot_d = torch.argsort(ud[:, :m], dim=1)[:, :k_det]  # [P, k_det]
                pts = self._sample_detections(obs, [obs.detections[d] for _, d in props], pi,
                                              ud[:, m:].reshape(-1, k_det, 2))
                parts[pi.unsqueeze(1), slot_d] = pts
                match = None  # particles moved: match again
        # 5-6. weights: measurement times context; the context enters as the change of the
        # neighbours' belief since the last step, so a prior is not re-counted at every step
        reps = self._representatives(prev, prev_w)
        logw = self.context_change(parts, reps, on)
        self._ctx_reps, self._ctx_on = reps, on
        logw += self._log_measurement(obs, parts, pairs, match, frame)
        if frame is not None:
            self._release(pairs, on)
        if fresh_log is not None:
            logw += fresh_log
        if frame is not None:
            self._views.add(*frame, float(obs.hfov))
        # objects are inside rooms: a proposal that fell outside (a wall, outdoors) keeps no mass
        logw += torch.where(self._room_at(parts) >= 0, 0.0, -20.0)
        logw -= logw.max(dim=1, keepdim=True).values
        w = logw.clamp_min_(-80.0).exp_()  # below e^-80 a weight is nil (and exp would go denormal)
        self.particles = parts
        self.weights = w / w.sum(dim=1, keepdim=True)

    def apply_prior(self) -> None:
        """Weight the initial particles by the context of eq. 5.3 (the prior from B(R_ij)), except
        those of objects whose particles :meth:`draw_prior` drew from B(R_ij) itself.

        Call after the landmark priors are set; ``step`` calls it on first use.
        """
        on = self.localised()
        logw = self.context(self.particles, self.particles, self.weights, on)
        logw[self._drawn] = 0.0  # drawn from B(R) already (draw_prior): not weighted twice
        logw = logw - logw.max(dim=1, keepdim=True).values
        w = logw.exp() * self.weights
        self.weights = w / w.sum(dim=1, keepdim=True)
        self._ctx_reps = self._representatives(self.particles.clone(), self.weights.clone())
        self._ctx_on = on
        self._prior_done = True

    def index(self, obj_id: str) -> int:
        return [o.id for o in self.objects].index(obj_id)

    def mean(self, i: int) -> torch.Tensor:
        """Weighted mean location ``[2]`` of object i."""
        return (self.particles[i] * self.weights[i].unsqueeze(1)).sum(0)

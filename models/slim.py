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
round, Proximity is a Gaussian whose spread grows with both sizes, Disjoint = 1 - the others.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from models.gop import R_CONTAIN, R_DISJOINT, R_IN, R_ON, R_PROX, R_SUPPORT
from models.search_map import SearchMap
from models.search_views import visible_pairs


@dataclass(frozen=True)
class SlimConfig:
    """Settings of the SLiM filter; potentials of eq. 5.2, edge threshold of 5.4.1."""

    num_particles: int = 100
    p_tp: float = 0.8
    p_fp: float = 0.05
    p_tn: float = 0.95
    p_fn: float = 0.2
    edge_threshold: float = 0.2
    reinvigorate: float = 0.05  # fraction of each object's particles replaced per step
    reinvigorate_related: float = 0.7  # of those, the share drawn around related objects
    motion_sigma: float = 0.03  # m per step, targets and dynamic landmarks
    bearing_margin: float = 0.04  # rad, around a detection's bearing interval
    range_tolerance: float = 0.5  # m, around a detection's range
    footprint_margin: float = 0.05  # m, phi_In / phi_On tolerance
    proximity_sigma: float = 0.3  # m, plus half the two objects' mean extents
    detection_proposals: float = 0.1  # share of particles proposed inside an unexplained detection
    context: bool = True  # False: UDS, eq. 5.3 omitted
    context_points: int = 16  # C representatives of each neighbour in the context potential
    #: m: a neighbour's belief lends context (eq. 5.3) and reinvigoration only once localised
    #: (weighted spread below this, or pinned); a belief still spread over the rooms carries no
    #: location, and its particles would only imprint sampling noise that the objects then
    #: reinforce in each other until all of them clump at one random spot
    localised_spread: float = 1.0
    #: weight reinvigorated particles by the negative information of the past views that
    #: covered them (P_FN / P_TN per view), so that fresh particles do not refill searched space
    view_memory: bool = True
    #: weight of the reinvigorated particles of an object anchored by its own evidence (a
    #: detection or a landmark prior), relative to its surviving particles: the probability
    #: that it moved since, per step, is about reinvigorate * this
    anchored_fresh_weight: float = 0.05
    #: a localised object takes a detection only with this much of its mass inside the box
    association_gate: float = 0.0


@dataclass(frozen=True)
class SlimObject:
    """A tracked object: id, class, size (x, y, z), detection range (m), whether it is pinned."""

    id: str
    cls: str
    size: tuple[float, float, float]
    range_m: float
    pinned: bool = False


@dataclass(frozen=True)
class SeenDetection:
    """One detection in world terms: class, bearing interval (rad, world frame), range (m)."""

    cls: str
    bearing_lo: float
    bearing_hi: float
    range_m: float | None


@dataclass(frozen=True)
class SlimObservation:
    """The camera's 2-D pose and field of view at time t, and what was detected (z_t)."""

    cam_xy: tuple[float, float]
    cam_yaw: float
    hfov: float
    detections: tuple[SeenDetection, ...] = ()


def _wrap(a: torch.Tensor) -> torch.Tensor:
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


class SlimFilter:
    """Particles ``[N, M, 2]`` and weights ``[N, M]`` of N objects; ``relations`` ``[N, N, 6]`` = B(R_ij)."""

    def __init__(
        self,
        objects: Sequence[SlimObject],
        smap: SearchMap,
        relations: torch.Tensor | None,
        room_weights: torch.Tensor,
        config: SlimConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.objects = list(objects)
        self.map = smap
        self.config = config or SlimConfig()
        n, m = len(self.objects), self.config.num_particles
        self.gen = torch.Generator().manual_seed(seed)
        self.half = torch.tensor([[o.size[0] / 2, o.size[1] / 2] for o in self.objects])  # [N, 2]
        self.range = torch.tensor([o.range_m for o in self.objects])  # [N]
        self.pinned = torch.tensor([o.pinned for o in self.objects])  # [N]
        classes = sorted({o.cls for o in self.objects})
        self.cls_index = torch.tensor([classes.index(o.cls) for o in self.objects])
        self.classes = classes
        if relations is None:
            relations = torch.zeros(n, n, 6)
            relations[..., R_DISJOINT] = 1.0
        assert relations.shape == (n, n, 6), relations.shape
        self.relations = relations.to(torch.float32)
        co = 1.0 - self.relations[..., R_DISJOINT]
        co.fill_diagonal_(0.0)
        self.cooccur = co  # [N, N]
        self.edges = (co > self.config.edge_threshold) & self.config.context  # [N, N]
        self._edge_i, self._edge_j = torch.nonzero(self.edges, as_tuple=True)
        # reinvigoration from rooms: a cumulative distribution over cells per object [N, C]
        assert room_weights.shape == (n, len(smap.rooms)), room_weights.shape
        flat_room = smap.room.reshape(-1)
        ok = (flat_room >= 0) & ~smap.walls.reshape(-1)
        area = torch.bincount(flat_room[ok], minlength=len(smap.rooms)).to(torch.float32).clamp_min(1.0)
        per_room = room_weights.to(torch.float32) / area  # [N, R]
        cell_p = torch.zeros(n, flat_room.shape[0])
        cell_p[:, ok] = per_room[:, flat_room[ok]]
        cell_p[cell_p.sum(1) <= 0] = ok.to(torch.float32)
        self._cell_cdf = torch.cumsum(cell_p / cell_p.sum(1, keepdim=True), dim=1)
        self._area = float(((smap.room >= 0) & ~smap.walls).sum()) * smap.resolution**2
        self.particles = self._sample_rooms(m)
        self.weights = torch.full((n, m), 1.0 / m)
        self._ctx_parts = self.particles.clone()  # the neighbours the current context was computed on
        self._ctx_w = self.weights.clone()
        self.anchored = torch.zeros(n, dtype=torch.bool)  # [N] seen (a detection) or given a prior
        self._views: list[tuple[float, float, float]] = []  # past camera poses (x, y, yaw)
        self._hfov = 0.0
        self._ctx_on = self.localised()  # [N] which neighbours that context used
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
        close = torch.cdist(parts, parts) <= self.config.localised_spread  # [N, M, M]
        mode = torch.bmm(close.to(weights.dtype), weights.unsqueeze(-1)).squeeze(-1).max(1).values
        held = getattr(self, "_ctx_on", torch.zeros_like(self.pinned))  # hysteresis: 0.6 to enter, 0.3 to stay
        return self.pinned | (self.anchored & ((mode >= 0.6) | (held & (mode >= 0.3))))

    # ----------------------------------------------------------------- sampling helpers
    def _sample_rooms(self, k: int) -> torch.Tensor:
        """``k`` points per object ``[N, k, 2]`` from each object's room prior."""
        n = len(self.objects)
        u = torch.rand(n, k, generator=self.gen)
        idx = torch.searchsorted(self._cell_cdf, u).clamp_max(self._cell_cdf.shape[1] - 1)
        w = self.map.shape[1]
        jitter = (torch.rand(n, k, 2, generator=self.gen) - 0.5) * self.map.resolution
        return self.map.cell_centres(idx // w, idx % w) + jitter

    def set_prior(self, index: int, xy: tuple[float, float], sigma: float) -> None:
        """Put object ``index``'s particles around ``xy`` (a landmark prior, Table 5.1)."""
        m = self.config.num_particles
        centre = torch.tensor(xy, dtype=torch.float32)
        pts = centre + torch.randn(m, 2, generator=self.gen) * sigma
        outside = self.map.room_of(pts) < 0  # objects stand inside rooms
        self.particles[index] = torch.where(outside.unsqueeze(1), centre.expand(m, 2), pts)
        self.weights[index] = 1.0 / m
        self.anchored[index] = True

    def _sample_related(self, k: int, on: torch.Tensor | None = None) -> torch.Tensor:
        """``k`` points per object ``[N, k, 2]`` near related objects: j ~ co-occurrence, r ~ B(R_ij)."""
        n = len(self.objects)
        obj = torch.arange(n).repeat_interleave(k)
        on = self.localised() if on is None else on
        co = (self.cooccur * (self.edges & on.unsqueeze(0)))[obj]  # [K, N]
        has = co.sum(1) > 0
        co = torch.where(has.unsqueeze(1), co, torch.ones_like(co))
        j = torch.multinomial(co, 1, generator=self.gen).squeeze(1)
        l_idx = torch.multinomial(self.weights[j], 1, generator=self.gen).squeeze(1)
        base = self.particles[j, l_idx]  # [K, 2]
        rel = self.relations[obj, j].clone()
        rel[:, R_DISJOINT] = 0.0
        rel = torch.where(rel.sum(1, keepdim=True) > 0, rel, torch.ones_like(rel))
        r = torch.multinomial(rel, 1, generator=self.gen).squeeze(1)
        u = torch.rand(obj.shape[0], 2, generator=self.gen) * 2 - 1
        inside = (r == R_IN) | (r == R_ON)
        around = (r == R_CONTAIN) | (r == R_SUPPORT)
        offset = torch.where(inside.unsqueeze(1), u * self.half[j], torch.zeros_like(u))
        offset = torch.where(around.unsqueeze(1), u * self.half[obj], offset)
        sig = self.config.proximity_sigma + 0.5 * (self.half[obj].mean(1) + self.half[j].mean(1))
        prox = (r == R_PROX).unsqueeze(1)
        offset = torch.where(prox, torch.randn(obj.shape[0], 2, generator=self.gen) * sig.unsqueeze(1), offset)
        out = (base + offset).reshape(n, k, 2)
        return torch.where(has.reshape(n, k, 1), out, self._sample_rooms(k))

    def _sample_detection(self, obs: SlimObservation, det: SeenDetection, i: int, k: int) -> torch.Tensor:
        """``k`` points ``[k, 2]`` inside a detection's bearing interval and range band."""
        lo, hi = det.bearing_lo, det.bearing_lo + float(_wrap(torch.tensor(det.bearing_hi - det.bearing_lo)))
        bearing = lo + (hi - lo) * torch.rand(k, generator=self.gen)
        if det.range_m is None:
            rng = 0.3 + (float(self.range[i]) - 0.3) * torch.rand(k, generator=self.gen)
        else:
            tol = self.config.range_tolerance * 0.8
            rng = det.range_m + tol * (2 * torch.rand(k, generator=self.gen) - 1)
        cam = torch.tensor(obs.cam_xy, dtype=torch.float32)
        return cam + rng.unsqueeze(1) * torch.stack([torch.cos(bearing), torch.sin(bearing)], dim=1)

    # ----------------------------------------------------------------- potentials
    def _match(self, obs: SlimObservation, pts: torch.Tensor) -> torch.Tensor:
        """``pi(o) in z``: which points ``[K, 2]`` fall in which detection -> bool ``[D, K]``."""
        cam = torch.tensor(obs.cam_xy, dtype=torch.float32)
        d = pts - cam
        bearing = torch.atan2(d[:, 1], d[:, 0])
        dist = d.norm(dim=-1)
        lo = torch.tensor([z.bearing_lo for z in obs.detections]).unsqueeze(1)
        hi = torch.tensor([z.bearing_hi for z in obs.detections]).unsqueeze(1)
        mid = _wrap((lo + hi) / 2)
        half = _wrap(hi - lo).abs() / 2 + self.config.bearing_margin
        ok = _wrap(bearing.unsqueeze(0) - mid).abs() <= half
        rng = torch.tensor([z.range_m if z.range_m is not None else -1.0 for z in obs.detections]).unsqueeze(1)
        ok &= (rng < 0) | ((dist.unsqueeze(0) - rng).abs() <= self.config.range_tolerance)
        return ok

    def associate(
        self, obs: SlimObservation, parts: torch.Tensor, weights: torch.Tensor, on: torch.Tensor | None = None
    ) -> tuple[list[tuple[int, int]], torch.Tensor | None]:
        """Greedy data association: (object, detection) pairs by the object mass inside each box,
        and the match table ``[D, N, M]`` (None without detections of tracked classes).

        Gating: an object whose belief is localised (``on`` ``[N]``) elsewhere, with less than
        ``association_gate`` of its mass inside the box, is not a candidate: the detection is
        another instance of its class (or clutter), not evidence that it jumped there.
        """
        if not obs.detections:
            return [], None
        n, m, _ = parts.shape
        known = [d for d, z in enumerate(obs.detections) if z.cls in self.classes]
        if not known:
            return [], None
        match = self._match(obs, parts.reshape(-1, 2)).reshape(len(obs.detections), n, m)
        cls = torch.tensor([self.classes.index(z.cls) if z.cls in self.classes else -1 for z in obs.detections])
        same = cls.unsqueeze(1) == self.cls_index.unsqueeze(0)  # [D, N]
        mass = (match.float() * weights.unsqueeze(0)).sum(-1) + 1e-3  # [D, N]
        mass = mass * same
        if on is not None:
            same = same & ~(on.unsqueeze(0) & (mass < self.config.association_gate))
        pairs: list[tuple[int, int]] = []
        taken: set[int] = set()
        for d in torch.argsort(mass.max(1).values, descending=True).tolist():
            if not bool(same[d].any()):
                continue
            for i in torch.argsort(mass[d], descending=True).tolist():
                if bool(same[d, i]) and i not in taken:
                    taken.add(i)
                    pairs.append((i, d))
                    break
        return pairs, match

    def measurement(
        self,
        obs: SlimObservation,
        parts: torch.Tensor,
        pairs: Sequence[tuple[int, int]],
        match: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """phi_m of eq. 5.2 for every particle ``parts`` ``[N, M, 2]`` -> ``[N, M]``."""
        cfg = self.config
        n, m, _ = parts.shape
        flat = parts.reshape(-1, 2)
        cam = torch.tensor(obs.cam_xy, dtype=torch.float32)
        vis = self.map.visible(cam, obs.cam_yaw, obs.hfov, flat, self.range.repeat_interleave(m)).reshape(n, m)
        phi = torch.where(vis, torch.tensor(cfg.p_fn), torch.tensor(cfg.p_tn))
        if pairs:
            if match is None:
                match = self._match(obs, flat).reshape(len(obs.detections), n, m)
            for i, d in pairs:
                phi[i] = torch.where(match[d, i], torch.tensor(cfg.p_tp), torch.tensor(cfg.p_fp))
        return phi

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
        cdf = cdf / cdf[:, -1:]
        u = ((torch.arange(c) + 0.5) / c).expand(n, c).contiguous()
        idx = torch.searchsorted(cdf, u).clamp_max(m - 1)
        return torch.gather(parts, 1, idx.unsqueeze(-1).expand(n, c, 2)), torch.full((n, c), 1.0 / c)

    def context(
        self, particles: torch.Tensor, prev: torch.Tensor, prev_w: torch.Tensor, on: torch.Tensor | None = None
    ) -> torch.Tensor:
        """log prod_j phi_c,B(R_ij) of eq. 5.3 (Algorithm 2, step 6) -> ``[N, M]``.

        Evaluated only on the edges (i, j) with 1 - B(R_ij = Disjoint) > threshold, O(E M^2).
        Each phi_r is a density over o_i given o_j: In / On uniform on o_j's footprint, Contain /
        Support uniform on o_i's footprint around o_j, Proximity a 2-D Gaussian, Disjoint uniform
        over the map (the seed's 0/1 indicators and Disjoint = 1 - the rest, normalised by the
        area each covers, so that B(R_ij = r) puts that share of o_i's mass where r holds).

        :param particles: shape ``[N, M, 2]``, o_t^i(k)
        :param prev: shape ``[N, M, 2]``, o_{t-1}^j(l); ``prev_w`` ``[N, M]`` their weights
        :param on: shape ``[N]``, the neighbours j that lend context (default: all)
        """
        ei, ej = self._edge_i, self._edge_j
        if on is not None:
            keep = on[ej]
            ei, ej = ei[keep], ej[keep]
        return self._context_edges(particles, prev, prev_w, ei, ej, torch.ones(ei.shape[0]))

    def _context_edges(self, particles: torch.Tensor, prev: torch.Tensor, prev_w: torch.Tensor,
                       ei: torch.Tensor, ej: torch.Tensor, sign: torch.Tensor) -> torch.Tensor:
        """sum over edges (i, j) of sign * log phi_c(o_i | o_j) -> ``[N, M]``; j indexes ``prev``
        (whose objects are ``j mod N``: the object's sizes and B(R_ij))."""
        n, m, _ = particles.shape
        out = torch.zeros(n, m)
        if ei.numel() == 0:
            return out
        cfg = self.config
        ej_obj = ej % n
        prev, prev_w = self._representatives(prev, prev_w)
        xi, yj = particles[ei], prev[ej]  # [E, M, 2], [E, C, 2]
        dx = (xi[..., 0].unsqueeze(2) - yj[..., 0].unsqueeze(1)).abs()  # [E, M, C]
        dy = (xi[..., 1].unsqueeze(2) - yj[..., 1].unsqueeze(1)).abs()
        hj = self.half[ej_obj] + cfg.footprint_margin  # [E, 2]
        hi = self.half[ei] + cfg.footprint_margin
        in_j = (dx <= hj[:, 0, None, None]) & (dy <= hj[:, 1, None, None])  # o_i on / in o_j
        in_i = (dx <= hi[:, 0, None, None]) & (dy <= hi[:, 1, None, None])  # o_j on / in o_i
        sig = cfg.proximity_sigma + 0.5 * (self.half[ei].mean(1) + self.half[ej_obj].mean(1))
        s2 = (sig**2).reshape(-1, 1, 1)
        prox = torch.exp(-(dx * dx + dy * dy) / (2 * s2))
        b = self.relations[ei, ej_obj]  # [E, 6]
        # densities: uniform on a footprint (1 / area), a 2-D Gaussian, uniform over the map
        c_in = (b[:, R_IN] + b[:, R_ON]) / (4 * hj[:, 0] * hj[:, 1])
        c_con = (b[:, R_CONTAIN] + b[:, R_SUPPORT]) / (4 * hi[:, 0] * hi[:, 1])
        c_prox = b[:, R_PROX] / (2 * math.pi * s2.reshape(-1))
        kernel = (in_j.float() * c_in[:, None, None] + in_i.float() * c_con[:, None, None]
                  + prox * c_prox[:, None, None])  # [E, M, C]
        phi = torch.bmm(kernel, prev_w[ej].unsqueeze(-1)).squeeze(-1)  # [E, M]
        phi = phi + (b[:, R_DISJOINT] / self._area).unsqueeze(1)
        return out.index_add_(0, ei, phi.clamp_min(1e-9).log() * sign.unsqueeze(1))

    def context_change(self, parts: torch.Tensor, prev: torch.Tensor, prev_w: torch.Tensor,
                       on: torch.Tensor) -> torch.Tensor:
        """``context(parts, prev) - context(parts, last)`` ``[N, M]`` in one batched pass (the
        neighbours now and when the context was last applied, stacked as 2N neighbours)."""
        n = parts.shape[0]
        both = torch.cat([prev, self._ctx_parts]), torch.cat([prev_w, self._ctx_w])
        keep_now, keep_then = on[self._edge_j], self._ctx_on[self._edge_j]
        ei = torch.cat([self._edge_i[keep_now], self._edge_i[keep_then]])
        ej = torch.cat([self._edge_j[keep_now], self._edge_j[keep_then] + n])
        sign = torch.cat([torch.ones(int(keep_now.sum())), -torch.ones(int(keep_then.sum()))])
        return self._context_edges(parts, *both, ei, ej, sign)

    # ----------------------------------------------------------------- Algorithm 2
    def step(self, obs: SlimObservation) -> None:
        """One belief update (Algorithm 2) given observation z_t at camera pose x_t."""
        cfg = self.config
        n, m = self.weights.shape
        if not self._prior_done:
            self.apply_prior()
        prev, prev_w = self.particles, self.weights
        on = self.localised(prev, prev_w)  # the neighbours that lend context this step
        # 1. systematic resampling, all objects at once
        cdf = torch.cumsum(prev_w, dim=1)
        cdf = cdf / cdf[:, -1:]
        u = (torch.arange(m).unsqueeze(0) + torch.rand(n, 1, generator=self.gen)) / m
        idx = torch.searchsorted(cdf, u).clamp_max(m - 1)
        parts = torch.gather(prev, 1, idx.unsqueeze(-1).expand(n, m, 2))
        # 4. phi_p: random walk; pinned landmarks do not move
        move = (~self.pinned).float().reshape(n, 1, 1) * cfg.motion_sigma
        walked = parts + torch.randn(n, m, 2, generator=self.gen) * move
        parts = torch.where((self.map.room_of(walked) >= 0).unsqueeze(-1), walked, parts)
        # reinvigoration (5.4.1): from rooms and around related objects
        k = int(round(cfg.reinvigorate * m))
        if k > 0:
            n_rel = int(round(cfg.reinvigorate_related * k))
            fresh = torch.cat([self._sample_related(n_rel, on), self._sample_rooms(k - n_rel)], dim=1)
            slot = torch.argsort(torch.rand(n, m, generator=self.gen), dim=1)[:, :k]
            index = slot.unsqueeze(-1).expand(n, k, 2)
            keep = self.pinned.reshape(n, 1, 1)
            parts = parts.scatter(1, index, torch.where(keep, torch.gather(parts, 1, index), fresh))
            fresh_log = self._view_memory(fresh, slot)
            if cfg.anchored_fresh_weight < 1.0:
                # an object localised by evidence of its own moves away only rarely: its fresh
                # particles are a small kidnap hypothesis, not an equal share of the belief
                low = (self.anchored & ~self.pinned).float() * math.log(cfg.anchored_fresh_weight)
                kid = torch.zeros(n, m).scatter(1, slot, low.unsqueeze(1).expand(n, k))
                fresh_log = kid if fresh_log is None else fresh_log + kid
        else:
            fresh_log = None
        # a detection with no particle near it also proposes particles inside it
        uniform = torch.full((n, m), 1.0 / m)
        pairs, match = self.associate(obs, parts, uniform, on)
        for i, _ in pairs:
            self.anchored[i] = True
        if pairs and match is not None:
            k_det = max(1, int(round(cfg.detection_proposals * m)))
            moved = False
            for i, d in pairs:
                if bool(self.pinned[i]) or float(match[d, i].float().mean()) >= cfg.detection_proposals:
                    continue
                slot = torch.randperm(m, generator=self.gen)[:k_det]
                parts[i, slot] = self._sample_detection(obs, obs.detections[d], i, k_det)
                moved = True
            if moved:
                match = None  # particles moved: match again
        # 5-6. weights: measurement times context; the context enters as the change of the
        # neighbours' belief since the last step, so a prior is not re-counted at every step
        ctx = self.context_change(parts, prev, prev_w, on)
        self._ctx_parts, self._ctx_w, self._ctx_on = prev, prev_w, on
        logw = self.measurement(obs, parts, pairs, match).log() + ctx
        if fresh_log is not None:
            logw = logw + fresh_log
        if obs.hfov > 0:
            self._views.append((float(obs.cam_xy[0]), float(obs.cam_xy[1]), float(obs.cam_yaw)))
            self._hfov = float(obs.hfov)
        # objects are inside rooms: a proposal that fell outside (a wall, outdoors) keeps no mass
        logw = logw + torch.where(self.map.room_of(parts) >= 0, 0.0, -20.0)
        logw = logw - logw.max(dim=1, keepdim=True).values
        w = logw.exp()
        self.particles = parts
        self.weights = w / w.sum(dim=1, keepdim=True)

    def _view_memory(self, fresh: torch.Tensor, slot: torch.Tensor) -> torch.Tensor | None:
        """log prod over past views of P_FN / P_TN at the fresh particles ``[N, k, 2]`` placed
        at ``slot`` ``[N, k]`` -> ``[N, M]`` (0 elsewhere; for objects never detected: a past
        detection would make that view's negative evidence wrong there)."""
        if not self.config.view_memory or not self._views:
            return None
        n, k, _ = fresh.shape
        cams = torch.tensor(self._views)  # [V, 3]
        ranges = self.range.repeat_interleave(k)
        seen = visible_pairs(self.map, cams[:, :2], cams[:, 2], self._hfov, fresh.reshape(-1, 2), ranges)
        count = seen.sum(0).reshape(n, k).float()  # [N, k]: views that covered each fresh particle
        count = torch.where((self.anchored | self.pinned).unsqueeze(1), torch.zeros_like(count), count)
        log_ratio = math.log(self.config.p_fn / self.config.p_tn)
        return torch.zeros(n, self.config.num_particles).scatter(1, slot, count * log_ratio)

    def apply_prior(self) -> None:
        """Weight the initial particles by the context of eq. 5.3 (the prior from B(R_ij)).

        Call after the landmark priors are set; ``step`` calls it on first use.
        """
        on = self.localised()
        logw = self.context(self.particles, self.particles, self.weights, on)
        logw = logw - logw.max(dim=1, keepdim=True).values
        w = logw.exp() * self.weights
        self.weights = w / w.sum(dim=1, keepdim=True)
        self._ctx_parts, self._ctx_w, self._ctx_on = self.particles.clone(), self.weights.clone(), on
        self._prior_done = True

    def index(self, obj_id: str) -> int:
        return [o.id for o in self.objects].index(obj_id)

    def mean(self, i: int) -> torch.Tensor:
        """Weighted mean location ``[2]`` of object i."""
        return (self.particles[i] * self.weights[i].unsqueeze(1)).sum(0)

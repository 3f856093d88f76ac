"""Sampling helpers of SLiM (seed 5.4.1): room priors, landmark priors, related objects, detections;
and the release of anchors that later views refute (eq. 5.2 negative evidence).

A mixin of :class:`models.slim.SlimFilter`: the methods read the filter's tensors (``particles``
``[N, M, 2]``, ``weights`` ``[N, M]``, the precomputed tables of ``__init__``) and its generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch

from models.slim_alias import alias_weights
from models.slim_chain import chain_log_context
from models.slim_floor import build_floor, mix_log
from models.slim_potentials import EdgeConstants, context_edges
from models.slim_prior import filter_mixture_log
from models.slim_types import SeenDetection, SlimObservation
from models.slim_unlocated import refreshed_log
from models.slim_views import ViewBank


class Draws:
    """The randomness of one step, drawn at once: ``n_uniform`` uniforms and ``n_normal`` standard
    normals (Box-Muller on the same draw), handed out in consecutive slices (views, no copies)."""

    def __init__(self, gen: torch.Generator, n_uniform: int, n_normal: int) -> None:
        h = (n_normal + 1) // 2
        buf = torch.rand(n_uniform + 2 * h, generator=gen)
        self._u, self._at = buf[:n_uniform], 0
        r = torch.log1p(-buf[n_uniform:n_uniform + h]).mul_(-2.0).sqrt_()
        a = buf[n_uniform + h:].mul(2 * math.pi)
        self._z, self._zat = torch.cat([r * torch.cos(a), r * torch.sin(a)]), 0

    def u(self, *shape: int) -> torch.Tensor:
        c = math.prod(shape)
        self._at += c
        return self._u[self._at - c:self._at].view(shape)

    def z(self, *shape: int) -> torch.Tensor:
        c = math.prod(shape)
        self._zat += c
        return self._z[self._zat - c:self._zat].view(shape)


class SlimSampling:
    """Where new particles come from: ``[N, k, 2]`` per object, all objects at once; what an open
    container hides (the region E of eq. 5.2 of a particle inside one)."""

    def _init_containers(self) -> None:
        """The view memory raster (one row per detection range in use, plus the container depth
        when an object ``hides``), and the tables of :meth:`container_cells`."""
        n, m = self.weights.shape
        self._hides = torch.tensor([o.hides for o in self.objects], dtype=torch.bool)  # [N]
        self._containers = [j for j, o in enumerate(self.objects) if o.container]
        self._boxes_on = bool(self._hides.any()) and bool(self._containers)
        self._may_box = torch.tensor([o.may_box for o in self.objects], dtype=torch.bool)  # [N] models.slim_unlocated
        self._unloc_on = self.config.unlocated_boxes and bool(self._may_box.any()) and bool(self._containers)
        self._boxed_parts = torch.zeros(n, m, dtype=torch.bool)  # [N, M] a refreshed particle inside an unlocated box
        self._box_share: torch.Tensor | None = None  # [H W] log share of that hypothesis at the last refresh
        #: bool [H W] the mapped furniture's cells, where an unlocated container stands
        #: (srp_kb.tasks.search_setup.furniture_cells); None: anywhere
        self.support: torch.Tensor | None = None
        self._is_container = torch.zeros(n, dtype=torch.bool)  # [N] open containers (models.slim_chain)
        self._is_container[self._containers] = True
        depth_on = self._boxes_on or self._unloc_on  # the raster row of views within the container depth
        depth = torch.tensor([self.config.container_depth], dtype=self.range.dtype)
        ranges = torch.cat([self.range, depth]) if depth_on else self.range
        # the graded miss band (``SlimObject.far_m``): one more raster row per far range in use
        far = torch.tensor([max(o.far_m, 0.0) for o in self.objects], dtype=self.range.dtype)
        has_far = far > self.range
        uniq, rows = torch.unique(torch.cat([ranges, far[has_far]]), return_inverse=True)  # [U], [N (+1) + F]
        self._range_row = rows[:n]
        self._box_row = int(rows[n]) if depth_on else 0
        self._far_row = torch.full((n,), -1, dtype=torch.long)
        self._far_row[has_far] = rows[ranges.shape[0]:]
        self._views = ViewBank(self.map, self.config.profile_bins, uniq)  # the view memory raster
        self._hides_m = self._hides.repeat_interleave(m)  # [N M]
        h, w = self.map.shape
        self._no_inbox = np.zeros((h + 2) * (w + 2), dtype=np.uint8)
        self._inbox = self._no_inbox
        self._drawn = torch.zeros(n, dtype=torch.bool)  # [N] initial particles drawn from B(R)

    def container_cells(self, parts: torch.Tensor, weights: torch.Tensor) -> np.ndarray:
        """Which padded map cells ``[(H + 2) (W + 2)]`` (uint8) lie in a located open container.

        A container is located when anchored by evidence of its own (a detection, a landmark
        prior) or pinned, and its weighted spread is within ``localised_spread``; its cells are
        those within its half size + ``footprint_margin`` of its weighted mean (where phi_In of
        eq. 5.3 holds for that mean). Empty when no tracked object hides in containers.
        (Inflating that by the container's spread was tried: the box on the lounge's table then
        capped E over the whole table top, and the table's objects waited for close views.)
        """
        if not self._boxes_on:
            return self._no_inbox
        h, w = self.map.shape
        out = np.zeros((h + 2, w + 2), dtype=np.uint8)
        p, wt = parts.numpy(), weights.numpy()
        org, res = self.map.origin, self.map.resolution
        for j in self._containers:  # the few containers, not particles
            if not (bool(self.anchored[j]) or bool(self.pinned[j])):
                continue
            mean = (p[j] * wt[j][:, None]).sum(0) / max(float(wt[j].sum()), 1e-12)
            spread = float(np.sqrt((((p[j] - mean) ** 2).sum(1) * wt[j]).sum() / max(float(wt[j].sum()), 1e-12)))
            if spread > self.config.localised_spread:
                continue
            reach = self.half[j].numpy() + self.config.footprint_margin
            lo = np.floor((mean - reach - np.asarray(org)) / res).astype(int) + 1
            hi = np.floor((mean + reach - np.asarray(org)) / res).astype(int) + 1
            out[max(lo[1], 0):max(hi[1] + 1, 0), max(lo[0], 0):max(hi[0] + 1, 0)] = 1
        return out.reshape(-1)

    def _boxed_ranges(self, parts: torch.Tensor) -> torch.Tensor:
        """The depth of E ``[N M]`` per particle ``parts`` ``[N, M, 2]``: the object's range, or the
        container depth for a particle of an object that hides, in a located container."""
        if not self._boxes_on:
            return self._range_m
        inside = torch.from_numpy(self._inbox[self._cell_at(parts.reshape(-1, 2)).numpy()].astype(bool))
        depth = torch.tensor(self.config.container_depth, dtype=self._range_m.dtype)
        return torch.where(self._hides_m & inside, torch.minimum(self._range_m, depth), self._range_m)

    def particle_ranges(self, i: int) -> torch.Tensor:
        """The depth of E ``[M]`` of object ``i``'s particles now (view selection: a view sees a
        particle in a located container only from within the container depth)."""
        m = self.weights.shape[1]
        rng = torch.full((m,), float(self.range[i]))
        inside = torch.zeros(m, dtype=torch.bool)
        if self._unloc_on and bool(self._may_box[i]) and not bool(self.anchored[i]):  # models.slim_unlocated
            inside = self._boxed_parts[i].clone()
        if self._boxes_on and bool(self._hides[i]):
            inbox = self.container_cells(self.particles, self.weights)
            inside |= torch.from_numpy(inbox[self._cell_at(self.particles[i]).numpy()].astype(bool))
        return torch.where(inside, torch.minimum(rng, torch.tensor(self.config.container_depth)), rng)

    def draw_prior(self, index: int) -> bool:
        """Draw object ``index``'s particles from the prior over relations (5.4.1 with GOP's
        B(R_ij)): with probability prod_j B(R_ij = Disjoint) over the located neighbours j (those
        that lend context) a room sample (the particle already there), else a relation and
        neighbour (j, r) ~ B(R_ij = r), a particle of o_j, and a pose given r (on / in o_j's
        footprint, around it by Proximity). A remembered supporter far away then holds particles
        from the start (reweighting room samples, :meth:`apply_prior`, cannot put mass where no
        particle lies). False (nothing changed) when no located neighbour is related."""
        on = self.localised()
        co = self.cooccur[index] * (self.edges[index] & on)
        if not bool((co > 0).any()):
            return False
        m = self.weights.shape[1]
        p_room = float(torch.prod(1.0 - co[co > 0]))
        related = self._sample_related(m, on)[index]
        keep = torch.rand(m, generator=self.gen) < p_room
        self.particles[index] = torch.where(keep.unsqueeze(1), self.particles[index], related)
        self.weights[index] = 1.0 / m
        self._drawn[index] = True
        return True

    def memory_log_posterior(self, index: int) -> torch.Tensor:
        """log of object ``index``'s posterior over the map cells ``[H W]`` (-inf off the rooms) when
        no detection was ever associated with it, up to a constant: the room / surface prior of its
        reinvigoration (5.4.1), plus log P_FN / P_TN of eq. 5.2 once for every past view whose E held
        the cell (the view memory raster), plus log phi_c of eq. 5.3 against the neighbours that lent
        context at the last step (``_ctx_reps``, ``_ctx_on``), landmarks of one class localised onto one
        physical object lending one potential between them (:mod:`models.slim_alias`), and with
        ``SlimConfig.chain_supports`` a supporter's In / On potential not multiplied again inside a located container
        standing on it (:mod:`models.slim_chain`). For a static object this is the exact
        negative-evidence posterior of SLiM's measurement model, which a particle set of ``M`` with
        5% reinvigoration only approximates (impoverishment: a room whose particles all died stays
        empty, however often its rivals were refuted). With a floor (:meth:`set_floor`) the prior part is
        the mixture of :mod:`models.slim_floor` (GOP's context and the ontology's, each normalised)."""
        cfg = self.config
        h, w = self.map.shape
        if getattr(self, "_cells_xy", None) is None:
            rows, cols = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
            self._cells_xy = self.map.cell_centres(rows, cols).reshape(-1, 2)  # [H W, 2]
            prior = torch.diff(self._cell_cdf, dim=1, prepend=torch.zeros(self._cell_cdf.shape[0], 1))
            self._cell_logp = prior.clamp_min(0.0).log()  # [N, H W]
        logp = self._cell_logp[index].clone()
        miss = torch.zeros_like(logp)
        if cfg.view_memory and self._views.count:
            raster = self._views.raster[:, 1:-1, 1:-1].reshape(self._views.raster.shape[0], -1)  # [U, H W]
            count = raster[int(self._range_row[index])]
            if self._boxes_on and bool(self._hides[index]):  # a located box: the views that saw into it
                inside = torch.from_numpy(self._inbox.reshape(h + 2, w + 2)[1:-1, 1:-1].reshape(-1).astype(bool))
                count = torch.where(inside, raster[self._box_row], count)
            miss += count * math.log(cfg.p_fn / cfg.p_tn)
            far = int(self._far_row[index])
            if far >= 0:  # the views whose E missed the cell but whose detector range held it
                miss += (raster[far] - count).clamp_min(0.0) * math.log(cfg.p_fn_far / cfg.p_tn)
        on = self._ctx_on
        ok = torch.nonzero(torch.isfinite(logp)).squeeze(1)
        floor = getattr(self, "_floor", None)
        if cfg.context_mix and cfg.context and ok.numel():  # 5.4.1's prior over relations (models.slim_prior)
            base = logp[ok].clone()
            logp[ok] = self._mixture_log(index, base, self.relations, ok)
            if floor is not None:
                logp[ok] = mix_log(logp[ok], self._mixture_log(index, base, floor.relations, ok), floor.share)
            return refreshed_log(self, index, logp, miss)
        edges = torch.nonzero((self._edge_i == index) & on[self._edge_j]).squeeze(1)
        base = logp[ok].clone() if floor is not None else None
        if edges.numel() and ok.numel():
            exps = self._alias_exponents(on).index_select(0, self._edge_j[edges])
            logp[ok] += self._context_log(index, self._cell_points(ok), self._consts, edges, self._edge_j[edges], exps)
        if floor is not None and ok.numel():  # the ontology's floor under the remembered prior (models.slim_floor)
            f_edges = torch.nonzero((floor.edge_i == index) & on[floor.edge_j]).squeeze(1)
            if f_edges.numel():
                base += self._context_log(index, self._cell_points(ok), floor.consts, f_edges, floor.edge_j[f_edges],
                                          torch.ones(f_edges.shape[0]))
            logp[ok] = mix_log(logp[ok], base, floor.share)
        return refreshed_log(self, index, logp, miss)

    def _alias_exponents(self, on: torch.Tensor) -> torch.Tensor:
        """Each neighbour's exponent in eq. 5.3's product ``[N]`` at the last step's context (``on``, ``_ctx_reps``):
        1 / k for the k located landmarks of one class localised onto one physical object
        (:func:`models.slim_alias.alias_weights`), 1 for the rest; all 1 with ``SlimConfig.merge_aliases`` off."""
        if not self.config.merge_aliases:
            return torch.ones(on.shape[0])
        reps, rep_w = self._ctx_reps
        return alias_weights(reps, rep_w, on, self.cls_index, self.half)

    def _context_log(self, index: int, pts: torch.Tensor, consts: EdgeConstants, edges: torch.Tensor,
                     nbr: torch.Tensor, exps: torch.Tensor) -> torch.Tensor:
        """sum over ``edges`` of ``exps`` x log phi_c of eq. 5.3 on the cells ``pts[index]`` ``[K]`` against the last
        step's context (``_ctx_reps``): with ``SlimConfig.chain_supports`` a located container and its supporter as
        one chain (:func:`models.slim_chain.chain_log_context`), else the plain product (``context_edges``)."""
        reps, rep_w = self._ctx_reps
        if self.config.chain_supports:
            return chain_log_context(pts[index], consts, reps, rep_w, edges, nbr, exps, self.half, self._is_container,
                                     self.config.footprint_margin)
        return context_edges(pts, consts, reps, rep_w, edges, nbr, exps)[index]

    def _cell_points(self, ok: torch.Tensor) -> torch.Tensor:
        """The centres of the map cells ``ok`` ``[K]`` as points of every object ``[N, K, 2]`` (a view)."""
        n = self.weights.shape[0]
        return self._cells_xy.index_select(0, ok).unsqueeze(0).expand(n, ok.shape[0], 2)

    def set_floor(self, relations: torch.Tensor, share: float) -> None:
        """Keep the ontology's prior under the remembered one (:mod:`models.slim_floor`): ``relations``
        ``[N, N, 6]`` GOP's B(R_ij) with no memories, ``share`` its weight lambda in the target's
        refreshed prior (:meth:`memory_log_posterior`)."""
        cfg = self.config
        if not cfg.context:  # no context potentials (UDS): nothing to floor
            self._floor = None
            return
        self._floor = build_floor(relations, self.half, self._area, share, cfg.edge_threshold, cfg.footprint_margin,
                                  cfg.proximity_sigma)

    def _mixture_log(self, index: int, log_prior: torch.Tensor, relations: torch.Tensor, ok: torch.Tensor) -> torch.Tensor:
        """log of 5.4.1's prior over relations on the cells ``ok`` (:func:`models.slim_prior.filter_mixture_log`)."""
        return filter_mixture_log(self, index, log_prior, relations, ok)

    def refresh(self, index: int) -> bool:
        """Redraw object ``index``'s particles from :meth:`memory_log_posterior` (systematic, one
        uniform, jittered within each cell), equally weighted, while no detection anchors it and it
        is not pinned: the prior mass of every place the robot looked at and did not see it drains
        by P_FN / P_TN per view (eq. 5.2), wherever the particles happened to be. False (nothing
        changed) for an anchored or pinned object."""
        if bool(self.anchored[index]) or bool(self.pinned[index]):
            return False
        with torch.inference_mode():
            logp = self.memory_log_posterior(index)
            g = (logp - logp.max()).exp()
            cdf = torch.cumsum(g, 0)
            m = self.weights.shape[1]
            u = torch.rand(1 + 2 * m, generator=self.gen)
            idx = torch.searchsorted(cdf, (torch.arange(m) + u[0]) / m * cdf[-1]).clamp_max_(g.shape[0] - 1)
            jitter = (u[1:].reshape(m, 2) - 0.5) * self.map.resolution
            parts, weights = self.particles.clone(), self.weights.clone()
            parts[index] = self._cells_xy.index_select(0, idx) + jitter
            weights[index] = 1.0 / m
            share = self._box_share  # each particle's hypothesis (models.slim_unlocated)
            self._boxed_parts[index] = False if share is None else (
                torch.rand(m, generator=self.gen) < share.index_select(0, idx).exp())
            self.particles, self.weights = parts, weights
        return True

    def _cell_at(self, xy: torch.Tensor) -> torch.Tensor:
        """Flat index ``[...]`` of the cell of points ``[..., 2]`` in the grid padded by one cell."""
        # numpy (float32, the same IEEE operations as torch): a handful of ops on a few hundred points
        a = xy.numpy() if not xy.requires_grad else xy.detach().numpy()
        cell = np.floor((a - self._origin_np) / np.float32(self.map.resolution))
        cell = np.clip(cell, self._cell_lo_np, self._cell_max_np)
        return torch.from_numpy((cell[..., 0] + cell[..., 1] * self._stride_np + self._stride0).astype(np.int64))

    def _room_at(self, xy: torch.Tensor) -> torch.Tensor:
        """Room index of points ``[..., 2]`` (-1 outside every room), one gather on the padded grid."""
        return self._room_pad[self._cell_at(xy)]

    def _sample_rooms(self, k: int, u: torch.Tensor | None = None) -> torch.Tensor:
        """``k`` points per object ``[N, k, 2]`` from each object's room prior (``u`` ``[N, k, 3]`` uniforms)."""
        n = len(self.objects)
        u = torch.rand(n, k, 3, generator=self.gen) if u is None else u
        idx = torch.searchsorted(self._cell_cdf, u[..., 0].contiguous()).clamp_max_(self._cell_cdf.shape[1] - 1)
        w = self.map.shape[1]
        jitter = (u[..., 1:] - 0.5) * self.map.resolution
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
        self.evidence[index] = self._log["p_tp"] - self._log["p_fp"]

    def _sample_related(self, k: int, on: torch.Tensor | None = None, fallback: torch.Tensor | None = None,
                        u: torch.Tensor | None = None, z: torch.Tensor | None = None) -> torch.Tensor:
        """``k`` points per object ``[N, k, 2]`` near related objects: j ~ co-occurrence, r ~ B(R_ij).

        Objects with no related neighbour in ``on`` get ``fallback`` (default: room samples).
        All N k draws at once by inverse CDFs: (j, r) jointly, then o_j's particle l
        (``u`` ``[N k, 4]`` uniforms, ``z`` ``[N k, 2]`` normals; default: drawn here).
        """
        n, m = self.weights.shape
        if k not in self._obj_k:
            self._obj_k[k] = torch.arange(n).repeat_interleave(k)
        obj = self._obj_k[k]
        on = self.localised() if on is None else on
        co = self.cooccur * (self.edges & on)  # [N, N]: j must lend context
        has = co.sum(1) > 0
        joint = (co + (~has).unsqueeze(1)).unsqueeze(-1) * self._rel_norm  # [N, N, 6]
        cdf = joint.reshape(n, -1).cumsum(1).index_select(0, obj)  # [K, 6 N]
        u = torch.rand(obj.shape[0], 4, generator=self.gen) if u is None else u
        z = torch.randn(obj.shape[0], 2, generator=self.gen) if z is None else z
        jr = torch.searchsorted(cdf, u[:, :1] * cdf[:, -1:]).squeeze(1).clamp_max_(6 * n - 1)
        j = torch.div(jr, 6, rounding_mode="floor")
        w_cdf = self.weights.cumsum(1).index_select(0, j)  # [K, M]
        l_idx = torch.searchsorted(w_cdf, u[:, 1:2] * w_cdf[:, -1:]).squeeze(1).clamp_max_(m - 1)
        idx = obj * (6 * n) + jr  # (i, j, r)
        offset = (u[:, 2:4] * 2 - 1) * self._box_half.index_select(0, idx)
        offset += z * self._gauss.index_select(0, idx)
        out = (self.particles[j, l_idx] + offset).reshape(n, k, 2)
        fallback = self._sample_rooms(k) if fallback is None else fallback
        return torch.where(has.reshape(n, 1, 1), out, fallback)

    def _sample_detections(self, obs: SlimObservation, dets: Sequence[SeenDetection], objs: torch.Tensor,
                           u: torch.Tensor) -> torch.Tensor:
        """``k`` points per detection ``[P, k, 2]`` inside its bearing interval and range band
        (``objs`` ``[P]`` the associated objects, ``u`` ``[P, k, 2]`` uniforms), all at once."""
        par = torch.tensor([[d.bearing_lo, (d.bearing_hi - d.bearing_lo + math.pi) % (2 * math.pi) - math.pi,
                             -1.0 if d.range_m is None else d.range_m] for d in dets], dtype=torch.float32)
        lo, span, rng = par.unsqueeze(1).unbind(-1)  # [P, 1] each
        bearing = lo + span * u[..., 0]
        tol = self.config.range_tolerance * 0.8
        known = rng + tol * (2 * u[..., 1] - 1)
        unknown = 0.3 + (self.range.index_select(0, objs).unsqueeze(1) - 0.3) * u[..., 1]
        dist = torch.where(rng >= 0, known, unknown)
        cam = torch.tensor(obs.cam_xy, dtype=torch.float32)
        return cam + dist.unsqueeze(-1) * torch.stack([torch.cos(bearing), torch.sin(bearing)], dim=-1)

    def _fresh_log(self, fresh: torch.Tensor, slot: torch.Tensor, on: torch.Tensor) -> torch.Tensor | None:
        """log weights ``[N, M]`` of the fresh particles ``[N, k, 2]`` placed at ``slot`` ``[k]`` (0 elsewhere).

        ``on`` ``[N]``: the objects localised by evidence of their own (a detection, a prior).

        - view memory: prod over past views of P_FN / P_TN at each fresh particle, for objects
          not localised (for one localised by a detection, the views that saw it would make
          their negative evidence wrong there; a refuted false positive no longer counts);
        - an object localised by its own evidence: ``anchored_fresh_weight`` (a small kidnap
          hypothesis); once its belief has spread again, its fresh particles count in full.
        """
        cfg = self.config
        n, k, _ = fresh.shape
        log = None
        if cfg.view_memory and self._views.count:
            if k not in self._range_k:
                self._range_k[k] = self._range_row.repeat_interleave(k)
            # [N, k]: views that covered each fresh particle's cell
            cells = self._cell_at(fresh.reshape(-1, 2))
            rows = self._range_k[k]
            if self._boxes_on:  # a fresh particle in a located container: the views that saw into it
                inside = torch.from_numpy(self._inbox[cells.numpy()].astype(bool)) & self._hides.repeat_interleave(k)
                rows = torch.where(inside, self._box_row, rows)
            count = self._views.views_at(cells, rows).reshape(n, k)
            free = (~(on | self.pinned)).float().unsqueeze(1) * math.log(cfg.p_fn / cfg.p_tn)
            log = count * free
        if cfg.anchored_fresh_weight < 1.0:
            # an object localised by evidence of its own moves away only rarely: its fresh
            # particles are a small kidnap hypothesis, not an equal share of the belief
            low = ((on & ~self.pinned).float() * math.log(cfg.anchored_fresh_weight)).unsqueeze(1)
            log = low.expand(n, k) if log is None else log + low
        if log is None:
            return None
        out = torch.zeros(n, cfg.num_particles)
        out[:, slot] = log
        return out

    def _release(self, pairs: Sequence[tuple[int, int]], on: torch.Tensor | None = None) -> None:
        """Negative evidence against anchors (Bayes on the anchor being real): an anchored, not
        pinned object none of whose detections came in a view covering at least half of its
        belief loses ``share * log(P_FN / P_TN)``; at or below zero it is released. One whose
        belief the negative evidence has already spread (not localised, ``on`` ``[N]``) is
        released at the first view that does not confirm it."""
        share = self._in_view
        got = torch.zeros_like(self.anchored)
        if pairs:
            got[torch.tensor([i for i, _ in pairs])] = True
        miss = self.anchored & ~got & ~self.pinned & (share >= 0.5)
        self.evidence = torch.where(miss, self.evidence + share * (self._log["p_fn"] - self._log["p_tn"]), self.evidence)
        spread = self.anchored & ~got & ~self.pinned & (~on if on is not None else torch.zeros_like(got))
        self.anchored &= ~((miss & (self.evidence <= 0)) | spread)
        self.evidence = torch.where(spread, torch.zeros_like(self.evidence), self.evidence)

"""Sampling helpers of SLiM (seed 5.4.1): room priors, landmark priors, related objects, detections;
and the release of anchors that later views refute (eq. 5.2 negative evidence).

A mixin of :class:`models.slim.SlimFilter`: the methods read the filter's tensors (``particles``
``[N, M, 2]``, ``weights`` ``[N, M]``, the precomputed tables of ``__init__``) and its generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from models.slim_types import SeenDetection, SlimObservation


class SlimSampling:
    """Where new particles come from: ``[N, k, 2]`` per object, all objects at once."""

    def _room_at(self, xy: torch.Tensor) -> torch.Tensor:
        """Room index of points ``[..., 2]`` (-1 outside every room), one gather on the padded grid."""
        cell = torch.floor((xy - self._origin) / self.map.resolution).clamp_(self._cell_lo, self._cell_max)
        return self._room_pad[(cell @ self._stride + self._stride0).long()]

    def _sample_rooms(self, k: int) -> torch.Tensor:
        """``k`` points per object ``[N, k, 2]`` from each object's room prior."""
        n = len(self.objects)
        u = torch.rand(n, k, generator=self.gen)
        idx = torch.searchsorted(self._cell_cdf, u).clamp_max_(self._cell_cdf.shape[1] - 1)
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
        self.evidence[index] = self._log["p_tp"] - self._log["p_fp"]

    def _sample_related(self, k: int, on: torch.Tensor | None = None, fallback: torch.Tensor | None = None) -> torch.Tensor:
        """``k`` points per object ``[N, k, 2]`` near related objects: j ~ co-occurrence, r ~ B(R_ij).

        Objects with no related neighbour in ``on`` get ``fallback`` (default: room samples).
        All N k draws at once by inverse CDFs: (j, r) jointly, then o_j's particle l.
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
        u = torch.rand(obj.shape[0], 5, generator=self.gen)
        jr = torch.searchsorted(cdf, u[:, :1] * cdf[:, -1:]).squeeze(1).clamp_max_(6 * n - 1)
        j = torch.div(jr, 6, rounding_mode="floor")
        w_cdf = self.weights.cumsum(1).index_select(0, j)  # [K, M]
        l_idx = torch.searchsorted(w_cdf, u[:, 1:2] * w_cdf[:, -1:]).squeeze(1).clamp_max_(m - 1)
        idx = obj * (6 * n) + jr  # (i, j, r)
        offset = (u[:, 3:5] * 2 - 1) * self._box_half.index_select(0, idx)
        offset += torch.randn(obj.shape[0], 2, generator=self.gen) * self._gauss.index_select(0, idx)
        out = (self.particles[j, l_idx] + offset).reshape(n, k, 2)
        fallback = self._sample_rooms(k) if fallback is None else fallback
        return torch.where(has.reshape(n, 1, 1), out, fallback)

    def _sample_detection(self, obs: SlimObservation, det: SeenDetection, i: int, k: int) -> torch.Tensor:
        """``k`` points ``[k, 2]`` inside a detection's bearing interval and range band."""
        span = (det.bearing_hi - det.bearing_lo + math.pi) % (2 * math.pi) - math.pi
        bearing = det.bearing_lo + span * torch.rand(k, generator=self.gen)
        if det.range_m is None:
            rng = 0.3 + (float(self.range[i]) - 0.3) * torch.rand(k, generator=self.gen)
        else:
            tol = self.config.range_tolerance * 0.8
            rng = det.range_m + tol * (2 * torch.rand(k, generator=self.gen) - 1)
        cam = torch.tensor(obs.cam_xy, dtype=torch.float32)
        return cam + rng.unsqueeze(1) * torch.stack([torch.cos(bearing), torch.sin(bearing)], dim=1)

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

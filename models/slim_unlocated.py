"""A target inside a container no track has located yet: eq. 5.2's miss, marginalised (seed 5.4).

A small target may lie in an open container (a box) among the tracked landmarks. While that
container is not located, a view from farther than ``SlimConfig.container_depth`` cannot see into
it, whether or not the view's E holds the place: the target there is hidden (P_TP ~0.3 at 1.5 m,
``srp_kb.tasks.search_setup``). So the negative evidence of eq. 5.2 at a map cell x is a mixture
over the two hypotheses "in an unlocated container at x" (probability q(x)) and "in the open at x":

    P(misses | x) = q(x) prod_{v: x within the container depth of v} P_FN / P_TN
                  + (1 - q(x)) prod_{v: x in E_v} P_FN / P_TN  (x the far band's graded misses too),

one hypothesis for all the views, not a per-view mix. q(x) is the container's share of the target's
prior at x, marginalised over where each container may be (its own particles, which carry the
negative evidence of the views that did not see the container itself):

    q(x) = a(x) / (a(x) + (1 - B) P0(x)),  a(x) = sum_j B(In(target, j)) P_j(x),  B = sum_j B(In(target, j)),

P_j(x) the probability that a point uniform in container j's footprint lies in cell x (j's particle
weights summed over the footprint around x), where j stands: on the map's furniture (the given map's
footprints, 5.6.1) with s_j = min(1, sum_k B(On(j, k)) + B(In(j, k))) over the tracked objects k that are
neither the target nor containers, else on the floor (each part of j's belief normalised on its cells).
A box is not located by its own particles alone: spread over the rooms, they would make every floor
cell of a rarely visited room a likely box (measured: the lounge find lost seeds so, round 11). P0 is
the target's refreshed prior (room, surface and eq. 5.3's context, normalised). A container nowhere
near x (its mass was refuted there) gives q = 0: the plain miss.
"""

from __future__ import annotations

import math
from typing import Any

import torch


def on_support(mass: torch.Tensor, support: torch.Tensor, share: torch.Tensor) -> torch.Tensor:
    """``[J, H W]``: each container's cell mass ``mass`` split by where it stands: ``share`` ``[J]`` of it on the
    furniture cells ``support`` ``[H W]`` (bool), the rest on the other cells, each part normalised there (a part
    with no mass of j on its cells puts none)."""
    sup = support.to(mass.dtype).unsqueeze(0)
    on, off = mass * sup, mass * (1 - sup)
    on = on / on.sum(1, keepdim=True).clamp_min(1e-30)
    off = off / off.sum(1, keepdim=True).clamp_min(1e-30)
    return share.unsqueeze(1) * on + (1 - share).unsqueeze(1) * off


def container_cell_mass(parts: torch.Tensor, weights: torch.Tensor, reach: torch.Tensor,
                        origin: tuple[float, float], resolution: float, shape: tuple[int, int]) -> torch.Tensor:
    """P_j(x) ``[J, H W]``: for containers ``parts`` ``[J, M, 2]`` / ``weights`` ``[J, M]`` with footprint half
    sizes ``reach`` ``[J, 2]`` (m), the probability that a point drawn uniformly in container j's footprint
    lies in each map cell: the weight of j's particles within ``reach`` of the cell (a box sum over the
    particle-weight raster) over the footprint's cell count. Sums to 1 per container (less the mass
    whose footprint leaves the grid)."""
    h, w = shape
    j_n, m, _ = parts.shape
    cell = torch.floor((parts - torch.tensor(origin, dtype=parts.dtype)) / resolution).long()  # [J, M, 2]
    inside = (cell[..., 0] >= 0) & (cell[..., 0] < w) & (cell[..., 1] >= 0) & (cell[..., 1] < h)
    flat = (cell[..., 1].clamp(0, h - 1) * w + cell[..., 0].clamp(0, w - 1)) + torch.arange(j_n).unsqueeze(1) * (h * w)
    hist = torch.zeros(j_n * h * w, dtype=torch.float32)
    hist.index_add_(0, flat.reshape(-1), (weights * inside).reshape(-1).to(torch.float32))
    hist = hist.reshape(j_n, h, w)
    out = torch.empty(j_n, h * w)
    for j in range(j_n):  # the few containers, not particles
        rx = max(int(round(float(reach[j, 0]) / resolution)), 0)
        ry = max(int(round(float(reach[j, 1]) / resolution)), 0)
        kern = torch.ones(1, 1, 2 * ry + 1, 2 * rx + 1)
        box = torch.nn.functional.conv2d(hist[j].reshape(1, 1, h, w), kern, padding=(ry, rx))
        out[j] = box.reshape(-1) / float(kern.numel())
    return out


def unlocated_box_log(logp: torch.Tensor, b_in: torch.Tensor, p_j: torch.Tensor, miss_open: torch.Tensor,
                      miss_box: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(log posterior ``[K]``, log posterior share of the in-a-container hypothesis ``[K]``) on K cells.

    ``logp`` ``[K]`` the target's refreshed log prior (finite), ``b_in`` ``[J]`` B(In(target, j)) of the
    unlocated containers, ``p_j`` ``[J, K]`` :func:`container_cell_mass`, ``miss_open`` ``[K]`` the log
    negative evidence in the open (E's and the far band's misses), ``miss_box`` ``[K]`` the log negative
    evidence inside a container (the views that held the cell within the container depth)."""
    p0 = torch.softmax(logp, 0)
    big_b = float(b_in.sum().clamp(0.0, 1.0))
    a = (b_in.unsqueeze(1) * p_j).sum(0)
    rest = (1.0 - big_b) * p0
    q = a / (a + rest).clamp_min(1e-30)
    log_q = q.clamp_min(1e-30).log()
    log_open = (1.0 - q).clamp_min(1e-30).log()
    box = log_q + miss_box
    both = torch.logaddexp(box, log_open + miss_open)
    both = torch.where(q > 0, both, miss_open)
    share = torch.where(q > 0, box - both, torch.full_like(both, -math.inf))
    return logp + both, share


def refreshed_log(f: Any, index: int, logp: torch.Tensor, miss: torch.Tensor) -> torch.Tensor:
    """The target's refreshed log posterior ``[H W]`` of :meth:`models.slim.SlimFilter.memory_log_posterior`:
    ``logp + miss``, or, for an object that may lie in a container (``SlimObject.may_box``, with
    ``SlimConfig.unlocated_boxes``) while some container is not located (it lent no context at the last step),
    the mixture above. Leaves the cells' log share of the in-a-container hypothesis in ``f._box_share``
    (None: no such hypothesis), which :meth:`refresh` draws each particle's hypothesis from."""
    from models.gop import R_IN, R_ON

    f._box_share = None
    if not (f._unloc_on and bool(f._may_box[index])):
        return logp + miss
    on = f._ctx_on
    cont = [j for j in f._containers if not bool(on[j])]
    b_in = f.relations[index, cont, R_IN] if cont else torch.zeros(0)
    ok = torch.nonzero(torch.isfinite(logp)).squeeze(1)
    if not cont or float(b_in.sum()) <= 0 or ok.numel() == 0:
        return logp + miss
    cfg, smap = f.config, f.map
    reach = f.half[cont] + cfg.footprint_margin
    p_j = container_cell_mass(f.particles[cont], f.weights[cont], reach, smap.origin, smap.resolution,
                              smap.shape)
    furniture = [k for k, o in enumerate(f.objects) if k != index and not o.container]
    rel = f.relations[cont][:, furniture]  # [J, K, 6]
    share = (rel[..., R_ON] + rel[..., R_IN]).sum(1).clamp(0.0, 1.0)
    support = f.support  # the mapped furniture's cells (srp_kb.tasks.search_setup.furniture_cells)
    if support is not None:
        p_j = on_support(p_j, support.reshape(-1), share)
    p_j = p_j.index_select(1, ok)
    miss_box = torch.zeros(ok.shape[0])
    views = f._views
    if cfg.view_memory and views.count:
        count = views.raster[f._box_row, 1:-1, 1:-1].reshape(-1).index_select(0, ok)
        miss_box = count * math.log(cfg.p_fn / cfg.p_tn)
    post, share = unlocated_box_log(logp.index_select(0, ok), b_in, p_j, miss.index_select(0, ok), miss_box)
    out = torch.full_like(logp, -math.inf)
    out[ok] = post
    f._box_share = torch.full_like(logp, -math.inf)
    f._box_share[ok] = share
    return out

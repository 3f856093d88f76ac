"""The potentials of SLiM (seed 5.4.1) as batched tensor functions, for :mod:`models.slim`.

- :func:`match_detections`: ``pi(o) in z`` of eq. 5.2 for many points and all detections at once;
- :class:`EdgeConstants` / :func:`context_edges`: the context potential of eq. 5.3 over a list of
  directed edges (i, j), its per-edge constants (footprint densities, Proximity spread, B(R_ij))
  computed once per filter, since B(R_ij) and the sizes do not change during a search.

phi_r: In / On hold when o_i's point lies in o_j's footprint, Contain / Support the other way
round, Proximity is a Gaussian whose spread grows with both sizes, Disjoint = 1 - the others;
each is a density over o_i given o_j (uniform on a footprint, a 2-D Gaussian, uniform over the
map), so that B(R_ij = r) puts that share of o_i's mass where r holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from models.gop import R_CONTAIN, R_DISJOINT, R_IN, R_ON, R_PROX, R_SUPPORT


def match_detections(
    cam: torch.Tensor, det: torch.Tensor, pts: torch.Tensor, bearing_margin: float, range_tolerance: float
) -> torch.Tensor:
    """Which points ``[K, 2]`` fall in which detection -> bool ``[D, K]``.

    :param cam: shape ``[2]``, the camera position
    :param det: shape ``[D, 3]``, each detection's (bearing_lo, bearing_hi, range; range < 0: unknown)
    """
    d = pts - cam
    bearing = torch.atan2(d[:, 1], d[:, 0])
    dist = torch.linalg.vector_norm(d, dim=-1)
    lo, hi, rng = det[:, 0:1], det[:, 1:2], det[:, 2:3]
    span = torch.remainder(hi - lo + math.pi, 2 * math.pi) - math.pi
    mid = lo + span / 2
    half = span.abs() / 2 + bearing_margin
    off = torch.remainder(bearing.unsqueeze(0) - mid + math.pi, 2 * math.pi) - math.pi
    return (off.abs() <= half) & ((rng < 0) | ((dist.unsqueeze(0) - rng).abs() <= range_tolerance))


@dataclass(frozen=True)
class EdgeConstants:
    """Per-edge constants of eq. 5.3 for the E0 directed edges (i, j) of a filter.

    ``table`` ``[E0, 9]``: o_j's footprint half sizes + margin (2), o_i's (2), the In / On
    density B(In) + B(On) over o_j's footprint area, the Contain / Support density over o_i's,
    the Proximity density's weight B(Prox) / (2 pi s^2), -1 / (2 s^2), and B(Disjoint) / area.
    """

    ei: torch.Tensor  # [E0] long
    ej: torch.Tensor  # [E0] long
    table: torch.Tensor  # [E0, 9]

    @staticmethod
    def build(
        ei: torch.Tensor, ej: torch.Tensor, half: torch.Tensor, relations: torch.Tensor, area: float,
        footprint_margin: float, proximity_sigma: float,
    ) -> EdgeConstants:
        """``half`` ``[N, 2]`` the objects' half sizes, ``relations`` ``[N, N, 6]`` = B(R_ij)."""
        hj = half[ej] + footprint_margin
        hi = half[ei] + footprint_margin
        sig = proximity_sigma + 0.5 * (half[ei].mean(1) + half[ej].mean(1))
        s2 = sig**2
        b = relations[ei, ej]
        c_in = (b[:, R_IN] + b[:, R_ON]) / (4 * hj[:, 0] * hj[:, 1])
        c_con = (b[:, R_CONTAIN] + b[:, R_SUPPORT]) / (4 * hi[:, 0] * hi[:, 1])
        c_prox = b[:, R_PROX] / (2 * math.pi * s2)
        table = torch.stack([hj[:, 0], hj[:, 1], hi[:, 0], hi[:, 1], c_in, c_con, c_prox, -1 / (2 * s2),
                             b[:, R_DISJOINT] / area], dim=1)
        return EdgeConstants(ei, ej, table.to(torch.float32))


def context_edges(
    particles: torch.Tensor, consts: EdgeConstants, reps: torch.Tensor, rep_w: torch.Tensor, edges: torch.Tensor,
    nbr: torch.Tensor, sign: torch.Tensor,
) -> torch.Tensor:
    """sum over the selected edges of sign * log phi_c(o_i | o_j) (eq. 5.3) -> ``[N, M]``.

    :param particles: shape ``[N, M, 2]``, o_t^i(k)
    :param reps: shape ``[Q, C, 2]``, representatives of neighbour beliefs; ``rep_w`` ``[Q, C]``
    :param edges: shape ``[E]``, indices into ``consts`` (the edge (i, j))
    :param nbr: shape ``[E]``, which row of ``reps`` is o_j for each edge
    :param sign: shape ``[E]``, +1 or -1
    """
    n, m, _ = particles.shape
    out = torch.zeros(n, m)
    if edges.numel() == 0:
        return out
    ei = consts.ei.index_select(0, edges)
    phi = edge_phi(particles, consts, reps, rep_w, edges, nbr)  # [M, E]
    return out.index_add_(0, ei, phi.clamp_min_(1e-9).log_().mul_(sign).T)


def edge_phi(
    particles: torch.Tensor, consts: EdgeConstants, reps: torch.Tensor, rep_w: torch.Tensor, edges: torch.Tensor,
    nbr: torch.Tensor,
) -> torch.Tensor:
    """phi_c(o_i | o_j) of eq. 5.3 per selected edge ``[M, E]`` (a density over o_i's position, 1/m^2),
    o_i's particles ``particles[i]`` against o_j's representatives (arguments as :func:`context_edges`)."""
    ei = consts.ei.index_select(0, edges)
    hjx, hjy, hix, hiy, c_in, c_con, c_prox, g, c_dis = consts.table.index_select(0, edges).unbind(1)  # [E] each
    xi = particles.index_select(0, ei).permute(2, 1, 0).unsqueeze(2)  # [2, M, 1, E]
    yj = reps.index_select(0, nbr).permute(2, 1, 0).unsqueeze(1)  # [2, 1, C, E]
    dx, dy = (xi - yj).abs_().unbind(0)  # [M, C, E], the edges last: per-edge constants broadcast
    # Proximity; the exponent floored at -80 (e^-80 ~ 1e-35 is nil next to the Disjoint term):
    # exp into the denormal range costs some thirty times a normal one on x86
    kernel = torch.exp_((dx * dx).add_(dy * dy).mul_(g).clamp_min_(-80.0)).mul_(c_prox)
    kernel += torch.where((dx <= hjx) & (dy <= hjy), c_in, 0.0)  # o_i on / in o_j
    kernel += torch.where((dx <= hix) & (dy <= hiy), c_con, 0.0)  # o_j on / in o_i
    return (kernel * rep_w.index_select(0, nbr).T).sum(1).add_(c_dis)  # [M, E]

"""The ontology's floor under a remembered prior: SLiM's target prior as a two-part mixture (seed 5.4.1, 5.4.2).

GOP's B(R_ij) from a handful of past sightings (F_LT, F_ST) can be right about where a dynamic
object usually is and still wrong now: the map that wrote those memories may have missed it in a
place it also goes (a coke mislabelled in a box), or the object may have gone somewhere new. In
SLiM that error is amplified: the target's prior is eq. 5.3's product over every located
neighbour j of phi_c(o_i | o_j) = sum_r B(R_ij = r) phi_r, and a neighbour whose B(Disjoint)
memory pushed over 0.8 loses its context edge (5.4.1's 1 - B(Disjoint) > 0.2), so a place two
neighbours share (a box on a counter) falls from the ontology's ~0.4 of the mass to ~0.002
(docs/benchmarks.md, "Round 8 (14)"), out of reach of the negative evidence a few views bring.

The floor keeps the alternative in the model instead: the target's prior over the map cells is

    p(x) = (1 - lambda) p(x | B_GOP) + lambda p(x | B_CS)

with p(x | B) the room / surface prior times eq. 5.3's product of context potentials under the
beliefs B, each normalised over the cells; B_CS is GOP over the same objects with no memories
(F_CS and F_LC only: the ontology's belief), on its own context edges. The negative evidence of
eq. 5.2 multiplies both parts alike, so the posterior is that of the mixture prior and the
weight of each part is updated by how much of its mass the robot's views refuted (Bayes on the
mixture): once the remembered places are searched and empty, the ontology's places hold the
belief. ``lambda`` (``SlimConfig.memory_floor``) is the prior probability that the memory does
not describe where the object is now; it is 0 (off) by default: measured on the familiar lounge it
made the coke faster and lost the pringles and the DVD (docs/benchmarks.md, "Round 8 (14)"). With no
memories B_GOP = B_CS and no floor is set, so the unfamiliar-building search is unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from models.gop import R_DISJOINT
from models.slim_potentials import EdgeConstants


@dataclass(frozen=True)
class PriorFloor:
    """The floor's share ``lambda`` and the context edges (i, j) ``[E]`` of eq. 5.3 under B_CS (and B_CS itself)."""

    share: float
    consts: EdgeConstants
    edge_i: torch.Tensor
    edge_j: torch.Tensor
    #: ``[N, N, 6]`` B_CS (the mixture form of the refreshed prior, ``SlimConfig.context_mix``, reads it)
    relations: torch.Tensor | None = None


def build_floor(relations: torch.Tensor, half: torch.Tensor, area: float, share: float, edge_threshold: float,
                footprint_margin: float, proximity_sigma: float) -> PriorFloor:
    """The floor of a filter: ``relations`` ``[N, N, 6]`` the ontology's B(R_ij) (GOP with no
    memories), ``half`` ``[N, 2]`` the objects' half sizes, ``area`` the map's room area (m^2);
    edges where 1 - B_CS(Disjoint) > ``edge_threshold`` (5.4.1)."""
    if not 0.0 < share < 1.0:
        raise ValueError(f"memory floor share must lie in (0, 1), got {share}")
    rel = relations.to(torch.float32)
    co = 1.0 - rel[..., R_DISJOINT]
    co.fill_diagonal_(0.0)
    ei, ej = torch.nonzero(co > edge_threshold, as_tuple=True)
    consts = EdgeConstants.build(ei, ej, half, rel, area, footprint_margin, proximity_sigma)
    return PriorFloor(share, consts, ei, ej, rel)


def mix_log(log_main: torch.Tensor, log_floor: torch.Tensor, share: float) -> torch.Tensor:
    """log of ``(1 - share) p_main + share p_floor`` ``[K]``, each part normalised over the ``K`` cells
    (unnormalised logs in, -inf allowed)."""
    a = log_main - torch.logsumexp(log_main, 0)
    b = log_floor - torch.logsumexp(log_floor, 0)
    return torch.logaddexp(a + math.log1p(-share), b + math.log(share))

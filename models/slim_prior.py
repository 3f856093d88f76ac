"""The target's prior over relations (seed 5.4.1 with eq. 5.3's phi_r): a mixture that carries GOP's B(R_ij).

SLiM reinvigorates an object "by sampling from known room areas, as well as sampling around other
objects o_j based on B(R_ij)" (5.4.1): a prior over (neighbour, relation) pairs. As a density over
the map cells x (the search's refreshed target prior, :meth:`models.slim.SlimFilter.memory_log_posterior`):

    p(x) = p_room b(x) + (1 - p_room) sum_j sum_r [B(R_ij = r) / sum_k (1 - B(R_ik = Disjoint))] psi_jr(x)

- ``b(x)`` the room / surface prior of the object (normalised over the map's cells);
- ``psi_jr(x) = b(x) h_r(x | o_j) / sum_x' b(x') h_r(x' | o_j)``: the relation's place, eq. 5.3's phi_r
  (``h``: o_i's point in o_j's footprint for In / On, o_j's in o_i's for Contain / Support, the
  Proximity Gaussian whose spread grows with both sizes) averaged over o_j's belief (its
  representatives), weighted by the surface prior and **normalised to unit mass on the map**, so that
  each (j, r) puts exactly its weight on the map, however much of phi_r a wall or the map's edge cuts off;
- ``p_room = prod_j B(R_ij = Disjoint)`` over the located neighbours j, the chance that none of them
  places o_i (the room sample of 5.4.1).

What this keeps that eq. 5.3's product over neighbours loses: a place's share tracks the B(R_ij = r)
of the relation that puts it there. The product rewards a place once per neighbour that relates to
it (a box on a table gains from both), so two places GOP holds at 0.3 and 0.16 came out 330 : 1 on
the familiar lounge (docs/benchmarks.md, "Round 8 (14)"); and 5.4.1's edge threshold
(1 - B(Disjoint) > 0.2) made a neighbour's place vanish when its belief crossed 0.2, while the
kept neighbours' places kept factors >> 1. Here every located neighbour with any relation mass
counts with exactly that mass (no threshold: a soft weight), and a neighbour that is missing (not
located, or absent) is neutral: the other places' shares keep their ratios (their weights are
renormalised over the located neighbours, property-tested in tests/test_slim_prior.py).

:func:`relation_mixture` also has the first-order form of eq. 5.3's product (``form="odds"``): each place
its odds B(R_ij = r) / B(R_ij = Disjoint) against the room's 1, overlapping places adding. The filter uses
this module with ``SlimConfig(context_mix=True)`` (``context_form``); off by default, see there.
"""

from __future__ import annotations

from typing import Any

import torch

from models.gop import R_CONTAIN, R_DISJOINT, R_IN, R_ON, R_PROX, R_SUPPORT


def relation_weights(beliefs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``beliefs`` ``[E, 6]`` B(R_ij) of the located neighbours -> the mixture's weights ``[E, 3]``
    (In + On, Contain + Support, Proximity: the three places of phi_r) and ``p_room`` (a 0-d tensor).

    The related share 1 - p_room is split over (j, r) in proportion to B(R_ij = r); the weights and
    p_room sum to 1."""
    b = beliefs.to(torch.float32)
    w = torch.stack([b[:, R_IN] + b[:, R_ON], b[:, R_CONTAIN] + b[:, R_SUPPORT], b[:, R_PROX]], dim=1).clamp_min(0.0)
    p_room = torch.prod(b[:, R_DISJOINT].clamp(0.0, 1.0)) if b.shape[0] else torch.tensor(1.0)
    total = w.sum()  # sum_j (1 - B(R_ij = Disjoint))
    if float(total) <= 0.0:
        return torch.zeros_like(w), torch.tensor(1.0)
    return w * ((1.0 - p_room) / total), p_room


def relation_places(
    pts: torch.Tensor, base: torch.Tensor, half_i: torch.Tensor, reps: torch.Tensor, rep_w: torch.Tensor,
    half_j: torch.Tensor, sigma: torch.Tensor, margin: float,
) -> torch.Tensor:
    """psi_jr of each neighbour's three places on the cells ``pts`` ``[K, 2]`` -> ``[K, E, 3]``, each
    column normalised to mass 1 (all zero where the place has no prior mass on the map).

    :param base: shape ``[K]``, the room / surface prior b(x) on the cells (>= 0)
    :param half_i: shape ``[2]``, o_i's footprint half sizes
    :param reps: shape ``[E, C, 2]``, representatives of each neighbour's belief; ``rep_w`` ``[E, C]``
    :param half_j: shape ``[E, 2]``, the neighbours' half sizes; ``sigma`` ``[E]`` the Proximity spreads
    """
    d = (pts.reshape(-1, 1, 1, 2) - reps.unsqueeze(0)).abs()  # [K, E, C, 2]
    hj = (half_j + margin).unsqueeze(0).unsqueeze(2)  # [1, E, 1, 2]
    hi = half_i + margin
    in_on = (d <= hj).all(-1).to(torch.float32)  # o_i's point on / in o_j's footprint
    con_sup = (d <= hi).all(-1).to(torch.float32)  # o_j's point on / in o_i's footprint
    prox = torch.exp(((d * d).sum(-1) * (-0.5 / (sigma * sigma)).reshape(1, -1, 1)).clamp_min(-80.0))
    w = rep_w.unsqueeze(0)  # [1, E, C]
    h = torch.stack([(in_on * w).sum(2), (con_sup * w).sum(2), (prox * w).sum(2)], dim=2)  # [K, E, 3]
    g = h * base.reshape(-1, 1, 1)
    mass = g.sum(0, keepdim=True)  # [1, E, 3]
    return torch.where(mass > 0, g / mass.clamp_min(1e-30), torch.zeros_like(g))


def odds_weights(beliefs: torch.Tensor, floor: float = 1e-3) -> torch.Tensor:
    """The first-order form's weights ``[E, 3]``: each place's odds B(R_ij = r) / B(R_ij = Disjoint)
    (``floor`` keeps a certain relation finite), against the room part's 1."""
    b = beliefs.to(torch.float32)
    w = torch.stack([b[:, R_IN] + b[:, R_ON], b[:, R_CONTAIN] + b[:, R_SUPPORT], b[:, R_PROX]], dim=1).clamp_min(0.0)
    return w / b[:, R_DISJOINT].clamp_min(floor).unsqueeze(1)


def relation_mixture(
    pts: torch.Tensor, base: torch.Tensor, half_i: torch.Tensor, reps: torch.Tensor, rep_w: torch.Tensor,
    half_j: torch.Tensor, sigma: torch.Tensor, beliefs: torch.Tensor, margin: float, form: str = "share",
) -> torch.Tensor:
    """p(x) of the module docstring on the cells ``pts`` ``[K, 2]`` -> ``[K]`` (sums to 1).

    ``base`` ``[K]`` the room / surface prior (any scale, >= 0), ``beliefs`` ``[E, 6]`` B(R_ij) of the
    E located neighbours (arguments of :func:`relation_places`). A place with no prior mass on the
    map (a neighbour's footprint outside every room) gives its weight to the room part.

    ``form="odds"``: eq. 5.3's product to first order, p(x) ~ b(x) (1 + sum_j sum_r odds_jr K h_jr(x) /
    sum_x' h_jr(x')) with odds_jr = B(R_ij = r) / B(R_ij = Disjoint) (:func:`odds_weights`, h_jr phi_r's
    place normalised on the map's K cells): where one neighbour's place covers x this is the product's
    phi_c / phi_c(Disjoint) exactly; where several overlap their terms add instead of multiplying; a
    neighbour adds mass only at its places and leaves every other ratio as it was."""
    b = base / base.sum().clamp_min(1e-30)
    if beliefs.shape[0] == 0:
        return b
    if form == "odds":
        psi = relation_places(pts, torch.ones_like(b), half_i, reps, rep_w, half_j, sigma, margin)  # [K, E, 3]
        a = (psi * odds_weights(beliefs).unsqueeze(0)).sum((1, 2)) * b.shape[0]
        p = b * (1.0 + a)
        return p / p.sum().clamp_min(1e-30)
    if form != "share":
        raise ValueError(f"unknown relation prior form {form!r}")
    w, p_room = relation_weights(beliefs)
    psi = relation_places(pts, b, half_i, reps, rep_w, half_j, sigma, margin)  # [K, E, 3]
    held = (psi.sum(0) > 0).to(w.dtype)  # [E, 3]
    lost = (w * (1.0 - held)).sum()
    return (p_room + lost) * b + (psi * (w * held).unsqueeze(0)).sum((1, 2))


def proximity_sigma(half_i: torch.Tensor, half_j: torch.Tensor, sigma0: float) -> torch.Tensor:
    """The Proximity spread ``[E]`` of eq. 5.3 (as :class:`models.slim_potentials.EdgeConstants`):
    ``sigma0`` plus half the two objects' mean half sizes."""
    return sigma0 + 0.5 * (half_i.mean() + half_j.mean(1))



def filter_mixture_log(f: Any, index: int, log_prior: torch.Tensor, relations: torch.Tensor, ok: torch.Tensor) -> torch.Tensor:
    """log of 5.4.1's prior over relations on the cells ``ok`` ``[K]`` (``log_prior`` the room / surface
    prior there, ``relations`` ``[N, N, 6]`` the B(R_ij) it carries): :func:`models.slim_prior.relation_mixture`
    over every neighbour that lent context at the last step (``_ctx_on``, ``_ctx_reps``) with any relation
    mass, no edge threshold. A mixture, not eq. 5.3's product: a place several located neighbours share
    (a box on a counter: In(box), On(counter)) holds the mass GOP gives it, not one density ratio per
    neighbour, and a neighbour whose belief is mostly Disjoint keeps its small share."""
    co = 1.0 - relations[index, :, R_DISJOINT]
    co[index] = 0.0
    nbrs = torch.nonzero(f._ctx_on & (co > 0)).squeeze(1)
    base = (log_prior - log_prior.max()).exp()
    if nbrs.numel() == 0:
        return log_prior
    reps, rep_w = f._ctx_reps
    half_j = f.half.index_select(0, nbrs)
    sig = proximity_sigma(f.half[index], half_j, f.config.proximity_sigma)
    p = relation_mixture(f._cells_xy.index_select(0, ok), base, f.half[index], reps.index_select(0, nbrs),
                         rep_w.index_select(0, nbrs), half_j, sig, relations[index].index_select(0, nbrs),
                         f.config.footprint_margin, f.config.context_form)
    return p.clamp_min(1e-30).log()


__all__ = ["filter_mixture_log", "odds_weights", "proximity_sigma", "relation_mixture", "relation_places",
           "relation_weights"]

"""A container and its supporter as one chain of places in eq. 5.3's product over neighbours.

Eq. 5.3 multiplies the context potential of every located neighbour j of the target o_i,
prod_j phi_c,B(R_ij)(o_i | o_j), each phi_c = sum_r B(R_ij = r) phi_r, with phi_In / phi_On uniform on
o_j's footprint. A container j standing on a supporter k (a box on a table) lies inside k's footprint,
so at a place x in the box both In(o_i, j) and On(o_i, k) hold and the product multiplies their
potentials: the box's place gets B(In_ij) / A_j x B(On_ik) / A_k against the floor's
B(Dis_ij) / A x B(Dis_ik) / A, one place counted twice. The seed's relation hypotheses of 5.4.1 are
mutually exclusive: o_i is in the box, or on the table beside it, or elsewhere; "in the box" already
places it over the table. As one chain:

    phi_c(x | o_k) = B(On_ik) phi_On(x | o_k) [x outside every located container j on k] + (the rest of phi_c)

so inside the box only In(o_i, j) (and k's other relations, Proximity, B(Dis_ik)) weighs x, and k's On
potential holds the table top outside the box. The prior at the box is then the one-neighbour In prior
(property-tested in tests/test_slim_chain.py), not its product with On.

Which containers lie on which supporter comes from the beliefs, never from the truth: j (an open
container, ``SlimObject.container``, lending context, itself a neighbour of o_i) is on k when j's weighted
mean lies within k's footprint (half sizes + the footprint margin) at k's weighted mean and k's footprint
is the larger (two tracks of one size on one place are :mod:`models.slim_alias`'s aliases, not a chain).
The hole is j's footprint (+ margin) at j's weighted mean, as :meth:`models.slim.SlimFilter.container_cells`.
Used by the target's refreshed prior (:meth:`models.slim_sampling.SlimSampling.memory_log_posterior`,
``SlimConfig.chain_supports``).
"""

from __future__ import annotations

import torch

from models.slim_alias import weighted_means
from models.slim_potentials import EdgeConstants, edge_phi


def supported_containers(mean: torch.Tensor, half: torch.Tensor, container: torch.Tensor, nbr: torch.Tensor,
                         margin: float) -> torch.Tensor:
    """Which of the target's neighbours ``nbr`` ``[E]`` (object indices) stand on which -> bool ``[E, E]``,
    ``[e, f]``: neighbour f is an open container (``container`` ``[N]`` bool) whose mean lies in neighbour e's
    footprint (``half`` ``[N, 2]`` + ``margin``, at ``mean`` ``[N, 2]``), e's footprint strictly larger than f's."""
    m, h = mean.index_select(0, nbr), half.index_select(0, nbr)  # [E, 2]
    inside = ((m.unsqueeze(0) - m.unsqueeze(1)).abs() <= (h + margin).unsqueeze(1)).all(-1)  # [e, f]
    area = h.prod(1)
    larger = area.unsqueeze(1) > area.unsqueeze(0)
    return inside & larger & container.index_select(0, nbr).unsqueeze(0) & (nbr.unsqueeze(1) != nbr.unsqueeze(0))


def chain_log_context(pts: torch.Tensor, consts: EdgeConstants, reps: torch.Tensor, rep_w: torch.Tensor,
                      edges: torch.Tensor, nbr: torch.Tensor, exps: torch.Tensor, half: torch.Tensor,
                      container: torch.Tensor, margin: float) -> torch.Tensor:
    """sum over the target's edges ``edges`` ``[E]`` (all of one o_i; ``nbr`` ``[E]`` each edge's o_j) of
    exps * log phi_c(x | o_j) of eq. 5.3, with each supporter's In / On term taken out inside the footprints
    of the located containers standing on it (the module docstring) -> ``[K]`` on the points ``pts`` ``[K, 2]``.

    ``reps`` ``[N, C, 2]`` / ``rep_w`` ``[N, C]`` the neighbours' representatives, ``exps`` ``[E]`` the
    exponents of :mod:`models.slim_alias`, ``half`` ``[N, 2]``, ``container`` ``[N]`` bool, ``margin`` the
    footprint margin. With no container on any neighbour this is eq. 5.3's plain sum of logs."""
    k = pts.shape[0]
    if edges.numel() == 0:
        return torch.zeros(k)
    n = reps.shape[0]
    i = int(consts.ei[edges[0]])
    full = pts.unsqueeze(0).expand(n, k, 2)
    phi = edge_phi(full, consts, reps, rep_w, edges, nbr)  # [K, E]
    mean = weighted_means(reps, rep_w)
    on_top = supported_containers(mean, half, container, nbr, margin)  # [E, E]
    on_top &= (nbr != i).unsqueeze(0)
    if bool(on_top.any()):
        # [K, E]: x in the footprint of a container f standing on neighbour e
        in_f = ((pts.unsqueeze(1) - mean.index_select(0, nbr).unsqueeze(0)).abs()
                <= (half.index_select(0, nbr) + margin).unsqueeze(0)).all(-1)  # [K, F=E]
        hole = (in_f.unsqueeze(1) & on_top.unsqueeze(0)).any(-1)  # [K, E]
        tab = consts.table.index_select(0, edges)  # [E, 9]
        d = (pts.reshape(k, 1, 1, 2) - reps.index_select(0, nbr).unsqueeze(0)).abs()  # [K, E, C, 2]
        in_k = (d <= tab[:, 0:2].reshape(1, -1, 1, 2)).all(-1).to(phi.dtype)  # x on / in o_j at each representative
        in_on = (in_k * rep_w.index_select(0, nbr).unsqueeze(0)).sum(2) * tab[:, 4].unsqueeze(0)  # [K, E]
        phi = torch.where(hole, phi - in_on, phi)
    return (phi.clamp_min(1e-9).log() * exps.unsqueeze(0)).sum(1)


__all__ = ["chain_log_context", "supported_containers"]

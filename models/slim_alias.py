"""Aliased landmarks: one physical object is one piece of context (eq. 5.3's product over neighbours).

SLiM tracks each landmark of the given scene as its own belief, so two landmarks of one class (the
lounge's two boxes) can both be localised onto one physical object: the detections of that one box
were associated first with one track, then with the other. Eq. 5.3 multiplies the context potential
of every located neighbour j, prod_j phi_c,B(R_ij)(o_i | o_j); with both tracks on one box its place
is counted twice (phi_In(box_a) x phi_In(box_b), a density ratio of ~800 x 800 against the floor in
the lounge), although the robot has evidence of one box there, not two. Two objects of one class
cannot overlap on the floor plan, so located neighbours of one class whose footprints (at their
weighted means) overlap are one object: each member of such a group of ``k`` lends its potential
with exponent 1 / k, so the group contributes the geometric mean of its members' potentials, one
potential's worth, wherever the group's members sit.
"""

from __future__ import annotations

import torch


def weighted_means(reps: torch.Tensor, rep_w: torch.Tensor) -> torch.Tensor:
    """Each object's weighted mean ``[N, 2]`` of its representatives ``reps`` ``[N, C, 2]`` (``rep_w`` ``[N, C]``)."""
    return (reps * rep_w.unsqueeze(-1)).sum(1) / rep_w.sum(1, keepdim=True).clamp_min(1e-12)


def alias_weights(reps: torch.Tensor, rep_w: torch.Tensor, on: torch.Tensor, cls_index: torch.Tensor,
                  half: torch.Tensor) -> torch.Tensor:
    """The exponent of each neighbour's context potential in eq. 5.3's product ``[N]``: 1 / k for a
    member of a group of ``k`` located (``on`` ``[N]``) objects of one class (``cls_index`` ``[N]``)
    linked by overlapping footprints (``half`` ``[N, 2]`` half sizes, axis-aligned, centred at the
    weighted mean of ``reps`` ``[N, C, 2]`` with weights ``rep_w`` ``[N, C]``; overlap is transitive
    within a group), 1 for every other object. All pairs at once: ``[N, N]`` tensors, the groups by
    the transitive closure of the overlap relation (log2 N boolean products)."""
    n = on.shape[0]
    mean = weighted_means(reps, rep_w)  # [N, 2]
    gap = (mean.unsqueeze(1) - mean.unsqueeze(0)).abs()  # [N, N, 2]
    reach = half.unsqueeze(1) + half.unsqueeze(0)
    link = (gap < reach).all(-1) & (cls_index.unsqueeze(1) == cls_index.unsqueeze(0))
    link &= on.unsqueeze(1) & on.unsqueeze(0)
    link |= torch.eye(n, dtype=torch.bool)
    reach_n = link.to(torch.float32)
    for _ in range(max(1, (n - 1).bit_length())):  # paths of length up to 2^steps >= n - 1
        reach_n = (reach_n @ reach_n).clamp_max_(1.0)
    return 1.0 / reach_n.sum(1)

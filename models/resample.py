"""Systematic resampling for the project's particle filters (DIGEST's pose filter, CT-Map's objects).

Pyro's ``_systematic_sample`` copies particle ``j`` ``floor(P C_j + u) - floor(P C_(j-1) + u)`` times
(``C`` the cumulative weight over the last axis, one ``u`` per batch row). In float32 the last ``C_j``
can fall a few ulp below 1; with a small ``u`` every count then lands below P and the last index is
P, out of range (gen_45's DIGEST teach raised ``IndexError`` there). :func:`systematic_resample`
clamps to ``P - 1``: those slots get the last particle, and every other draw, so every seeded run,
is pyro's own.
"""

from __future__ import annotations

import torch
from pyro.infer.smcfilter import _systematic_sample

__all__ = ["systematic_resample"]


def systematic_resample(probs: torch.Tensor) -> torch.Tensor:
    """Ancestor indices ``[..., P]`` of normalised weights ``probs`` ``[..., P]`` (module docstring)."""
    return _systematic_sample(probs).clamp_(max=probs.shape[-1] - 1)

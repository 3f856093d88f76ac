"""The fused SLiM step: the batched potentials equal their plain per-edge / per-ray definitions."""

from __future__ import annotations

import math

import torch

from models.gop import R_CONTAIN, R_DISJOINT, R_IN, R_ON, R_PROX, R_SUPPORT
from models.search_map import MapRoom, SearchMap
from models.slim import SeenDetection, SlimConfig, SlimFilter, SlimObject, SlimObservation
from models.slim_views import ViewBank

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (5, 0), (5, 5), (0, 5))),
         MapRoom("b", "LivingRoom", ((5, 0), (10, 0), (10, 5), (5, 5)))]
WALLS = [((0, 0), (10, 0)), ((10, 0), (10, 5)), ((10, 5), (0, 5)), ((0, 5), (0, 0)), ((5, 0), (5, 2)), ((5, 3), (5, 5))]
SMAP = SearchMap.build(ROOMS, WALLS)


def _filter(seed: int = 0) -> SlimFilter:
    objs = [SlimObject("cup", "Cup", (0.08, 0.08, 0.1), 2.5), SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0),
            SlimObject("sofa", "Sofa", (2.0, 0.9, 0.8), 5.0)]
    rel = torch.zeros(3, 3, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1] = torch.tensor([0.0, 0.6, 0.0, 0.0, 0.1, 0.3])
    rel[1, 0] = torch.tensor([0.0, 0.0, 0.0, 0.6, 0.1, 0.3])
    rel[0, 2] = torch.tensor([0.0, 0.2, 0.0, 0.0, 0.3, 0.5])
    rel[2, 0] = torch.tensor([0.0, 0.0, 0.0, 0.2, 0.3, 0.5])
    return SlimFilter(objs, SMAP, rel, torch.ones(3, 2), SlimConfig(), seed=seed)


def _reference_context(f: SlimFilter, parts: torch.Tensor, prev: torch.Tensor, prev_w: torch.Tensor) -> torch.Tensor:
    """Eq. 5.3 edge by edge and relation by relation, with all M neighbour particles."""
    n, m, _ = parts.shape
    out = torch.zeros(n, m)
    cfg = f.config
    for i in range(n):
        for j in range(n):
            if not bool(f.edges[i, j]):
                continue
            b = f.relations[i, j]
            hj, hi = f.half[j] + cfg.footprint_margin, f.half[i] + cfg.footprint_margin
            sig = cfg.proximity_sigma + 0.5 * (f.half[i].mean() + f.half[j].mean())
            d = (parts[i].unsqueeze(1) - prev[j].unsqueeze(0)).abs()  # [M, M, 2]
            on_j = ((d <= hj).all(-1)).float() / (4 * hj[0] * hj[1])
            on_i = ((d <= hi).all(-1)).float() / (4 * hi[0] * hi[1])
            gauss = torch.exp(-(d**2).sum(-1) / (2 * sig**2)) / (2 * math.pi * sig**2)
            dens = (b[R_IN] + b[R_ON]) * on_j + (b[R_CONTAIN] + b[R_SUPPORT]) * on_i + b[R_PROX] * gauss
            phi = (dens * prev_w[j].unsqueeze(0)).sum(1) + b[R_DISJOINT] / f._area
            out[i] += phi.clamp_min(1e-9).log()
    return out


def test_batched_context_equals_the_edge_by_edge_sum() -> None:
    f = _filter()
    g = torch.Generator().manual_seed(3)
    parts = torch.rand(3, 100, 2, generator=g) * torch.tensor([10.0, 5.0])
    prev = parts[:, torch.randperm(100, generator=g)] + 0.1
    prev_w = torch.rand(3, 100, generator=g)
    prev_w = prev_w / prev_w.sum(1, keepdim=True)
    full = SlimFilter(f.objects, SMAP, f.relations, torch.ones(3, 2), SlimConfig(context_points=100), seed=0)
    got = full.context(parts, prev, prev_w)
    want = _reference_context(full, parts, prev, prev_w)
    assert torch.allclose(got, want, atol=1e-4)


def test_profile_visibility_matches_the_ray_march() -> None:
    bank = ViewBank(SMAP, 128)
    g = torch.Generator().manual_seed(0)
    total = wrong = 0
    for _ in range(40):
        cam = torch.rand(2, generator=g) * torch.tensor([10.0, 5.0])
        if not bool(SMAP.free(cam.reshape(1, 2))[0]):
            continue
        yaw = float(torch.rand(1, generator=g) * 2 * math.pi - math.pi)
        pts = torch.rand(500, 2, generator=g) * torch.tensor([10.0, 5.0])
        rng = torch.full((500,), 4.0)
        want = SMAP.visible(cam, yaw, math.radians(60), pts, rng)
        c, rot, prof = bank.frame((float(cam[0]), float(cam[1])), yaw, math.radians(60))
        got = bank.seen(bank.local(c.unsqueeze(0), rot.unsqueeze(0), pts), prof.unsqueeze(0), math.radians(60), rng)[0]
        total += int(want.sum())
        wrong += int((want != got).sum())
    assert total > 500
    assert wrong <= 0.03 * total  # both discretise E: cells along a ray vs bins of one profile


def test_step_is_reproducible_and_keeps_landmarks_in_place() -> None:
    obs = SlimObservation((1.0, 1.0), 0.8, math.radians(60), (SeenDetection("Table", 0.6, 1.0, 1.4),))
    runs = []
    for _ in range(2):
        f = _filter(seed=5)
        f.set_prior(2, (8.0, 2.5), 0.4)  # the sofa: a landmark prior, never seen in this run
        for _ in range(25):
            f.step(obs)
        runs.append(f)
    assert torch.equal(runs[0].particles, runs[1].particles) and torch.equal(runs[0].weights, runs[1].weights)
    # an anchored landmark's belief stays where its prior put it (fresh particles are a small kidnap hypothesis)
    assert (runs[0].mean(2) - torch.tensor([8.0, 2.5])).norm() < 0.8

"""The fused SLiM step: the batched potentials equal their plain per-edge / per-ray definitions."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gop import R_CONTAIN, R_DISJOINT, R_IN, R_ON, R_PROX, R_SUPPORT
from models.search_map import MapRoom, SearchMap
from models.slim import SeenDetection, SlimConfig, SlimFilter, SlimObject, SlimObservation
from models.slim_sampling import Draws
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


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.floats(0.3, 9.7), st.floats(0.3, 4.7), st.floats(-math.pi, math.pi)), min_size=1, max_size=6),
       st.integers(0, 10_000))
def test_view_memory_raster_counts_the_views_of_eq_5_2(poses: list, seed: int) -> None:
    """The raster (one update per view) equals the plain count over the list of past views of
    points in E (eq. 5.2): exactly at cell centres, and within the cells its E boundary crosses
    (at most 8% of random points off, by at most one view per view) elsewhere."""
    ranges = torch.tensor([2.5, 4.0])
    bank = ViewBank(SMAP, 128, ranges)
    hfov = math.radians(60)
    frames = [bank.frame((x, y), yaw, hfov) for x, y, yaw in poses]
    for fr in frames:
        bank.add(*fr, hfov)
    g = torch.Generator().manual_seed(seed)
    h, w = SMAP.shape
    rows, cols = torch.randint(0, h, (300,), generator=g), torch.randint(0, w, (300,), generator=g)
    centres = SMAP.cell_centres(rows, cols)
    anywhere = torch.rand(300, 2, generator=g) * torch.tensor([10.0, 5.0])
    cells = (rows + 1) * (w + 2) + cols + 1  # the padded layout
    for u in range(2):
        rng = torch.full((300,), float(ranges[u]))
        plain = sum(bank.seen(bank.local(c.unsqueeze(0), r.unsqueeze(0), centres), p.unsqueeze(0), hfov, rng)[0].float()
                    for c, r, p in frames)
        assert torch.equal(bank.views_at(cells, torch.full((300,), u)), plain)
        plain_any = sum(bank.seen(bank.local(c.unsqueeze(0), r.unsqueeze(0), anywhere), p.unsqueeze(0), hfov, rng)[0].float()
                        for c, r, p in frames)
        f = _filter()
        got = bank.views_at(f._cell_at(anywhere), torch.full((300,), u))
        assert float((got != plain_any).float().mean()) <= 0.08
        assert float((got - plain_any).abs().max()) <= len(frames)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000))
def test_one_draw_per_step_is_uniform_and_normal(seed: int) -> None:
    a = Draws(torch.Generator().manual_seed(seed), 4000, 4001)
    b = Draws(torch.Generator().manual_seed(seed), 4000, 4001)
    ua, za = a.u(40, 100), a.z(4001)
    assert torch.equal(ua, b.u(40, 100)) and torch.equal(za, b.z(4001))
    assert float(ua.min()) >= 0.0 and float(ua.max()) < 1.0 and abs(float(ua.mean()) - 0.5) < 0.03
    assert abs(float(za.mean())) < 0.1 and abs(float(za.std()) - 1.0) < 0.07


@settings(max_examples=10, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(0.05, 0.6), st.one_of(st.none(), st.floats(0.8, 2.4)), st.integers(0, 10_000))
def test_detection_proposals_lie_in_the_detection(lo: float, width: float, rng: float | None, seed: int) -> None:
    """The batched proposals are inside z (the matching of eq. 5.2, ``pi(o) in z``)."""
    f = _filter(seed)
    det = SeenDetection("Cup", lo, lo + width, rng)
    obs = SlimObservation((2.5, 2.5), lo + width / 2, math.radians(60), (det, det))
    u = torch.rand(2, 30, 2, generator=torch.Generator().manual_seed(seed))
    pts = f._sample_detections(obs, [det, det], torch.tensor([0, 1]), u)
    assert pts.shape == (2, 30, 2)
    assert bool(f._match(obs, pts.reshape(-1, 2)).all())


def steps_agree(ref: SlimFilter, fused: SlimFilter, steps: list) -> None:
    """Step the torch reference and the compiled filter from the same state through ``steps``
    ((x, y, yaw), detections, blind) and assert they agree after each."""
    for (x, y, yaw), dets, blind in steps:
        obs = SlimObservation((x, y), yaw, 0.0 if blind else math.radians(60),
                              tuple(SeenDetection(c, lo, lo + wd, r) for c, lo, wd, r in dets))
        _copy_state(ref, fused)
        ref.step(obs)
        fused.step(obs)
        same = (ref.particles - fused.particles).abs().amax(-1) <= 1e-4
        assert float(same.float().mean()) >= 0.97
        assert torch.equal(ref.anchored, fused.anchored) and torch.equal(ref._ctx_on, fused._ctx_on)
        assert torch.allclose(ref.evidence, fused.evidence, atol=1e-5)
        if bool(same.all()):
            assert torch.allclose(ref.weights, fused.weights, atol=2e-4, rtol=1e-3)
        assert float((ref._views.raster - fused._views.raster).abs().sum()) <= 2  # a cell centre on E's edge
        assert fused._views.count == ref._views.count


def _copy_state(src: SlimFilter, dst: SlimFilter) -> None:
    """Put ``dst`` in ``src``'s state: belief, anchors, context memory, view memory, generator."""
    dst.particles, dst.weights = src.particles.clone(), src.weights.clone()
    dst.anchored, dst.evidence = src.anchored.clone(), src.evidence.clone()
    dst._ctx_reps = (src._ctx_reps[0].clone(), src._ctx_reps[1].clone())
    dst._ctx_on, dst._prior_done = src._ctx_on.clone(), src._prior_done
    dst._views._raster_np[:] = src._views._raster_np
    dst._views.count = src._views.count
    dst.gen.set_state(src.gen.get_state())


_POSE = st.tuples(st.floats(0.4, 9.6), st.floats(0.4, 4.6), st.floats(-math.pi, math.pi))
_DET = st.tuples(st.sampled_from(["Cup", "Table", "Sofa", "Chair"]), st.floats(-math.pi, math.pi), st.floats(0.05, 0.5),
                 st.one_of(st.none(), st.floats(0.5, 3.5)))


@settings(max_examples=8, deadline=None)
@given(st.lists(st.tuples(_POSE, st.lists(_DET, max_size=3), st.booleans()), min_size=2, max_size=5),
       st.integers(0, 10_000), st.booleans(), st.sampled_from([0.0, 0.0, 0.3, 0.6]))
def test_the_compiled_step_equals_the_torch_reference(steps: list, seed: int, prior: bool, gate: float) -> None:
    """The compiled step (models/slim_fused.py) is the reference step (eq. 5.2, 5.3, Algorithm 2)
    draw for draw: from the same state and generator, the same particles, weights, anchors,
    evidence and view memory (float32 rounding aside: a particle may sit on a cell boundary);
    with an association gate too (the kernel covers it: no torch fallback)."""
    ref = _filter(seed)
    fused = SlimFilter(ref.objects, SMAP, ref.relations, torch.ones(3, 2),
                       SlimConfig(fused=True, association_gate=gate), seed=seed)
    ref = SlimFilter(ref.objects, SMAP, ref.relations, torch.ones(3, 2),
                     SlimConfig(fused=False, association_gate=gate), seed=seed)
    if prior:
        ref.set_prior(2, (8.0, 2.5), 0.4)
    steps_agree(ref, fused, steps)


def test_a_seed_gives_the_same_compiled_belief() -> None:
    obs = [SlimObservation((2.0 + 0.5 * k, 2.0), 0.3 * k, math.radians(60),
                           (SeenDetection("Cup", 0.3 * k - 0.1, 0.3 * k + 0.1, 1.5),) if k % 2 else ()) for k in range(8)]
    runs = []
    for _ in range(2):
        f = _filter(seed=11)
        assert f.config.fused
        for o in obs:
            f.step(o)
        runs.append((f.particles.clone(), f.weights.clone(), f._views.raster.clone()))
    assert all(torch.equal(a, b) for a, b in zip(*runs, strict=True))

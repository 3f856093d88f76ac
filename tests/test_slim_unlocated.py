"""A target inside a container no track has located yet (:mod:`models.slim_unlocated`): eq. 5.2's miss
marginalised over "in an unlocated container at x" against the plain definitions, and in the filter."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gop import R_DISJOINT, R_IN, R_ON
from models.search_map import MapObstacle, MapRoom, SearchMap
from models.slim import SlimConfig, SlimFilter, SlimObject, SlimObservation
from models.slim_unlocated import container_cell_mass, on_support, unlocated_box_log

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (5, 0), (5, 5), (0, 5))),
         MapRoom("b", "LivingRoom", ((5, 0), (10, 0), (10, 5), (5, 5)))]
WALLS = [((0, 0), (10, 0)), ((10, 0), (10, 5)), ((10, 5), (0, 5)), ((0, 5), (0, 0)), ((5, 0), (5, 2)), ((5, 3), (5, 5))]
SMAP = SearchMap.build(ROOMS, WALLS, [MapObstacle((2.0, 2.0), (1.2, 0.8))])
HFOV = math.radians(60)


@settings(max_examples=30, deadline=None)
@given(cells=st.lists(st.tuples(st.integers(10, 90), st.integers(10, 45), st.floats(0.01, 1.0), st.floats(0.1, 0.9)),
                     min_size=1, max_size=6),
       half=st.tuples(st.integers(0, 4), st.integers(0, 4)))
def test_container_cell_mass_is_the_footprint_share_of_each_particle(cells: list, half: tuple) -> None:
    """P_j(x) equals the plain definition: sum over particles l of w_l [cell x within the footprint's cell
    reach of l's cell] / (the footprint's cell count); it sums to 1 when every footprint is inside the grid."""
    res = SMAP.resolution
    pts = [(SMAP.origin[0] + (c + f) * res, SMAP.origin[1] + (r + f) * res, wl) for c, r, wl, f in cells]
    half = ((half[0] + 0.3) * res, (half[1] + 0.3) * res)
    parts = torch.tensor([[p[0], p[1]] for p in pts]).unsqueeze(0)
    w = torch.tensor([p[2] for p in pts])
    w = (w / w.sum()).unsqueeze(0)
    reach = torch.tensor([half])
    got = container_cell_mass(parts, w, reach, SMAP.origin, SMAP.resolution, SMAP.shape)[0]
    h, wd = SMAP.shape
    rx, ry = round(half[0] / res), round(half[1] / res)
    want = torch.zeros(h, wd)
    for (c, r, _, _), wl in zip(cells, w[0].tolist(), strict=True):
        want[max(r - ry, 0):r + ry + 1, max(c - rx, 0):c + rx + 1] += wl / ((2 * rx + 1) * (2 * ry + 1))
    assert torch.allclose(got, want.reshape(-1), atol=1e-5)
    assert abs(float(got.sum()) - 1.0) < 1e-4


@settings(max_examples=40, deadline=None)
@given(k=st.integers(2, 10), j=st.integers(1, 3), data=st.data())
def test_a_container_stands_on_the_furniture_by_its_support_share(k: int, j: int, data: st.DataObject) -> None:
    """on_support: share s_j of container j's mass on the furniture cells, 1 - s_j on the rest, each part
    normalised there (plain loops), so a container spread over the rooms stands on the furniture."""
    mass = torch.tensor(data.draw(st.lists(st.lists(st.floats(0.01, 1.0), min_size=k, max_size=k), min_size=j, max_size=j)))
    sup = torch.tensor(data.draw(st.lists(st.booleans(), min_size=k, max_size=k)))
    share = torch.tensor(data.draw(st.lists(st.floats(0.0, 1.0), min_size=j, max_size=j)))
    got = on_support(mass, sup, share)
    for i in range(j):
        z_on = sum(float(mass[i, x]) for x in range(k) if bool(sup[x]))
        z_off = sum(float(mass[i, x]) for x in range(k) if not bool(sup[x]))
        for x in range(k):
            want = float(share[i]) * float(mass[i, x]) / z_on if bool(sup[x]) else (1 - float(share[i])) * float(mass[i, x]) / z_off
            assert abs(float(got[i, x]) - want) < 1e-5
        if 0 < int(sup.sum()) < k:
            assert abs(float(got[i].sum()) - 1.0) < 1e-4


@settings(max_examples=40, deadline=None)
@given(k=st.integers(1, 8), j=st.integers(1, 3), data=st.data())
def test_the_mixture_is_the_plain_definition(k: int, j: int, data: st.DataObject) -> None:
    """log post(x) - log prior(x) = log(q(x) prod_box + (1 - q(x)) prod_open), q = a / (a + (1 - B) P0),
    a = sum_j B_j P_j(x) (scalar loops over the cells); the share is q prod_box over that sum."""
    fl = st.floats(-5.0, 5.0)
    logp = torch.tensor(data.draw(st.lists(fl, min_size=k, max_size=k)))
    b = torch.tensor(data.draw(st.lists(st.floats(0.0, 0.45), min_size=j, max_size=j)))
    p_j = torch.tensor(data.draw(st.lists(st.lists(st.floats(0.0, 1.0), min_size=k, max_size=k), min_size=j, max_size=j)))
    mo = torch.tensor(data.draw(st.lists(st.floats(-8.0, 0.0), min_size=k, max_size=k)))
    mb = torch.tensor(data.draw(st.lists(st.floats(-8.0, 0.0), min_size=k, max_size=k)))
    post, share = unlocated_box_log(logp, b, p_j, mo, mb)
    z = sum(math.exp(v) for v in logp.tolist())
    big_b = min(float(b.sum()), 1.0)
    for x in range(k):
        p0 = math.exp(float(logp[x])) / z
        a = sum(float(b[i]) * float(p_j[i, x]) for i in range(j))
        q = a / (a + (1 - big_b) * p0) if a > 0 else 0.0
        lik = q * math.exp(float(mb[x])) + (1 - q) * math.exp(float(mo[x]))
        assert abs(float(post[x]) - (float(logp[x]) + math.log(lik))) < 1e-4
        if q > 0:
            assert abs(math.exp(float(share[x])) - q * math.exp(float(mb[x])) / lik) < 1e-4
        # far views alone (no close one) never drain a place below its in-a-container share
        assert float(post[x]) >= float(logp[x]) + math.log(max(q, 1e-30)) + float(mb[x]) - 1e-4


def _filter(unlocated: bool, seed: int = 0) -> SlimFilter:
    objs = [SlimObject("coke", "Coke", (0.07, 0.07, 0.12), 1.5, far_m=2.5, may_box=True),
            SlimObject("box", "Box", (0.3, 0.3, 0.2), 3.0, container=True),
            SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0)]
    rel = torch.zeros(3, 3, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1] = 0.0
    rel[0, 1, R_IN], rel[0, 1, R_DISJOINT] = 0.5, 0.5
    rel[0, 2] = 0.0
    rel[0, 2, R_ON], rel[0, 2, R_DISJOINT] = 0.3, 0.7
    rel[1, 2] = 0.0
    rel[1, 2, R_ON], rel[1, 2, R_DISJOINT] = 0.6, 0.4
    cfg = SlimConfig(num_particles=100, unlocated_boxes=unlocated)
    return SlimFilter(objs, SMAP, rel, torch.ones(3, 2), cfg, seed=seed)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 40), dist=st.floats(1.6, 2.3))
def test_a_far_view_does_not_refute_a_box_no_track_located(seed: int, dist: float) -> None:
    """A view from beyond the container depth (1.15 m) but within E of a place where the unlocated box may
    stand: with the hypothesis the place keeps more of the target's refreshed posterior than the plain miss;
    the particles drawn there carry the hypothesis and are seen only within the container depth; switched
    off, the posterior is the plain one (prior + misses)."""
    on, off = _filter(True, seed), _filter(False, seed)
    xy = (2.0 + dist, 2.0)
    gen = torch.Generator().manual_seed(seed)
    box = torch.tensor([2.0, 2.0]) + torch.randn(100, 2, generator=gen) * 0.4  # the box may be there: not located
    h, w = SMAP.shape
    rows, cols = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    xy_c = SMAP.cell_centres(rows, cols)
    table = ((xy_c[..., 0] - 2.0).abs() <= 0.7) & ((xy_c[..., 1] - 2.0).abs() <= 0.5)  # the mapped table's cells
    for f in (on, off):
        f.support = table
        f.particles[1] = box
        f.step(SlimObservation(xy, math.pi, HFOV, ()))
    g_on, g_off = on.memory_log_posterior(0), off.memory_log_posterior(0)
    cells = on._cells_xy
    near = (torch.linalg.vector_norm(cells - torch.tensor([2.0, 2.0]), dim=1) < 0.3) & torch.isfinite(g_on)
    p_on = torch.softmax(g_on, 0)[near].sum()
    p_off = torch.softmax(g_off, 0)[near].sum()
    assert float(p_on) > float(p_off)
    assert on._box_share is not None and off._box_share is None
    on.refresh(0)
    rng = on.particle_ranges(0)
    assert bool((rng[on._boxed_parts[0]] == on.config.container_depth).all())
    assert bool((rng[~on._boxed_parts[0]] == 1.5).all())
    off.refresh(0)
    assert not bool(off._boxed_parts.any())


def test_a_located_box_takes_no_hypothesis() -> None:
    """A container that lent context at the last step (located) is not an unlocated one: the posterior is
    the plain one."""
    f = _filter(True)
    f._ctx_on = torch.tensor([False, True, False])
    g = f.memory_log_posterior(0)
    assert f._box_share is None
    f._ctx_on = torch.tensor([False, False, False])
    g2 = f.memory_log_posterior(0)
    assert f._box_share is not None
    assert torch.isfinite(g).sum() == torch.isfinite(g2).sum()

"""The search's negative-evidence posterior (eq. 5.2 with the view memory raster, eq. 5.3's context)
and the redraw of the unanchored target from it (``SlimFilter.memory_log_posterior`` / ``refresh``)."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gop import R_DISJOINT
from models.search_map import MapObstacle, MapRoom, SearchMap
from models.slim import SeenDetection, SlimConfig, SlimFilter, SlimObject, SlimObservation

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (5, 0), (5, 5), (0, 5))),
         MapRoom("b", "LivingRoom", ((5, 0), (10, 0), (10, 5), (5, 5)))]
WALLS = [((0, 0), (10, 0)), ((10, 0), (10, 5)), ((10, 5), (0, 5)), ((0, 5), (0, 0)), ((5, 0), (5, 2)), ((5, 3), (5, 5))]
SMAP = SearchMap.build(ROOMS, WALLS, [MapObstacle((2.0, 2.0), (1.2, 0.8))])
HFOV = math.radians(60)


def _filter(seed: int = 0, far: float = 2.5, context: bool = False, m: int = 100, pinned: bool = False) -> SlimFilter:
    objs = [SlimObject("cup", "Cup", (0.08, 0.08, 0.1), 1.5, far_m=far),
            SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0, pinned=pinned)]
    rel = torch.zeros(2, 2, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1] = torch.tensor([0.0, 0.6, 0.0, 0.0, 0.1, 0.3])
    rel[1, 0] = torch.tensor([0.0, 0.0, 0.0, 0.6, 0.1, 0.3])
    room_w = torch.tensor([[3.0, 1.0], [1.0, 1.0]])
    return SlimFilter(objs, SMAP, rel, room_w, SlimConfig(context=context, num_particles=m), seed=seed)


def _cells() -> torch.Tensor:
    h, w = SMAP.shape
    rows, cols = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    return SMAP.cell_centres(rows, cols).reshape(-1, 2)


poses = st.lists(st.tuples(st.floats(0.4, 9.6), st.floats(0.4, 4.6), st.floats(-math.pi, math.pi)),
                 min_size=1, max_size=5)


@settings(max_examples=8, deadline=None)
@given(views=poses, seed=st.integers(0, 50), far=st.sampled_from([0.0, 2.5, 3.0]))
def test_the_posterior_is_the_prior_times_every_view_miss(views: list, seed: int, far: float) -> None:
    """Without context: log g(c) - log prior(c) = sum over views of log P_FN / P_TN where c was in E,
    plus log P_FN_far / P_TN where c was beyond E but within the far range (brute force per view)."""
    f = _filter(seed=seed, far=far)
    base = f.memory_log_posterior(0).clone()
    cells = _cells()
    want = torch.zeros(cells.shape[0])
    cfg = f.config
    for x, y, yaw in views:
        f.step(SlimObservation((x, y), yaw, HFOV, ()))
        cam, rot, prof = f._views.frame((x, y), yaw, HFOV)
        loc = f._views.local(cam.unsqueeze(0), rot.unsqueeze(0), cells)
        near = f._views.seen(loc, prof.unsqueeze(0), HFOV, torch.full((cells.shape[0],), 1.5))[0]
        want += near.float() * math.log(cfg.p_fn / cfg.p_tn)
        if far > 1.5:
            out = f._views.seen(loc, prof.unsqueeze(0), HFOV, torch.full((cells.shape[0],), far))[0] & ~near
            want += out.float() * math.log(cfg.p_fn_far / cfg.p_tn)
    got = f.memory_log_posterior(0)
    ok = torch.isfinite(base)
    assert torch.equal(torch.isfinite(got), ok)
    assert torch.allclose((got - base)[ok], want[ok], atol=1e-4)


@settings(max_examples=5, deadline=None)
@given(views=poses, seed=st.integers(0, 50))
def test_refresh_draws_the_posterior(views: list, seed: int) -> None:
    """The redrawn particles lie in the rooms, equally weighted, each room's share of them its
    share of the posterior; the same seed redraws the same particles."""
    a, b = _filter(seed=seed, m=3000), _filter(seed=seed, m=3000)
    for f in (a, b):
        for x, y, yaw in views:
            f.step(SlimObservation((x, y), yaw, HFOV, ()))
        assert f.refresh(0)
    assert torch.equal(a.particles[0], b.particles[0])
    g = (a.memory_log_posterior(0) - a.memory_log_posterior(0).max()).exp()
    room = SMAP.room.reshape(-1)
    part_room = SMAP.room_of(a.particles[0])
    assert bool((part_room >= 0).all())
    assert torch.allclose(a.weights[0], torch.full((3000,), 1 / 3000))
    for k in range(len(ROOMS)):
        want = float(g[room == k].sum() / g.sum())
        got = float((part_room == k).float().mean())
        assert abs(got - want) < 0.04, (k, got, want)


def test_refresh_leaves_an_anchored_target_alone() -> None:
    f = _filter()
    cam, bearing = (3.5, 2.5), 0.0
    f.step(SlimObservation(cam, bearing, HFOV, (SeenDetection("Cup", -0.05, 0.05, 1.0),)))
    assert bool(f.anchored[0])
    before = f.particles[0].clone()
    assert not f.refresh(0)
    assert torch.equal(f.particles[0], before)


def test_views_drain_the_place_looked_at() -> None:
    """Five empty views from one pose: the share of the posterior in their E falls by (P_FN /
    P_TN)^5 against the rest, and the redrawn particles follow."""
    f = _filter(far=0.0)
    cells = _cells()
    cam, rot, prof = f._views.frame((2.5, 2.5), math.pi, HFOV)
    loc = f._views.local(cam.unsqueeze(0), rot.unsqueeze(0), cells)
    spot = f._views.seen(loc, prof.unsqueeze(0), HFOV, torch.full((cells.shape[0],), 1.5))[0]
    g0 = f.memory_log_posterior(0).exp()
    odds0 = float(g0[spot].sum() / g0[~spot].sum())
    for _ in range(5):
        f.step(SlimObservation((2.5, 2.5), math.pi, HFOV, ()))
    f.refresh(0)
    g = f.memory_log_posterior(0).exp()
    odds = float(g[spot].sum() / g[~spot].sum())
    ratio = (f.config.p_fn / f.config.p_tn) ** 5
    assert odds0 > 0.01 and math.isclose(odds, odds0 * ratio, rel_tol=1e-3)
    c = ((f.particles[0] - torch.tensor(SMAP.origin)) / SMAP.resolution).floor().long()
    in_spot = spot.reshape(SMAP.shape)[c[:, 1], c[:, 0]]
    assert float(in_spot.float().mean()) < 0.05


def test_context_of_a_located_table_raises_its_footprint() -> None:
    """With the table pinned (it lends context), the cup's posterior on the table's footprint is
    higher than beside it in the same room by eq. 5.3: (c_in + c_dis) / c_dis."""
    f = _filter(context=True, pinned=True)
    f.set_prior(1, (2.0, 2.0), 0.01)
    f.step(SlimObservation((0.0, 0.0), 0.0, 0.0, ()))  # no view: the context only
    g = f.memory_log_posterior(0)
    cells = _cells()
    on = ((cells - torch.tensor([2.0, 2.0])).abs() < torch.tensor([0.5, 0.3])).all(1)
    off = ((cells - torch.tensor([4.0, 4.0])).abs() < torch.tensor([0.5, 0.3])).all(1)
    assert float(g[on].mean() - g[off].mean()) > math.log(10.0)


@settings(max_examples=10, deadline=None)
@given(x=st.floats(0.5, 9.5), y=st.floats(0.5, 4.5), yaw=st.floats(-math.pi, math.pi), seed=st.integers(0, 50))
def test_a_view_counts_the_far_band_at_its_lower_detection_rate(x: float, y: float, yaw: float, seed: int) -> None:
    """View selection's seen mass: E's mass, plus the band out to far_m weighted by
    (1 - p_fn_far) / (1 - p_fn); without a band, E's mass alone."""
    from types import SimpleNamespace

    from models.search_views import SearchConfig, Views, view_mass
    from srp_kb.tasks.search import _seen_mass

    one = lambda v: torch.tensor([v], dtype=torch.float32)  # noqa: E731
    views = Views(torch.tensor([[x, y]]), one(yaw), torch.tensor([[x, y]]), torch.zeros(1, dtype=torch.long),
                  one(0.0), one(0.0))
    setup = SimpleNamespace(map=SMAP)
    cfg, p_det = SearchConfig(), 0.7
    for far in (0.0, 3.0):
        f = _filter(seed=seed, far=far)
        depth = f.particle_ranges(0)
        got = float(_seen_mass(setup, f, views, depth, cfg, p_det)[0])
        near = float(view_mass(SMAP, views, f.particles[0], f.weights[0], depth, cfg.hfov)[0])
        if far == 0.0:
            assert got == near
        else:
            whole = float(view_mass(SMAP, views, f.particles[0], f.weights[0], 3.0, cfg.hfov)[0])
            want = near + (whole - near) * (1 - f.config.p_fn_far) / p_det
            assert math.isclose(got, want, rel_tol=1e-5, abs_tol=1e-6) and near <= got + 1e-6


def _context_filter(b_on: float, mix: bool, box: bool) -> SlimFilter:
    """The cup with a pinned table at (2.02, 2.03) (B(On(cup, table)) = b_on > the edge threshold, the rest Disjoint) and,
    with ``box``, a pinned box on the same spot that the cup is In with the same belief."""
    objs = [SlimObject("cup", "Cup", (0.08, 0.08, 0.1), 1.5), SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0, pinned=True)]
    if box:
        objs.append(SlimObject("box", "Box", (0.3, 0.2, 0.15), 2.5, pinned=True))
    n = len(objs)
    rel = torch.zeros(n, n, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1] = torch.tensor([0.0, b_on, 0.0, 0.0, 0.0, 1.0 - b_on])
    rel[1, 0] = torch.tensor([0.0, 0.0, 0.0, b_on, 0.0, 1.0 - b_on])
    if box:
        rel[0, 2] = torch.tensor([b_on, 0.0, 0.0, 0.0, 0.0, 1.0 - b_on])
        rel[2, 0] = torch.tensor([0.0, 0.0, b_on, 0.0, 0.0, 1.0 - b_on])
    f = SlimFilter(objs, SMAP, rel, torch.ones(n, 2), SlimConfig(context_mix=mix), seed=0)
    for k in range(1, n):
        f.set_prior(k, (2.02, 2.03), 0.0)
    f.step(SlimObservation((0.0, 0.0), 0.0, 0.0, ()))  # no view: the context only
    return f


@settings(max_examples=10, deadline=None)
@given(b_on=st.floats(0.25, 0.9))
def test_the_refreshed_context_puts_gop_s_share_on_a_located_supporter(b_on: float) -> None:
    """The mixture of 5.4.1 (``SlimConfig.context_mix``, models.slim_prior): with one located table, the
    cup's posterior mass on the table's footprint is B(On) + B(Disjoint) x the room prior's share there
    (each relation's place normalised on the map); a box on the same spot that the cup is In with the
    same belief adds no more than its own share (eq. 5.3's product instead multiplies the two density
    ratios)."""
    cells = _cells()
    foot = ((cells - torch.tensor([2.02, 2.03])).abs() <= torch.tensor([0.65, 0.45])).all(1)
    f = _context_filter(b_on, True, False)
    g = f.memory_log_posterior(0).exp()
    g = g / g.sum()
    prior = f._cell_logp[0].exp()
    share = float(prior[foot].sum())
    want = b_on + (1 - b_on) * share
    assert abs(float(g[foot].sum()) - want) < 0.01
    two = _context_filter(b_on, True, True).memory_log_posterior(0).exp()
    two_mass = float((two / two.sum())[foot].sum())
    p_room = (1 - b_on) ** 2
    assert two_mass <= (1 - p_room) + p_room * share + 0.03
    prod = _context_filter(b_on, False, True).memory_log_posterior(0).exp()
    assert float((prod / prod.sum())[foot].sum()) >= two_mass - 1e-6

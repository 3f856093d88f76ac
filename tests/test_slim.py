"""SLiM (seed 5.4, Algorithm 2): normalised weights, negative and positive measurements, context."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gop import R_DISJOINT
from models.search_map import MapObstacle, MapRoom, SearchMap
from models.search_views import SearchConfig, fit_gmms, utilities, view_candidates
from models.slim import SeenDetection, SlimConfig, SlimFilter, SlimObject, SlimObservation

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (5, 0), (5, 5), (0, 5))),
         MapRoom("b", "LivingRoom", ((5, 0), (10, 0), (10, 5), (5, 5)))]
WALLS = [((0, 0), (10, 0)), ((10, 0), (10, 5)), ((10, 5), (0, 5)), ((0, 5), (0, 0)), ((5, 0), (5, 2)), ((5, 3), (5, 5))]
SMAP = SearchMap.build(ROOMS, WALLS, [MapObstacle((2.0, 2.0), (1.2, 0.8))])


def _filter(context: bool = True, seed: int = 0, cup_range: float = 2.5) -> SlimFilter:
    objs = [SlimObject("cup", "Cup", (0.08, 0.08, 0.1), cup_range), SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0)]
    rel = torch.zeros(2, 2, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1] = torch.tensor([0.0, 0.6, 0.0, 0.0, 0.1, 0.3])
    rel[1, 0] = torch.tensor([0.0, 0.0, 0.0, 0.6, 0.1, 0.3])
    return SlimFilter(objs, SMAP, rel, torch.ones(2, 2), SlimConfig(context=context), seed=seed)


def _view_mass(f: SlimFilter, obj: int, cam: tuple[float, float], yaw: float) -> float:
    vis = SMAP.visible(torch.tensor(cam), yaw, math.radians(60), f.particles[obj], f.range[obj])
    return float((f.weights[obj] * vis).sum())


@settings(max_examples=15, deadline=None)
@given(x=st.floats(0.5, 9.5), y=st.floats(0.5, 4.5), yaw=st.floats(-math.pi, math.pi), seed=st.integers(0, 99))
def test_weights_stay_normalised(x: float, y: float, yaw: float, seed: int) -> None:
    f = _filter(seed=seed)
    obs = SlimObservation((x, y), yaw, math.radians(60), (SeenDetection("Table", yaw - 0.2, yaw + 0.2, 1.5),))
    for _ in range(3):
        f.step(obs)
        assert torch.allclose(f.weights.sum(1), torch.ones(2), atol=1e-5)
        assert bool((f.weights >= 0).all()) and bool(torch.isfinite(f.particles).all())


def test_empty_view_moves_mass_away() -> None:
    f = _filter(context=False)
    cam, yaw = (6.0, 2.5), 0.0
    before = _view_mass(f, 0, cam, yaw)
    empty = SlimObservation(cam, yaw, math.radians(60), ())
    for _ in range(3):
        f.step(empty)
    after = _view_mass(f, 0, cam, yaw)
    assert before > 0.04
    assert after < 0.5 * before


def test_detection_concentrates_mass_and_context_pulls_the_target() -> None:
    f = _filter(context=True, seed=1, cup_range=0.5)  # the cup itself stays out of view
    cam = (1.0, 1.0)
    bearing = math.atan2(1.0, 1.0)
    seen = SlimObservation(cam, bearing, math.radians(60), (SeenDetection("Table", bearing - 0.25, bearing + 0.25, 1.4),))
    on_table = lambda i: float((f.weights[i] * ((f.particles[i] - torch.tensor([2.0, 2.0])).abs() < torch.tensor([0.7, 0.5])).all(1)).sum())  # noqa: E731
    cup_before = on_table(0)
    for _ in range(4):
        f.step(seen)
    assert (f.mean(1) - torch.tensor([2.0, 2.0])).norm() < 0.6
    assert on_table(1) > 0.5
    # B(On(cup, table)) = 0.6 puts the cup's mass on the table once the table is localised
    assert on_table(0) > max(0.3, 3 * cup_before)


def test_views_look_at_components_and_rank_by_utility() -> None:
    f = _filter()
    cfg = SearchConfig()
    mix = fit_gmms(f.particles[:1], f.weights[:1], cfg.k_max, cfg.em_iterations, cfg.max_std)
    assert torch.allclose(mix.weights.sum(1), torch.ones(1), atol=1e-4)
    field = SMAP.distance_field((7.0, 2.5))
    views = view_candidates(SMAP, mix, 0, 2.0, field, cfg)
    assert views.xy.shape[0] > 0
    assert bool(SMAP.free(views.xy).all())
    d = views.target - views.xy
    assert torch.allclose(torch.atan2(d[:, 1], d[:, 0]), views.yaw, atol=1e-4)
    u = utilities(views, cfg)
    # closer views score higher at equal omega (eq. 5.6)
    near = views.d_nav.argmin()
    far = views.d_nav.argmax()
    if views.omega[near] >= views.omega[far]:
        assert u[near] > u[far]


def test_two_detections_of_two_objects_in_one_frame() -> None:
    f = _filter(seed=2)
    obs = SlimObservation((1.0, 1.0), 0.8, math.radians(60),
                          (SeenDetection("Table", 0.6, 1.0, 1.4), SeenDetection("Cup", 0.7, 0.8, 1.3)))
    for _ in range(2):
        f.step(obs)
    assert torch.allclose(f.weights.sum(1), torch.ones(2), atol=1e-5)


def test_a_false_positive_anchor_is_released_by_views_that_do_not_confirm_it() -> None:
    f = _filter(context=False, seed=4)
    cam, yaw = (6.0, 2.5), 0.0
    hit = SlimObservation(cam, yaw, math.radians(60), (SeenDetection("Cup", -0.05, 0.05, 1.5),))
    f.step(hit)
    assert bool(f.anchored[0]) and float(f.evidence[0]) > 0
    # later views covering the anchored belief (a wide field of view: it cannot slip out) see nothing
    empty = SlimObservation(cam, yaw, math.radians(170), ())
    for _ in range(8):
        f.step(empty)
    assert not bool(f.anchored[0]) and float(f.evidence[0]) <= 0

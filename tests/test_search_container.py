"""A target inside an open container, and the prior over relations (seed 5.4.1, eq. 5.2).

- a particle of an object that ``hides`` in the footprint of a located container takes P_FN only
  from a view that stands within the container depth (a side view does not see into the box), in
  the measurement (reference and compiled step alike), the view memory and view selection;
- :meth:`SlimFilter.draw_prior` puts the target's particles at the located landmarks B(R) relates
  it to, and leaves them alone when no landmark is located.
"""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gop import R_DISJOINT, R_IN, R_ON, R_PROX
from models.search_map import MapRoom, SearchMap
from models.search_views import Views, view_mass
from models.slim import SeenDetection, SlimConfig, SlimFilter, SlimObject, SlimObservation

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (5, 0), (5, 5), (0, 5))),
         MapRoom("b", "LivingRoom", ((5, 0), (10, 0), (10, 5), (5, 5)))]
WALLS = [((0, 0), (10, 0)), ((10, 0), (10, 5)), ((10, 5), (0, 5)), ((0, 5), (0, 0)), ((5, 0), (5, 2)), ((5, 3), (5, 5))]
SMAP = SearchMap.build(ROOMS, WALLS)
BOX = (2.5, 2.5)


def _filter(seed: int = 0, fused: bool = False, in_box: float = 0.6, hides: bool = True) -> SlimFilter:
    objs = [SlimObject("coke", "Coke", (0.07, 0.07, 0.12), 1.5, hides=hides),
            SlimObject("box", "Box", (0.3, 0.2, 0.15), 3.0, container=True),
            SlimObject("table", "Table", (1.2, 0.8, 0.75), 4.0)]
    rel = torch.zeros(3, 3, 6)
    rel[..., R_DISJOINT] = 1.0
    rel[0, 1, R_DISJOINT], rel[0, 1, R_IN], rel[0, 1, R_PROX] = 0.9 - in_box, in_box, 0.1
    rel[0, 2, R_DISJOINT], rel[0, 2, R_ON] = 0.7, 0.3
    return SlimFilter(objs, SMAP, rel, torch.ones(3, 2), SlimConfig(fused=fused), seed=seed)


def _box_located(f: SlimFilter, xy: tuple[float, float] = BOX, sigma: float = 0.05) -> None:
    f.set_prior(1, xy, sigma)


@settings(max_examples=12, deadline=None)
@given(st.floats(0.3, 1.45), st.floats(-math.pi, math.pi))
def test_a_particle_in_a_located_box_is_missed_only_by_a_view_into_it(dist: float, bearing: float) -> None:
    """eq. 5.2 over E: a coke particle at the box's centre takes P_FN from a view within the
    container depth (1.15 m) looking at it, P_TN from one farther away (still within the coke's
    1.5 m range); without a located box, or for an object that does not hide, P_FN from both."""
    f = _filter()
    _box_located(f)
    cam = (BOX[0] + dist * math.cos(bearing), BOX[1] + dist * math.sin(bearing))
    yaw = math.atan2(BOX[1] - cam[1], BOX[0] - cam[0])
    parts = f.particles.clone()
    parts[0] = torch.tensor(BOX)  # every coke particle in the box
    f._inbox = f.container_cells(parts, f.weights)
    w = f.measurement(SlimObservation(cam, yaw, math.radians(60)), parts, [])
    cfg = f.config
    depth_ok = dist <= cfg.container_depth - 0.02
    too_far = dist >= cfg.container_depth + 0.02
    if depth_ok:
        assert torch.allclose(w[0], torch.tensor(cfg.p_fn))
    elif too_far:
        assert torch.allclose(w[0], torch.tensor(cfg.p_tn))
    plain = _filter(hides=False)
    _box_located(plain)
    plain._inbox = plain.container_cells(parts, plain.weights)
    w2 = plain.measurement(SlimObservation(cam, yaw, math.radians(60)), parts, [])
    if dist <= 1.5 - 0.02:
        assert torch.allclose(w2[0], torch.tensor(cfg.p_fn))


def test_an_unlocated_box_hides_nothing() -> None:
    f = _filter()
    assert not bool(f.container_cells(f.particles, f.weights).any())  # room samples: not anchored
    _box_located(f, sigma=1.5)  # anchored, but spread over the room
    assert not bool(f.container_cells(f.particles, f.weights).any())
    _box_located(f)
    cells = f.container_cells(f.particles, f.weights)
    inside = cells[f._cell_at(torch.tensor([list(BOX)])).numpy()]
    outside = cells[f._cell_at(torch.tensor([[BOX[0] + 1.0, BOX[1]]])).numpy()]
    assert bool(inside.all()) and not bool(outside.any())


_POSE = st.tuples(st.floats(0.4, 9.6), st.floats(0.4, 4.6), st.floats(-math.pi, math.pi))
_DET = st.tuples(st.sampled_from(["Coke", "Box", "Table", "Chair"]), st.floats(-math.pi, math.pi), st.floats(0.05, 0.5),
                 st.one_of(st.none(), st.floats(0.5, 3.5)))


@settings(max_examples=8, deadline=None)
@given(st.lists(st.tuples(_POSE, st.lists(_DET, max_size=2), st.booleans()), min_size=2, max_size=5),
       st.integers(0, 10_000), st.floats(0.2, 2.0), st.floats(0.2, 4.8))
def test_the_compiled_step_equals_the_reference_with_a_located_box(steps: list, seed: int, bx: float, by: float) -> None:
    """The container's E and view memory in the compiled kernel (models/slim_fused.py) equal the
    torch reference draw for draw, from the same state (a located box, the coke drawn into it)."""
    ref, fused = _filter(seed), _filter(seed, fused=True)
    _box_located(ref, (bx, by))
    ref.draw_prior(0)
    assert bool(ref.container_cells(ref.particles, ref.weights).any())  # the box's cells are in play
    for (x, y, yaw), dets, blind in steps:
        obs = SlimObservation((x, y), yaw, 0.0 if blind else math.radians(60),
                              tuple(SeenDetection(c, lo, lo + wd, r) for c, lo, wd, r in dets))
        fused.particles, fused.weights = ref.particles.clone(), ref.weights.clone()
        fused.anchored, fused.evidence = ref.anchored.clone(), ref.evidence.clone()
        fused._ctx_reps = (ref._ctx_reps[0].clone(), ref._ctx_reps[1].clone())
        fused._ctx_on, fused._prior_done = ref._ctx_on.clone(), ref._prior_done
        fused._drawn = ref._drawn.clone()
        fused._views._raster_np[:] = ref._views._raster_np
        fused._views.count = ref._views.count
        fused.gen.set_state(ref.gen.get_state())
        ref.step(obs)
        fused.step(obs)
        assert bool(ref._inbox.any()) == bool(fused._inbox.any())
        same = (ref.particles - fused.particles).abs().amax(-1) <= 1e-4
        assert float(same.float().mean()) >= 0.97
        assert torch.equal(ref.anchored, fused.anchored)
        assert torch.allclose(ref.evidence, fused.evidence, atol=1e-5)
        if bool(same.all()):
            assert torch.allclose(ref.weights, fused.weights, atol=2e-4, rtol=1e-3)
        assert float((ref._views.raster - fused._views.raster).abs().sum()) <= 2


@settings(max_examples=12, deadline=None)
@given(st.floats(0.2, 2.0), st.floats(0.2, 4.8), st.floats(0.2, 0.85), st.integers(0, 1000))
def test_the_prior_draws_the_target_at_the_related_landmark(bx: float, by: float, in_box: float, seed: int) -> None:
    """draw_prior: the share of the target's particles in the located box's footprint follows
    B(In) (with Proximity's share near it); with no located landmark nothing moves."""
    f = _filter(seed, in_box=in_box)
    before = f.particles[0].clone()
    assert not f.draw_prior(0)  # nothing located yet
    assert torch.equal(f.particles[0], before)
    _box_located(f, (bx, by), 0.02)
    assert f.draw_prior(0)
    d = (f.particles[0] - torch.tensor([bx, by])).abs()
    in_fp = ((d <= f.half[1] + 0.05).all(-1)).float().mean()
    # B(In) = in_box of the non-Disjoint 0.1 + in_box, times 1 - p_room = 1 - B(Disjoint); room
    # samples may fall in the footprint too (a few)
    expect = in_box
    assert abs(float(in_fp) - expect) <= 4 * math.sqrt(expect * (1 - expect) / 100) + 0.05
    assert torch.allclose(f.weights[0], torch.full((100,), 0.01))
    f.apply_prior()  # the drawn prior is not reweighted by the context a second time
    assert torch.allclose(f.weights[0], torch.full((100,), 0.01))


@settings(max_examples=12, deadline=None)
@given(st.floats(0.3, 1.45), st.floats(-math.pi, math.pi))
def test_view_selection_counts_a_boxed_particle_only_from_a_view_into_the_box(dist: float, bearing: float) -> None:
    f = _filter()
    _box_located(f)
    f.particles[0] = torch.tensor(BOX)
    depth = f.particle_ranges(0)
    assert torch.allclose(depth, torch.full((100,), f.config.container_depth))
    cam = torch.tensor([[BOX[0] + dist * math.cos(bearing), BOX[1] + dist * math.sin(bearing)]])
    yaw = torch.atan2(torch.tensor(BOX[1]) - cam[:, 1], torch.tensor(BOX[0]) - cam[:, 0])
    views = Views(cam, yaw, torch.tensor([BOX]), torch.zeros(1, dtype=torch.long), torch.ones(1), torch.ones(1))
    mass = float(view_mass(SMAP, views, f.particles[0], f.weights[0], depth, math.radians(60))[0])
    plain = float(view_mass(SMAP, views, f.particles[0], f.weights[0], 1.5, math.radians(60))[0])
    if dist >= f.config.container_depth + 0.05:
        assert mass == 0.0 and plain > 0.99
    elif dist <= f.config.container_depth - 0.3:
        assert mass > 0.99


def test_the_container_e_is_a_switch_of_prepare() -> None:
    """``prepare(container_e=)``: the lounge's coke (small, two boxes among the landmarks) hides in
    containers only when asked (off by default: :data:`CONTAINER_VIEWS`); the boxes are containers."""
    import numpy as np

    from srp_kb.bench.search import _scene_doc
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.loader import resolve_placements, scene_from_dict
    from srp_kb.tasks.search_setup import CONTAINER_VIEWS, prepare

    scene = resolve_placements(scene_from_dict(_scene_doc("lounge")), np.random.default_rng(0))
    for on in (False, True):
        setup = prepare(scene, get_catalog(), "Coke", "ihs", container_e=on)
        assert setup.objects[0].hides is on
        assert {o.id for o in setup.objects if o.container} == {"box_table", "box_counter"}
    assert prepare(scene, get_catalog(), "Coke", "ihs").objects[0].hides is CONTAINER_VIEWS

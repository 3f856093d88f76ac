"""CT-Map's existence posterior (models.ctmap_existence), its yaw estimate and the miss term.

Property tests over generated tracks: without context the existence is T-Map's smoothed
detection rate; a weaker track inside a stronger one loses existence (eq. 4.5's "no object
intersection"), the stronger one does not; a learnt instance offset (phi_ins) that still holds
raises existence, one that no longer holds lowers it. The yaw of a box is the circular mean of
its particles on the circle of 2 yaw (both of its half-turn modes count). An object in view
but never detected loses the particles that claim it is there (the miss term).
"""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.ctmap import ClassTable, CTMap, CTMapConfig
from models.ctmap_existence import _share_inside, existence
from models.ctmap_potentials import CameraView
from srp_kb.scene.catalog import get_catalog
from tests.test_ctmap import _K, _look_at, _render

SMALL = ["Cup", "Coke", "Bowl", "Mug", "Cereal", "Milk", "Shampoo", "Loofah", "DVD", "Fork"]


@pytest.fixture(scope="module")
def classes() -> ClassTable:
    return dataclasses.replace(ClassTable.from_catalog(get_catalog()), parts=None)


_CLASSES: list[ClassTable] = []


def _table() -> ClassTable:
    if not _CLASSES:
        _CLASSES.append(dataclasses.replace(ClassTable.from_catalog(get_catalog()), parts=None))
    return _CLASSES[0]


counts = st.tuples(st.integers(0, 30), st.integers(0, 30)).map(lambda t: (min(t), max(t)))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(SMALL), st.floats(-2, 2), st.floats(-2, 2), st.floats(-3.1, 3.1), counts),
                min_size=1, max_size=6))
def test_without_context_existence_is_the_smoothed_detection_rate(objs) -> None:
    ct = _table()
    cls = torch.tensor([ct.index(c) for c, *_ in objs])
    pose = torch.tensor([[x, y, 0.74, 0.0, 0.0, yaw] for _, x, y, yaw, _ in objs])
    hits = torch.tensor([float(h) for *_, (h, _) in objs])
    view = torch.tensor([float(v) for *_, (_, v) in objs])
    e = existence(pose, cls, hits, view, ct, use_context=False)
    assert torch.allclose(e, (hits + 1) / (view + 2), atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(SMALL), st.sampled_from(SMALL), st.floats(-0.01, 0.01), st.floats(-0.01, 0.01),
       st.floats(-3.1, 3.1), st.integers(2, 6), st.integers(8, 20))
def test_a_weaker_track_inside_a_stronger_one_loses_existence(a, b, dx, dy, yaw, weak_hits, strong_hits) -> None:
    """Two tracks of one physical object (a duplicate, a confused view's track): the one
    detected less often loses; the other keeps its detection rate."""
    ct = _table()
    cls = torch.tensor([ct.index(a), ct.index(b)])
    pose = torch.tensor([[0.3, 0.2, 0.74, 0.0, 0.0, yaw], [0.3 + dx, 0.2 + dy, 0.74, 0.0, 0.0, yaw]])
    hits = torch.tensor([float(strong_hits), float(weak_hits)])
    view = torch.tensor([20.0, 20.0])
    plain = existence(pose, cls, hits, view, ct, use_context=False)
    ctx = existence(pose, cls, hits, view, ct, use_context=True)
    assert float(ctx[0]) == pytest.approx(float(plain[0]), abs=1e-6)
    if bool(ct.container[cls].any()):
        return
    assert float(ctx[1]) < float(plain[1])
    # a duplicate of the same class: it lies wholly inside the other
    same = existence(pose, cls[:1].repeat(2), hits, view, ct, use_context=True)
    assert float(same[1]) < 0.5 * float(plain[1])


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(SMALL), st.sampled_from(SMALL), st.floats(-0.01, 0.01), st.floats(-0.01, 0.01),
       st.floats(-3.1, 3.1), st.integers(1, 4), st.integers(8, 20), st.floats(0.5, 0.65))
def test_a_short_track_of_a_confused_view_loses_to_its_objects_track(a, b, dx, dy, yaw, short, strong_hits, rate) -> None:
    """A track seen in all of its few frames (a confused view: ``short`` of ``short``) inside
    the object's own track, detected ``strong_hits`` times at a lower rate: the short one loses
    (it explains fewer of the detections there), the object's keeps its detection rate."""
    ct = _table()
    if a == b or bool(ct.container[torch.tensor([ct.index(a), ct.index(b)])].any()):
        return
    cls = torch.tensor([ct.index(a), ct.index(b)])
    pose = torch.tensor([[0.3, 0.2, 0.74, 0.0, 0.0, yaw], [0.3 + dx, 0.2 + dy, 0.74, 0.0, 0.0, yaw]])
    hits = torch.tensor([float(strong_hits), float(short)])
    view = torch.tensor([(strong_hits + 1) / rate - 2, float(short)])
    plain = existence(pose, cls, hits, view, ct, use_context=False)
    assert float(plain[1]) > float(plain[0])  # the short track has the higher rate
    ctx = existence(pose, cls, hits, view, ct, use_context=True)
    assert float(ctx[0]) == pytest.approx(float(plain[0]), abs=1e-6)
    assert float(ctx[1]) < float(plain[1])


@settings(max_examples=30, deadline=None)
@given(st.floats(0.05, 0.5), st.floats(0.0, 0.2), st.floats(0.6, 2.0), st.floats(-3.1, 3.1))
def test_share_inside_is_one_within_and_zero_apart(s, off, apart, yaw) -> None:
    pose = torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, yaw], [off * s, 0.0, 0.0, 0.0, 0.0, yaw], [apart + 2 * s, 0.0, 0.0, 0.0, 0.0, 0.0]])
    size = torch.tensor([[4 * s, 4 * s, 4 * s], [s, s, s], [s, s, s]])
    share = _share_inside(pose, size, 4, 0.0)
    assert float(share[1, 0]) == pytest.approx(1.0)  # the small box lies inside the big one
    assert float(share[2, 0]) == 0.0 and float(share[0, 2]) == 0.0
    assert float(share[0, 0]) == 0.0  # nothing against itself


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 0.2), st.floats(-0.2, 0.2), st.floats(0.45, 0.8))
def test_a_learnt_instance_offset_that_holds_raises_existence(dx, dy, moved) -> None:
    """phi_ins (learnt by end_visit): a cup still where it was beside the bowl is more likely
    there than a track the learnt offset does not explain."""
    ct = _table()
    cls = torch.tensor([ct.index("Cup"), ct.index("Bowl")])
    hits = torch.tensor([6.0, 12.0])
    view = torch.tensor([12.0, 12.0])
    bowl = [0.0, 0.0, 0.74, 0.0, 0.0, 0.0]
    learnt = torch.zeros(2, 2, 3)
    learnt[0, 1] = torch.tensor([dx + 0.2, dy, 0.0])  # apart: no interpenetration
    learnt[1, 0] = -learnt[0, 1]
    var = torch.full((2, 2), 0.02)
    known = torch.tensor([[False, True], [True, False]])
    nb = known.clone()
    seen = torch.tensor([True, True])

    def e_cup(offset: list[float]) -> float:
        pose = torch.tensor([[bowl[0] + offset[0], bowl[1] + offset[1], 0.74, 0.0, 0.0, 0.0], bowl])
        return float(existence(pose, cls, hits, view, ct, True, nb, learnt, var, known, seen)[0])

    here = [float(learnt[0, 1, 0]), float(learnt[0, 1, 1])]
    away = [here[0] + moved, here[1]]  # further from the bowl: about 3 sigma off the learnt offset
    unknown = float(existence(torch.tensor([[here[0], here[1], 0.74, 0, 0, 0], bowl]), cls, hits, view, ct, True, nb,
                              learnt, var, torch.zeros(2, 2, dtype=torch.bool), seen)[0])
    assert e_cup(here) > unknown > e_cup(away)


@settings(max_examples=25, deadline=None)
@given(st.floats(-3.1, 3.1), st.floats(0.0, 0.4), st.floats(0.02, 0.12), st.integers(0, 1000))
def test_box_yaw_is_the_circular_mean_over_both_half_turn_modes(yaw, flipped, spread, seed) -> None:
    ct = _table()
    m = CTMap(ct, CTMapConfig(num_particles=200), seed=0)
    m.add_object(ct.index("DVD"), torch.tensor([0.0, 0.0, 0.74, 0.0, 0.0, yaw]), 0.0)
    g = torch.Generator().manual_seed(seed)
    M = 200
    yaws = yaw + spread * torch.randn(M, generator=g) + math.pi * (torch.rand(M, generator=g) < flipped).float()
    m.pose[0, :, 5] = torch.remainder(yaws + math.pi, 2 * math.pi) - math.pi
    w = torch.full((M,), 1.0 / M)
    est = m._yaw(0, ct.index("DVD"), w, float(m.pose[0, 0, 5]))
    err = abs(math.remainder(2 * (est - yaw), 2 * math.pi)) / 2  # a box's yaw modulo pi
    assert err < max(0.03, 3 * spread / math.sqrt(M) + 0.01)


def test_an_object_in_view_but_never_detected_stays_where_it_was(classes: ClassTable) -> None:
    """A DVD mapped on a far table, an hour later: the particles that "moved" (eq. 4.3) onto
    the table in view, where nothing is detected, do not take the track (the miss term)."""
    K = _K()
    T = _look_at([1.9, 0.0, 1.3], [0.0, 0.0, 0.7])
    near = torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    far = torch.tensor([0.0, 8.0, 0.0, 0.0, 0.0, 0.0])
    tab = classes.index("Table")
    objs = [(near, classes.size[tab]), (far, classes.size[tab])]
    depth = _render(objs, K, T)
    place = {}
    for p_d in (0.6, 0.0):
        cfg = CTMapConfig(num_particles=200, use_context=False, furniture_extent=0, miss_p_detect=p_d)
        m = CTMap(classes, cfg, seed=1)
        m.add_object(tab, near, 0.0, spread=0.0)
        m.add_object(tab, far, 0.0, spread=0.0)
        m.add_object(classes.index("DVD"), torch.tensor([0.1, 8.0, 0.74, 0.0, 0.0, 0.0]), 0.0)
        for k in range(6):
            m.step(CameraView(depth, K, T, 7200.0 + k), torch.zeros(0, 4), torch.zeros(0, len(classes.names)))
        dvd = m.estimates()[2]
        place[p_d] = dvd.pose[1]
    assert place[0.6] > 7.0, place


@settings(max_examples=30, deadline=None)
@given(st.sampled_from([("Cup", "Mug"), ("Loofah", "Bowl"), ("Coke", "Bowl"), ("Spoon", "Mug"), ("Coke", "Box"),
                        ("Shampoo", "Basket")]), st.floats(-0.005, 0.005), st.integers(8, 20), st.integers(1, 6))
def test_only_what_fits_in_a_container_may_be_inside_it(pair, dx, strong_hits, weak_hits) -> None:
    """A weaker track inside a container's track keeps its rate only if it fits in the
    container's footprint (a spoon in a mug, a coke in a bowl or a box); one that does not (a cup in a
    mug, a loofah in a bowl: a confused view's track on the object) loses, as outside containers."""
    ct = _table()
    inner, outer = pair
    cls = torch.tensor([ct.index(outer), ct.index(inner)])
    pose = torch.tensor([[0.3, 0.2, 0.74, 0.0, 0.0, 0.0], [0.3 + dx, 0.2, 0.745, 0.0, 0.0, 0.0]])
    hits = torch.tensor([float(strong_hits), float(weak_hits)])
    view = torch.tensor([20.0, 20.0])
    plain = existence(pose, cls, hits, view, ct, use_context=False)
    ctx = existence(pose, cls, hits, view, ct, use_context=True)
    fits = bool((ct.size[cls[1], :2].sort(descending=True).values <= 0.8 * ct.size[cls[0], :2].sort(descending=True).values).all())
    assert fits == (pair in {("Spoon", "Mug"), ("Coke", "Bowl"), ("Coke", "Box"), ("Shampoo", "Basket")})
    if fits:
        assert float(ctx[1]) == pytest.approx(float(plain[1]), abs=1e-6)
    else:
        assert float(ctx[1]) < float(plain[1])

"""A small target that may lie in an open box: refuted sightings are not checked again, the
target is marked ``boxed`` only when the map holds an open container, and check views of a
boxed target stand within CONTAINER_E of it, in the detector's near band."""

from __future__ import annotations

import math

import numpy as np
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.search_confirm import Sightings, bin_codes
from models.search_goals import CAMERA_AHEAD, fresh_view_pose
from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.loader import scene_from_dict
from tests.test_search_unseen import _obs, two_room_building


@settings(max_examples=30, deadline=None)
@given(px=st.floats(-3, 3), py=st.floats(-3, 3),
       views=st.lists(st.tuples(st.floats(-math.pi, math.pi), st.floats(0.5, 2.3),
                                st.sampled_from(["Coke", "Sprite", "Pringles", "Cup"])), min_size=1, max_size=10),
       lookalike=st.integers(0, 2))
def test_a_refuted_sighting_is_never_checked_again(px: float, py: float, views: list, lookalike: int) -> None:
    """Whatever the views, a check is asked for only at a sighting whose look-alike bins do not
    outnumber its target bins by the refute margin (or at a place with one look-alike bin and no
    target label, when no target sighting is open), and every refuted one is out of the open list."""
    s = Sightings("Coke", {"Sprite", "Pringles"}, lookalike_checks=lookalike)
    for b, d, lab in views:
        cam = (px + d * math.cos(b), py + d * math.sin(b))
        if s.add(_obs(cam, [(lab, (px, py))])) is not None:
            break
        for it in s.items:
            pro, con = it.tally()
            if it.hits:
                con = 0 if it.crowd >= 2 else con
                want = it.checks < s.check_budget(it) and con - pro < s.refute_margin and it.misses - it.hits < s.refute_margin
            else:  # look-alike labels only: weak evidence, a check or two
                want = con <= 1 and it.checks < s.lookalike_checks
            assert (it in s.open()) == (want and not it.confirmed(s.views_needed))
        c = s.next_check()
        if c is not None and c.hits:
            pro, con = c.tally()
            con = 0 if c.crowd >= 2 else con
            assert con - pro < s.refute_margin and c.misses - c.hits < s.refute_margin
        elif c is not None:  # a look-alike-only place is checked only when no target sighting is open
            assert c.tally()[1] <= 1 and not any(o.hits for o in s.open())


def test_a_sprite_seen_from_three_bins_after_one_coke_label_is_dropped() -> None:
    s = Sightings("Coke", {"Sprite"})
    p = (1.0, 1.0)
    for b, lab in ((0.5, "Coke"), (1.5, "Sprite"), (2.6, "Sprite")):
        s.add(_obs((p[0] + math.cos(b), p[1] + math.sin(b)), [(lab, p)]))
    assert s.items[0].tally() == (1, 2) and s.open() == s.items  # one bin short of refuted
    s.add(_obs((p[0] + math.cos(3.6), p[1] + math.sin(3.6)), [("Sprite", p)]))
    assert s.items[0].tally() == (1, 3) and s.open() == []
    assert s.next_check() is None
    s.add(_obs((p[0] + math.cos(4.6), p[1] + math.sin(4.6)), [("Coke", p)]))
    assert s.open() == s.items  # a new target bin reopens it


def test_a_false_positive_missed_by_three_checks_is_dropped() -> None:
    s = Sightings("Coke", {"Sprite"})
    p = (1.0, 1.0)
    s.add(_obs((p[0] + math.cos(0.5), p[1] + math.sin(0.5)), [("Coke", p)]))
    for b in (1.5, 2.6, 3.6):
        assert s.next_check() is s.items[0]
        s.add(_obs((p[0] + math.cos(b), p[1] + math.sin(b)), []))
    assert s.items[0].misses == 3 and s.next_check() is None


def _prepare(doc: dict, target: str = "Coke"):
    from srp_kb.tasks.search_setup import attach_free_space, free_space_grid, prepare

    cat = get_catalog()
    scene = scene_from_dict(doc)
    grid = free_space_grid(scene, cat)
    return attach_free_space(prepare(scene, cat, target, "ihs"), grid)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), boxed=st.booleans())
def test_boxed_only_when_the_map_holds_an_open_container(seed: int, boxed: bool) -> None:
    """A generated building with a box on its table marks a small target boxed; the same
    building with the coke on the bare table (no box) does not; a larger target never is."""
    doc = two_room_building(seed)
    if not boxed:
        doc["objects"] = [o for o in doc["objects"] if o["id"] != "box"]
        doc["placements"] = {"coke": [{"p": 1.0, "on": "table"}]}
    assert _prepare(doc).boxed is boxed
    cat = get_catalog()
    big = next(c for c in cat.object_classes if cat.get(c).size_class != "small" and not cat.get(c).is_landmark)
    assert _prepare(doc, big).boxed is False  # a class the world does not list: its catalog size


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_a_boxed_check_view_looks_into_the_box_from_close_by(seed: int) -> None:
    """Check views of a boxed target (fresh viewpoint bins, CONTAINER_E deep) stand within
    CONTAINER_E of the box, in band 0 of the detector's bins (seen from above)."""
    from srp_kb.scene.loader import resolve_placements
    from srp_kb.tasks.search_setup import CONTAINER_E

    doc = two_room_building(seed)
    scene = resolve_placements(scene_from_dict(doc), np.random.default_rng(seed))
    setup = _prepare(doc)
    box = scene.object("box")
    start = tuple(doc["robot"]["pose"][:2])
    looked: set[tuple[int, int]] = set()
    for _ in range(3):
        got = fresh_view_pose(setup.map, start, (box.pose[0], box.pose[1]), looked, CONTAINER_E, math.radians(60))
        if got is None:
            break
        (x, y), _ = got
        d = math.hypot(box.pose[0] - x, box.pose[1] - y)
        assert 0.4 <= d <= CONTAINER_E + 1e-6
        cam_d = d - CAMERA_AHEAD  # the head camera stands in front of the base, toward the box
        code = int(bin_codes(torch.tensor([math.atan2(y - box.pose[1], x - box.pose[0])]), torch.tensor([cam_d]))[0])
        assert code % 1000 == 0  # the near band
        assert (code // 1000, code % 1000) not in looked  # a fresh viewpoint bin each time
        looked.add((code // 1000, code % 1000))


@settings(max_examples=30, deadline=None)
@given(bearing=st.floats(-math.pi, math.pi), dist=st.floats(0.5, 1.1), misses=st.integers(1, 4))
def test_a_check_that_saw_nothing_spends_its_bin_only_after_bin_misses(bearing: float, dist: float, misses: int) -> None:
    """A miss into a box is drawn per frame (not persistent as a confusion is): the bin stays
    fresh for another check until ``bin_misses`` checks from it saw nothing; a label spends it."""
    s = Sightings("Coke", {"Sprite"})
    p = (0.0, 0.0)
    cam = (dist * math.cos(bearing), dist * math.sin(bearing))
    s.add(_obs((-cam[0], -cam[1]), [("Coke", p)]))  # the first label from the opposite side
    code = int(bin_codes(torch.tensor([bearing]), torch.tensor([dist]), 8.0, 0.12)[0])
    for k in range(misses):
        if s.next_check() is None:
            break
        s.add(_obs(cam, []))
        vbin = (code // 1000, code % 1000)
        if code >= 0:
            assert (vbin in s.items[0].looked) == (k + 1 >= s.bin_misses)
    s.add(_obs(cam, [("Sprite", p)]))
    if code >= 0:
        assert (code // 1000, code % 1000) in s.items[0].looked


def test_a_lookalike_beside_the_target_refutes_nothing() -> None:
    """A sprite 0.25 m from the coke (one place): the sprite's own bins do not drop the place
    once one frame showed both labels there; it stays open for checks until confirmed."""
    s = Sightings("Coke", {"Sprite"})
    coke, sprite = (1.0, 1.0), (1.2, 0.85)
    for b in (0.3, 1.3, 2.3):
        s.add(_obs((sprite[0] + math.cos(b), sprite[1] + math.sin(b)), [("Sprite", sprite)]))
    s.add(_obs((coke[0] + math.cos(3.5), coke[1] + math.sin(3.5)), [("Coke", coke), ("Sprite", sprite)]))
    assert s.items[0].crowd >= 2 and s.items[0].tally()[1] >= 3
    assert s.next_check() is s.items[0]

"""Search in buildings that are not shipped: a generator of two-room buildings (a box on a
table holding the coke, random layout), the found-check from the robot's own evidence, and
the check views. The slow test is issue 14's target "found in at least 9 of 10 seeds"."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.search_confirm import Sightings, bin_codes, viewpoint_bin
from models.search_goals import fresh_view_pose, reachable_now
from models.slim_types import SeenDetection, SlimObservation
from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.loader import scene_from_dict

FURNITURE = ("Sofa", "Cabinet", "Counter", "Desk")


def two_room_building(seed: int) -> dict:
    """A random two-room building: rooms side by side (3.5-5.5 m wide, 3.5-5 m deep, a
    1.0-1.4 m door at a random height of the dividing wall), a table in a random room at a
    random spot at least 1.1 m from the walls with a box on it holding the coke, a piece of
    furniture against a wall of the other room (and maybe one in the table's room, 2 m from
    the table), the robot starting in the other room."""
    rng = np.random.default_rng(seed)
    w1, w2 = rng.uniform(3.5, 5.5, 2)
    depth = float(rng.uniform(3.5, 5.0))
    x_mid, x_end = float(w1), float(w1 + w2)
    door_w = float(rng.uniform(1.0, 1.4))
    door_y = float(rng.uniform(0.3 + door_w / 2 + 0.3, depth - door_w / 2 - 0.6))
    walls = [{"from": [0, 0], "to": [x_end, 0]}, {"from": [x_end, 0], "to": [x_end, depth]},
             {"from": [x_end, depth], "to": [0, depth]}, {"from": [0, depth], "to": [0, 0]},
             {"from": [x_mid, 0], "to": [x_mid, door_y - door_w / 2]},
             {"from": [x_mid, door_y + door_w / 2], "to": [x_mid, depth]}]
    classes = [("Kitchen", "LivingRoom"), ("LivingRoom", "Bedroom"), ("Office", "Kitchen")][int(rng.integers(3))]
    rooms = [{"id": "room_a", "class": classes[0], "polygon": [[0, 0], [x_mid, 0], [x_mid, depth], [0, depth]]},
             {"id": "room_b", "class": classes[1], "polygon": [[x_mid, 0], [x_end, 0], [x_end, depth], [x_mid, depth]]}]
    table_room = int(rng.integers(2))
    lo, hi = (0.0, x_mid) if table_room == 0 else (x_mid, x_end)
    tx = float(rng.uniform(lo + 1.1, hi - 1.1))
    ty = float(rng.uniform(1.1, depth - 1.1))
    objects = [{"id": "table", "class": "Table", "pose": [tx, ty, 0, 0, 0, float(rng.choice([0.0, math.pi / 2]))]},
               {"id": "box", "class": "Box", "on": "table"},
               {"id": "coke", "class": "Coke"}]
    for k, room in enumerate([1 - table_room, table_room][: int(rng.integers(1, 3))]):
        cls = FURNITURE[int(rng.integers(len(FURNITURE)))]
        a, b = (0.0, x_mid) if room == 0 else (x_mid, x_end)
        fx = float(rng.uniform(a + 0.8, b - 0.8))
        if room == table_room and abs(fx - tx) < 2.0:
            continue  # no space beside the table: one piece only
        against = bool(rng.integers(2))  # the back wall or the front wall
        fy, yaw = (depth - 0.45, math.pi) if against else (0.45, 0.0)
        objects.append({"id": f"{cls.lower()}_{k}", "class": cls, "pose": [fx, fy, 0, 0, 0, yaw]})
    start_room = 1 - table_room
    a, b = (0.0, x_mid) if start_room == 0 else (x_mid, x_end)
    robot = [float((a + b) / 2), float(rng.uniform(1.2, depth - 1.2)), float(rng.uniform(-math.pi, math.pi))]
    return {"srp_scene": 1, "name": f"unseen_{seed}", "kind": "building", "rooms": rooms, "walls": walls,
            "robot": {"pose": robot}, "objects": objects, "placements": {"coke": [{"p": 1.0, "in": "box"}]}}


def _setup(doc: dict):
    from srp_kb.tasks.search_setup import attach_free_space, free_space_grid, prepare

    cat = get_catalog()
    scene = scene_from_dict(doc)
    grid = free_space_grid(scene, cat)
    return scene, grid, attach_free_space(prepare(scene, cat, "Coke", "ihs"), grid)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_a_generated_building_has_a_reachable_view_of_the_box(seed: int) -> None:
    """The generator's buildings are searchable: the box on the table is seen from a pose the
    navigator reaches from the start, in a fresh viewpoint bin (the check views' poses)."""
    from srp_kb.scene.loader import resolve_placements

    doc = two_room_building(seed)
    scene = resolve_placements(scene_from_dict(doc), np.random.default_rng(seed))
    _, grid, setup = _setup(doc)
    box = scene.object("box")
    start = tuple(doc["robot"]["pose"][:2])
    assert grid.free(*start) or grid.nearest_free(*start, 0.6) is not None
    got = fresh_view_pose(setup.map, start, (box.pose[0], box.pose[1]), set(), 2.2, math.radians(60))
    assert got is not None
    (x, y), yaw = got
    assert bool(reachable_now(setup.map, start, torch.tensor([[x, y]]))[0])
    d = math.hypot(box.pose[0] - x, box.pose[1] - y)
    assert 0.4 <= d <= 2.2
    assert abs((math.atan2(box.pose[1] - y, box.pose[0] - x) - yaw + math.pi) % (2 * math.pi) - math.pi) < 1e-4
    # a second check from a bin not yet looked from: another bin
    b0 = viewpoint_bin(math.atan2(y - box.pose[1], x - box.pose[0]), d)
    again = fresh_view_pose(setup.map, start, (box.pose[0], box.pose[1]), {b0}, 2.2, math.radians(60))
    if again is not None:
        (x2, y2), _ = again
        b1 = viewpoint_bin(math.atan2(y2 - box.pose[1], x2 - box.pose[0]), math.hypot(box.pose[0] - x2, box.pose[1] - y2))
        assert b1 != b0


def _obs(cam: tuple[float, float], labels_at: list[tuple[str, tuple[float, float]]]) -> SlimObservation:
    dets = []
    for cls, (px, py) in labels_at:
        b = math.atan2(py - cam[1], px - cam[0])
        dets.append(SeenDetection(cls, b - 0.02, b + 0.02, math.hypot(px - cam[0], py - cam[1])))
    return SlimObservation(cam, 0.0, math.radians(60), tuple(dets))


@settings(max_examples=60, deadline=None)
@given(px=st.floats(-3, 3), py=st.floats(-3, 3), bearings=st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=6),
       dists=st.lists(st.floats(0.5, 2.3), min_size=6, max_size=6),
       labels=st.lists(st.sampled_from(["Coke", "Sprite", "Pringles", "Cup"]), min_size=6, max_size=6))
def test_a_find_needs_two_viewpoint_bins_and_a_majority(px: float, py: float, bearings: list[float],
                                                         dists: list[float], labels: list[str]) -> None:
    """Confirmation from the robot's own views: never from one viewpoint bin, never while the
    look-alike bins are as many as the target bins (one object per frame), always once two
    sure bins called it the target and none a look-alike."""
    s = Sightings("Coke", {"Sprite", "Pringles"})
    bins_t: set[tuple[int, int]] = set()
    bins_a: set[tuple[int, int]] = set()
    per_bin: dict[tuple[int, int], list[int]] = {}
    got = None
    for b, d, lab in zip(bearings, dists, labels, strict=False):
        cam = (px + d * math.cos(b), py + d * math.sin(b))
        now = s.add(_obs(cam, [(lab, (px, py))]))
        code = int(bin_codes(torch.tensor([b]), torch.tensor([d]), 8.0, 0.12)[0])
        if code >= 0 and lab in ("Coke", "Sprite", "Pringles"):
            vb = (code // 1000, code % 1000)
            per_bin.setdefault(vb, [0, 0])[0 if lab == "Coke" else 1] += 1
        if now is not None and got is None:   # the votes as they stood when it confirmed (the search stops there)
            got = now
            pro = sum(1 for t, a in per_bin.values() if t > a)
            con = sum(1 for t, a in per_bin.values() if a > t)
            assert pro >= 2 and pro > con, (per_bin, got)
    if got is not None:
        assert math.hypot(got.x - px, got.y - py) < 0.5
    del bins_t, bins_a


def test_one_bin_never_confirms_and_two_clean_bins_do() -> None:
    s = Sightings("Coke", {"Sprite"})
    p = (1.0, 1.0)
    for k in range(6):  # many frames, one viewpoint bin (sector 0, band 0)
        cam = (p[0] + 1.0 * math.cos(0.3 + 0.01 * k), p[1] + 1.0 * math.sin(0.3 + 0.01 * k))
        assert s.add(_obs(cam, [("Coke", p)])) is None
    cam = (p[0] + 1.0 * math.cos(1.55), p[1] + 1.0 * math.sin(1.55))  # sector 1
    got = s.add(_obs(cam, [("Coke", p)]))
    assert got is not None and got.views == 2
    # a lone look-alike: two target bins against two look-alike bins is no find
    s = Sightings("Coke", {"Sprite"})
    for b, lab in ((0.5, "Sprite"), (1.5, "Sprite"), (2.6, "Coke"), (3.6, "Coke")):
        cam = (p[0] + math.cos(b), p[1] + math.sin(b))
        assert s.add(_obs(cam, [(lab, p)])) is None
    # ... unless a frame shows two objects there (a sprite beside the coke in one box)
    cam = (p[0] + math.cos(4.6), p[1] + math.sin(4.6))
    assert s.add(_obs(cam, [("Sprite", (p[0] + 0.1, p[1])), ("Coke", p)])) is not None


def test_the_search_never_reads_the_truth_to_decide_found() -> None:
    """A world whose only coke-labelled object is a sprite: the robot may call it found (its
    evidence says so), the scorer says it is not correct; no Coke, no truth in the loop."""
    from srp_kb.tasks.search import find

    doc = two_room_building(7)
    doc["objects"] = [o for o in doc["objects"] if o["id"] != "coke"] + [{"id": "sprite", "class": "Sprite"}]
    doc["placements"] = {"sprite": [{"p": 1.0, "in": "box"}]}
    res = find(None, scene_from_dict(doc), "coke", "ihs", "unknown", seed=1, env="geometric", budget_s=40)
    assert res.correct is False and res.spl == 0.0
    assert (res.stop == "found") == res.found
    if res.found:
        assert res.object_id is None and res.position is not None  # no coke listed: no id to name


@pytest.mark.slow
def test_unseen_generated_buildings_found_in_nine_of_ten_seeds() -> None:
    """Issue 14: a building that is not shipped, on the pybullet Fetch: found (and right, by
    the scorer) in at least 9 of 10 seeds, each seed its own random layout."""
    from srp_kb.tasks.search import find

    ok = [find(None, scene_from_dict(two_room_building(s)), "coke", "ihs", "unknown", seed=s, env="sim").success
          for s in range(10)]
    assert sum(ok) >= 9, ok


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), split=st.booleans())
def test_the_room_prior_gives_each_room_class_its_affinity_whatever_its_number_of_rooms(seed: int,
                                                                                        split: bool) -> None:
    """Without memories the target's room prior follows the ontology's In(cls, room class):
    a class's total mass is (F_CS / max)^2 of the others' scale, shared by its rooms by area,
    so a building with two rooms of one class does not double that class."""
    from srp_kb.tasks.search_setup import build_map, room_prior

    cat = get_catalog()
    doc = two_room_building(seed)
    if split:  # both rooms of one class
        doc["rooms"][1]["class"] = doc["rooms"][0]["class"]
    smap = build_map(scene_from_dict(doc), cat)
    w = room_prior(cat, "Coke", smap, True)
    area = torch.bincount(smap.room[smap.room >= 0].reshape(-1), minlength=2).float()
    cs = torch.tensor([cat.commonsense("Coke", "In", r.cls) for r in smap.rooms])
    if split or float(cs.max() - cs.min()) < 1e-9:
        assert torch.allclose(w / w.sum(), area / area.sum(), atol=1e-5)
    else:
        want = (cs / cs.max()).clamp_min(0.05) ** 2
        assert torch.allclose(w / w.sum(), want / want.sum(), atol=1e-5)

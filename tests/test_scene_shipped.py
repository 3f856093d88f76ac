"""The shipped scenes: they load, goals hold their intended relations, starts can reach them."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import pytest
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

from srp_kb.paths import scenes_dir
from srp_kb.scene import get_catalog, load_scene, scene_graph
from srp_kb.scene.geometry import footprint

TABLETOP = sorted((scenes_dir() / "tabletop").glob("*.yaml"))
GOALS = sorted(p.stem[len("goal_"):] for p in TABLETOP if p.stem.startswith("goal_"))
SHOULDER = (0.03, 0.0)
REACH = 0.76


def test_five_goals_with_two_starts_each() -> None:
    assert len(GOALS) == 5
    names = {p.stem for p in TABLETOP}
    for goal in GOALS:
        assert {f"start_{goal}_a", f"start_{goal}_b"} <= names
    assert len(TABLETOP) == 15


@pytest.mark.parametrize("path", TABLETOP, ids=[p.stem for p in TABLETOP])
def test_tabletop_scene(path: Path) -> None:
    cat = get_catalog()
    scene = load_scene(path)
    assert scene.kind == "tabletop" and scene.robot == (0.0, 0.0, 0.0)
    classes = [o.cls for o in scene.objects]
    assert 4 <= len(classes) <= 6 and "Tray" in classes and "Table" in classes
    table = scene.object("table")
    assert 0.85 <= math.hypot(*table.pose[:2]) <= 0.95
    g = scene_graph(scene)
    assert g.holds("on", "tray", "table") and g.supporter["table"] is None
    for o in scene.objects:
        info = cat.get(o.cls)
        if info.graspable:
            d = math.hypot(o.pose[0] - SHOULDER[0], o.pose[1] - SHOULDER[1])
            assert d <= REACH, f"{o.id} is {d:.2f} m from the shoulder"
        assert g.supporter[o.id] is not None or o.id == "table"


@pytest.mark.parametrize("goal", GOALS)
def test_starts_match_their_goal(goal: str) -> None:
    cat = get_catalog()
    g_scene = load_scene(scenes_dir() / "tabletop" / f"goal_{goal}.yaml")
    g_graph = scene_graph(g_scene)
    movable = [o.cls for o in g_scene.objects if cat.get(o.cls).graspable]
    assert 2 <= len(movable) <= 4
    for side in "ab":
        s_scene = load_scene(scenes_dir() / "tabletop" / f"start_{goal}_{side}.yaml")
        assert Counter(o.cls for o in s_scene.objects) == Counter(o.cls for o in g_scene.objects)
        # the fixed things stay: the table and the tray do not move
        for fixed in ("table", "tray"):
            assert s_scene.object(fixed).pose == pytest.approx(g_scene.object(fixed).pose)
        s_graph = scene_graph(s_scene)
        assert set(s_graph.relations) != set(g_graph.relations)
        # reachable by pick/place: every goal relation is between objects that exist, its
        # supporters are not moved by the robot or are movable classes
        for rel, a, b in g_graph.relations:
            assert cat.get(g_scene.object(a).cls).graspable or rel == "near" or a == "tray"
            assert b in s_scene.ids()


GOAL_RELATIONS = {
    "breakfast": [("on", "plate", "tray"), ("on", "cup", "plate"), ("on", "bowl", "tray"),
                  ("in", "spoon", "bowl"), ("near", "bowl", "plate")],
    "coffee": [("on", "plate", "tray"), ("on", "mug", "plate"), ("on", "spoon", "tray"),
               ("near", "plate", "spoon")],
    "snack": [("on", "coke", "tray"), ("on", "sprite", "tray"), ("on", "pringles", "tray"),
              ("near", "coke", "sprite")],
    "dinner": [("on", "plate", "tray"), ("on", "fork", "tray"), ("on", "knife", "tray"),
               ("near", "fork", "plate"), ("near", "knife", "plate")],
    "cereal": [("on", "bowl", "tray"), ("in", "spoon", "bowl"), ("on", "milk", "tray"),
               ("on", "cereal", "tray"), ("near", "bowl", "milk")],
}


@pytest.mark.parametrize("goal", sorted(GOAL_RELATIONS))
def test_goal_relations(goal: str) -> None:
    g = scene_graph(load_scene(scenes_dir() / "tabletop" / f"goal_{goal}.yaml"))
    for rel in GOAL_RELATIONS[goal]:
        assert rel in g.relations, rel
    assert not g.holds("near", "coke", "pringles") if goal == "snack" else True
    assert not g.holds("near", "fork", "knife") if goal == "dinner" else True


def _free_space(scene) -> Polygon:
    """Where the centre of a 0.6 m wide robot fits: rooms minus walls and furniture, inflated."""
    rooms = unary_union([Polygon(r.polygon) for r in scene.rooms])
    walls = [LineString([w.start, w.end]).buffer(0.05 + 0.30, cap_style="flat") for w in scene.walls]
    furniture = [footprint(o.pose, o.size).buffer(0.30) for o in scene.objects
                 if get_catalog().get(o.cls).is_landmark]
    return rooms.buffer(-0.30).difference(unary_union(walls + furniture))


def _component(free, point):
    parts = getattr(free, "geoms", [free])
    for part in parts:
        if part.covers(point):
            return part
    return None


@pytest.mark.parametrize("name", ["apartment", "lounge"])
def test_building_rooms_are_connected_by_doors(name: str) -> None:
    scene = load_scene(scenes_dir() / "building" / f"{name}.yaml")
    free = _free_space(scene)
    start = Point(scene.robot[0], scene.robot[1])
    home = _component(free, start)
    assert home is not None, "robot start is not in free space"
    for room in scene.rooms:
        inner = Polygon(room.polygon).buffer(-0.5)
        assert home.intersection(inner).area > 0.5 * inner.area, room.id


def test_apartment() -> None:
    cat = get_catalog()
    scene = load_scene(scenes_dir() / "building" / "apartment.yaml")
    xs = [p[0] for r in scene.rooms for p in r.polygon]
    ys = [p[1] for r in scene.rooms for p in r.polygon]
    assert (max(xs) - min(xs), max(ys) - min(ys)) == (10, 11)
    assert len(scene.rooms) == 4
    landmarks = [o for o in scene.objects if cat.get(o.cls).is_landmark]
    assert len(landmarks) == 6
    for target in ("coffee_machine", "laptop", "cup"):
        entries = scene.placements[target]
        assert [e.p for e in entries] == [0.5, 0.5]
        assert len({e.relation for e in entries}) == 2
    g = scene_graph(scene)
    assert set(g.rooms) == set(scene.ids())
    assert all(g.supporter[o.id] == "floor" for o in landmarks)


def test_lounge() -> None:
    scene = load_scene(scenes_dir() / "building" / "lounge.yaml")
    by_id = {r.id: Polygon(r.polygon) for r in scene.rooms}
    lr, cr1, cr2 = by_id["lr"].centroid, by_id["cr1"].centroid, by_id["cr2"].centroid
    mid = Point((cr1.x + cr2.x) / 2, (cr1.y + cr2.y) / 2)
    assert lr.distance(mid) == pytest.approx(27.0, abs=1.0)
    assert by_id["cr1"].touches(by_id["cr2"])  # side by side
    g = scene_graph(scene)
    assert g.holds("in", "pringles", "cabinet") and g.holds("on", "popcorn", "table")
    assert g.holds("on", "box_table", "table") and g.holds("on", "box_counter", "counter")
    assert g.holds("near", "counter", "sink")
    assert g.rooms["counter_cr1"] == "cr1" and g.rooms["counter_cr2"] == "cr2"
    p = {k: {e.relation: e.p for e in v} for k, v in scene.placements.items()}
    assert p["coke"][("in", "box_table")] > p["coke"][("in", "box_counter")] > p["coke"][("on", "counter")]
    assert p["dvd"] == {("on", "counter_cr1"): 0.5, ("on", "counter_cr2"): 0.5}
    assert p["tv_remote"][("on", "table")] > 0.5


def test_graph_json_matches_the_contract(cli) -> None:
    res = cli("graph", scenes_dir() / "building" / "lounge.yaml", "--json")
    assert res.code == 0, res.err
    data = res.json()
    assert set(data) == {"scene", "objects", "relations", "clear", "rooms"}
    assert data["scene"] == "lounge"
    assert all(set(o) == {"id", "class", "pose"} and len(o["pose"]) == 6 for o in data["objects"])
    assert ["in", "pringles", "cabinet"] in data["relations"]
    assert data["rooms"]["pringles"] == "lr"
    runs = [cli("graph", scenes_dir() / "building" / "lounge.yaml", "--sample", "--seed", str(k),
                "--json").json() for k in range(6)]
    assert len({str(r["objects"]) for r in runs}) > 1  # the hidden placements are drawn
    assert runs[0] == cli("graph", scenes_dir() / "building" / "lounge.yaml", "--sample",
                          "--seed", "0", "--json").json()
    res = cli("graph", scenes_dir() / "tabletop" / "goal_breakfast.yaml")
    assert res.code == 0 and "spoon" in res.out and "in(spoon, bowl)" in res.out



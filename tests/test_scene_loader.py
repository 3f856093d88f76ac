"""Scene files: every bad input of CONTRACT section 1 is refused (exit 2, one clear line)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.errors import SceneError
from srp_kb.scene import get_catalog, load_scene, resolve_placements, scene_graph
from srp_kb.scene.loader import scene_from_dict

HEAD = "srp_scene: 1\nname: bad\nkind: tabletop\n"
TABLE = "  - {id: table, class: Table, pose: [0.9, 0, 0, 0, 0, 0]}\n"
BUILDING = """srp_scene: 1
name: bad
kind: building
rooms:
  - {id: kitchen, class: Kitchen, polygon: [[0, 0], [5, 0], [5, 5], [0, 5]]}
objects:
  - {id: counter, class: Counter, pose: [2, 0.5, 0, 0, 0, 0]}
  - {id: table, class: Table, pose: [2, 3, 0, 0, 0, 0]}
  - {id: coke, class: Coke}
"""

# (name, file text, fragments the error must contain; None = the object is not named)
BAD = [
    ("bad_yaml", HEAD + "objects: [ {id: table, class: Table\n", ["bad YAML"]),
    ("not_mapping", "- 1\n- 2\n", ["must be a YAML mapping"]),
    ("no_version", "name: bad\nkind: tabletop\nobjects:\n" + TABLE, ["missing 'srp_scene'"]),
    ("bad_version", "srp_scene: 7\nname: bad\nkind: tabletop\nobjects:\n" + TABLE,
     ["unsupported srp_scene version 7"]),
    ("no_name", "srp_scene: 1\nkind: tabletop\nobjects:\n" + TABLE, ["missing 'name'"]),
    ("no_kind", "srp_scene: 1\nname: bad\nobjects:\n" + TABLE, ["missing 'kind'"]),
    ("bad_kind", "srp_scene: 1\nname: bad\nkind: tabletopp\nobjects:\n" + TABLE,
     ["unknown kind 'tabletopp'", "did you mean 'tabletop'"]),
    ("no_objects", HEAD, ["missing 'objects'"]),
    ("empty_objects", HEAD + "objects: []\n", ["non-empty list"]),
    ("unknown_key", HEAD + "objets: []\nobjects:\n" + TABLE, ["unknown key 'objets'",
                                                             "did you mean 'objects'"]),
    ("bad_id", HEAD + "objects:\n  - {id: Table-1, class: Table, pose: [0.9, 0, 0, 0, 0, 0]}\n",
     ["bad id 'Table-1'"]),
    ("duplicate_id", HEAD + "objects:\n" + TABLE + TABLE, ["object 'table'", "duplicate id"]),
    ("unknown_class", HEAD + "objects:\n" + TABLE + "  - {id: coke, class: Cokee, on: table}\n",
     ["object 'coke'", "unknown class 'Cokee'", "did you mean 'Coke'"]),
    ("missing_class", HEAD + "objects:\n  - {id: coke, on: table}\n", ["object 'coke'",
                                                                      "missing 'class'"]),
    ("nan", HEAD + "objects:\n  - {id: table, class: Table, pose: [.nan, 0, 0, 0, 0, 0]}\n",
     ["object 'table'", "NaN or infinite"]),
    ("inf", HEAD + "objects:\n" + TABLE + "  - {id: cup, class: Cup, on: table, at: [.inf, 0]}\n",
     ["object 'cup'", "NaN or infinite"]),
    ("short_pose", HEAD + "objects:\n  - {id: table, class: Table, pose: [0.9, 0, 0]}\n",
     ["object 'table'", "'pose' must have 6 numbers, got 3"]),
    ("bad_size", HEAD + "objects:\n" + TABLE + "  - {id: cup, class: Cup, on: table, size: [0.1, 0.1]}\n",
     ["object 'cup'", "'size' must have 3 numbers"]),
    ("pose_and_on", HEAD + "objects:\n" + TABLE
     + "  - {id: cup, class: Cup, on: table, pose: [0.9, 0, 0.74, 0, 0, 0]}\n",
     ["object 'cup'", "both 'pose' and 'on'/'in'"]),
    ("no_placement", HEAD + "objects:\n" + TABLE + "  - {id: cup, class: Cup}\n",
     ["object 'cup'", "needs a 'pose'"]),
    ("missing_supporter", HEAD + "objects:\n" + TABLE + "  - {id: cup, class: Cup, on: tabel}\n",
     ["object 'cup'", "supporter 'tabel'", "did you mean 'table'"]),
    ("in_not_container", HEAD + "objects:\n" + TABLE + "  - {id: cup, class: Cup, in: table}\n",
     ["object 'cup'", "needs a container", "use 'on: table'"]),
    ("on_container", HEAD + "objects:\n" + TABLE + "  - {id: box, class: Box, on: table}\n"
     "  - {id: cup, class: Cup, on: box}\n", ["object 'cup'", "names a container", "use 'in: box'"]),
    ("cycle", HEAD + "objects:\n" + TABLE + "  - {id: plate, class: Plate, on: cup}\n"
     "  - {id: cup, class: Cup, on: plate}\n", ["placement cycle", "cup -> plate -> cup"]),
    ("interpenetration", HEAD + "objects:\n" + TABLE
     + "  - {id: cup, class: Cup, pose: [0.9, 0, 0.74, 0, 0, 0]}\n"
     "  - {id: mug, class: Coke, pose: [0.93, 0, 0.74, 0, 0, 0]}\n",
     ["'cup' and 'mug' interpenetrate"]),
    ("does_not_fit", HEAD + "objects:\n" + TABLE + "  - {id: bowl, class: Bowl, on: table}\n"
     "  - {id: coke, class: Coke, in: bowl}\n  - {id: laptop, class: Laptop, in: bowl}\n",
     ["object 'laptop'", "does not fit in 'bowl'"]),
    ("rooms_in_tabletop", HEAD + "rooms: []\nobjects:\n" + TABLE, ["only for building scenes"]),
    ("placements_sum", BUILDING + "placements:\n  coke:\n    - {p: 0.5, on: counter}\n"
     "    - {p: 0.2, on: table}\n", ["placements of 'coke'", "sum to 0.7, not 1"]),
    ("placements_missing_object", BUILDING + "placements:\n  coke:\n    - {p: 1.0, on: counter}\n"
     "  cokee:\n    - {p: 1.0, on: table}\n", ["placements of 'cokee'", "does not exist",
                                               "did you mean 'coke'"]),
    ("placements_missing_supporter", BUILDING + "placements:\n  coke:\n    - {p: 1.0, on: countr}\n",
     ["placements of 'coke'", "supporter 'countr'"]),
    ("room_self_intersecting", BUILDING.replace("[[0, 0], [5, 0], [5, 5], [0, 5]]",
                                                "[[0, 0], [5, 5], [5, 0], [0, 5]]")
     + "placements:\n  coke:\n    - {p: 1.0, on: counter}\n", ["room 'kitchen'", "not a simple polygon"]),
    ("room_clockwise", BUILDING.replace("[[0, 0], [5, 0], [5, 5], [0, 5]]",
                                        "[[0, 0], [0, 5], [5, 5], [5, 0]]")
     + "placements:\n  coke:\n    - {p: 1.0, on: counter}\n", ["room 'kitchen'", "counter-clockwise"]),
    ("room_bad_class", BUILDING.replace("class: Kitchen", "class: Kitchn")
     + "placements:\n  coke:\n    - {p: 1.0, on: counter}\n", ["room 'kitchen'", "did you mean 'Kitchen'"]),
    ("robot_bad", HEAD + "robot: {pose: [0, 0]}\nobjects:\n" + TABLE, ["robot", "3 numbers"]),
]


@pytest.mark.parametrize("name,text,fragments", BAD, ids=[b[0] for b in BAD])
def test_bad_scene_refused(cli, tmp_path: Path, name: str, text: str, fragments: list[str]) -> None:
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    res = cli("graph", path, "--json")
    assert res.code == 2, res.out + res.err
    assert json.loads(res.out)["exit_code"] == 2     # with --json the error is on stdout too
    assert "Traceback" not in res.err
    lines = [ln for ln in res.err.splitlines() if ln.strip()]
    assert lines and all(ln.startswith("error:") for ln in lines), res.err
    assert str(path) in res.err  # names the file
    for fragment in fragments:
        assert fragment in res.err, (fragment, res.err)


def test_missing_file(cli, tmp_path: Path) -> None:
    res = cli("graph", tmp_path / "nope.yaml")
    assert res.code == 2 and "no such scene file" in res.err and "Traceback" not in res.err


def test_all_problems_reported_at_once(tmp_path: Path) -> None:
    path = tmp_path / "many.yaml"
    path.write_text(HEAD + "objects:\n" + TABLE + "  - {id: a, class: Cokee, on: table}\n"
                    "  - {id: b, class: Cup, on: nowhere}\n  - {id: C, class: Cup, on: table}\n")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert len(info.value.lines) == 3
    assert all(str(path) in line for line in info.value.lines)


def test_yaml_12_keeps_on_a_string(tmp_path: Path) -> None:
    path = tmp_path / "ok.yaml"
    path.write_text(HEAD + "objects:\n" + TABLE + "  - id: cup\n    class: Cup\n    on: table\n"
                    "  - {id: coke, class: Coke, on: table, at: [0.3, 0.1]}\n")
    scene = load_scene(path)
    assert scene.object("cup").on == "table"
    cup, coke = scene.object("cup"), scene.object("coke")
    assert cup.pose[:3] == pytest.approx((0.9, 0.0, 0.74))
    assert coke.pose[:3] == pytest.approx((1.2, 0.1, 0.74))
    assert scene_graph(scene).holds("on", "cup", "table")


def test_spots_without_at_are_distinct_and_deterministic(tmp_path: Path) -> None:
    path = tmp_path / "spots.yaml"
    body = "".join(f"  - {{id: c{i}, class: Coke, on: table}}\n" for i in range(6))
    path.write_text(HEAD + "objects:\n" + TABLE + body)
    a, b = load_scene(path), load_scene(path)
    assert [o.pose for o in a.objects] == [o.pose for o in b.objects]
    xy = {tuple(round(v, 6) for v in o.pose[:2]) for o in a.objects[1:]}
    assert len(xy) == 6
    assert a.object("c0").pose[:2] == pytest.approx((0.9, 0.0))  # the first takes the centre


def test_containers_are_hollow_and_resting_is_not_interpenetration(tmp_path: Path) -> None:
    path = tmp_path / "hollow.yaml"
    path.write_text(HEAD + "objects:\n" + TABLE
                    + "  - {id: box, class: Box, on: table}\n  - {id: coke, class: Coke, in: box}\n"
                    "  - {id: sprite, class: Sprite, in: box}\n"
                    "  - {id: bowl, class: Bowl, pose: [0.6, 0.2, 0.74, 0, 0, 0]}\n"
                    "  - {id: spoon, class: Spoon, pose: [0.6, 0.2, 0.744, 0, 0, 0.3]}\n")
    g = scene_graph(load_scene(path))
    assert g.holds("in", "coke", "box") and g.holds("in", "sprite", "box")
    assert g.holds("in", "spoon", "bowl") and g.holds("near", "coke", "sprite")


def test_resolve_placements_is_seeded_and_follows_p() -> None:
    from srp_kb.paths import scenes_dir

    scene = load_scene(scenes_dir() / "building" / "lounge.yaml")
    one = resolve_placements(scene, np.random.default_rng(5))
    two = resolve_placements(scene, np.random.default_rng(5))
    assert [o.pose for o in one.objects] == [o.pose for o in two.objects]
    counts: dict[str, int] = {}
    for seed in range(120):
        g = scene_graph(resolve_placements(scene, np.random.default_rng(seed)))
        where = g.supporter["coke"]
        counts[where] = counts.get(where, 0) + 1
        assert g.supporter["pringles"] == "cabinet" and g.supporter["popcorn"] == "table"
        assert g.supporter["dvd"] in ("counter_cr1", "counter_cr2")
    # p = 0.5 box_table, 0.1 table, 0.3 box_counter, 0.1 counter; 120 draws, 4 sigma bounds
    assert 38 <= counts.get("box_table", 0) <= 82
    assert 16 <= counts.get("box_counter", 0) <= 56
    assert 4 <= counts.get("table", 0) + counts.get("counter", 0) <= 44


VALID = {
    "srp_scene": 1, "name": "fuzz", "kind": "building",
    "rooms": [{"id": "k", "class": "Kitchen", "polygon": [[0, 0], [5, 0], [5, 5], [0, 5]]}],
    "walls": [{"from": [0, 0], "to": [5, 0]}],
    "robot": {"pose": [1, 1, 0]},
    "objects": [{"id": "table", "class": "Table", "pose": [2, 2, 0, 0, 0, 0]},
                {"id": "box", "class": "Box", "on": "table", "at": [0.2, 0.1]},
                {"id": "coke", "class": "Coke"}],
    "placements": {"coke": [{"p": 0.5, "in": "box"}, {"p": 0.5, "on": "table"}]},
}
JUNK = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True),
                 st.text(max_size=6), st.lists(st.floats(-2, 2), max_size=7),
                 st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_mutated_scenes_fail_cleanly(data) -> None:
    import copy

    doc = copy.deepcopy(VALID)
    paths = [p for p in _paths(doc) if p]
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        node = doc
        try:
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = data.draw(JUNK)
        except (KeyError, IndexError, TypeError):
            continue
    try:
        scene = scene_from_dict(doc, "fuzz.yaml")
    except SceneError as exc:
        assert exc.lines and all(line.startswith("fuzz.yaml") for line in exc.lines)
    else:
        scene_graph(scene)


PLACEABLE = ["Tray", "Plate", "Cup", "Mug", "Bowl", "Box", "Coke", "Spoon", "Fork", "Laptop",
             "DVD", "Cereal", "Basket", "TVRemote"]


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_relational_placement_agrees_with_the_scene_graph(data) -> None:
    """Whatever ``on:``/``in:`` a file asks for and the loader accepts, the graph says back."""
    cat = get_catalog()
    objects = [{"id": "table", "class": "Table",
                "pose": [0.9, 0.0, 0.0, 0.0, 0.0, data.draw(st.floats(-3.2, 3.2))]}]
    for i in range(data.draw(st.integers(1, 6))):
        cls = data.draw(st.sampled_from(PLACEABLE))
        parent = data.draw(st.sampled_from(objects))
        rel = "in" if cat.is_container(parent["class"]) and data.draw(st.booleans()) else "on"
        obj = {"id": f"o{i}", "class": cls, rel: parent["id"]}
        if data.draw(st.booleans()):
            half = [s / 2 for s in cat.get(parent["class"]).size[:2]]
            obj["at"] = [data.draw(st.floats(-half[0], half[0])), data.draw(st.floats(-half[1], half[1]))]
        objects.append(obj)
    doc = {"srp_scene": 1, "name": "placed", "kind": "tabletop", "objects": objects}
    try:
        scene = scene_from_dict(doc, "placed.yaml")
    except SceneError as exc:
        assert all(line.startswith("placed.yaml") for line in exc.lines)
        return
    g = scene_graph(scene)
    for obj in objects[1:]:
        rel, target = ("in", obj["in"]) if "in" in obj else ("on", obj["on"])
        assert g.supporter[obj["id"]] == target, (obj, g.relations)
        assert g.holds(rel, obj["id"], target)
        # geometry, independently of the graph: bottom on the top / inner floor, same yaw
        placed, support = scene.object(obj["id"]), scene.object(target)
        area = cat.support_area(support.cls, support.size, rel)
        assert placed.pose[2] == pytest.approx(support.pose[2] + area.height, abs=1e-9)
        assert placed.pose[5] == pytest.approx(support.pose[5])
        if "at" in obj:
            c, s_ = math.cos(support.pose[5]), math.sin(support.pose[5])
            u, v = obj["at"]
            assert placed.pose[0] == pytest.approx(support.pose[0] + c * u - s_ * v, abs=1e-9)
            assert placed.pose[1] == pytest.approx(support.pose[1] + s_ * u + c * v, abs=1e-9)

"""``srp map``: a smoke run on a small building scene, and bad input."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SCENE = """\
srp_scene: 1
name: den
kind: building
rooms:
  - {id: den, class: LivingRoom, polygon: [[0, 0], [5, 0], [5, 4], [0, 4]]}
walls:
  - {from: [0, 0], to: [5, 0]}
  - {from: [5, 0], to: [5, 4]}
  - {from: [5, 4], to: [0, 4]}
  - {from: [0, 4], to: [0, 0]}
robot: {pose: [1.0, 1.0, 0.0]}
objects:
  - {id: table, class: Table, pose: [3.0, 2.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: cereal, class: Cereal, on: table, at: [-0.2, 0.1]}
  - {id: bowl, class: Bowl, on: table, at: [0.25, -0.1]}
placements:
  bowl:
    - {p: 0.5, on: table, at: [0.25, -0.1]}
    - {p: 0.5, on: table, at: [-0.3, -0.2]}
"""


@pytest.fixture
def den(tmp_path: Path) -> Path:
    path = tmp_path / "den.yaml"
    text = SCENE
    try:  # the room class must be one of the ontology's; fall back to any room class
        from srp_kb.scene.catalog import get_catalog

        rooms = get_catalog().room_classes
        if "LivingRoom" not in rooms and rooms:
            text = text.replace("LivingRoom", rooms[0])
    except Exception:
        pass
    path.write_text(text)
    return path


def test_map_smoke_json_and_kb(cli, den: Path) -> None:
    res = cli("map", "--world", den, "--visits", "1", "--json", "--seed", "3")
    assert res.code == 0, res.err
    out = res.json()
    assert set(out) == {"objects", "relations_recorded", "frames", "fps"}
    assert out["frames"] > 0 and out["fps"] > 0
    classes = {o["class"] for o in out["objects"]}
    assert "Table" in classes
    for o in out["objects"]:
        assert set(o) == {"id", "class", "class_belief", "pose"} and len(o["pose"]) == 6
        assert abs(sum(o["class_belief"].values()) - 1) < 0.05
    table = next(o for o in out["objects"] if o["class"] == "Table")
    assert table["id"] == "table"
    assert abs(table["pose"][0] - 3.0) < 0.5 and abs(table["pose"][1] - 2.0) < 0.5
    # the map and the relations went into the KB
    from srp_kb.kb import KnowledgeBase

    kb = KnowledgeBase.embedded(Path(os.environ["SRP_KB"]))
    try:
        ids = {o.id for o in kb.objects()}
        assert "table" in ids
        if out["relations_recorded"]:
            on = [o["id"] for o in out["objects"] if o["class"] != "Table"]
            assert any(kb.relation_counts(i, "table").get("On", 0) for i in on)
    finally:
        kb.close()


def test_map_bad_input(cli, den: Path, tmp_path: Path) -> None:
    res = cli("map", "--json")
    assert res.code == 2 and "error:" in res.err and "--world" in res.err
    res = cli("map", "--world", den, "--visits", "0")
    assert res.code == 2 and "visits" in res.err
    res = cli("map", "--world", tmp_path / "nowhere.yaml")
    assert res.code == 2 and "error:" in res.err
    assert "Traceback" not in res.err

"""Search (seed 5.5): a seeded find on a small world, `srp find` JSON, bad input, where."""

from __future__ import annotations

from pathlib import Path

import pytest

SMALL = """srp_scene: 1
name: two_rooms
kind: building
rooms:
  - {id: kitchen, class: Kitchen, polygon: [[0, 0], [4, 0], [4, 4], [0, 4]]}
  - {id: living_room, class: LivingRoom, polygon: [[4, 0], [8, 0], [8, 4], [4, 4]]}
walls:
  - {from: [0, 0], to: [8, 0]}
  - {from: [8, 0], to: [8, 4]}
  - {from: [8, 4], to: [0, 4]}
  - {from: [0, 4], to: [0, 0]}
  - {from: [4, 0], to: [4, 1.4]}
  - {from: [4, 2.8], to: [4, 4]}
robot: {pose: [6.0, 2.0, 3.1415927]}
objects:
  - {id: table, class: Table, pose: [2.0, 2.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: sofa, class: Sofa, pose: [6.5, 3.4, 0.0, 0.0, 0.0, 3.1415927]}
  - {id: cup, class: Cup}
placements:
  cup:
    - {p: 0.7, on: table}
    - {p: 0.3, on: sofa}
"""


@pytest.fixture
def small_world(tmp_path: Path) -> Path:
    path = tmp_path / "two_rooms.yaml"
    path.write_text(SMALL)
    return path


def test_seeded_find_succeeds_and_repeats(small_world: Path) -> None:
    from srp_kb.scene import load_scene
    from srp_kb.tasks.search import find

    scene = load_scene(small_world)
    a = find(None, scene, "cup", "ihs", "unknown", seed=3, env="geometric", budget_s=120)
    b = find(None, scene, "cup", "ihs", "unknown", seed=3, env="geometric", budget_s=120)
    assert a.found and a.object_id == "cup"
    assert 0 < a.search_time_s <= 120 and a.views >= 1 and 0 < a.spl <= 1
    assert (a.views, a.search_time_s, a.path_m) == (b.views, b.search_time_s, b.path_m)
    assert max(a.select_ms) < 1000


def test_find_in_pybullet_with_a_tiny_budget(small_world: Path) -> None:
    from srp_kb.scene import load_scene
    from srp_kb.tasks.search import find

    res = find(None, load_scene(small_world), "Cup", "ids", "known-dynamic", seed=1, env="sim", budget_s=60)
    assert res.found and res.object_id == "cup"
    assert res.search_time_s <= 60 and res.path_m > 0


def test_cli_find_json(cli, small_world: Path) -> None:
    res = cli("find", "cup", "--world", str(small_world), "--env", "geometric", "--seed", "3", "--json")
    assert res.code == 0, res.err
    out = res.json()
    for key in ("target", "found", "object_id", "views", "search_time_s", "path_m", "strategy", "prior", "seed", "spl",
                "stop"):
        assert key in out
    assert out["target"] == "Cup" and out["found"] is True and out["object_id"] == "cup"
    assert out["strategy"] == "ihs" and out["prior"] == "unknown" and out["seed"] == 3 and out["stop"] == "found"


def test_cli_find_unknown_object_and_strategy(cli, small_world: Path) -> None:
    res = cli("find", "cupp", "--world", str(small_world), "--env", "geometric")
    assert res.code == 2
    assert "error:" in res.err and "did you mean" in res.err and "cup" in res.err
    res = cli("find", "cup", "--world", str(small_world), "--strategy", "ihz")
    assert res.code == 2 and "ihs" in res.err
    res = cli("find", "cup", "--world", "no_such_world")
    assert res.code == 2 and "error:" in res.err


def test_where_ranks_the_likely_places(small_world: Path) -> None:
    from srp_kb.scene import load_scene
    from srp_kb.tasks.answers import where

    scene = load_scene(small_world)
    answer = where(None, scene, "Cup")
    assert answer.basis == "common sense" and answer.places
    ps = [pl.p for pl in answer.places]
    assert all(0 <= p <= 1 for p in ps) and ps == sorted(ps, reverse=True)
    assert {pl.landmark for pl in answer.places} <= {"table", "sofa"}


def test_memories_follow_the_support_chain() -> None:
    from ruamel.yaml import YAML

    from srp_kb.scene.loader import scene_from_dict
    from srp_kb.tasks.memories import generate_visits, pair_relations

    doc = YAML(typ="safe").load(SMALL)
    doc["objects"].append({"id": "box", "class": "Box", "on": "table"})
    doc["placements"]["cup"] = [{"p": 1.0, "in": "box"}]
    scene = scene_from_dict(doc)
    rel = pair_relations(scene, ["cup"], ["box", "table", "sofa"])
    assert rel == {("cup", "box"): "In", ("cup", "table"): "On", ("cup", "sofa"): "Disjoint"}
    obs = generate_visits(scene, ["cup"], ["box", "table", "sofa"], visits=5, seed=1)
    assert obs and {o.relation for o in obs} <= {"In", "On", "Disjoint", "Proximity"}
    assert len({o.visit for o in obs}) <= 5

"""`srp demo`: the pieces fast, the whole headline run in the slow suite."""

from __future__ import annotations

from pathlib import Path

import pytest

from srp_kb.kb import KnowledgeBase
from srp_kb.paths import scenes_dir
from srp_kb.tasks.demo import WORLD, remember_visits


def test_remember_visits_fills_an_empty_kb_once(tmp_path: Path) -> None:
    kb = KnowledgeBase.embedded(tmp_path / "kb")
    try:
        first = remember_visits(kb, scenes_dir() / WORLD, seed=3)
        assert first["visits"] == 20 and first["observations"] > 100
        assert sum(kb.relation_counts("coke", "box_table").values()) + sum(
            kb.relation_counts("coke", "table").values()) > 0
        again = remember_visits(kb, scenes_dir() / WORLD, seed=3)
        assert again["observations"] == 0
    finally:
        kb.close()


def test_scene_graph_picture(tmp_path: Path) -> None:
    from srp_kb.scene.graph import scene_graph
    from srp_kb.scene.loader import load_scene
    from srp_kb.tasks.pictures import draw_scene_graph

    scene = load_scene(scenes_dir() / "tabletop/goal_breakfast.yaml")
    out = draw_scene_graph(scene_graph(scene), {o.id: o.cls for o in scene.objects}, tmp_path / "g.png", "goal")
    assert out.stat().st_size > 10_000


@pytest.mark.slow
def test_demo_runs_end_to_end(cli, tmp_path: Path) -> None:
    res = cli("demo", "--oracle", "--json")
    out = res.json()
    assert out["teach"]["task"] == "breakfast"
    assert out["do"]["success"] is True
    assert set(out["find"]) >= {"target", "found", "object_id", "views", "search_time_s", "path_m"}
    for picture in out["pictures"]:
        assert Path(picture).is_file()
    assert res.code == (0 if out["find"]["found"] else 1)

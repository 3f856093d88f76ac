"""``srp map`` on a building this project does not ship: two rooms, seven objects, a coke in
a box. Scored against the simulator's ground truth here, in the test, only."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

HOUSE = """\
srp_scene: 1
name: house
kind: building
rooms:
  - {id: kitchen, class: Kitchen, polygon: [[0, 0], [5, 0], [5, 4], [0, 4]]}
  - {id: living, class: LivingRoom, polygon: [[5, 0], [10, 0], [10, 4], [5, 4]]}
walls:
  - {from: [0, 0], to: [10, 0]}
  - {from: [10, 0], to: [10, 4]}
  - {from: [10, 4], to: [0, 4]}
  - {from: [0, 4], to: [0, 0]}
  - {from: [5, 0], to: [5, 1.5]}
  - {from: [5, 2.8], to: [5, 4]}
robot: {pose: [2.5, 2.0, 0.0]}
objects:
  - {id: counter, class: Counter, pose: [2.0, 0.45, 0.0, 0.0, 0.0, 0.0]}
  - {id: box, class: Box, on: counter, at: [-0.4, 0.0]}
  - {id: coke, class: Coke, in: box}
  - {id: cup, class: Cup, on: counter, at: [0.4, 0.05]}
  - {id: table, class: Table, pose: [7.5, 2.2, 0.0, 0.0, 0.0, 0.5]}
  - {id: sprite, class: Sprite, on: table, at: [0.2, 0.1]}
  - {id: sofa, class: Sofa, pose: [7.5, 3.5, 0.0, 0.0, 0.0, 0.0]}
"""


@pytest.mark.slow
def test_map_an_unseen_building(tmp_path: Path) -> None:
    """Every object seen well (>= 30 % of it, 30 pixels, in >= 3 frames) is mapped within
    0.3 m with its class; every mapped object is a real one of its class within 0.3 m; at
    least 3 relation observations go into the KB, among them the box on the counter."""
    from srp_kb.kb import KnowledgeBase
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.detector import Detector
    from srp_kb.tasks.mapping import map_world

    path = tmp_path / "house.yaml"
    path.write_text(HOUSE)
    scene = load_scene(path)
    oracle = Detector(seed=0)
    seen: dict[str, int] = {}
    truth: dict[str, tuple] = {}

    def score(frame, world) -> None:  # ground truth for the scorer only
        for v in oracle.visible(frame, world):
            if v.visible >= 0.3 and v.pixels >= 30:
                seen[v.id] = seen.get(v.id, 0) + 1
        if not truth:
            truth.update({s.id: (s.cls, s.pose) for s in world.object_states()})

    kb = KnowledgeBase.embedded(tmp_path / "kb")
    try:
        res = map_world(kb, scene, seed=0, on_frame=score)
        visible = sorted(k for k, n in seen.items() if n >= 3)
        assert {"counter", "table", "sofa", "cup", "sprite", "box"} <= set(visible)
        for oid in visible:
            cls, pose = truth[oid]
            near = [o for o in res.objects if o.cls == cls and math.dist(o.pose[:3], pose[:3]) <= 0.3]
            assert near, (oid, cls, pose, [(o.id, o.cls, o.pose[:3]) for o in res.objects])
        for o in res.objects:
            assert any(c == o.cls and math.dist(o.pose[:3], p[:3]) <= 0.3 for c, p in truth.values()), o
        assert res.relations_recorded >= 3
        stored = {o.id: o.cls for o in kb.objects()}
        box = next(i for i, c in stored.items() if c == "Box")
        counter = next(i for i, c in stored.items() if c == "Counter")
        assert kb.relation_counts(box, counter).get("On", 0) >= 1
    finally:
        kb.close()

"""``srp map`` on a building this project does not ship: two rooms, seven objects, a coke in
a box. Scored against the simulator's ground truth here, in the test, only."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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


def _layout(rng: np.random.Generator) -> str:
    """One draw of :func:`random_house`'s layout from ``rng``."""
    cx, cy = rng.uniform(1.2, 3.8), rng.uniform(0.4, 0.5)
    tx, ty, tyaw = rng.uniform(6.3, 8.7), rng.uniform(1.5, 2.0), rng.uniform(-0.6, 0.6)
    sx = rng.uniform(6.2, 8.8)
    a, b, c = rng.uniform(-0.6, -0.2), rng.uniform(0.2, 0.7), rng.uniform(-0.1, 0.1)
    small = ["Sprite", "Bowl", "Mug"][int(rng.integers(3))]
    ox, oy = rng.uniform(-0.35, 0.35), rng.uniform(-0.2, 0.2)
    head = HOUSE.split("objects:")[0]
    return head + f"""objects:
  - {{id: counter, class: Counter, pose: [{cx:.3f}, {cy:.3f}, 0.0, 0.0, 0.0, 0.0]}}
  - {{id: box, class: Box, on: counter, at: [{a:.3f}, 0.0]}}
  - {{id: coke, class: Coke, in: box}}
  - {{id: cup, class: Cup, on: counter, at: [{b:.3f}, {c:.3f}]}}
  - {{id: table, class: Table, pose: [{tx:.3f}, {ty:.3f}, 0.0, 0.0, 0.0, {tyaw:.3f}]}}
  - {{id: small, class: {small}, on: table, at: [{ox:.3f}, {oy:.3f}]}}
  - {{id: sofa, class: Sofa, pose: [{sx:.3f}, 3.5, 0.0, 0.0, 0.0, 0.0]}}
"""


def house_grid(text: str):
    """The generated house ``text`` loaded, and the navigator's occupancy grid of it from the robot's start."""
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.occupancy import GridConfig, OccupancyGrid
    from srp_kb.tasks.search_setup import mapped_obstacles

    with tempfile.TemporaryDirectory(prefix="srp-house-") as tmp:
        path = Path(tmp) / "house.yaml"
        path.write_text(text)
        scene = load_scene(path)
    start = (float(scene.robot[0]), float(scene.robot[1]))
    grid = OccupancyGrid.from_boxes(scene, [(o.pose, o.size) for o in mapped_obstacles(scene, get_catalog())],
                                    GridConfig(), [start])
    return scene, grid, start


def reachable_share(text: str) -> dict[str, float]:
    """Per room, the share of its free cells (the navigator's grid: walls and floor-standing
    objects, 0.30 m robot radius) that lie in the robot start's connected free region."""
    from shapely import contains_xy
    from shapely.geometry import Polygon

    scene, grid, start = house_grid(text)
    H, W = grid.shape
    gx, gy = np.meshgrid(grid.origin[0] + (np.arange(W) + 0.5) * grid.resolution,
                         grid.origin[1] + (np.arange(H) + 0.5) * grid.resolution)
    region = grid.labels[grid.cell(*start)]
    out = {}
    for room in scene.rooms:
        free = contains_xy(Polygon(room.polygon), gx, gy) & grid.free_mask
        out[room.id] = float((free & (grid.labels == region)).sum() / max(int(free.sum()), 1))
    return out


def random_house(seed: int) -> str:
    """A two-room building this project does not ship, its layout drawn from ``seed``: a
    counter against the kitchen wall with a box (a coke inside) and a cup on it, a table at a
    random place and yaw in the living room with a small object on it, a sofa by the wall.
    A layout whose table and sofa wall off the living room (less than ``0.9`` of either room's
    free space reachable from the robot's start) is drawn again from the same generator."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        text = _layout(rng)
        if min(reachable_share(text).values()) >= 0.9:
            return text
    raise RuntimeError(f"no connected layout in 50 draws from seed {seed}")


def _map_and_score(text: str, tmp: Path, required: set[str]) -> None:
    """Every object seen well (>= 30 % of it, 30 pixels, in >= 3 frames) is mapped within
    0.3 m with its class; every mapped object is a real one of its class within 0.3 m; at
    least 3 relation observations go into the KB, among them the box on the counter."""
    from srp_kb.kb import KnowledgeBase
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.detector import Detector
    from srp_kb.tasks.mapping import map_world

    path = tmp / "house.yaml"
    path.write_text(text)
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

    kb = KnowledgeBase.embedded(tmp / "kb")
    try:
        res = map_world(kb, scene, seed=0, on_frame=score)
        visible = sorted(k for k, n in seen.items() if n >= 3)
        assert required <= set(visible), visible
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


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_generated_houses_are_connected(seed: int) -> None:
    """Every generated house lets the robot reach both rooms from its start, and every obstacle
    of the mapping route (the counter, the table, the sofa) from at least one of its viewpoints."""
    from shapely.geometry import Polygon

    from srp_kb.tasks.mapping import MappingConfig, _viewpoint, route

    text = random_house(seed)
    assert min(reachable_share(text).values()) >= 0.9
    scene, grid, start = house_grid(text)
    cfg = MappingConfig()
    centres = {r.id: Polygon(r.polygon).centroid for r in scene.rooms}
    plan = route(scene, grid)
    assert {rid for rid, _ in plan} == set(centres)
    for rid, o in plan:
        base = math.atan2(centres[rid].y - o.y, centres[rid].x - o.x)
        vps = [_viewpoint(grid, (o.x, o.y), o.half + cfg.standoff, (o.x + math.cos(base + s), o.y + math.sin(base + s)))
               for s in cfg.view_sides]
        assert any(vp is not None and grid.reachable(start, vp[:2]) for vp in vps), (rid, o)


def test_the_blocked_layouts_are_redrawn() -> None:
    """The first draws of seeds 259822243 and 129911121 (round 10's "no path" houses) wall off
    the living room; the generator draws those seeds' houses again."""
    for seed in (259822243, 129911121):
        first = _layout(np.random.default_rng(seed))
        assert reachable_share(first)["living"] < 0.5
        assert random_house(seed) != first
        assert min(reachable_share(random_house(seed)).values()) >= 0.9


@pytest.mark.slow
def test_map_an_unseen_building(tmp_path: Path) -> None:
    """The hand-written house (a coke in a box on the counter, a sprite on the table, a sofa)."""
    _map_and_score(HOUSE, tmp_path, {"counter", "table", "sofa", "cup", "sprite", "box"})


@pytest.mark.slow
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1))
def test_map_generated_buildings(seed: int) -> None:
    """Random two-room layouts (:func:`random_house`): the same targets as the house above."""
    with tempfile.TemporaryDirectory(prefix="srp-house-") as tmp:
        _map_and_score(random_house(seed), Path(tmp), {"counter", "table", "sofa"})

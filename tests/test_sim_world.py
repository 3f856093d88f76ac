"""World from a scene: bodies from catalog parts, settling, ground truth = the file's graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from srp_kb.paths import scenes_dir
from srp_kb.scene.graph import scene_graph
from srp_kb.scene.loader import load_scene
from srp_kb.sim.world import World

SCENES = sorted((scenes_dir() / "tabletop").glob("*.yaml")) + sorted((scenes_dir() / "building").glob("*.yaml"))


def test_scenes_are_shipped() -> None:
    assert len(SCENES) >= 3


@pytest.mark.parametrize("path", SCENES, ids=lambda s: s.stem)
def test_settled_scene_keeps_its_graph(path: Path) -> None:
    scene = load_scene(path)
    with World.from_scene(scene, seed=0) as world:
        truth = world.scene_graph()
        expected = scene_graph(scene)
        assert truth.relations == expected.relations
        assert truth.clear == expected.clear
        assert truth.rooms == expected.rooms
        # settled: nothing is still moving, and nothing moved far from the file's pose
        lin, ang = world.speeds()
        assert lin < 0.02 and ang < 0.2
        for state in world.object_states():
            assert np.linalg.norm(np.subtract(state.pose[:3], scene.object(state.id).pose[:3])) < 0.03, state.id


def _tabletop(name: str = "start_breakfast_a") -> World:
    return World.from_scene(load_scene(scenes_dir() / "tabletop" / f"{name}.yaml"), seed=0)


def test_bodies_ids_and_static_furniture() -> None:
    with _tabletop() as world:
        assert set(world.bodies) == set(world.scene.ids())
        for oid, uid in world.bodies.items():
            assert world.id_of_body(uid) == oid
        assert world.id_of_body(world.robot.body) is None
        table = world.bodies["table"]
        assert p.getDynamicsInfo(table, -1, physicsClientId=world.client.id)[0] == 0.0  # static
        cup = world.bodies["cup"]
        assert p.getDynamicsInfo(cup, -1, physicsClientId=world.client.id)[0] > 0.0
        # the table stands in front of the robot, the object poses are the scene's world poses
        x, y, _ = world.robot.base_pose()
        assert world.pose_of("table")[0] > x + 0.4
        np.testing.assert_allclose(world.pose_of("table"), world.scene.object("table").pose, atol=1e-6)


def test_tray_is_open_at_the_top() -> None:
    """A ray straight down at the tray centre ends on its inner floor, not on a lid."""
    with _tabletop() as world:
        x, y, z = world.pose_of("tray")[:3]
        hit = p.rayTest((x, y, z + 0.5), (x, y, z - 0.1), physicsClientId=world.client.id)[0]
        assert hit[0] == world.bodies["tray"]
        assert hit[3][2] < z + 0.012  # base slab 0.008, well below the rim top


def test_building_walls_and_room_graph() -> None:
    scene = load_scene(scenes_dir() / "building" / "apartment.yaml")
    with World.from_scene(scene, seed=0) as world:
        assert len(world.walls) == len(scene.walls)
        aabb = p.getAABB(world.walls[0], physicsClientId=world.client.id)
        assert aabb[1][2] == pytest.approx(2.0, abs=0.01)
        assert world.scene_graph().rooms


def test_from_scene_is_reproducible() -> None:
    a, b = _tabletop(), _tabletop()
    try:
        np.testing.assert_allclose([s.pose for s in a.object_states()], [s.pose for s in b.object_states()])
    finally:
        a.close()
        b.close()

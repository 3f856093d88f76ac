"""Stowing the arm after a place never sweeps an object off the table (gen_14: a coke put
down 5 cm inside the table's edge beside the base was knocked to the floor by the elbow
coming down on the left)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as p
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

from srp_kb.scene.loader import load_scene
from srp_kb.sim import arm
from srp_kb.sim.carry import STOW_ROUTES, clear_stow
from srp_kb.sim.world import World

#: gen_14's table seen from the stand the coke was placed from (robot at the origin, facing +x)
SCENE = """\
srp_scene: 1
name: stow_beside
kind: tabletop
robot: {pose: [0.0, 0.0, 0.0]}
objects:
  - {id: table, class: Table, pose: [0.576, 0.498, 0.0, 0.0, 0.0, -0.937638], size: [1.713, 0.841, 0.74]}
  - {id: coke, class: Coke, on: table, at: [0.0, 0.0]}
"""


def _put(world: World, oid: str, x: float, y: float, yaw: float) -> None:
    """Stand ``oid`` upright on the table top at (x, y)."""
    z = p.getBasePositionAndOrientation(world.bodies[oid], physicsClientId=world.client.id)[0][2]
    quat = p.getQuaternionFromEuler((0.0, 0.0, yaw))
    p.resetBasePositionAndOrientation(world.bodies[oid], (x, y, z), quat, physicsClientId=world.client.id)
    world.step(60)


@settings(max_examples=6, deadline=None, phases=[Phase.explicit, Phase.reuse, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.floats(-0.03, 0.03), st.floats(-0.02, 0.02), st.floats(-math.pi, math.pi))
@example(0.03, 0.0, 0.5)   # the unchecked left stow knocks this one to the floor
def test_stow_leaves_an_object_beside_the_base_where_it_is(tmp_path: Path, dx: float, dy: float, yaw: float) -> None:
    path = tmp_path / "stow.yaml"
    path.write_text(SCENE)
    with World.from_scene(load_scene(path), seed=0) as world:
        # the hand in front, as after a place (the tucked arm's way out is blocked by the table here)
        world.robot.reset_joints(dict(zip(arm.CHAIN, arm.HIGH, strict=True)))
        _put(world, "coke", 0.132 + dx, 0.445 + dy, yaw)
        before = np.array(world.pose_of("coke")[:3])
        route = clear_stow(world)
        assert len(route) > 1                        # a route to a side exists here
        arm.stow(world)
        world.step(120)
        after = np.array(world.pose_of("coke")[:3])
        assert np.linalg.norm(after - before) < 0.005, (before, after)
        q = world.robot.joint_positions(arm.CHAIN)
        assert abs(q[1]) > 1.0                       # beside the robot, out of the camera's way
        assert arm.unstow(world)                     # and back in front from that side
        assert abs(world.robot.joint_positions(arm.CHAIN)[1]) < 0.1


def test_stow_prefers_the_left_when_it_is_clear() -> None:
    from srp_kb.paths import scenes_dir

    with World.from_scene(load_scene(scenes_dir() / "tabletop" / "start_breakfast_a.yaml"), seed=0) as world:
        assert arm.unstow(world)
        route = clear_stow(world)
        assert [tuple(q) for q in route] == [getattr(arm, n) for n in STOW_ROUTES[0]]

"""Place paths (srp_kb.sim.place_motion).

Regression of the shipped dinner_a knock-off fault run: the knocked plate came to rest on the
fork, was picked tilted 0.24 rad, and every place pose asked for the hand turned to make the
plate level: "no reachable free place on 'tray'". An object held askew is now placed with
the hand's present tilt, its lowest corner at the release height."""

from __future__ import annotations

import numpy as np
import pybullet as p
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.paths import scenes_dir
from srp_kb.scene.loader import load_scene
from srp_kb.sim.arm import CHAIN, ik_of, top_down
from srp_kb.sim.manipulation import GraspConfig, _attach
from srp_kb.sim.place_motion import plan_place
from srp_kb.sim.world import World

DINNER = scenes_dir() / "tabletop" / "start_dinner_a.yaml"


def _hold(world: World, obj: str, roll: float, grip: tuple[float, float, float]) -> None:
    """Put the gripper top-down at ``grip`` and ``obj`` in it, tilted ``roll`` about x."""
    ik = ik_of(world)
    q = ik.solve(np.array(grip), top_down(0.0), current=world.robot.joint_positions(CHAIN))
    assert q is not None
    world.robot.reset_joints(dict(zip(CHAIN, q.tolist(), strict=True)))
    pos, _ = world.robot.link_pose("gripper_link")
    quat = p.getQuaternionFromEuler((roll, 0.0, 1.5707963))
    p.resetBasePositionAndOrientation(world.bodies[obj], (pos[0], pos[1], pos[2] - 0.02), quat,
                                      physicsClientId=world.client.id)
    _attach(world, obj)


@settings(max_examples=4, deadline=None)
@given(st.floats(0.12, 0.35), st.sampled_from([1.0, -1.0]))
def test_a_plate_held_askew_is_put_on_the_tray(roll: float, sign: float) -> None:
    """The path ends with the tilted plate over the tray, its lowest corner at the release
    height above the tray floor (the tilt kept, not levelled by a hand it cannot reach)."""
    with World.from_scene(load_scene(DINNER), seed=0, settle=False) as world:
        _hold(world, "plate", sign * roll, (0.55, 0.32, 1.0))
        cfg = GraspConfig()
        plan = plan_place(world, "plate", "on", "tray", cfg, None)
        assert plan is not None
        path, quat, _ = plan
        ik = ik_of(world)
        g_pos, g_orn = ik.fk(path[-1], world.robot.base_pose())
        cid = world.client.id
        gp, go = world.robot.link_pose("gripper_link")
        o_pos, o_orn = p.getBasePositionAndOrientation(world.bodies["plate"], physicsClientId=cid)
        inv = p.invertTransform(gp.tolist(), go.tolist())
        rel = p.multiplyTransforms(inv[0], inv[1], o_pos, o_orn)
        pos, orn = p.multiplyTransforms(g_pos.tolist(), g_orn.tolist(), *rel)
        r = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        half = np.asarray(world.sizes["plate"]) / 2
        lowest = pos[2] - float(np.abs(r[2, :]) @ half)
        tray = world.pose_of("tray")
        floor = tray[2] + world.catalog.support_area("Tray", world.sizes["tray"], "on").height
        assert abs(lowest - (floor + cfg.release_drop)) < 0.008
        assert abs(r[2, 2] - np.cos(roll)) < 0.05          # the tilt is kept
        tx, ty = tray[:2]
        assert abs(pos[0] - tx) < 0.2 and abs(pos[1] - ty) < 0.15

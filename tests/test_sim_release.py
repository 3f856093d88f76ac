"""Letting go (srp_kb.sim.release): a pad still on a released object no longer collides with
it until the hand is away, so the rise cannot carry it up (gen_6's cup); nothing changes for
a release where no pad touches."""

from __future__ import annotations

import numpy as np
import pybullet as p
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.paths import scenes_dir
from srp_kb.scene.loader import load_scene
from srp_kb.sim import arm, manipulation
from srp_kb.sim.arm import CHAIN, move_path
from srp_kb.sim.grasps import grasp_frame
from srp_kb.sim.place_motion import line_ik
from srp_kb.sim.release import let_go, rejoin, touching
from srp_kb.sim.world import World

BREAKFAST = scenes_dir() / "tabletop" / "start_breakfast_a.yaml"


def _shift_hand(world: World, quat: np.ndarray, v: np.ndarray) -> None:
    start = np.asarray(world.robot.link_pose("gripper_link")[0])
    path = line_ik(world, start, start + v, quat, world.robot.joint_positions(CHAIN), 0.01)
    assert path is not None
    move_path(world, path)


@settings(max_examples=2, deadline=None)
@given(st.sampled_from([-1.0, 1.0]), st.floats(0.0, 0.003))
def test_a_pad_left_on_the_released_object_passes_through_it_until_the_hand_is_away(side: float,
                                                                                    press: float) -> None:
    """The open hand around the cup, the cup pushed against one pad (``side``, ``press`` into
    it): ``let_go`` parts them, the hand sweeping the pad 2 cm into the cup moves it no more
    than a brush, the rise leaves it on the table, and once the hand is away the collisions
    are back (``rejoin``); with no pad touching, ``let_go`` changes nothing."""
    with World.from_scene(load_scene(BREAKFAST), seed=3, settle=False) as world:
        uid = world.bodies["cup"]
        cup0 = np.array(world.pose_of("cup")[:3])
        arm.unstow(world)
        cfg = manipulation.GraspConfig()
        plan = manipulation._plan_grasp(world, grasp_frame(world, "cup"),
                                        cup0[2] + world.sizes["cup"][2] - cfg.below_top, cfg, obj_id="cup")
        assert plan is not None
        path, quat, opening = plan
        arm.move_gripper(world, opening)
        assert manipulation._run(world, path)
        assert not let_go(world, uid) and not world.released_apart        # nothing touches: as it was
        grip, orn = world.robot.link_pose("gripper_link")
        closing = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)[:, 1]
        closing[2] = 0.0
        closing /= np.linalg.norm(closing)
        shift = world.robot.gripper_opening() / 2 - world.sizes["cup"][0] / 2 + press
        pos, q = p.getBasePositionAndOrientation(uid, physicsClientId=world.client.id)
        p.resetBasePositionAndOrientation(uid, (np.asarray(pos) + side * shift * closing).tolist(), q,
                                          physicsClientId=world.client.id)
        world.step(5)
        assert touching(world, uid)
        pressed = np.array(world.pose_of("cup")[:3])
        assert let_go(world, uid) and world.released_apart == {uid}
        rejoin(world)
        assert world.released_apart == {uid}                 # the pad still overlaps it: kept apart
        _shift_hand(world, quat, -side * 0.02 * closing)     # the pad through the cup
        assert np.linalg.norm(np.array(world.pose_of("cup")[:2]) - pressed[:2]) < 0.005
        manipulation._retreat(world, quat, grip[2] + 0.15)
        world.step(60)
        cup = np.array(world.pose_of("cup")[:3])
        assert abs(cup[2] - cup0[2]) < 0.003                  # not carried up
        rejoin(world)
        assert not world.released_apart                       # away: the pads collide with it again

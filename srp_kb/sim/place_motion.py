"""Planning a place's arm path (seed 3.5.3: the place needs a collision-free trajectory to a
pose that makes the relation hold): place poses from :mod:`srp_kb.sim.place_poses`, for each
the hand's pose that puts the held object there, a straight rise to the transit height, a
carry around the taller neighbours (:func:`srp_kb.sim.carry.carry_route`) and a straight
descent to the release height; plus the IK line and height helpers pick and place share.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

from srp_kb.scene.geometry import footprint, z_range
from srp_kb.sim.arm import CHAIN, collides, ik_of
from srp_kb.sim.carry import CarryConfig, carry_route, held_rel_at
from srp_kb.sim.carry import obstacles as carry_obstacles
from srp_kb.sim.place_poses import Hand, PlaceConfig, sample_place_poses, yaw_options

if TYPE_CHECKING:
    from shapely.geometry import Polygon

    from srp_kb.sim.manipulation import GraspConfig
    from srp_kb.sim.world import World

#: the open fingers reach this far below gripper_link's origin
FINGER_HANG = 0.035
#: clearance above the highest object in reach when moving across, and the highest transit
TRANSIT_MARGIN = 0.04
TRANSIT_MAX = 1.30


def line_ik(world: World, start: np.ndarray, end: np.ndarray, quat: np.ndarray, q0: np.ndarray,
            step: float) -> list[np.ndarray] | None:
    """IK along a straight gripper path (each waypoint seeded by the last); None if one fails."""
    ik = ik_of(world)
    n = max(1, math.ceil(float(np.linalg.norm(end - start)) / step))
    out, q = [], q0
    for k in range(1, n + 1):
        q = ik.solve(start + (end - start) * k / n, quat, current=q)
        if q is None:
            return None
        out.append(q)
    return out


def transit_z(world: World, hang: float, exclude: set[str]) -> float:
    """Gripper height for moving over the table: ``hang`` (what hangs below the gripper: the
    fingers, or the held object) above the highest object within reach, capped by the arm."""
    x, y, _ = world.robot.base_pose()
    tops = [z_range(s.pose, s.size)[1] for s in world.object_states()
            if s.id not in exclude and math.hypot(s.pose[0] - x, s.pose[1] - y) < 1.6]
    return min(max(tops, default=0.0) + hang + TRANSIT_MARGIN, TRANSIT_MAX)


def ik_above(world: World, xy: np.ndarray, z_low: float, z_high: float, quat: np.ndarray,
             cur: np.ndarray) -> tuple[np.ndarray, float] | None:
    """IK at (x, y, z) for the highest reachable z from ``z_high`` down to ``z_low``; None at
    once when ``z_low`` itself is out of reach (the path goes down through it: one failing
    solve, not four, rules out a pose, most of a crowded place's cost)."""
    ik = ik_of(world)
    if z_high > z_low and ik.solve(np.array([xy[0], xy[1], z_low]), quat, current=cur) is None:
        return None
    for z in np.linspace(z_high, z_low, 4) if z_high > z_low else [z_low]:
        q = ik.solve(np.array([xy[0], xy[1], z]), quat, current=cur)
        if q is not None:
            return q, float(z)
    return None


def held_hand(world: World, obj_id: str) -> Hand:
    """How the gripper holds ``obj_id`` now, in the object's frame (for the palm's footprint)."""
    robot, cid = world.robot, world.client.id
    g_pos, g_orn = robot.link_pose("gripper_link")
    o_pos, o_orn = p.getBasePositionAndOrientation(world.bodies[obj_id], physicsClientId=cid)
    inv = p.invertTransform(g_pos.tolist(), g_orn.tolist())
    rel_inv = p.invertTransform(*p.multiplyTransforms(inv[0], inv[1], o_pos, o_orn))
    closing = np.array(p.getMatrixFromQuaternion(rel_inv[1])).reshape(3, 3)[:, 1]  # fingers' axis, object frame
    return Hand(float(rel_inv[0][0]), float(rel_inv[0][1]), math.atan2(closing[1], closing[0]))


def plan_place(world: World, obj_id: str, relation: str, target_id: str, cfg: GraspConfig,
               place_config: PlaceConfig | None, prefer_near: Sequence[str] = (),
               keep_away: Sequence[str] = (), spare: Sequence[str] = (), hints: Sequence[Polygon] = (),
               ) -> tuple[list[np.ndarray], np.ndarray, float] | None:
    """Joint path to the first reachable sampled pose: across at the transit height (a straight
    line), then straight down to the release height; and the transit height. With
    ``keep_away`` the pose is out of the way of those objects (a move aside); poses that leave
    room beside the objects of ``spare`` (still to be picked) come first; poses covering the
    demonstrated footprints ``hints`` before others (:func:`sample_place_poses`)."""
    robot, cid, uid = world.robot, world.client.id, world.bodies[obj_id]
    g_pos, g_orn = robot.link_pose("gripper_link")
    o_pos, o_orn = p.getBasePositionAndOrientation(uid, physicsClientId=cid)
    inv = p.invertTransform(g_pos.tolist(), g_orn.tolist())
    rel = p.multiplyTransforms(inv[0], inv[1], o_pos, o_orn)  # object in the gripper frame
    rel_inv = p.invertTransform(*rel)
    size = world.sizes[obj_id]
    held_bottom = z_range(world.pose_of(obj_id), size)[0]
    hang = float(g_pos[2]) - held_bottom
    z_t = max(transit_z(world, hang + 0.01, {obj_id}), float(g_pos[2]))
    drop = cfg.release_drop
    if relation == "in":  # release with the fingers above the rim: the object drops in
        rim = z_range(world.pose_of(target_id), world.sizes[target_id])[1]
        drop_rim = rim + 0.01 + FINGER_HANG - hang  # object bottom height that keeps fingers clear
    hand = held_hand(world, obj_id)
    # an object held askew (picked where it lay tilted or on its side): placed with the hand's
    # present tilt, its footprint the outline of its tilted box turned with the candidate yaw
    now = world.pose_of(obj_id)
    yaw_now = now[5]
    tilted = float(np.array(p.getMatrixFromQuaternion(o_orn)).reshape(3, 3)[2, 2]) < math.cos(0.1)
    shape = None
    if tilted:
        c, s_ = math.cos(-yaw_now), math.sin(-yaw_now)
        rel_xy = np.asarray(footprint(now, size).exterior.coords)[:-1] - np.asarray(o_pos[:2])
        shape = rel_xy @ np.array([[c, s_], [-s_, c]])       # [K, 2] outline at yaw 0
    poses = sample_place_poses(world, obj_id, relation, target_id, yaw_options(yaw_now),
                               place_config, hand, prefer_near, shape, keep_away=keep_away,
                               spare=spare, hints=hints)
    cur = robot.joint_positions(CHAIN)
    base_xy = np.asarray(robot.base_pose()[:2])
    obs_at: dict[float, list] = {}
    rise_cap: dict[tuple, float | None] = {}
    for pose in poses:
        bottom = pose[2] + drop
        if relation == "in":
            bottom = max(bottom, drop_rim)
        if tilted:   # the hand and object turned as they are about the vertical: lowest corner down
            turn = p.getQuaternionFromEuler((0.0, 0.0, pose[5] - yaw_now))
            orn = p.multiplyTransforms((0, 0, 0), turn, (0, 0, 0), o_orn)[1]
            r_o = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            centre_z = bottom + float(np.abs(r_o[2, :]) @ (np.asarray(size) / 2))
        else:
            orn = p.getQuaternionFromEuler((0.0, 0.0, pose[5]))
            centre_z = bottom + size[2] / 2
        grip_pos, grip_orn = p.multiplyTransforms((pose[0], pose[1], centre_z), orn, *rel_inv)
        target, quat = np.asarray(grip_pos), np.asarray(grip_orn)
        # the hand first rises (turning to the pose's yaw) where it is: no higher than it reaches
        # there (at the edge of the reach a tall held object cannot go to the full transit height,
        # and every pose's rise failed: gen_0); once per hand orientation
        key = tuple(np.round(quat, 3))
        if key not in rise_cap:
            up = ik_above(world, g_pos[:2], float(g_pos[2]), max(z_t, float(g_pos[2])), quat, cur)
            rise_cap[key] = None if up is None else up[1]
        if rise_cap[key] is None:
            continue
        z_top = max(min(z_t, rise_cap[key]), target[2] + 0.05)
        found = ik_above(world, target[:2], target[2] + 0.05, z_top, quat, cur)
        if found is None:
            continue
        q_pre, z_pre = found
        start = np.array([g_pos[0], g_pos[1], z_pre])
        # carried across at z_pre: around whatever stands taller than the carried bottom
        low = round(min(z_pre - hang, z_pre - FINGER_HANG), 3)
        if low not in obs_at:
            obs_at[low] = carry_obstacles(world, low, {obj_id})
        if shape is None:
            rel_fp = held_rel_at((pose[0], pose[1], bottom, 0.0, 0.0, pose[5]), size, target[:2])
        else:
            c, s_ = math.cos(pose[5]), math.sin(pose[5])
            rel_fp = shape @ np.array([[c, s_], [-s_, c]]) + np.array(pose[:2]) - target[:2]
        route = carry_route(start[:2], target[:2], rel_fp, obs_at[low], base_xy, CarryConfig())
        if route is None:
            continue
        across = line_ik(world, np.asarray(g_pos), start, quat, cur, 0.05) if abs(g_pos[2] - z_pre) > 0.01 else []
        if across is None:
            continue
        over, here, q = [], start, across[-1] if across else cur
        for xy in route:
            nxt = np.array([xy[0], xy[1], z_pre])
            leg = line_ik(world, here, nxt, quat, q, 0.06)
            if leg is None:
                break
            over += leg
            here, q = nxt, leg[-1]
        else:
            down = line_ik(world, here, target, quat, q, cfg.line_step)
            if down is None or collides(world, down[-1], {uid}):
                continue
            return [*across, *over, *down], quat, z_t
    return None

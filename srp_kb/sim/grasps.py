"""Top-down grasp frames of an object in any resting pose (seed 3.5.3: a pick needs a grasp
the gripper can close on): upright, turned about z or lying on its side.

The frame comes from the object's pose, not its class's upright size: of the object's three
local axes the most vertical one is "up"; the other two are horizontal, and the fingers
close across the narrower of them (a lying milk box is gripped across its 7 cm side, not
along its 20 cm length). Candidates add quarter turns where the wide side fits the gripper
too, and points off the middle along the long axis (away from a neighbour the palm would
hit), ordered so that the fingers open away from the nearest neighbour first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

from srp_kb.sim.fetch import MAX_OPENING

if TYPE_CHECKING:
    from srp_kb.sim.world import World


#: tilt (rad) of the approaches that lean the wrist away from a taller neighbour
TILT = 0.5


@dataclass(frozen=True)
class GraspFrame:
    """Grasp centre (world xyz, the object's middle), the width across the fingers at the
    first yaws, the (yaw, width) options, and the horizontal long axis with its half length."""

    centre: np.ndarray
    width: float
    yaws: list[tuple[float, float]]
    long_axis: np.ndarray
    half_long: float


def _rotation(pose: tuple[float, ...]) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(p.getQuaternionFromEuler(pose[3:6]))).reshape(3, 3)


def horizontal_axes(pose: tuple[float, ...], size: tuple[float, float, float]) -> tuple[int, int, int]:
    """(up, narrow, wide): indices of the object's local axes that point most vertically, and
    of the narrower and the wider horizontal one."""
    r = _rotation(pose)
    up = int(np.argmax(np.abs(r[2, :])))
    a, b = (k for k in range(3) if k != up)
    return (up, a, b) if size[a] <= size[b] else (up, b, a)


def _yaw_closing_along(direction: np.ndarray) -> float:
    """Gripper yaw whose fingers close along the horizontal ``direction`` (the closing axis
    is the gripper's y axis, (-sin yaw, cos yaw))."""
    return math.atan2(float(direction[1]), float(direction[0])) - math.pi / 2


def grasp_frame(world: World, obj_id: str) -> GraspFrame:
    """The top-down grasp frame of ``obj_id`` as it rests now (see the module docstring)."""
    pose, size = world.pose_of(obj_id), world.sizes[obj_id]
    r = _rotation(pose)
    mug = world.catalog.get(world.classes[obj_id]).shape == "mug"
    up, narrow, wide = horizontal_axes(pose, size)
    local = np.zeros(3)
    local[2] = size[2] / 2                       # the frame is the bottom face's centre
    if mug and up == 2:                          # grasp the body, not the handle
        local[0] = -size[0] / 2 + size[1] / 2
        narrow, wide = 1, 0
        body, other = size[1], size[1]
    else:
        body, other = size[narrow], size[wide]
    centre = np.asarray(pose[:3]) + r @ local

    def flat(k: int) -> np.ndarray:
        v = np.array([r[0, k], r[1, k], 0.0])
        n = float(np.linalg.norm(v))
        return v / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])

    yaw = _yaw_closing_along(flat(narrow))
    yaws = [(yaw, float(body)), (yaw + math.pi, float(body))]
    if other < MAX_OPENING - 0.01 and not mug:   # fits both ways: quarter turns too
        yaws += [(yaw + math.pi / 2, float(other)), (yaw - math.pi / 2, float(other))]
    yaws = [(math.remainder(y, 2 * math.pi), w) for y, w in yaws]
    half_long = 0.0 if mug else float(size[wide]) / 2
    return GraspFrame(centre, float(body), yaws, flat(wide), half_long)


def _neighbour_direction(world: World, obj_id: str, centre: np.ndarray, radius: float = 0.2) -> np.ndarray | None:
    """Unit horizontal direction from ``centre`` to the nearest other movable object within
    ``radius`` whose top is above the grasp centre (what open fingers or the palm could hit)."""
    best, out = radius, None
    for oid in world.dynamic_ids():
        if oid == obj_id or oid == world.held:
            continue
        pos = np.asarray(world.pose_of(oid)[:3])
        top = pos[2] + max(world.sizes[oid])   # generous: any orientation
        d = pos[:2] - centre[:2]
        dist = float(np.linalg.norm(d))
        if 1e-6 < dist < best and top > centre[2]:
            best, out = dist, d / dist
    return out


def grasp_candidates(world: World, obj_id: str, frame: GraspFrame, tilt: float = TILT,
                     ) -> list[tuple[np.ndarray, float, float, float]]:
    """(grasp point, yaw, width, tilt) to try: straight down at the middle first, then for a
    long object points off the middle along its long axis, the one away from the nearest
    neighbour first; at each point the yaws whose fingers open least towards that neighbour
    come first. Last, with a neighbour that stands above the grasp, the approaches tilted by
    ``tilt`` about the closing axis so that the wrist leans away from it (the approach comes
    in towards the neighbour, the wrist and palm stay clear of its top)."""
    near = _neighbour_direction(world, obj_id, frame.centre)

    def towards(yaw: float) -> float:   # |cos| of the closing axis to the neighbour
        if near is None:
            return 0.0
        return abs(-math.sin(yaw) * near[0] + math.cos(yaw) * near[1])

    base = sorted(frame.yaws[:2], key=lambda yw: towards(yw[0])) + \
        sorted(frame.yaws[2:], key=lambda yw: towards(yw[0]))
    if near is not None:   # a stable sort keeps the narrow-side grasps first among equals
        base = sorted(base, key=lambda yw: round(towards(yw[0]), 1))
    out = [(frame.centre, yaw, width, 0.0) for yaw, width in base]
    if frame.half_long >= 0.03:
        shift = min(0.025, frame.half_long - 0.015)
        signs = [1.0, -1.0]
        if near is not None and float(np.dot(frame.long_axis[:2], near[:2])) > 0:
            signs = [-1.0, 1.0]                     # away from the neighbour first
        narrow = [yw for yw in base if abs(yw[1] - frame.width) < 1e-9]
        for sign in signs:
            out += [(frame.centre + sign * shift * frame.long_axis, yaw, width, 0.0) for yaw, width in narrow[:2]]
    if near is not None and tilt > 0:
        for yaw, width in base:
            lean = math.cos(yaw) * near[0] + math.sin(yaw) * near[1]   # palm normal . neighbour
            if abs(lean) > 0.5:
                out.append((frame.centre, yaw, width, math.copysign(tilt, lean)))
    return out


def fingers_cut(world: World, q: np.ndarray, uid: int, opening: float, depth: float = 0.002) -> bool:
    """Whether the open fingers at chain values ``q`` [8] would cut more than ``depth`` into
    body ``uid`` (the object to grasp: closing on it needs them beside it, not in it). The
    joints are set for the query only and restored at once."""
    from srp_kb.sim.arm import CHAIN
    from srp_kb.sim.fetch import FINGER_JOINTS

    robot, cid = world.robot, world.client.id
    idx = [robot.joints[n].index for n in (*CHAIN, *FINGER_JOINTS)]
    saved = p.getJointStates(robot.body, idx, physicsClientId=cid)
    for i, v in zip(idx, [*q, opening / 2, opening / 2], strict=True):
        p.resetJointState(robot.body, i, float(v), physicsClientId=cid)
    cut = any(c[8] < -depth for f in robot.finger_links
              for c in p.getClosestPoints(robot.body, uid, 0.0, linkIndexA=f, physicsClientId=cid))
    for i, st in zip(idx, saved, strict=True):
        p.resetJointState(robot.body, i, st[0], st[1], physicsClientId=cid)
    return cut

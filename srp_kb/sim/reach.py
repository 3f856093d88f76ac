"""Moving the base to a nearby pose from which the arm reaches a point (seed 3.5.3: pick
and place need a collision-free arm trajectory; the base stands where one exists).

Candidates lie on rays around the point, facing it: on each ray the closest spot the base
fits (so anywhere along a table's edge), spread over approach directions and cheapest first
(travel at 1 m/s plus turning at 1.7 rad/s, the limits of seed 5.6). For each, the robot checks the stand
kinematically (the base clear of every body, ``feasible()`` -- the arm's IK -- holding
there) and then drives to the first that passes with the navigation primitive
(:func:`srp_kb.sim.navigation.navigate_to`: A* on the occupancy grid, turn and drive in
small steps, the clock advancing by the path); a stand it cannot drive to is skipped. A
held object rides along with the gripper.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pybullet as p

from srp_kb.sim.fetch import BASE_SPEED, BASE_TURN_RATE

if TYPE_CHECKING:
    from srp_kb.sim.world import World

#: distances (m) from the point to the base centre tried on each approach ray: the Fetch's
#: top-down IK reaches about 0.80 m from the base centre at table height
RADII = np.arange(0.42, 0.821, 0.04)
ANGLES = 48
#: first pass: approach directions at least this far apart (rad)
SPREAD = math.radians(20.0)
#: links of the base that must stay clear of furniture and walls
BASE_LINKS = ("base_link", "r_wheel_link", "l_wheel_link", "torso_fixed_link", "torso_lift_link")
MAX_CANDIDATES = 12
#: the base only moves this far on its own (further: navigate_to first), in a straight line
MAX_TRAVEL = 2.5
#: the Fetch base cylinder (fetch.urdf)
BASE_RADIUS = 0.28


def _held_rel(world: World) -> tuple | None:
    if world.held is None:
        return None
    cid = world.client.id
    g = world.robot.link_pose("gripper_link")
    o = p.getBasePositionAndOrientation(world.bodies[world.held], physicsClientId=cid)
    inv = p.invertTransform(g[0].tolist(), g[1].tolist())
    return p.multiplyTransforms(inv[0], inv[1], o[0], o[1])


def _set_base(world: World, pose: tuple[float, float, float], rel: tuple | None) -> None:
    world.robot.set_base_pose(*pose)
    if rel is None or world.held is None:
        return
    cid = world.client.id
    g = world.robot.link_pose("gripper_link")
    pos, orn = p.multiplyTransforms(g[0].tolist(), g[1].tolist(), *rel)
    uid = world.bodies[world.held]
    world.wake(world.held)
    p.resetBasePositionAndOrientation(uid, pos, orn, physicsClientId=cid)
    p.resetBaseVelocity(uid, (0, 0, 0), (0, 0, 0), physicsClientId=cid)


def base_is_free(world: World, margin: float = 0.03) -> bool:
    """Whether the base links keep ``margin`` from every static body, wall and object."""
    cid, robot = world.client.id, world.robot
    links = [robot.link_index(n) for n in BASE_LINKS]
    others = list(world.walls) + [uid for oid, uid in world.bodies.items() if oid != world.held]
    for uid in others:
        for link in links:
            if p.getClosestPoints(robot.body, uid, margin, linkIndexA=link, physicsClientId=cid):
                return False
    return True


def travel_time(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    """Turn towards b, drive, turn to b's heading: seconds at the base limits."""
    d = math.hypot(b[0] - a[0], b[1] - a[1])
    if d < 1e-6:
        return abs(math.remainder(b[2] - a[2], 2 * math.pi)) / BASE_TURN_RATE
    heading = math.atan2(b[1] - a[1], b[0] - a[0])
    turn = abs(math.remainder(heading - a[2], 2 * math.pi)) + abs(math.remainder(b[2] - heading, 2 * math.pi))
    return d / BASE_SPEED + turn / BASE_TURN_RATE


def stand_candidates(world: World, xy: np.ndarray, start: tuple[float, float, float],
                     grid: Any) -> list[tuple[float, float, float]]:
    """Stands facing ``xy`` that the base can stand on, one per approach direction (the
    closest free one of :data:`RADII` on each of :data:`ANGLES` rays: the most reach to
    spare), cheapest to drive to first; all within :data:`MAX_TRAVEL` of ``start``.

    Vectorised over the [ANGLES, RADII] grid of candidates (one free-space lookup)."""
    ang = 2 * np.pi * np.arange(ANGLES) / ANGLES                      # [A]
    xs = float(xy[0]) - np.cos(ang)[:, None] * RADII[None, :]        # [A, R]
    ys = float(xy[1]) - np.sin(ang)[:, None] * RADII[None, :]
    free = grid.free_xy(np.stack([xs.ravel(), ys.ravel()], axis=1)).reshape(xs.shape)
    free &= np.hypot(xs - start[0], ys - start[1]) <= MAX_TRAVEL
    rows = np.flatnonzero(free.any(axis=1))
    first = free[rows].argmax(axis=1)                                 # the closest free radius
    poses = [(float(xs[i, j]), float(ys[i, j]), float(ang[i])) for i, j in zip(rows, first, strict=True)]
    return sorted(poses, key=lambda pose: travel_time(start, pose))


def _spread(poses: list[tuple[float, float, float]], min_turn: float) -> list[tuple[float, float, float]]:
    """The poses reordered so that, cheapest first, each approach direction differs from those
    before it by at least ``min_turn`` (rad); the rest follow in their order."""
    first, rest = [], []
    for pose in poses:
        if all(abs(math.remainder(pose[2] - q[2], 2 * math.pi)) >= min_turn for q in first):
            first.append(pose)
        else:
            rest.append(pose)
    return first + rest


def reposition_base(world: World, xy: np.ndarray, feasible: Callable[[], bool],
                    max_stands: int = MAX_CANDIDATES, stand_effort: int | None = None) -> bool:
    """Move the base near ``xy`` so that ``feasible()`` holds; False (base restored) if none.

    Stands come from :func:`stand_candidates` (anywhere around the point the base fits, so
    along the whole table edge), spread over approach directions so that a neighbour that
    blocks the hand from one side is passed from another; at most ``max_stands`` the base
    fits on are checked, cheapest first, each with at most ``stand_effort`` IK iterations
    (:func:`srp_kb.sim.budget.ik_budget`), and the first that passes is driven to."""
    from srp_kb.sim.budget import ik_budget

    start = world.robot.base_pose()
    rel = _held_rel(world)
    grid_cache: dict[str, Any] = {}
    grid = _grid(world, grid_cache)
    tried = 0
    for pose in _spread(stand_candidates(world, xy, start, grid), SPREAD):
        _set_base(world, pose, rel)
        if not base_is_free(world):
            continue
        tried += 1
        if stand_effort is None:
            ok = feasible()
        else:
            with ik_budget(world, stand_effort) as budget:
                ok = feasible()
            if budget.ik.limit is not None and budget.ik.work >= budget.ik.limit:
                break            # the enclosing budget is spent: no stand can be checked
        _set_base(world, start, rel)
        if ok and _drive(world, pose, grid_cache):
            return True
        if tried >= max_stands:
            break
    _set_base(world, start, rel)
    return False


#: the grid the base drives on: finer than the building default and the base's own radius,
#: so that stands a few centimetres from the table edge are reachable
DRIVE_RESOLUTION = 0.025


def _grid(world: World, cache: dict[str, Any]) -> Any:
    """The occupancy grid the base drives on (built once per reposition)."""
    from srp_kb.sim.occupancy import OccupancyGrid

    if "grid" not in cache:
        cache["grid"] = OccupancyGrid.from_world(world, resolution=DRIVE_RESOLUTION, robot_radius=BASE_RADIUS)
    return cache["grid"]


def _drive(world: World, pose: tuple[float, float, float], cache: dict[str, Any]) -> bool:
    """Drive the base from where it stands to ``pose`` (navigation primitive); False if no path."""
    from srp_kb.sim.navigation import navigate_to

    res = navigate_to(world, pose, _grid(world, cache))
    if not res.ok:
        return False
    x, y, yaw = world.robot.base_pose()
    return math.hypot(x - pose[0], y - pose[1]) <= 0.02 and abs(math.remainder(yaw - pose[2], 2 * math.pi)) <= 0.05

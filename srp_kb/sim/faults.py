"""Fault injection for the SRP fault-recovery benchmark: a slipping first grasp, and an
object knocked off the tray after the n-th completed primitive (real physics pushes)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p
from shapely.geometry import Point

from srp_kb.scene.geometry import footprint, z_range

if TYPE_CHECKING:
    from srp_kb.sim.world import World


@dataclass(frozen=True)
class FaultInjection:
    """``slip_first_grasp``: the first grasp's constraint drops during the lift, the object
    falls back. ``knock_off_after_action``: after that many completed primitives an object on
    a tray is pushed off it (once)."""

    slip_first_grasp: bool = False
    knock_off_after_action: int | None = None

    @property
    def any(self) -> bool:
        return self.slip_first_grasp or self.knock_off_after_action is not None


#: push speed (m/s) and its upward part, enough to clear a tray rim and land beside the tray
PUSH_SPEED = 1.2
PUSH_UP = 1.0
PUSH_STEPS = 240


def should_slip(world: World) -> bool:
    """True for the grasp that the fault makes slip (the first one)."""
    return world.faults.slip_first_grasp and world.grasps == 1


def on_tray(world: World) -> list[str]:
    """Objects whose ground-truth supporter is a tray (class Tray), sorted."""
    graph = world.scene_graph()
    out = []
    for rel, a, b in graph.relations:
        if rel in ("on", "in") and world.classes.get(b, "").lower() == "tray" and a != world.held:
            out.append(a)
    return sorted(out)


def knock_off(world: World) -> str | None:
    """Push one object (seeded choice) off its tray with a real velocity; returns its id."""
    victims = on_tray(world)
    if not victims:
        return None
    graph = world.scene_graph()
    clear = [v for v in victims if v in graph.clear]  # rather an object nothing rests on
    pool = clear or victims
    victim = pool[int(world.rng.integers(len(pool)))]
    tray = graph.supporter[victim]
    # push off the tray over a near rim with table beyond it (a knocked object lands beside the
    # tray, not on the floor, and within the arm's reach)
    tx, ty, _, _, _, tyaw = world.pose_of(tray)
    ox, oy = world.pose_of(victim)[:2]
    c, s_ = math.cos(tyaw), math.sin(tyaw)
    hx, hy = world.sizes[tray][0] / 2, world.sizes[tray][1] / 2
    under = graph.supporter.get(tray)
    land = footprint(world.pose_of(under), world.sizes[under]) if under in world.bodies else None
    reach = 0.5 * max(world.sizes[victim][:2]) + 0.06
    best, d = -math.inf, np.array([1.0, 0.0])
    lx, ly = c * (ox - tx) + s_ * (oy - ty), -s_ * (ox - tx) + c * (oy - ty)
    robot = np.asarray(world.robot.base_pose()[:2], dtype=float)
    for local in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)):
        w = np.array([c * local[0] - s_ * local[1], s_ * local[0] + c * local[1]])
        edge = hx if local[0] else hy
        centre = np.array([tx, ty]) + w * (edge + reach)
        margin = -1.0 if land is None else land.exterior.distance(Point(*centre)) * (
            1.0 if land.contains(Point(*centre)) else -1.0)
        to_rim = (hx - local[0] * lx) if local[0] else (hy - local[1] * ly)
        # on the table with room to spare first, then a short way over the rim that lands
        # near the robot (within the arm's reach)
        score = (10.0 if margin > 0.05 else margin) - to_rim - float(np.linalg.norm(centre - robot))
        if score > best:
            best, d = score, w
    cid = world.client.id
    uid = world.bodies[victim]
    world.wake(victim)
    tray_fp = footprint(world.pose_of(tray), world.sizes[tray])
    # a hop straight up until it clears the rim, then a sustained sideways shove (no spin) until
    # it is clear of the tray; then it is let go where it is
    rim = z_range(world.pose_of(tray), world.sizes[tray])[1] + 0.01
    for _ in range(PUSH_STEPS // 4):
        if z_range(world.pose_of(victim), world.sizes[victim])[0] > rim:
            break
        p.resetBaseVelocity(uid, [0, 0, PUSH_UP], [0, 0, 0], physicsClientId=cid)
        world.step(1)
    for _ in range(PUSH_STEPS):
        v = p.getBaseVelocity(uid, physicsClientId=cid)[0]
        p.resetBaseVelocity(uid, [PUSH_SPEED * d[0], PUSH_SPEED * d[1], v[2]], [0, 0, 0], physicsClientId=cid)
        world.step(1)
        if not footprint(world.pose_of(victim), world.sizes[victim]).intersects(tray_fp):
            p.resetBaseVelocity(uid, [0, 0, 0], [0, 0, 0], physicsClientId=cid)  # clear of it: stop
            break
    world.settle()
    return victim


def after_primitive(world: World) -> str | None:
    """Count a completed primitive; fire the knock-off fault when its turn comes."""
    world.primitives_done += 1
    n = world.faults.knock_off_after_action
    if n is not None and world.primitives_done == n:
        return knock_off(world)
    return None

"""Fault injection for the SRP fault-recovery benchmark: a slipping first grasp, and an
object knocked off the tray after the n-th completed primitive (real physics pushes)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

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
PUSH_SPEED = 1.4
PUSH_UP = 1.0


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
    victim = victims[int(world.rng.integers(len(victims)))]
    tray = next(b for rel, a, b in world.scene_graph().relations if a == victim and rel in ("on", "in"))
    vx, vy = np.array(world.pose_of(victim)[:2]) - np.array(world.pose_of(tray)[:2])
    if math.hypot(vx, vy) < 1e-3:
        vx, vy = 0.0, 1.0
    d = np.array([vx, vy]) / math.hypot(vx, vy)
    cid = world.client.id
    p.resetBaseVelocity(world.bodies[victim], [PUSH_SPEED * d[0], PUSH_SPEED * d[1], PUSH_UP], [0, 0, 0],
                        physicsClientId=cid)
    world.step(120)
    world.settle()
    return victim


def after_primitive(world: World) -> str | None:
    """Count a completed primitive; fire the knock-off fault when its turn comes."""
    world.primitives_done += 1
    n = world.faults.knock_off_after_action
    if n is not None and world.primitives_done == n:
        return knock_off(world)
    return None

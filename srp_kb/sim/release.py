"""Letting go of a placed object (seed 3.5.3: a place ends with the object resting where the
relation holds and the hand away from it).

On release the fingers open and the grasp constraint goes.  A finger pad that sank into the
object's surface while it was held (pybullet's box-cylinder contact: gen_6's cup, carried
onto a plate) stays stuck to it: contacts with opposing normals hold the object against
gravity on the one pad, and it follows the hand in every direction -- measured from the
saved release state of gen_6, a 2 cm move out along the contact normal, 1.5 cm in, 4 cm
either way along the cup's tangent each dragged the cup along and the rise then lifted it
10 cm, before it fell.  No motion of a real hand corresponds to that artefact, so
:func:`let_go` checks the finger contacts with the released body after the opening and,
where a pad still touches it, switches the collisions of the finger pads with that body off
until the hand is away (:func:`rejoin`, after the rise and the stow; a pad still overlapping
the body then keeps it off until the next pick starts).  The object drops the release
height (about 1 cm) and rests as placed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import pybullet as p

if TYPE_CHECKING:
    from srp_kb.sim.world import World


@dataclass(frozen=True)
class ReleaseConfig:
    """What counts as a pad touching the released body, and as clear of it again (m)."""

    touch: float = 0.001
    clear: float = 0.004


def touching(world: World, uid: int, within: float = ReleaseConfig.touch) -> bool:
    """Whether a finger pad lies within ``within`` of body ``uid``."""
    robot, cid = world.robot, world.client.id
    return any(p.getClosestPoints(robot.body, uid, within, linkIndexA=f, physicsClientId=cid)
               for f in robot.finger_links)


def _filter(world: World, uid: int, enable: bool) -> None:
    robot, cid = world.robot, world.client.id
    for f in robot.finger_links:
        p.setCollisionFilterPair(robot.body, uid, f, -1, int(enable), physicsClientId=cid)


def let_go(world: World, uid: int, config: ReleaseConfig | None = None) -> bool:
    """After the fingers opened and the constraint went: where a pad still touches body
    ``uid``, its collisions with the pads go off (module docstring); True if they did."""
    cfg = config or ReleaseConfig()
    if not touching(world, uid, cfg.touch):
        return False
    _filter(world, uid, False)
    world.released_apart.add(uid)
    return True


def rejoin(world: World, config: ReleaseConfig | None = None, force: bool = False) -> None:
    """Switch the pads' collisions back on with every body :func:`let_go` parted them from
    that no pad overlaps any more (all of them with ``force``: before a grasp closes)."""
    cfg = config or ReleaseConfig()
    for uid in sorted(world.released_apart):
        if force or not touching(world, uid, cfg.clear):
            _filter(world, uid, True)
            world.released_apart.discard(uid)
